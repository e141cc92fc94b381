-- 0015: each bridge is evaluated at most once per `evaluate_every` (fleet.toml
-- `[statistic] evaluate_every_s`, a day by default), however many stored crossings queue it
-- meanwhile, so that the alarm's false-alarm rate per evaluation bounds a yearly rate (at most
-- `alarm_rate` times the evaluations a year holds). Stored reports still queue their bridge at
-- once (evaluation_queue); a worker dequeues a bridge only when its last evaluation here is
-- at least `evaluate_every` old, in the same transaction that evaluates it and records the
-- new time (crates/fleet/src/evaluate.rs). Times are the database's clock.
-- Released: never edit; add a later migration instead.

CREATE TABLE bridge_schedule (
    fleet TEXT NOT NULL,
    bridge_id TEXT NOT NULL,
    -- When the bridge was last evaluated (the evaluating transaction's now()), whether or not
    -- the evaluation found anything new to write.
    last_evaluated_at TIMESTAMPTZ NOT NULL,
    PRIMARY KEY (fleet, bridge_id)
);

INSERT INTO bridge_schedule (fleet, bridge_id, last_evaluated_at)
SELECT fleet, bridge_id, max(evaluated_at) FROM bridge_evaluations GROUP BY fleet, bridge_id;
