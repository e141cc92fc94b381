-- 0002: the fleet statistic, the bridges' states, alarms and trailer flags. These tables are
-- the contract other readers (the dashboard) build on: the columns documented here keep their
-- meaning; a change is a new migration. Released: never edit; add 0003_*.sql instead.
--
-- How they are filled (crates/fleet/src/evaluate.rs): every report an ingest worker stores
-- queues its (fleet, bridge) in evaluation_queue in the same transaction. A worker then
-- evaluates the bridge under a per-bridge advisory lock: it refreshes trailer_bridge_stats for
-- the bridge's trailers, updates their trailer_flags, combines the unflagged trailers' p-values
-- into one bridge_evaluations row, opens or closes the bridge's alarm, and dequeues the bridge,
-- all in one transaction. A worker killed in between leaves the bridge queued, and the next
-- worker evaluates it: each evaluation is written once.

-- Bridges waiting for an evaluation.
CREATE TABLE evaluation_queue (
    fleet TEXT NOT NULL,
    bridge_id TEXT NOT NULL,
    -- When a stored report last queued it.
    queued_at TIMESTAMPTZ NOT NULL DEFAULT now(),
    PRIMARY KEY (fleet, bridge_id)
);

-- Each trailer's own change statistic on each bridge: the trailer's speed-matched baseline
-- (its first `baseline_n` usable crossings of the bridge, gross outliers screened as the
-- processor does) against its last `sliding_n` usable crossings, with a permutation p-value.
CREATE TABLE trailer_bridge_stats (
    fleet TEXT NOT NULL,
    trailer TEXT NOT NULL,
    bridge_id TEXT NOT NULL,
    -- Entry time (trailer clock, ns) of the trailer's latest crossing of the bridge these
    -- figures include.
    t_ns BIGINT NOT NULL,
    -- The trailer's crossings of the bridge stored, and those usable for the statistic
    -- (complete, good quality, a finite damping indicator of the trailer's kind).
    n_crossings BIGINT NOT NULL,
    n_usable BIGINT NOT NULL,
    -- Baseline size reached (< the configured size while learning) and current-set size.
    baseline_n INTEGER NOT NULL,
    sliding_n INTEGER NOT NULL,
    -- Baseline minus current at matched speed in units of the 2 % -> 3 % expected fall
    -- (positive: damping rose); NULL while learning.
    statistic DOUBLE PRECISION,
    -- One-sided permutation p-value of `statistic` over splits of baseline and current set
    -- together: (1 + splits at or above it) / (1 + splits); NULL while learning.
    p_value DOUBLE PRECISION,
    -- 'learning' (baseline not complete) or 'compared'.
    state TEXT NOT NULL CHECK (state IN ('learning', 'compared')),
    updated_at TIMESTAMPTZ NOT NULL DEFAULT now(),
    PRIMARY KEY (fleet, trailer, bridge_id)
);

-- One row per evaluation of a bridge (appended, never updated).
CREATE TABLE bridge_evaluations (
    id BIGSERIAL PRIMARY KEY,
    fleet TEXT NOT NULL,
    bridge_id TEXT NOT NULL,
    evaluated_at TIMESTAMPTZ NOT NULL DEFAULT now(),
    -- Entry time (trailer clock, ns) of the latest crossing the evaluation includes.
    t_ns BIGINT NOT NULL,
    -- The fleet statistic: Stouffer's Z of the unflagged compared trailers' p-values,
    -- sum(Phi^-1(1 - p_i)) / sqrt(K); NULL while learning. Standard normal with no change.
    statistic DOUBLE PRECISION,
    -- Its one-sided p-value, 1 - Phi(statistic); NULL while learning.
    p_value DOUBLE PRECISION,
    -- Alarm threshold on `statistic` (Phi^-1(1 - alarm rate per evaluation)) and warning
    -- threshold (Phi^-1(1 - warning rate per evaluation)).
    threshold DOUBLE PRECISION NOT NULL,
    warning_threshold DOUBLE PRECISION NOT NULL,
    -- learning: no unflagged trailer has a complete baseline; alarm: statistic > threshold;
    -- warning: statistic > warning_threshold; normal otherwise.
    state TEXT NOT NULL CHECK (state IN ('learning', 'normal', 'warning', 'alarm')),
    -- Trailers whose statistic entered (K), trailers with crossings of the bridge, trailers
    -- left out because flagged, and the bridge's crossings stored.
    n_trailers INTEGER NOT NULL,
    n_trailers_seen INTEGER NOT NULL,
    n_trailers_flagged INTEGER NOT NULL,
    n_crossings BIGINT NOT NULL
);
CREATE INDEX bridge_evaluations_bridge ON bridge_evaluations (fleet, bridge_id, id);

-- Each bridge's current state: its latest evaluation.
CREATE VIEW bridge_states AS
SELECT DISTINCT ON (fleet, bridge_id)
    fleet, bridge_id, id AS evaluation_id, evaluated_at, t_ns, statistic, p_value, threshold,
    warning_threshold, state, n_trailers, n_trailers_seen, n_trailers_flagged, n_crossings
FROM bridge_evaluations
ORDER BY fleet, bridge_id, id DESC;

-- A bridge's alarm: opened by the first evaluation in state 'alarm', closed by the first
-- later one in state 'normal' (a 'warning' keeps it open). At most one open per bridge.
CREATE TABLE alarms (
    id BIGSERIAL PRIMARY KEY,
    fleet TEXT NOT NULL,
    bridge_id TEXT NOT NULL,
    opened_at TIMESTAMPTZ NOT NULL DEFAULT now(),
    -- The opening evaluation (bridge_evaluations.id), its statistic and threshold, and the
    -- entry time of its latest crossing.
    evaluation_id BIGINT NOT NULL REFERENCES bridge_evaluations (id),
    statistic DOUBLE PRECISION NOT NULL,
    threshold DOUBLE PRECISION NOT NULL,
    t_ns BIGINT NOT NULL,
    -- NULL while open; then when, and by which evaluation, it closed.
    closed_at TIMESTAMPTZ,
    closed_evaluation_id BIGINT REFERENCES bridge_evaluations (id)
);
CREATE UNIQUE INDEX alarms_one_open ON alarms (fleet, bridge_id) WHERE closed_at IS NULL;

-- A trailer whose own statistics move on many bridges at once while the other trailers'
-- statistics on the same bridges do not: a trailer problem (sensor, payload). While a flag is
-- open the trailer is left out of every bridge's fleet statistic. At most one open per trailer.
CREATE TABLE trailer_flags (
    id BIGSERIAL PRIMARY KEY,
    fleet TEXT NOT NULL,
    trailer TEXT NOT NULL,
    flagged_at TIMESTAMPTZ NOT NULL DEFAULT now(),
    -- One line for a person, e.g. 'moved on 4 of 5 bridges, the fleet on 0 of 12'.
    reason TEXT NOT NULL,
    -- {"bridges": n, "moved": m, "share": m/n, "fleet_share": x, "moved_bridges": [...]}.
    detail JSONB NOT NULL,
    -- NULL while open; set when the trailer no longer moves alone.
    cleared_at TIMESTAMPTZ
);
CREATE UNIQUE INDEX trailer_flags_one_open ON trailer_flags (fleet, trailer)
    WHERE cleared_at IS NULL;

-- A trailer's health summaries as its uplink sends them (none does yet: the table is here so
-- that readers can rely on it). `at` is the summary's time, `payload` the summary as sent.
CREATE TABLE trailer_health (
    fleet TEXT NOT NULL,
    trailer TEXT NOT NULL,
    at TIMESTAMPTZ NOT NULL,
    payload JSONB NOT NULL,
    received_at TIMESTAMPTZ NOT NULL DEFAULT now(),
    PRIMARY KEY (fleet, trailer, at)
);
