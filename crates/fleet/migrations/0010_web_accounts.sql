-- 0010: the dashboard's accounts, sessions and alarm acknowledgements (crates/web). Each
-- account belongs to one fleet and has one role. Sessions are kept server-side: the cookie
-- holds a random token, the row its expiry and its CSRF token. Acknowledgements and account
-- changes are an append-only audit trail: rows are never updated or deleted (a trigger
-- refuses it). Released: never edit; add a later migration instead.
CREATE TABLE web_users (
    id BIGSERIAL PRIMARY KEY,
    fleet TEXT NOT NULL,
    username TEXT NOT NULL UNIQUE,
    role TEXT NOT NULL CHECK (role IN ('viewer', 'engineer', 'admin')),
    password_hash TEXT NOT NULL,
    disabled BOOLEAN NOT NULL DEFAULT false,
    created_at TIMESTAMPTZ NOT NULL DEFAULT now()
);

CREATE TABLE web_sessions (
    token TEXT PRIMARY KEY,
    user_id BIGINT NOT NULL REFERENCES web_users (id) ON DELETE CASCADE,
    csrf TEXT NOT NULL,
    created_at TIMESTAMPTZ NOT NULL DEFAULT now(),
    expires_at TIMESTAMPTZ NOT NULL
);
CREATE INDEX web_sessions_expiry ON web_sessions (expires_at);

CREATE TABLE alarm_acknowledgements (
    id BIGSERIAL PRIMARY KEY,
    fleet TEXT NOT NULL,
    alarm_id BIGINT NOT NULL,
    username TEXT NOT NULL,
    comment TEXT NOT NULL,
    acknowledged_at TIMESTAMPTZ NOT NULL DEFAULT now()
);
CREATE INDEX alarm_acknowledgements_alarm ON alarm_acknowledgements (fleet, alarm_id);

CREATE TABLE web_audit (
    id BIGSERIAL PRIMARY KEY,
    fleet TEXT NOT NULL,
    actor TEXT NOT NULL,
    action TEXT NOT NULL,
    detail TEXT NOT NULL,
    at TIMESTAMPTZ NOT NULL DEFAULT now()
);

CREATE FUNCTION web_append_only() RETURNS trigger LANGUAGE plpgsql AS $$
BEGIN
    RAISE EXCEPTION '% is an append-only audit trail: % refused', TG_TABLE_NAME, TG_OP;
END;
$$;
CREATE TRIGGER alarm_acknowledgements_append_only BEFORE UPDATE OR DELETE ON alarm_acknowledgements
    FOR EACH ROW EXECUTE FUNCTION web_append_only();
CREATE TRIGGER web_audit_append_only BEFORE UPDATE OR DELETE ON web_audit
    FOR EACH ROW EXECUTE FUNCTION web_append_only();

-- The bridges page's per-fleet counts over the last 30 days.
CREATE INDEX crossings_fleet_bridge_time ON crossings (fleet, bridge_id, received_at);
