//! `driveby uplink`: the trailer's stored crossing reports to the fleet's JetStream, store and
//! forward. Each report is published with its crossing's identity as `Nats-Msg-Id`, so a
//! resend after a lost ack is stored once at the hub; it is marked sent (in the uplink's own
//! state file) only after JetStream's PubAck. While the hub is unreachable the reports simply
//! stay in the results store and the uplink retries with backoff: nothing is dropped, and a
//! backlog beyond the configured bound is reported.
//!
//! With a recordings folder, each stored crossing's raw window is cut at once (while the
//! recording is still there) into a spool in the state file, and sent to the trailer's own
//! object-store bucket after its report has been acknowledged: reports first. The spool is
//! bounded in bytes; when it is full the oldest windows are dropped, never a report, and the
//! health summary (sent every health interval) counts them. Health summaries the hub does not
//! take wait in a spool of their own (the newest [`HEALTH_SPOOL_KEEP`]) and follow the next
//! one it does.

pub mod health;
pub mod source;
pub mod state;
pub mod window;

use std::sync::Arc;
use std::time::{Duration, Instant};

use async_nats::jetstream::{
    self, message::PublishMessage, object_store::ObjectStore, publish::PublishAck,
};
use tokio::sync::watch;

use crate::config::UplinkConfig;
use crate::connect::{ConnectionEvents, EventLog, connect};
use crate::envelope::{HealthEnvelope, ReportEnvelope, SCHEMA, UplinkSummary};
use crate::error::{FleetError, Result};
use crate::subjects::{
    STREAM, health_subject, msg_id, report_subject, window_bucket, window_object,
};
use source::{Source, StoredCrossing};
use state::{Acked, Spooled, State};
use window::{Cut, Recordings};

/// Spooled windows sent per round at most (reports go first: a round's reports are sent
/// before its windows, and the next round's reports do not wait behind a long spool).
const WINDOWS_PER_ROUND: usize = 4;

/// Health summaries the hub did not take that are kept for it: a day's at the default interval
/// of a minute. Older ones are dropped first.
pub const HEALTH_SPOOL_KEEP: usize = 1_440;

/// Spooled health summaries sent after each new one, so a day's backlog drains in 12 rounds.
pub const HEALTH_PER_ROUND: usize = 120;

/// What one round did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Round {
    /// Stored rows looked at.
    pub rows: usize,
    /// Published and acknowledged (of which `duplicates` the hub had already).
    pub acked: usize,
    pub duplicates: usize,
    /// Published without an acknowledgement (retried next round).
    pub failed: usize,
    /// Rows that can never be sent (unreadable report, an id no header can carry).
    pub unsendable: usize,
    /// Stored reports not yet acknowledged after this round.
    pub backlog: u64,
    /// `backlog` is above the configured bound.
    pub over_bound: bool,
    /// Raw windows cut into the spool, dropped from it (full), found missing from the
    /// recordings, stored by the hub, and not stored (retried next round).
    pub windows_cut: usize,
    pub windows_dropped: u64,
    pub windows_unavailable: usize,
    pub windows_sent: usize,
    pub windows_failed: usize,
}

/// A connected uplink.
pub struct Uplink {
    cfg: UplinkConfig,
    js: jetstream::Context,
    events: Arc<ConnectionEvents>,
    source: Source,
    state: State,
    subject: String,
    over_bound: bool,
    recordings: Option<Recordings>,
    bucket: Option<ObjectStore>,
    last_health: Option<Instant>,
}

/// Publishes one envelope with its message id; the ack says whether the hub had it already.
pub async fn publish(
    js: &jetstream::Context,
    subject: &str,
    envelope: &ReportEnvelope,
) -> Result<PublishAck> {
    let id = msg_id(
        &envelope.fleet,
        &envelope.trailer,
        &envelope.bridge_id,
        envelope.t_enter_ns,
    )
    .ok_or_else(|| FleetError::nats(subject, "bridge id unfit for a message id"))?;
    let payload = serde_json::to_vec(envelope).map_err(|e| FleetError::nats(subject, e))?;
    publish_acked(js, subject, payload, id).await
}

/// Publishes `payload` to the stream with message id `id` and waits for the hub's ack.
async fn publish_acked(
    js: &jetstream::Context,
    subject: &str,
    payload: Vec<u8>,
    id: String,
) -> Result<PublishAck> {
    let ack = js
        .send_publish(
            subject.to_owned(),
            PublishMessage::build()
                .payload(payload.into())
                .message_id(id)
                .expected_stream(STREAM),
        )
        .await
        .map_err(|e| FleetError::nats(format!("publishing to {subject}"), e))?;
    ack.await
        .map_err(|e| FleetError::nats(format!("acknowledgement of {subject}"), e))
}

