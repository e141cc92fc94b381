-- 0014: what the bridge evaluation reads on every round, kept small. Each (bridge, trailer)'s
-- crossings stored and latest entry time, kept by a trigger on crossings in the same
-- transaction as the crossings, so that an evaluation finds the trailers whose crossings
-- changed by reading one row per trailer instead of counting all the bridge's crossings
-- (crates/fleet/src/evaluate.rs). Nothing deletes or updates crossings (as 0012 says); a later
-- migration that does must keep this table too. And the reports are compressed with lz4
-- instead of pglz (new rows; the worker's insert spent more time compressing than parsing).
-- Released: never edit; add a later migration instead.

ALTER TABLE crossings ALTER COLUMN report SET COMPRESSION lz4;

CREATE TABLE bridge_trailer_counts (
    fleet TEXT NOT NULL,
    bridge_id TEXT NOT NULL,
    trailer TEXT NOT NULL,
    -- count(*) and max(t_enter_ns) of the pair's crossings.
    n_crossings BIGINT NOT NULL,
    last_t_ns BIGINT NOT NULL,
    PRIMARY KEY (fleet, bridge_id, trailer)
);

-- One statement's new crossings, keys in order (two transactions meeting on the same pairs
-- take their row locks in the same order).
CREATE FUNCTION crossings_count_trailers() RETURNS trigger LANGUAGE plpgsql AS $$
BEGIN
    INSERT INTO bridge_trailer_counts AS s (fleet, bridge_id, trailer, n_crossings, last_t_ns)
    SELECT fleet, bridge_id, trailer, count(*), max(t_enter_ns) FROM new_crossings
    GROUP BY 1, 2, 3 ORDER BY 1, 2, 3
    ON CONFLICT (fleet, bridge_id, trailer) DO UPDATE
        SET n_crossings = s.n_crossings + EXCLUDED.n_crossings,
            last_t_ns = greatest(s.last_t_ns, EXCLUDED.last_t_ns);
    RETURN NULL;
END;
$$;

-- No crossing may be stored between the trigger and the backfill below.
LOCK TABLE crossings IN SHARE ROW EXCLUSIVE MODE;

CREATE TRIGGER crossings_trailer_counts AFTER INSERT ON crossings
    REFERENCING NEW TABLE AS new_crossings
    FOR EACH STATEMENT EXECUTE FUNCTION crossings_count_trailers();

INSERT INTO bridge_trailer_counts (fleet, bridge_id, trailer, n_crossings, last_t_ns)
SELECT fleet, bridge_id, trailer, count(*), max(t_enter_ns) FROM crossings GROUP BY 1, 2, 3;
