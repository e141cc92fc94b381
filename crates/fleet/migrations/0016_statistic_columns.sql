-- 0016: the fleet statistic's reading of each crossing in columns of its own, filled by the
-- ingest worker from the report it stores (crate::statistic::usable_report, the same rule the
-- evaluation applies to a report's JSON), so that an evaluation reads three numbers per
-- crossing instead of decompressing and parsing each report's jsonb. Rows stored before this
-- migration keep stat_read false and are read from their report as before.
-- Released: never edit; add a later migration instead.

ALTER TABLE crossings
    -- Whether the stat_* columns were filled when the row was stored.
    ADD COLUMN stat_read BOOLEAN NOT NULL DEFAULT false,
    -- The damping indicator's kind; NULL when the crossing is not usable for the statistic
    -- (incomplete, a quality flag, no finite indicator or no positive speed).
    ADD COLUMN stat_kind TEXT,
    -- The indicator's value and its expected fall for the reference damping rise; the speed is
    -- the speed_mps column.
    ADD COLUMN stat_value DOUBLE PRECISION,
    ADD COLUMN stat_expected_fall DOUBLE PRECISION;
