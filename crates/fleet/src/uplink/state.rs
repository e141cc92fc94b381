//! The uplink's own state, in its own SQLite file: which crossings the hub has acknowledged
//! (by identity, so a rebuilt results store is not sent again), which stored rows cannot be
//! sent and why, and a cursor below which every row is settled (so a round reads only what is
//! new). Raw windows have their own cursor (the rows whose window has been cut), a spool of
//! cut windows waiting for the hub (bounded in bytes: the oldest go first when it is full),
//! and each crossing's window outcome (sent, dropped, unavailable, unsendable). Health
//! summaries the hub has not taken wait in a spool of their own (bounded in count).

use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use rusqlite::{Connection, OpenFlags, OptionalExtension, params};

use super::source::Source;
use crate::error::{FleetError, Result};

const SCHEMA: &str = "
CREATE TABLE IF NOT EXISTS sent (
    bridge_id TEXT NOT NULL,
    t_enter_ns INTEGER NOT NULL,
    source_row INTEGER NOT NULL,
    stream_seq INTEGER NOT NULL,
    duplicate INTEGER NOT NULL,
    acked_unix_ms INTEGER NOT NULL,
    PRIMARY KEY (bridge_id, t_enter_ns)
);
CREATE INDEX IF NOT EXISTS sent_source_row ON sent (source_row);
CREATE TABLE IF NOT EXISTS unsendable (
    source_row INTEGER PRIMARY KEY,
    reason TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS cursor (
    k INTEGER PRIMARY KEY CHECK (k = 0),
    source_row INTEGER NOT NULL
);
CREATE TABLE IF NOT EXISTS window_cursor (
    k INTEGER PRIMARY KEY CHECK (k = 0),
    source_row INTEGER NOT NULL
);
CREATE TABLE IF NOT EXISTS window_spool (
    bridge_id TEXT NOT NULL,
    t_enter_ns INTEGER NOT NULL,
    source_row INTEGER NOT NULL,
    bytes INTEGER NOT NULL,
    mcap BLOB NOT NULL,
    PRIMARY KEY (bridge_id, t_enter_ns)
);
CREATE TABLE IF NOT EXISTS windows (
    bridge_id TEXT NOT NULL,
    t_enter_ns INTEGER NOT NULL,
    outcome TEXT NOT NULL CHECK (outcome IN ('sent', 'dropped', 'unavailable', 'unsendable')),
    bytes INTEGER NOT NULL,
    at_unix_ms INTEGER NOT NULL,
    PRIMARY KEY (bridge_id, t_enter_ns)
);
CREATE TABLE IF NOT EXISTS health_spool (
    at_unix_ms INTEGER PRIMARY KEY,
    payload BLOB NOT NULL
);";

/// A raw window waiting in the spool.
#[derive(Debug, Clone, PartialEq)]
pub struct Spooled {
    pub bridge_id: String,
    pub t_enter_ns: u64,
    pub source_row: i64,
    pub mcap: Vec<u8>,
}

/// Counts of the raw windows, for the health summary.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct WindowCounts {
    /// Cut and waiting for the hub, and their bytes.
    pub spooled: u64,
    pub spooled_bytes: u64,
    /// Acknowledged by the hub's object store.
    pub sent: u64,
    /// Dropped from a full spool (their reports were kept).
    pub dropped: u64,
    /// No recording held the window.
    pub unavailable: u64,
    /// The stored report does not read, so no window can be cut for it.
    pub unsendable: u64,
}

fn now_ms() -> i64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_millis() as i64)
}

/// A crossing the hub acknowledged.
#[derive(Debug, Clone, PartialEq)]
pub struct Acked {
    pub bridge_id: String,
    pub t_enter_ns: u64,
    pub source_row: i64,
    pub stream_seq: u64,
    pub duplicate: bool,
}

/// The open state file.
#[derive(Debug)]
pub struct State {
    path: PathBuf,
    conn: Connection,
}

impl State {
    /// Opens (creating) the state file.
    pub fn open(path: &Path) -> Result<Self> {
        let e = FleetError::sqlite;
        let conn = Connection::open(path).map_err(e(path))?;
        conn.pragma_update(None, "journal_mode", "WAL")
            .map_err(e(path))?;
        conn.pragma_update(None, "synchronous", "FULL")
            .map_err(e(path))?;
        conn.busy_timeout(Duration::from_secs(5)).map_err(e(path))?;
        conn.execute_batch(SCHEMA).map_err(e(path))?;
        Ok(Self {
            path: path.to_path_buf(),
            conn,
        })
    }

