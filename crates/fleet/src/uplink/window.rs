//! A crossing's raw window cut out of the acquisition daemon's recordings: an MCAP excerpt
//! holding, of every recording in the folder, the axle samples, vehicle speed and GNSS fixes
//! logged within the crossing's analysis window, and the crossing report itself on
//! `/crossing/report`. Each recording is read through the one hardened reader; which span of
//! time each file holds is remembered (while its size does not change), so a cut reads only
//! the files that can hold its window. The newest two `/acquire/health` messages and the
//! newest `/gnss/fix` seen are kept for the health summary.

use std::collections::HashMap;
use std::io::Cursor;
use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime};

use driveby_wire::mcap_read::{McapItem, McapReader, ReadOptions};
use driveby_wire::mcap_write::{RecordingWriter, WriterOptions};
use driveby_wire::report::CrossingReport;
use driveby_wire::topics::{
    ACQUIRE_HEALTH, CROSSING_REPORT_TOPIC, Format, GNSS_FIX, TRAILER_ACCEL, Topic, VEHICLE_SPEED,
};

/// The report's channel in an excerpt (JSON, with the report's JSON Schema).
pub const REPORT_TOPIC: Topic = Topic {
    name: CROSSING_REPORT_TOPIC,
    schema_name: "driveby.CrossingReport",
    format: Format::Json {
        schema: driveby_wire::report::SCHEMA,
    },
};

/// The recorded topics an excerpt keeps.
pub const KEPT: [&str; 3] = [TRAILER_ACCEL.name, VEHICLE_SPEED.name, GNSS_FIX.name];

/// A recording folder this long unchanged is no longer being written: a window whose end
/// it has not reached is cut from what there is.
const QUIET: Duration = Duration::from_secs(30);

/// What a cut gave.
#[derive(Debug)]
pub enum Cut {
    /// The excerpt, and how many recorded messages it holds.
    Window { mcap: Vec<u8>, messages: u64 },
    /// The recordings do not reach the window's end yet (the recorder has not flushed it).
    NotYet,
    /// No recording holds anything of the window (deleted by retention, or never recorded).
    Unavailable,
}

#[derive(Debug, Clone, Copy)]
struct Span {
    len: u64,
    first_ns: u64,
    last_ns: u64,
}

/// The recordings folder and what is known of its files.
#[derive(Debug)]
pub struct Recordings {
    dir: PathBuf,
    spans: HashMap<PathBuf, Span>,
    /// The newest two acquisition health messages, older first.
    health: Vec<(u64, serde_json::Value)>,
    gnss: Option<(u64, serde_json::Value)>,
}

/// The analysis window of a report, `[start, end]` in ns (entry to exit when it has none).
pub fn window_of(r: &CrossingReport) -> (u64, u64) {
    match (r.window_start_ns, r.window_end_ns) {
        (Some(a), Some(b)) if a <= b => (a, b),
        _ => (r.t_enter_ns.min(r.t_exit_ns), r.t_exit_ns.max(r.t_enter_ns)),
    }
}

impl Recordings {
    pub fn new(dir: &Path) -> Self {
        Self {
            dir: dir.to_path_buf(),
            spans: HashMap::new(),
            health: Vec::new(),
            gnss: None,
        }
    }

    /// The newest two `/acquire/health` messages read so far (log time, JSON), older first.
    pub fn health(&self) -> &[(u64, serde_json::Value)] {
        &self.health
    }

    /// The newest `/gnss/fix` read so far.
    pub fn gnss(&self) -> Option<&(u64, serde_json::Value)> {
        self.gnss.as_ref()
    }

    fn note(&mut self, m: &mcap::Message<'static>) {
        let topic = m.channel.topic.as_str();
        if topic == ACQUIRE_HEALTH.name {
            if self.health.iter().any(|(t, _)| *t == m.log_time)
                || self.health.len() == 2 && self.health[0].0 > m.log_time
            {
                return;
            }
            if let Ok(v) = serde_json::from_slice::<serde_json::Value>(&m.data) {
                self.health.push((m.log_time, v));
                self.health.sort_by_key(|(t, _)| *t);
                if self.health.len() > 2 {
                    self.health.remove(0);
                }
            }
        } else if topic == GNSS_FIX.name
            && self.gnss.as_ref().is_none_or(|(t, _)| m.log_time >= *t)
            && let Ok(v) = serde_json::from_slice::<serde_json::Value>(&m.data)
        {
            self.gnss = Some((m.log_time, v));
        }
    }