/// The envelope of a stored crossing, or why it cannot be sent.
pub fn envelope(
    fleet: &str,
    trailer: &str,
    row: &StoredCrossing,
) -> Result<ReportEnvelope, String> {
    if msg_id(fleet, trailer, &row.bridge_id, row.t_enter_ns).is_none() {
        return Err(format!(
            "bridge id {:?} cannot be a message id",
            row.bridge_id
        ));
    }
    crate::envelope::check_report(
        &row.report_json,
        &row.bridge_id,
        row.t_enter_ns,
        &format!("results store crossing {}", row.row),
    )?;
    let report = serde_json::value::RawValue::from_string(row.report_json.clone())
        .map_err(|e| format!("report_json is not JSON: {e}"))?;
    Ok(ReportEnvelope {
        schema: SCHEMA.into(),
        fleet: fleet.to_owned(),
        trailer: trailer.to_owned(),
        bridge_id: row.bridge_id.clone(),
        t_enter_ns: row.t_enter_ns,
        source_row: row.row,
        report,
    })
}

/// What a row past the window cursor needs: nothing (its window is known), an outcome (its
/// report is unfit to cut by), or a cut.
enum WindowStep {
    Known,
    Unfit,
    Cut,
}

enum Slot {
    Settled,
    Unsendable(String),
    InFlight(ReportEnvelope, tokio::task::JoinHandle<Result<PublishAck>>),
}

impl Uplink {
    /// Opens the state file and connects (returning at once while the hub is unreachable).
    pub async fn connect(cfg: UplinkConfig) -> Result<Self> {
        let state = State::open(&cfg.state)?;
        let (client, events) = connect(
            &cfg.nats,
            &format!("driveby-uplink {}.{}", cfg.fleet, cfg.trailer),
        )
        .await?;
        let mut js = jetstream::new(client);
        js.set_timeout(cfg.ack_timeout);
        Ok(Self {
            subject: report_subject(&cfg.fleet, &cfg.trailer),
            source: Source::new(&cfg.store),
            js,
            events,
            state,
            recordings: cfg.recordings.as_deref().map(Recordings::new),
            cfg,
            over_bound: false,
            bucket: None,
            last_health: None,
        })
    }

    /// What the connection heard from the servers (refused publishes among them).
    pub fn events(&self) -> EventLog {
        self.events.snapshot()
    }

    /// Stored reports not yet acknowledged.
    pub fn backlog(&mut self) -> Result<u64> {
        self.state.unsent(&mut self.source)
    }

    /// Reports the hub has acknowledged.
    pub fn sent(&self) -> Result<u64> {
        self.state.sent_count()
    }

    /// One round: the next `batch` stored rows past the cursor, the unsent of them published
    /// together, the acknowledged recorded, the cursor moved past every settled row.
    pub async fn round(&mut self) -> Result<Round> {
        let mut cursor = self.state.cursor()?;
        let (_, max_row) = self.source.count_after(cursor)?;
        if max_row < cursor {
            // A new results store numbers from 1 again; the identities in `sent` still
            // keep what was sent from being sent twice.
            tracing::warn!(store = %self.source.path().display(), cursor, max_row,
                "results store has fewer rows than the uplink had read: reading it anew");
            cursor = 0;
        }
        let rows = self.source.after(cursor, self.cfg.batch)?;
        let mut slots = Vec::with_capacity(rows.len());
        for row in &rows {
            if self.state.is_sent(&row.bridge_id, row.t_enter_ns)? {
                slots.push(Slot::Settled);
                continue;
            }
            match envelope(&self.cfg.fleet, &self.cfg.trailer, row) {
                Err(reason) => {
                    tracing::error!(store = %self.source.path().display(), row = row.row,
                        %reason, "stored crossing cannot be sent");
                    slots.push(Slot::Unsendable(reason));
                }
                Ok(env) => {
                    let js = self.js.clone();
                    let subject = self.subject.clone();
                    let e = env.clone();
                    let task = tokio::spawn(async move { publish(&js, &subject, &e).await });
                    slots.push(Slot::InFlight(env, task));
                }
            }
        }
        let mut out = Round {
            rows: rows.len(),
            ..Round::default()
        };
        let mut acked = Vec::new();
        let mut unsendable = Vec::new();
        let mut new_cursor = cursor;
        let mut prefix = true;
        for (row, slot) in rows.iter().zip(slots) {
            let settled = match slot {
                Slot::Settled => true,
                Slot::Unsendable(reason) => {
                    out.unsendable += 1;
                    unsendable.push((row.row, reason));
                    true
                }
                Slot::InFlight(env, task) => {
                    let result = task
                        .await
                        .map_err(|e| FleetError::nats("publish task", e))
                        .and_then(|r| r);
                    match result {
                        Ok(ack) => {
                            out.acked += 1;
                            out.duplicates += usize::from(ack.duplicate);
                            acked.push(Acked {
                                bridge_id: env.bridge_id,
                                t_enter_ns: env.t_enter_ns,
                                source_row: row.row,
                                stream_seq: ack.sequence,
                                duplicate: ack.duplicate,
                            });
                            true
                        }
                        Err(e) => {
                            if out.failed == 0 {
                                tracing::warn!(error = %e, row = row.row, "report not acknowledged");
                            }
                            out.failed += 1;
                            false
                        }
                    }
                }
            };
            prefix &= settled;
            if prefix {
                new_cursor = row.row;
            }
        }
        self.state.settle(&acked, &unsendable, new_cursor)?;
        if self.recordings.is_some() {
            self.cut_windows(&mut out).await?;
            if out.failed == 0 {
                self.send_windows(&mut out).await?;
            }
        }
        out.backlog = self.backlog()?;
        out.over_bound = out.backlog > self.cfg.backlog_warn;
        if out.over_bound && !self.over_bound {
            tracing::warn!(
                backlog = out.backlog,
                bound = self.cfg.backlog_warn,
                "uplink backlog above its bound: the hub is not taking reports as fast as they are made"
            );
        } else if !out.over_bound && self.over_bound {
            tracing::info!(
                backlog = out.backlog,
                bound = self.cfg.backlog_warn,
                "uplink backlog back within its bound"
            );
        }
        self.over_bound = out.over_bound;
        Ok(out)
    }

