//! The processor's results store, read only: the uplink never writes it, and reads it while
//! the processor writes (WAL lets a reader see every committed crossing without blocking the
//! writer). The processor owns that schema; this reads only `crossings`' identity columns and
//! the stored `report_json`.

use std::path::{Path, PathBuf};
use std::time::Duration;

use rusqlite::{Connection, OpenFlags, params};

use crate::error::{FleetError, Result};

/// One stored crossing.
#[derive(Debug, Clone, PartialEq)]
pub struct StoredCrossing {
    pub row: i64,
    pub bridge_id: String,
    pub t_enter_ns: u64,
    pub report_json: String,
}

/// A read-only view of the processor's store; the file may not exist yet (no crossing so far).
#[derive(Debug)]
pub struct Source {
    path: PathBuf,
    conn: Option<Connection>,
}

impl Source {
    pub fn new(path: &Path) -> Self {
        Self {
            path: path.to_path_buf(),
            conn: None,
        }
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The connection, opened on first use once the file exists; `None` while it does not.
    fn conn(&mut self) -> Result<Option<&Connection>> {
        if self.conn.is_none() {
            if !self.path.exists() {
                return Ok(None);
            }
            let conn = Connection::open_with_flags(
                &self.path,
                OpenFlags::SQLITE_OPEN_READ_ONLY | OpenFlags::SQLITE_OPEN_NO_MUTEX,
            )
            .map_err(FleetError::sqlite(&self.path))?;
            conn.busy_timeout(Duration::from_secs(5))
                .map_err(FleetError::sqlite(&self.path))?;
            self.conn = Some(conn);
        }
        Ok(self.conn.as_ref())
    }

    /// Up to `limit` crossings with a row id above `after`, in row order.
    pub fn after(&mut self, after: i64, limit: usize) -> Result<Vec<StoredCrossing>> {
        let path = self.path.clone();
        let Some(conn) = self.conn()? else {
            return Ok(Vec::new());
        };
        let mut stmt = conn
            .prepare_cached(
                "SELECT id, bridge_id, t_enter_ns, report_json FROM crossings
                 WHERE id > ?1 ORDER BY id LIMIT ?2",
            )
            .map_err(FleetError::sqlite(&path))?;
        let rows = stmt
            .query_map(params![after, limit as i64], |r| {
                Ok(StoredCrossing {
                    row: r.get(0)?,
                    bridge_id: r.get(1)?,
                    t_enter_ns: r.get::<_, i64>(2)? as u64,
                    report_json: r.get(3)?,
                })
            })
            .map_err(FleetError::sqlite(&path))?;
        rows.collect::<rusqlite::Result<Vec<_>>>()
            .map_err(FleetError::sqlite(&path))
    }

    /// Crossings with a row id above `after`, and the highest row id stored (0 for none).
    pub fn count_after(&mut self, after: i64) -> Result<(u64, i64)> {
        let path = self.path.clone();
        let Some(conn) = self.conn()? else {
            return Ok((0, 0));
        };
        conn.query_row(
            "SELECT (SELECT count(*) FROM crossings WHERE id > ?1),
                    (SELECT coalesce(max(id), 0) FROM crossings)",
            [after],
            |r| Ok((r.get::<_, i64>(0)? as u64, r.get::<_, i64>(1)?)),
        )
        .map_err(FleetError::sqlite(&path))
    }
}