    /// The folder's finished or growing recordings, by name.
    fn files(&self) -> Vec<(PathBuf, u64, Option<SystemTime>)> {
        let Ok(rd) = std::fs::read_dir(&self.dir) else {
            return Vec::new();
        };
        let mut v: Vec<_> = rd
            .filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().ends_with(".mcap"))
            .filter_map(|e| {
                let m = e.metadata().ok()?;
                m.is_file().then(|| (e.path(), m.len(), m.modified().ok()))
            })
            .collect();
        v.sort();
        v
    }

    /// Reads `path` whole; `keep` gets each message of a kept topic. Updates its span and
    /// the newest health.
    fn read(&mut self, path: &Path, len: u64, mut keep: impl FnMut(&mcap::Message<'static>)) {
        let reader = match McapReader::open(path, ReadOptions::default()) {
            Ok(r) => r,
            Err(e) => {
                tracing::warn!(error = %e, "recording unreadable; skipped");
                return;
            }
        };
        let (mut first, mut last) = (u64::MAX, 0u64);
        for item in reader {
            let m = match item {
                Ok(McapItem::Message(m)) => m,
                Ok(McapItem::Metadata(_)) => continue,
                // Damaged records are skipped by the reader; a file still being written ends
                // without its footer.
                Err(e) => {
                    tracing::debug!(error = %e, "recording record skipped");
                    continue;
                }
            };
            first = first.min(m.log_time);
            last = last.max(m.log_time);
            self.note(&m);
            if KEPT.contains(&m.channel.topic.as_str()) {
                keep(&m);
            }
        }
        self.spans.insert(
            path.to_path_buf(),
            Span {
                len,
                first_ns: first,
                last_ns: last,
            },
        );
    }

    /// Brings the spans up to date (reads the files that are new or have grown).
    pub fn refresh(&mut self) {
        let files = self.files();
        self.spans
            .retain(|p, _| files.iter().any(|(f, _, _)| f == p));
        for (path, len, _) in files {
            if self.spans.get(&path).is_none_or(|s| s.len != len) {
                self.read(&path, len, |_| {});
            }
        }
    }

    /// Cuts the raw window of `report` (stored as `report_json`).
    pub fn cut(&mut self, report: &CrossingReport, report_json: &str) -> Result<Cut, String> {
        let (start, end) = window_of(report);
        self.refresh();
        let files = self.files();
        let newest_change = files.iter().filter_map(|(_, _, m)| *m).max();
        let reached = self.spans.values().any(|s| s.last_ns >= end);
        let quiet = newest_change
            .and_then(|t| t.elapsed().ok())
            .is_none_or(|d| d >= QUIET);
        if !reached && !quiet {
            return Ok(Cut::NotYet);
        }
        let mut kept: Vec<mcap::Message<'static>> = Vec::new();
        for (path, len, _) in files {
            let Some(s) = self.spans.get(&path).copied() else {
                continue;
            };
            if s.last_ns < start || s.first_ns > end {
                continue;
            }
            self.read(&path, len, |m| {
                if (start..=end).contains(&m.log_time) {
                    kept.push(m.clone());
                }
            });
        }
        if kept.is_empty() {
            return Ok(Cut::Unavailable);
        }
        kept.sort_by_key(|m| m.log_time);
        let messages = kept.len() as u64;
        let mut w = RecordingWriter::copying(Cursor::new(Vec::new()), WriterOptions::default())
            .map_err(|e| format!("starting the excerpt: {e}"))?;
        for m in &kept {
            w.copy(m).map_err(|e| format!("writing the excerpt: {e}"))?;
        }
        let t_report = report.t_exit_ns.clamp(start, end);
        w.write_encoded(REPORT_TOPIC, t_report, report_json.as_bytes())
            .map_err(|e| format!("writing the report into the excerpt: {e}"))?;
        w.finish()
            .map_err(|e| format!("finishing the excerpt: {e}"))?;
        Ok(Cut::Window {
            mcap: w.into_inner().into_inner(),
            messages,
        })
    }
}
