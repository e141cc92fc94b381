//! The results store: an embedded SQLite database (WAL journal, full sync, so a power loss
//! loses at most the transaction in flight and never corrupts the file) with crossings, their
//! indicators, quality and change statistics, and per-bridge baselines. The live processor
//! writes through [`StoreWriter`], a thread fed by a bounded channel, so a slow disk never
//! blocks the stream: when the queue is full a report is dropped and counted.
//!
//! A crossing is stored once: its identity is (bridge, time the front trailer axle entered the
//! deck), UNIQUE in the schema, so analysing or replaying the same recording again stores
//! nothing new ([`Store::insert_if_new`], [`WriterStats::duplicates`]).

pub mod schema;

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::thread::JoinHandle;

use crossbeam_channel::{Sender, TrySendError, bounded};
use rusqlite::{Connection, OptionalExtension, params};
use serde::{Deserialize, Serialize};

use crate::baseline::{BaselineSnapshot, RestoreError};
use crate::error::{ProcessError, Result};
use crate::processor::Processor;
use crate::report::CrossingReport;

/// One row of a bridge's history.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HistoryRow {
    pub id: i64,
    pub t_enter_ns: u64,
    pub outcome: String,
    pub complete: bool,
    pub speed_mps: f64,
    pub peak_freq_hz: Option<f64>,
    pub peak_psd: Option<f64>,
    pub band_power: Option<f64>,
    pub truth_damping: Option<f64>,
    pub flags: Option<String>,
    /// The damping indicator (crate::damping) and which one it is.
    pub damping_indicator: Option<String>,
    pub damping_value: Option<f64>,
    /// Change against the baseline: statistic, its alarm threshold, and whether it alarmed.
    pub statistic: Option<f64>,
    pub threshold: Option<f64>,
    pub warning: Option<bool>,
}

/// The stored baselines.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StoredBaselines {
    pub readable: Vec<BaselineSnapshot>,
    /// Bridges whose stored baseline this version cannot read (one of an older indicator):
    /// they build a new baseline from their next crossings.
    pub unreadable: Vec<String>,
}

/// What [`Store::resume`] handed a processor.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Resumed {
    /// Baselines restored.
    pub restored: usize,
    /// Bridges whose stored baseline this version cannot read (they build a new one).
    pub unreadable: Vec<String>,
    /// Stored baselines the processor refused (another indicator or vehicle).
    pub refused: Vec<RestoreError>,
    /// Stored crossings the processor now knows, so a replay of them changes no baseline.
    pub known_crossings: usize,
}

/// An open results database.
#[derive(Debug)]
pub struct Store {
    conn: Connection,
}

impl Store {
    /// Opens (creating if needed) and migrates the database at `path`.
    pub fn open(path: impl AsRef<Path>) -> Result<Self> {
        let mut conn = Connection::open(path)?;
        conn.pragma_update(None, "journal_mode", "WAL")?;
        conn.pragma_update(None, "synchronous", "FULL")?;
        conn.pragma_update(None, "foreign_keys", "ON")?;
        conn.busy_timeout(std::time::Duration::from_secs(5))?;
        schema::migrate(&mut conn)?;
        Ok(Self { conn })
    }

    /// The schema version of the open file.
    pub fn schema_version(&self) -> Result<i64> {
        Ok(self
            .conn
            .pragma_query_value(None, "user_version", |r| r.get(0))?)
    }

    /// The journal mode (`wal`).
    pub fn journal_mode(&self) -> Result<String> {
        Ok(self
            .conn
            .pragma_query_value(None, "journal_mode", |r| r.get(0))?)
    }

    /// Stores one report (and its indicators, quality, change) in one transaction; returns its
    /// row id, or the row id of the same crossing stored before (which is left as it was).
    pub fn insert(&mut self, r: &CrossingReport) -> Result<i64> {
        match self.insert_if_new(r)? {
            Some(id) => Ok(id),
            None => self
                .crossing_id(&r.bridge_id, r.t_enter_ns)?
                .ok_or_else(|| ProcessError::Window("a stored crossing vanished".into())),
        }
    }