    /// Opens an existing state file read only (`driveby status`, beside a running uplink);
    /// `None` when there is none yet (the uplink has never run).
    pub fn open_read_only(path: &Path) -> Result<Option<Self>> {
        if !path.exists() {
            return Ok(None);
        }
        let e = FleetError::sqlite;
        let conn = Connection::open_with_flags(
            path,
            OpenFlags::SQLITE_OPEN_READ_ONLY | OpenFlags::SQLITE_OPEN_NO_MUTEX,
        )
        .map_err(e(path))?;
        conn.busy_timeout(Duration::from_secs(5)).map_err(e(path))?;
        Ok(Some(Self {
            path: path.to_path_buf(),
            conn,
        }))
    }

    /// Stored reports not yet settled (acknowledged, or found unsendable).
    pub fn unsent(&self, source: &mut Source) -> Result<u64> {
        let cursor = self.cursor()?;
        let (stored, _) = source.count_after(cursor)?;
        Ok(stored.saturating_sub(self.settled_after(cursor)?))
    }

    /// Every source row at or below this is settled.
    pub fn cursor(&self) -> Result<i64> {
        Ok(self
            .conn
            .query_row("SELECT source_row FROM cursor WHERE k = 0", [], |r| {
                r.get(0)
            })
            .optional()
            .map_err(FleetError::sqlite(&self.path))?
            .unwrap_or(0))
    }

    /// The hub acknowledged this crossing before.
    pub fn is_sent(&self, bridge_id: &str, t_enter_ns: u64) -> Result<bool> {
        let mut stmt = self
            .conn
            .prepare_cached("SELECT 1 FROM sent WHERE bridge_id = ?1 AND t_enter_ns = ?2")
            .map_err(FleetError::sqlite(&self.path))?;
        stmt.exists(params![bridge_id, t_enter_ns as i64])
            .map_err(FleetError::sqlite(&self.path))
    }

    /// Settled rows (sent or unsendable) above `after`.
    pub fn settled_after(&self, after: i64) -> Result<u64> {
        self.conn
            .query_row(
                "SELECT (SELECT count(*) FROM sent WHERE source_row > ?1)
                      + (SELECT count(*) FROM unsendable WHERE source_row > ?1)",
                [after],
                |r| r.get::<_, i64>(0),
            )
            .map(|n| n as u64)
            .map_err(FleetError::sqlite(&self.path))
    }

    /// Records acknowledgements, unsendable rows and the new cursor in one transaction.
    pub fn settle(
        &mut self,
        acked: &[Acked],
        unsendable: &[(i64, String)],
        cursor: i64,
    ) -> Result<()> {
        let path = self.path.clone();
        let e = || FleetError::sqlite(&path);
        let now_ms = now_ms();
        let tx = self.conn.transaction().map_err(e())?;
        for a in acked {
            tx.execute(
                "INSERT INTO sent VALUES (?1, ?2, ?3, ?4, ?5, ?6)
                 ON CONFLICT (bridge_id, t_enter_ns) DO NOTHING",
                params![
                    a.bridge_id,
                    a.t_enter_ns as i64,
                    a.source_row,
                    a.stream_seq as i64,
                    a.duplicate,
                    now_ms
                ],
            )
            .map_err(e())?;
        }
        for (row, reason) in unsendable {
            tx.execute(
                "INSERT INTO unsendable VALUES (?1, ?2) ON CONFLICT (source_row) DO NOTHING",
                params![row, reason],
            )
            .map_err(e())?;
        }
        tx.execute(
            "INSERT INTO cursor VALUES (0, ?1) ON CONFLICT (k) DO UPDATE SET source_row = ?1",
            [cursor],
        )
        .map_err(e())?;
        tx.commit().map_err(e())
    }

    /// Every source row at or below this has had its window cut (or found missing).
    pub fn window_cursor(&self) -> Result<i64> {
        Ok(self
            .conn
            .query_row(
                "SELECT source_row FROM window_cursor WHERE k = 0",
                [],
                |r| r.get(0),
            )
            .optional()
            .map_err(FleetError::sqlite(&self.path))?
            .unwrap_or(0))
    }