    /// Cuts the windows of the stored rows past the window cursor into the spool, in row
    /// order, stopping at a window the recordings do not reach yet. The cuts (file reads and
    /// compression) run on the blocking pool, so the runtime's other tasks (this uplink's
    /// health, other uplinks sharing the runtime) go on meanwhile.
    async fn cut_windows(&mut self, out: &mut Round) -> Result<()> {
        let Some(rec) = self.recordings.take() else {
            return Ok(());
        };
        let cursor = self.state.window_cursor()?;
        let rows = self.source.after(cursor, self.cfg.batch)?;
        // What each row needs, in row order; only the cuts leave this thread.
        let mut plan = Vec::with_capacity(rows.len());
        let mut jobs = Vec::new();
        for row in &rows {
            if self.state.window_known(&row.bridge_id, row.t_enter_ns)? {
                plan.push(WindowStep::Known);
                continue;
            }
            match crate::envelope::check_report(
                &row.report_json,
                &row.bridge_id,
                row.t_enter_ns,
                &format!("results store crossing {}", row.row),
            ) {
                Ok(report) => {
                    plan.push(WindowStep::Cut);
                    jobs.push((report, row.report_json.clone()));
                }
                Err(_) => plan.push(WindowStep::Unfit),
            }
        }
        let cut = tokio::task::spawn_blocking(move || {
            let mut rec = rec;
            let mut cuts = Vec::with_capacity(jobs.len());
            for (report, json) in &jobs {
                let c = rec.cut(report, json);
                let not_yet = matches!(c, Ok(Cut::NotYet));
                cuts.push(c);
                if not_yet {
                    break;
                }
            }
            (rec, cuts)
        })
        .await;
        let mut cuts = match cut {
            Ok((rec, cuts)) => {
                self.recordings = Some(rec);
                cuts.into_iter()
            }
            Err(e) => {
                // What it knew of the files is lost with it; it is read again next round.
                self.recordings = self.cfg.recordings.as_deref().map(Recordings::new);
                return Err(FleetError::nats("cutting raw windows", e));
            }
        };
        for (row, step) in rows.iter().zip(plan) {
            match step {
                WindowStep::Known => self.state.set_window_cursor(row.row)?,
                WindowStep::Unfit => self.state.window_outcome(
                    &row.bridge_id,
                    row.t_enter_ns,
                    "unsendable",
                    row.row,
                )?,
                WindowStep::Cut => {
                    // The cuts ended at the first window not reached yet.
                    let Some(cut) = cuts.next() else { break };
                    if !self.settle_cut(row, cut, out)? {
                        break;
                    }
                }
            }
        }
        Ok(())
    }

