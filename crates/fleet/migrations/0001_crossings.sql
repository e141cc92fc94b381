-- 0001: the fleet's crossings, one row per (fleet, trailer, bridge, entry time), and the
-- messages that could not be stored as crossings, kept with the reason. Released: never edit;
-- add 0002_*.sql instead.
CREATE TABLE crossings (
    id BIGSERIAL PRIMARY KEY,
    fleet TEXT NOT NULL,
    trailer TEXT NOT NULL,
    bridge_id TEXT NOT NULL,
    t_enter_ns BIGINT NOT NULL,
    t_exit_ns BIGINT,
    outcome TEXT,
    complete BOOLEAN,
    speed_mps DOUBLE PRECISION,
    report JSONB NOT NULL,
    source_row BIGINT NOT NULL,
    stream_seq BIGINT NOT NULL,
    received_at TIMESTAMPTZ NOT NULL DEFAULT now(),
    CONSTRAINT crossings_identity UNIQUE (fleet, trailer, bridge_id, t_enter_ns)
);
CREATE INDEX crossings_bridge_time ON crossings (bridge_id, t_enter_ns);

CREATE TABLE rejected_messages (
    id BIGSERIAL PRIMARY KEY,
    subject TEXT NOT NULL,
    stream_seq BIGINT NOT NULL UNIQUE,
    reason TEXT NOT NULL,
    payload BYTEA NOT NULL,
    received_at TIMESTAMPTZ NOT NULL DEFAULT now()
);
