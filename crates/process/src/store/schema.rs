//! Schema migrations of the results store, applied in order; `PRAGMA user_version` records how
//! many have run. Append new migrations; never edit one that has shipped.

use rusqlite::Connection;

use crate::error::{ProcessError, Result};

/// The migrations; migration `i` brings the schema to version `i + 1`.
pub const MIGRATIONS: &[&str] = &[
    // 1: crossings, their indicators and quality, per-bridge baselines.
    "CREATE TABLE crossings (
        id INTEGER PRIMARY KEY,
        bridge_id TEXT NOT NULL,
        t_enter_ns INTEGER NOT NULL,
        t_exit_ns INTEGER NOT NULL,
        outcome TEXT NOT NULL,
        complete INTEGER NOT NULL,
        direction INTEGER NOT NULL,
        speed_mps REAL NOT NULL,
        lag_s REAL,
        fs_hz REAL NOT NULL,
        samples INTEGER NOT NULL,
        truth_damping REAL,
        report_json TEXT NOT NULL
     );
     CREATE INDEX crossings_bridge_time ON crossings (bridge_id, t_enter_ns);
     CREATE TABLE indicators (
        crossing_id INTEGER PRIMARY KEY REFERENCES crossings (id) ON DELETE CASCADE,
        peak_freq_hz REAL NOT NULL,
        peak_psd REAL NOT NULL,
        band_power REAL NOT NULL,
        damping_ratio REAL,
        band_power_ratio REAL
     );
     CREATE TABLE quality (
        crossing_id INTEGER PRIMARY KEY REFERENCES crossings (id) ON DELETE CASCADE,
        flags TEXT NOT NULL,
        missing_front INTEGER NOT NULL,
        missing_rear INTEGER NOT NULL,
        longest_gap_s REAL NOT NULL,
        saturated_samples INTEGER NOT NULL,
        clipped_runs INTEGER NOT NULL,
        speed_cv REAL NOT NULL,
        gnss_fixes INTEGER NOT NULL,
        gnss_poor_fixes INTEGER NOT NULL,
        max_dead_reckoning_s REAL NOT NULL
     );
     CREATE TABLE baselines (
        bridge_id TEXT PRIMARY KEY,
        n INTEGER NOT NULL,
        mean_log10 REAL,
        std_log10 REAL,
        snapshot_json TEXT NOT NULL,
        updated_ns INTEGER NOT NULL
     );",
    // 2: change statistics of each crossing against its baseline.
    "CREATE TABLE change (
        crossing_id INTEGER PRIMARY KEY REFERENCES crossings (id) ON DELETE CASCADE,
        value_log10 REAL NOT NULL,
        z REAL,
        shift_log10 REAL NOT NULL,
        p_value REAL,
        warning INTEGER NOT NULL
     );",
    // 3: the excitation-normalised damping indicator and its speed-matched change statistic
    // (docs/study-detection). The log10-peak change rows are kept under their own name; the
    // baselines' statistics lose their unit in the column name, and say their indicator.
    "ALTER TABLE change RENAME TO change_log10_peak;
     CREATE TABLE damping (
        crossing_id INTEGER PRIMARY KEY REFERENCES crossings (id) ON DELETE CASCADE,
        indicator TEXT NOT NULL,
        value REAL NOT NULL,
        peak_psd REAL NOT NULL,
        predicted_peak_psd REAL,
        samples INTEGER NOT NULL
     );
     CREATE TABLE change (
        crossing_id INTEGER PRIMARY KEY REFERENCES crossings (id) ON DELETE CASCADE,
        indicator TEXT NOT NULL,
        value REAL NOT NULL,
        expected REAL NOT NULL,
        speed_mps REAL NOT NULL,
        baseline_n INTEGER NOT NULL,
        sliding_n INTEGER NOT NULL,
        statistic REAL NOT NULL,
        threshold REAL NOT NULL,
        warning INTEGER NOT NULL
     );
     ALTER TABLE baselines RENAME COLUMN mean_log10 TO mean;
     ALTER TABLE baselines RENAME COLUMN std_log10 TO std;
     ALTER TABLE baselines ADD COLUMN indicator TEXT;",
    // 4: a crossing's identity is its bridge and the time its front trailer axle entered the
    // deck (the same in every analysis of the same recording, live or offline). Storing it
    // again is a no-op; of the duplicates earlier versions stored, the first is kept.
    "CREATE TEMP TABLE duplicate_crossings AS
        SELECT id FROM crossings
        WHERE id NOT IN (SELECT min(id) FROM crossings GROUP BY bridge_id, t_enter_ns);
     DELETE FROM indicators WHERE crossing_id IN (SELECT id FROM duplicate_crossings);
     DELETE FROM quality WHERE crossing_id IN (SELECT id FROM duplicate_crossings);
     DELETE FROM change_log10_peak WHERE crossing_id IN (SELECT id FROM duplicate_crossings);
     DELETE FROM damping WHERE crossing_id IN (SELECT id FROM duplicate_crossings);
     DELETE FROM change WHERE crossing_id IN (SELECT id FROM duplicate_crossings);
     DELETE FROM crossings WHERE id IN (SELECT id FROM duplicate_crossings);
     DROP TABLE duplicate_crossings;
     CREATE UNIQUE INDEX crossings_identity ON crossings (bridge_id, t_enter_ns);",
];

/// The schema version this program writes.
pub fn current_version() -> i64 {
    MIGRATIONS.len() as i64
}

/// Brings `conn` to the current version (each migration in its own transaction).
pub fn migrate(conn: &mut Connection) -> Result<i64> {
    let found: i64 = conn.pragma_query_value(None, "user_version", |r| r.get(0))?;
    if found > current_version() {
        return Err(ProcessError::SchemaTooNew {
            found,
            supported: current_version(),
        });
    }
    for (i, sql) in MIGRATIONS.iter().enumerate().skip(found as usize) {
        let tx = conn.transaction()?;
        tx.execute_batch(sql)?;
        tx.pragma_update(None, "user_version", (i + 1) as i64)?;
        tx.commit()?;
    }
    Ok(found)
}