    /// The crossing's window is spooled or has an outcome already.
    pub fn window_known(&self, bridge_id: &str, t_enter_ns: u64) -> Result<bool> {
        let mut stmt = self
            .conn
            .prepare_cached(
                "SELECT 1 FROM windows WHERE bridge_id = ?1 AND t_enter_ns = ?2
                 UNION ALL SELECT 1 FROM window_spool WHERE bridge_id = ?1 AND t_enter_ns = ?2",
            )
            .map_err(FleetError::sqlite(&self.path))?;
        stmt.exists(params![bridge_id, t_enter_ns as i64])
            .map_err(FleetError::sqlite(&self.path))
    }

    /// Spools a cut window and, while the spool holds more than `budget` bytes, drops the
    /// oldest spooled windows (the new one included, if it alone is larger); returns how many
    /// were dropped. One transaction, with the window cursor moved to `cursor`.
    pub fn spool_window(&mut self, w: &Spooled, budget: u64, cursor: i64) -> Result<u64> {
        let path = self.path.clone();
        let e = || FleetError::sqlite(&path);
        let tx = self.conn.transaction().map_err(e())?;
        tx.execute(
            "INSERT INTO window_spool VALUES (?1, ?2, ?3, ?4, ?5)
             ON CONFLICT (bridge_id, t_enter_ns) DO NOTHING",
            params![
                w.bridge_id,
                w.t_enter_ns as i64,
                w.source_row,
                w.mcap.len() as i64,
                w.mcap
            ],
        )
        .map_err(e())?;
        let mut dropped = 0;
        loop {
            let total: i64 = tx
                .query_row(
                    "SELECT coalesce(sum(bytes), 0) FROM window_spool",
                    [],
                    |r| r.get(0),
                )
                .map_err(e())?;
            if total as u64 <= budget {
                break;
            }
            let oldest: Option<(String, i64, i64)> = tx
                .query_row(
                    "SELECT bridge_id, t_enter_ns, bytes FROM window_spool
                     ORDER BY source_row, t_enter_ns LIMIT 1",
                    [],
                    |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?)),
                )
                .optional()
                .map_err(e())?;
            let Some((bridge_id, t, bytes)) = oldest else {
                break;
            };
            tx.execute(
                "DELETE FROM window_spool WHERE bridge_id = ?1 AND t_enter_ns = ?2",
                params![bridge_id, t],
            )
            .map_err(e())?;
            tx.execute(
                "INSERT INTO windows VALUES (?1, ?2, 'dropped', ?3, ?4)
                 ON CONFLICT (bridge_id, t_enter_ns) DO NOTHING",
                params![bridge_id, t, bytes, now_ms()],
            )
            .map_err(e())?;
            dropped += 1;
        }
        set_window_cursor(&tx, cursor).map_err(e())?;
        tx.commit().map_err(e())?;
        Ok(dropped)
    }

    /// Records a window outcome without a spooled excerpt (unavailable, unsendable) and moves
    /// the window cursor.
    pub fn window_outcome(
        &mut self,
        bridge_id: &str,
        t_enter_ns: u64,
        outcome: &str,
        cursor: i64,
    ) -> Result<()> {
        let path = self.path.clone();
        let e = || FleetError::sqlite(&path);
        let tx = self.conn.transaction().map_err(e())?;
        tx.execute(
            "INSERT INTO windows VALUES (?1, ?2, ?3, 0, ?4)
             ON CONFLICT (bridge_id, t_enter_ns) DO NOTHING",
            params![bridge_id, t_enter_ns as i64, outcome, now_ms()],
        )
        .map_err(e())?;
        set_window_cursor(&tx, cursor).map_err(e())?;
        tx.commit().map_err(e())
    }

    /// Moves the window cursor alone (rows whose window is known already).
    pub fn set_window_cursor(&mut self, cursor: i64) -> Result<()> {
        set_window_cursor(&self.conn, cursor)
            .map(drop)
            .map_err(FleetError::sqlite(&self.path))
    }

    /// Up to `limit` spooled windows whose report the hub has acknowledged, oldest first.
    pub fn sendable_windows(&self, limit: usize) -> Result<Vec<Spooled>> {
        let mut stmt = self
            .conn
            .prepare_cached(
                "SELECT w.bridge_id, w.t_enter_ns, w.source_row, w.mcap FROM window_spool w
                 JOIN sent s ON s.bridge_id = w.bridge_id AND s.t_enter_ns = w.t_enter_ns
                 ORDER BY w.source_row, w.t_enter_ns LIMIT ?1",
            )
            .map_err(FleetError::sqlite(&self.path))?;
        let rows = stmt
            .query_map([limit as i64], |r| {
                Ok(Spooled {
                    bridge_id: r.get(0)?,
                    t_enter_ns: r.get::<_, i64>(1)? as u64,
                    source_row: r.get(2)?,
                    mcap: r.get(3)?,
                })
            })
            .map_err(FleetError::sqlite(&self.path))?;
        rows.collect::<rusqlite::Result<Vec<_>>>()
            .map_err(FleetError::sqlite(&self.path))
    }

    /// The hub stored a spooled window: it leaves the spool as sent.
    pub fn window_sent(&mut self, bridge_id: &str, t_enter_ns: u64, bytes: usize) -> Result<()> {
        let path = self.path.clone();
        let e = || FleetError::sqlite(&path);
        let tx = self.conn.transaction().map_err(e())?;
        tx.execute(
            "DELETE FROM window_spool WHERE bridge_id = ?1 AND t_enter_ns = ?2",
            params![bridge_id, t_enter_ns as i64],
        )
        .map_err(e())?;
        tx.execute(
            "INSERT INTO windows VALUES (?1, ?2, 'sent', ?3, ?4)
             ON CONFLICT (bridge_id, t_enter_ns) DO UPDATE SET outcome = 'sent'",
            params![bridge_id, t_enter_ns as i64, bytes as i64, now_ms()],
        )
        .map_err(e())?;
        tx.commit().map_err(e())
    }

    /// The windows' counts.
    pub fn window_counts(&self) -> Result<WindowCounts> {
        self.conn
            .query_row(
                "SELECT (SELECT count(*) FROM window_spool),
                        (SELECT coalesce(sum(bytes), 0) FROM window_spool),
                        (SELECT count(*) FROM windows WHERE outcome = 'sent'),
                        (SELECT count(*) FROM windows WHERE outcome = 'dropped'),
                        (SELECT count(*) FROM windows WHERE outcome = 'unavailable'),
                        (SELECT count(*) FROM windows WHERE outcome = 'unsendable')",
                [],
                |r| {
                    Ok(WindowCounts {
                        spooled: r.get::<_, i64>(0)? as u64,
                        spooled_bytes: r.get::<_, i64>(1)? as u64,
                        sent: r.get::<_, i64>(2)? as u64,
                        dropped: r.get::<_, i64>(3)? as u64,
                        unavailable: r.get::<_, i64>(4)? as u64,
                        unsendable: r.get::<_, i64>(5)? as u64,
                    })
                },
            )
            .map_err(FleetError::sqlite(&self.path))
    }

    /// When the hub last acknowledged a report (ms since 1970), if ever.
    pub fn last_ack_unix_ms(&self) -> Result<Option<i64>> {
        self.conn
            .query_row("SELECT max(acked_unix_ms) FROM sent", [], |r| r.get(0))
            .map_err(FleetError::sqlite(&self.path))
    }

    /// Keeps a health summary (JSON, by its time) until the hub has it; beyond `keep` the oldest
    /// are dropped. Returns how many were dropped.
    pub fn spool_health(&mut self, at_unix_ms: i64, payload: &[u8], keep: usize) -> Result<u64> {
        let path = self.path.clone();
        let e = || FleetError::sqlite(&path);
        let tx = self.conn.transaction().map_err(e())?;
        tx.execute(
            "INSERT OR IGNORE INTO health_spool (at_unix_ms, payload) VALUES (?1, ?2)",
            params![at_unix_ms, payload],
        )
        .map_err(e())?;
        let dropped = tx
            .execute(
                "DELETE FROM health_spool WHERE at_unix_ms NOT IN
                     (SELECT at_unix_ms FROM health_spool ORDER BY at_unix_ms DESC LIMIT ?1)",
                [keep as i64],
            )
            .map_err(e())?;
        tx.commit().map_err(e())?;
        Ok(dropped as u64)
    }

    /// The spooled health summaries, oldest first, at most `limit`.
    pub fn spooled_health(&self, limit: usize) -> Result<Vec<(i64, Vec<u8>)>> {
        let e = || FleetError::sqlite(&self.path);
        let mut q = self
            .conn
            .prepare("SELECT at_unix_ms, payload FROM health_spool ORDER BY at_unix_ms LIMIT ?1")
            .map_err(e())?;
        let rows = q
            .query_map([limit as i64], |r| Ok((r.get(0)?, r.get(1)?)))
            .map_err(e())?;
        rows.collect::<rusqlite::Result<_>>().map_err(e())
    }

    /// A spooled health summary the hub acknowledged.
    pub fn health_sent(&mut self, at_unix_ms: i64) -> Result<()> {
        self.conn
            .execute(
                "DELETE FROM health_spool WHERE at_unix_ms = ?1",
                [at_unix_ms],
            )
            .map(|_| ())
            .map_err(FleetError::sqlite(&self.path))
    }

    /// Crossings acknowledged so far.
    pub fn sent_count(&self) -> Result<u64> {
        self.conn
            .query_row("SELECT count(*) FROM sent", [], |r| r.get::<_, i64>(0))
            .map(|n| n as u64)
            .map_err(FleetError::sqlite(&self.path))
    }
}

