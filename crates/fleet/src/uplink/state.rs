//! The uplink's own state, in its own SQLite file: which crossings the hub has acknowledged
//! (by identity, so a rebuilt results store is not sent again), which stored rows cannot be
//! sent and why, and a cursor below which every row is settled (so a round reads only what is
//! new).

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
);";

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
        let now_ms = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_or(0, |d| d.as_millis() as i64);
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

    /// Crossings acknowledged so far.
    pub fn sent_count(&self) -> Result<u64> {
        self.conn
            .query_row("SELECT count(*) FROM sent", [], |r| r.get::<_, i64>(0))
            .map(|n| n as u64)
            .map_err(FleetError::sqlite(&self.path))
    }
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