    /// The row id of the crossing of `bridge_id` entered at `t_enter_ns`, if stored.
    pub fn crossing_id(&self, bridge_id: &str, t_enter_ns: u64) -> Result<Option<i64>> {
        Ok(self
            .conn
            .query_row(
                "SELECT id FROM crossings WHERE bridge_id = ?1 AND t_enter_ns = ?2",
                params![bridge_id, t_enter_ns as i64],
                |r| r.get(0),
            )
            .optional()?)
    }

    /// Stores one report unless the same crossing (bridge and entry time) is stored already;
    /// `None` for a duplicate, which changes nothing.
    pub fn insert_if_new(&mut self, r: &CrossingReport) -> Result<Option<i64>> {
        let json = r.to_json()?;
        let tx = self.conn.transaction()?;
        let added = tx.execute(
            "INSERT INTO crossings (bridge_id, t_enter_ns, t_exit_ns, outcome, complete, direction,
                speed_mps, lag_s, fs_hz, samples, truth_damping, report_json)
             VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12)
             ON CONFLICT (bridge_id, t_enter_ns) DO NOTHING",
            params![
                r.bridge_id,
                r.t_enter_ns as i64,
                r.t_exit_ns as i64,
                outcome_name(r),
                r.complete,
                r.direction,
                r.speed_mps,
                r.lag_s,
                r.fs_hz,
                r.samples as i64,
                r.truth.as_ref().map(|t| t.damping),
                json
            ],
        )?;
        if added == 0 {
            return Ok(None);
        }
        let id = tx.last_insert_rowid();
        if let Some(ind) = &r.indicators {
            tx.execute(
                "INSERT INTO indicators VALUES (?1, ?2, ?3, ?4, ?5, ?6)",
                params![
                    id,
                    ind.peak_freq_hz,
                    ind.peak_psd,
                    ind.band_power,
                    ind.damping_ratio,
                    ind.band_power_ratio
                ],
            )?;
        }
        let q = &r.quality;
        let flags = serde_json::to_string(&q.flags).unwrap_or_else(|_| "[]".into());
        tx.execute(
            "INSERT INTO quality VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11)",
            params![
                id,
                flags,
                q.missing_samples[0] as i64,
                q.missing_samples[1] as i64,
                q.longest_gap_s,
                q.saturated_samples as i64,
                q.clipped_runs as i64,
                q.speed_cv,
                q.gnss.fixes,
                q.gnss.poor_fixes,
                q.gnss.max_dead_reckoning_s
            ],
        )?;
        if let Some(d) = &r.damping {
            tx.execute(
                "INSERT INTO damping VALUES (?1, ?2, ?3, ?4, ?5, ?6)",
                params![
                    id,
                    d.kind.name(),
                    d.value,
                    d.peak_psd,
                    d.predicted_peak_psd,
                    d.samples as i64
                ],
            )?;
        }
        if let Some(c) = &r.change {
            tx.execute(
                "INSERT INTO change VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10)",
                params![
                    id,
                    c.indicator.name(),
                    c.value,
                    c.expected,
                    c.speed_mps,
                    c.baseline_n as i64,
                    c.sliding_n as i64,
                    c.statistic,
                    c.threshold,
                    c.warning
                ],
            )?;
        }
        tx.commit()?;
        Ok(Some(id))
    }

    /// Stores a bridge's baseline.
    pub fn save_baseline(&mut self, b: &BaselineSnapshot, t_ns: u64) -> Result<()> {
        let json = serde_json::to_string(b).map_err(|e| ProcessError::Window(e.to_string()))?;
        let band = b.band();
        self.conn.execute(
            "INSERT INTO baselines (bridge_id, n, mean, std, snapshot_json, updated_ns, indicator)
             VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)
             ON CONFLICT (bridge_id) DO UPDATE SET n = ?2, mean = ?3, std = ?4,
                snapshot_json = ?5, updated_ns = ?6, indicator = ?7",
            params![
                b.bridge_id,
                b.values.len() as i64,
                band.map(|x| x.0),
                band.map(|x| x.1),
                json,
                t_ns as i64,
                b.indicator.name()
            ],
        )?;
        Ok(())
    }

    /// All stored baselines, and the bridges whose stored baseline cannot be read.
    pub fn baselines(&self) -> Result<StoredBaselines> {
        let mut stmt = self
            .conn
            .prepare("SELECT bridge_id, snapshot_json FROM baselines ORDER BY bridge_id")?;
        let rows = stmt.query_map([], |r| Ok((r.get::<_, String>(0)?, r.get::<_, String>(1)?)))?;
        let mut out = StoredBaselines::default();
        for row in rows {
            let (bridge, json) = row?;
            match serde_json::from_str(&json) {
                Ok(b) => out.readable.push(b),
                Err(_) => out.unreadable.push(bridge),
            }
        }
        Ok(out)
    }

    /// The identity (bridge, entry time) of every stored crossing.
    pub fn crossing_identities(&self) -> Result<Vec<(String, u64)>> {
        let mut stmt = self
            .conn
            .prepare("SELECT bridge_id, t_enter_ns FROM crossings ORDER BY id")?;
        let rows = stmt.query_map([], |r| {
            Ok((r.get::<_, String>(0)?, r.get::<_, i64>(1)? as u64))
        })?;
        Ok(rows.collect::<rusqlite::Result<Vec<_>>>()?)
    }

    /// Picks up where the stored results end: restores the stored baselines into `processor`
    /// and tells it which crossings are stored, so that the same recording replayed again
    /// neither enters a baseline twice nor is compared against itself.
    pub fn resume(&self, processor: &mut Processor) -> Result<Resumed> {
        let stored = self.baselines()?;
        let refused = processor.restore_baselines(&stored.readable);
        let known = self.crossing_identities()?;
        let known_crossings = known.len();
        processor.mark_seen(known);
        Ok(Resumed {
            restored: stored.readable.len() - refused.len(),
            unreadable: stored.unreadable,
            refused,
            known_crossings,
        })
    }

    /// Number of stored crossings.
    pub fn count(&self) -> Result<i64> {
        Ok(self
            .conn
            .query_row("SELECT count(*) FROM crossings", [], |r| r.get(0))?)
    }

    /// A bridge's crossings, oldest first.
    pub fn history(&self, bridge_id: &str) -> Result<Vec<HistoryRow>> {
        let mut stmt = self.conn.prepare(
            "SELECT c.id, c.t_enter_ns, c.outcome, c.complete, c.speed_mps, i.peak_freq_hz,
                    i.peak_psd, i.band_power, c.truth_damping, q.flags, d.indicator, d.value,
                    ch.statistic, ch.threshold, ch.warning
             FROM crossings c
             LEFT JOIN indicators i ON i.crossing_id = c.id
             LEFT JOIN quality q ON q.crossing_id = c.id
             LEFT JOIN damping d ON d.crossing_id = c.id
             LEFT JOIN change ch ON ch.crossing_id = c.id
             WHERE c.bridge_id = ?1 ORDER BY c.t_enter_ns, c.id",
        )?;
        let rows = stmt.query_map([bridge_id], |r| {
            Ok(HistoryRow {
                id: r.get(0)?,
                t_enter_ns: r.get::<_, i64>(1)? as u64,
                outcome: r.get(2)?,
                complete: r.get(3)?,
                speed_mps: r.get(4)?,
                peak_freq_hz: r.get(5)?,
                peak_psd: r.get(6)?,
                band_power: r.get(7)?,
                truth_damping: r.get(8)?,
                flags: r.get(9)?,
                damping_indicator: r.get(10)?,
                damping_value: r.get(11)?,
                statistic: r.get(12)?,
                threshold: r.get(13)?,
                warning: r.get(14)?,
            })
        })?;
        Ok(rows.collect::<rusqlite::Result<Vec<_>>>()?)
    }

    /// The full report of crossing `id`; an error naming the row when its JSON is no report
    /// this program reads.
    pub fn report(&self, id: i64) -> Result<Option<CrossingReport>> {
        let json: Option<String> = self
            .conn
            .query_row(
                "SELECT report_json FROM crossings WHERE id = ?1",
                [id],
                |r| r.get(0),
            )
            .optional()?;
        json.map(|j| CrossingReport::from_json(&j, &format!("results store crossing {id}")))
            .transpose()
            .map_err(ProcessError::from)
    }

    /// `PRAGMA integrity_check` is "ok".
    pub fn integrity_ok(&self) -> Result<bool> {
        let s: String = self
            .conn
            .query_row("PRAGMA integrity_check", [], |r| r.get(0))?;
        Ok(s == "ok")
    }
}