    /// Records what one row's cut gave; false when its window is not recorded yet.
    fn settle_cut(
        &mut self,
        row: &StoredCrossing,
        cut: std::result::Result<Cut, String>,
        out: &mut Round,
    ) -> Result<bool> {
        match cut {
            Ok(Cut::NotYet) => return Ok(false),
            Ok(Cut::Unavailable) => {
                tracing::warn!(bridge = %row.bridge_id, t_enter_ns = row.t_enter_ns,
                    "no recording holds the crossing's raw window");
                out.windows_unavailable += 1;
                self.state.window_outcome(
                    &row.bridge_id,
                    row.t_enter_ns,
                    "unavailable",
                    row.row,
                )?;
            }
            Ok(Cut::Window { mcap, .. }) => {
                let w = Spooled {
                    bridge_id: row.bridge_id.clone(),
                    t_enter_ns: row.t_enter_ns,
                    source_row: row.row,
                    mcap,
                };
                let dropped =
                    self.state
                        .spool_window(&w, self.cfg.window_backlog_bytes, row.row)?;
                if dropped > 0 {
                    tracing::warn!(
                        dropped,
                        budget_bytes = self.cfg.window_backlog_bytes,
                        "window spool full: oldest raw windows dropped (their reports are kept)"
                    );
                }
                out.windows_cut += 1;
                out.windows_dropped += dropped;
            }
            Err(reason) => {
                tracing::error!(bridge = %row.bridge_id, t_enter_ns = row.t_enter_ns,
                    %reason, "raw window cannot be cut");
                self.state
                    .window_outcome(&row.bridge_id, row.t_enter_ns, "unsendable", row.row)?;
            }
        }
        Ok(true)
    }

    /// The trailer's window bucket, created on first use.
    async fn bucket(&mut self) -> Result<ObjectStore> {
        if let Some(b) = &self.bucket {
            return Ok(b.clone());
        }
        let name = window_bucket(&self.cfg.fleet, &self.cfg.trailer);
        let b = match self.js.get_object_store(&name).await {
            Ok(b) => b,
            Err(_) => self
                .js
                .create_object_store(jetstream::object_store::Config {
                    bucket: name.clone(),
                    description: Some(format!(
                        "raw crossing windows of trailer {}.{}",
                        self.cfg.fleet, self.cfg.trailer
                    )),
                    num_replicas: self.cfg.window_replicas,
                    storage: jetstream::stream::StorageType::File,
                    ..Default::default()
                })
                .await
                .map_err(|e| FleetError::nats(format!("creating object store {name}"), e))?,
        };
        self.bucket = Some(b.clone());
        Ok(b)
    }

    /// Sends spooled windows whose reports the hub has acknowledged, oldest first.
    async fn send_windows(&mut self, out: &mut Round) -> Result<()> {
        let ready = self.state.sendable_windows(WINDOWS_PER_ROUND)?;
        if ready.is_empty() {
            return Ok(());
        }
        let bucket = match self.bucket().await {
            Ok(b) => b,
            Err(e) => {
                tracing::warn!(error = %e, "window bucket unreachable");
                out.windows_failed += ready.len();
                return Ok(());
            }
        };
        for w in ready {
            let name = window_object(&w.bridge_id, w.t_enter_ns);
            let mut data = w.mcap.as_slice();
            match bucket.put(name.as_str(), &mut data).await {
                Ok(_) => {
                    self.state
                        .window_sent(&w.bridge_id, w.t_enter_ns, w.mcap.len())?;
                    out.windows_sent += 1;
                }
                Err(e) => {
                    tracing::warn!(error = %e, object = %name, "raw window not stored");
                    out.windows_failed += 1;
                    break;
                }
            }
        }
        Ok(())
    }

    /// The health summary as of now.
    pub fn health(&mut self) -> Result<HealthEnvelope> {
        if let Some(rec) = self.recordings.as_mut() {
            rec.refresh();
        }
        let uplink = UplinkSummary {
            reports_unsent: self.backlog()?,
            reports_sent: self.state.sent_count()?,
            windows: self.state.window_counts()?,
            last_ack_unix_ms: self.state.last_ack_unix_ms()?,
        };
        let (h, g) = match &self.recordings {
            Some(r) => (r.health(), r.gnss()),
            None => (&[][..], None),
        };
        Ok(health::summary(
            &self.cfg.fleet,
            &self.cfg.trailer,
            health::now_unix_ms(),
            h,
            g,
            uplink,
        ))
    }