fn set_window_cursor(c: &Connection, cursor: i64) -> rusqlite::Result<usize> {
    c.execute(
        "INSERT INTO window_cursor VALUES (0, ?1) ON CONFLICT (k) DO UPDATE SET source_row = ?1",
        [cursor],
    )
}

/// The uplink's backlog as `driveby status` shows it, read without writing either file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Backlog {
    /// Stored reports not yet acknowledged by the hub.
    pub unsent: u64,
    /// Reports the hub has acknowledged.
    pub sent: u64,
    /// The state file exists (the uplink has run).
    pub state_exists: bool,
}

/// The backlog of the uplink whose results store is `store` and state file `state`.
pub fn backlog(store: &Path, state: &Path) -> Result<Backlog> {
    let mut source = Source::new(store);
    Ok(match State::open_read_only(state)? {
        Some(st) => Backlog {
            unsent: st.unsent(&mut source)?,
            sent: st.sent_count()?,
            state_exists: true,
        },
        None => Backlog {
            unsent: source.count_after(0)?.0,
            sent: 0,
            state_exists: false,
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(tag: &str) -> PathBuf {
        let p = std::env::temp_dir().join(format!(
            "driveby-uplink-state-{tag}-{}.sqlite",
            std::process::id()
        ));
        let _ = std::fs::remove_file(&p);
        p
    }

    /// The health spool keeps the newest `keep`, hands them out oldest first, and lets one go
    /// when it is acknowledged; a summary spooled twice (a retry of the same time) is kept once.
    #[test]
    fn the_health_spool_keeps_the_newest_and_forgets_what_was_acknowledged() {
        let path = scratch("health");
        let mut s = State::open(&path).expect("state");
        let mut dropped = 0;
        for at in [10, 20, 30, 40, 50] {
            dropped += s
                .spool_health(at, format!("{{\"at\":{at}}}").as_bytes(), 3)
                .expect("spool");
        }
        assert_eq!(dropped, 2);
        assert_eq!(s.spool_health(50, b"again", 3).expect("spool"), 0);
        let held = s.spooled_health(10).expect("spooled");
        let ats: Vec<i64> = held.iter().map(|(t, _)| *t).collect();
        assert_eq!(ats, [30, 40, 50]);
        assert_eq!(
            held[2].1, b"{\"at\":50}",
            "the first payload of a time is kept"
        );
        assert_eq!(s.spooled_health(2).expect("spooled").len(), 2);
        s.health_sent(40).expect("sent");
        let ats: Vec<i64> = s
            .spooled_health(10)
            .expect("spooled")
            .iter()
            .map(|(t, _)| *t)
            .collect();
        assert_eq!(ats, [30, 50]);
        drop(s);
        // Kept across a restart of the uplink.
        let s = State::open(&path).expect("reopened");
        assert_eq!(s.spooled_health(10).expect("spooled").len(), 2);
        drop(s);
        for ext in ["", "-wal", "-shm"] {
            let _ = std::fs::remove_file(format!("{}{ext}", path.display()));
        }
    }
}