fn outcome_name(r: &CrossingReport) -> String {
    r.outcome.name().to_owned()
}

enum Job {
    Report(Box<CrossingReport>),
    Baseline(Box<BaselineSnapshot>, u64),
}

/// Counters of a [`StoreWriter`].
#[derive(Debug, Default)]
pub struct WriterStats {
    /// Reports written.
    pub written: AtomicU64,
    /// Reports not written because the same crossing was stored already.
    pub duplicates: AtomicU64,
    /// Reports dropped because the queue was full.
    pub dropped: AtomicU64,
    /// Writes that failed.
    pub failed: AtomicU64,
}

/// A writer thread owning the database; submitting never blocks.
#[derive(Debug)]
pub struct StoreWriter {
    tx: Option<Sender<Job>>,
    handle: Option<JoinHandle<()>>,
    stats: Arc<WriterStats>,
    path: PathBuf,
}

impl StoreWriter {
    /// Opens the database (migrating it) and starts the writer with a queue of `queue` jobs.
    pub fn spawn(path: impl AsRef<Path>, queue: usize) -> Result<Self> {
        let path = path.as_ref().to_path_buf();
        let mut store = Store::open(&path)?;
        let (tx, rx) = bounded::<Job>(queue.max(1));
        let stats = Arc::new(WriterStats::default());
        let st = Arc::clone(&stats);
        let handle = std::thread::Builder::new()
            .name("driveby-store".into())
            .spawn(move || {
                for job in rx {
                    let ok = match job {
                        Job::Report(r) => store.insert_if_new(&r).map(|id| id.is_some()),
                        Job::Baseline(b, t) => store.save_baseline(&b, t).map(|()| true),
                    };
                    match ok {
                        Ok(true) => st.written.fetch_add(1, Ordering::Relaxed),
                        Ok(false) => st.duplicates.fetch_add(1, Ordering::Relaxed),
                        Err(e) => {
                            tracing::error!(error = %e, "results store write failed");
                            st.failed.fetch_add(1, Ordering::Relaxed)
                        }
                    };
                }
            })
            .map_err(|source| ProcessError::Io {
                what: "starting the store writer thread".into(),
                source,
            })?;
        Ok(Self {
            tx: Some(tx),
            handle: Some(handle),
            stats,
            path,
        })
    }

    /// The database file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Counters.
    pub fn stats(&self) -> &WriterStats {
        &self.stats
    }

    /// Queues a report; `false` (and counted) when the queue is full.
    pub fn submit(&self, report: &CrossingReport) -> bool {
        self.send(Job::Report(Box::new(report.clone())))
    }

    /// Queues a baseline update.
    pub fn submit_baseline(&self, b: &BaselineSnapshot, t_ns: u64) -> bool {
        self.send(Job::Baseline(Box::new(b.clone()), t_ns))
    }

    fn send(&self, job: Job) -> bool {
        let Some(tx) = &self.tx else { return false };
        match tx.try_send(job) {
            Ok(()) => true,
            Err(TrySendError::Full(_) | TrySendError::Disconnected(_)) => {
                self.stats.dropped.fetch_add(1, Ordering::Relaxed);
                false
            }
        }
    }

    /// Writes what is queued and stops the thread.
    pub fn close(mut self) {
        self.shutdown();
    }

    fn shutdown(&mut self) {
        self.tx.take();
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

impl Drop for StoreWriter {
    fn drop(&mut self) {
        self.shutdown();
    }
}