    /// Makes a health summary, keeps it in the state file's spool, and sends what the spool
    /// holds: the new summary first (the back office's view of the trailer now), then those the
    /// hub did not take before, oldest first, [`HEALTH_PER_ROUND`] at most. A summary leaves the
    /// spool when the hub acknowledges it; the spool keeps the newest [`HEALTH_SPOOL_KEEP`].
    /// Fails when the new summary was not acknowledged (it waits in the spool).
    pub async fn send_health(&mut self) -> Result<HealthEnvelope> {
        let h = self.health()?;
        let subject = health_subject(&self.cfg.fleet, &self.cfg.trailer);
        let payload = serde_json::to_vec(&h).map_err(|e| FleetError::nats(&subject, e))?;
        let at = h.at_unix_ms;
        let dropped = self.state.spool_health(at, &payload, HEALTH_SPOOL_KEEP)?;
        if dropped > 0 {
            tracing::warn!(
                dropped,
                keep = HEALTH_SPOOL_KEEP,
                "health spool full: the oldest summaries the hub never took are dropped"
            );
        }
        self.send_spooled_health(at, payload).await?;
        // The older ones all in flight together, as a round's reports are.
        let older = self.state.spooled_health(HEALTH_PER_ROUND)?;
        let in_flight: Vec<_> = older
            .into_iter()
            .map(|(t, payload)| {
                let (js, subject, id) = (self.js.clone(), subject.clone(), self.health_id(t));
                (
                    t,
                    tokio::spawn(async move { publish_acked(&js, &subject, payload, id).await }),
                )
            })
            .collect();
        let mut failed = 0;
        for (t, task) in in_flight {
            match task.await {
                Ok(Ok(_)) => self.state.health_sent(t)?,
                Ok(Err(e)) => {
                    if failed == 0 {
                        tracing::warn!(error = %e, "spooled health summary not sent; kept");
                    }
                    failed += 1;
                }
                Err(e) => return Err(FleetError::nats("health publish task", e)),
            }
        }
        Ok(h)
    }

    /// A health summary's message id: its trailer and time, so a resend is known.
    fn health_id(&self, at_unix_ms: i64) -> String {
        format!(
            "{}/{}/health/{at_unix_ms}",
            self.cfg.fleet, self.cfg.trailer
        )
    }

    /// Publishes one spooled health summary and takes it out of the spool once acknowledged.
    async fn send_spooled_health(&mut self, at_unix_ms: i64, payload: Vec<u8>) -> Result<()> {
        let subject = health_subject(&self.cfg.fleet, &self.cfg.trailer);
        publish_acked(&self.js, &subject, payload, self.health_id(at_unix_ms)).await?;
        self.state.health_sent(at_unix_ms)
    }

    /// Rounds until `stop` turns true: at once again after a full round, after the poll
    /// interval when caught up, after a growing backoff when the hub did not answer.
    pub async fn run(mut self, mut stop: watch::Receiver<bool>) -> Result<()> {
        let mut backoff = self.cfg.backoff_min;
        while !*stop.borrow() {
            if self
                .last_health
                .is_none_or(|t| t.elapsed() >= self.cfg.health_interval)
            {
                // A summary the hub does not take waits in the spool for the next try.
                self.last_health = Some(Instant::now());
                if let Err(e) = self.send_health().await {
                    tracing::warn!(error = %e, "health summary not sent");
                }
            }
            let wait = match self.round().await {
                Ok(r) if r.failed == 0 => {
                    backoff = self.cfg.backoff_min;
                    if r.rows == self.cfg.batch {
                        Duration::ZERO
                    } else {
                        self.cfg.poll_interval
                    }
                }
                Ok(r) => {
                    tracing::warn!(
                        failed = r.failed,
                        backlog = r.backlog,
                        retry_in_s = backoff.as_secs_f64(),
                        "hub unreachable; retrying"
                    );
                    next_backoff(&mut backoff, self.cfg.backoff_max)
                }
                Err(e) => {
                    tracing::error!(error = %e, retry_in_s = backoff.as_secs_f64(),
                        "uplink round failed; retrying");
                    next_backoff(&mut backoff, self.cfg.backoff_max)
                }
            };
            if !wait.is_zero() {
                tokio::select! {
                    () = tokio::time::sleep(wait) => {}
                    _ = stop.changed() => {}
                }
            }
        }
        Ok(())
    }
}

fn next_backoff(backoff: &mut Duration, max: Duration) -> Duration {
    let now = *backoff;
    *backoff = (*backoff * 2).min(max);
    now
}

/// Runs the uplink on a current-thread runtime until `stop` turns true.
pub fn run_blocking(cfg: UplinkConfig, stop: watch::Receiver<bool>) -> Result<()> {
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .map_err(FleetError::Runtime)?;
    rt.block_on(async move { Uplink::connect(cfg).await?.run(stop).await })
}
