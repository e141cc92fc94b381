//! `driveby fleet ingest`: a worker on the stream's durable pull consumer. Every worker uses
//! the same durable name, so JetStream splits the messages among them, and when one stops the
//! others take its unacknowledged messages after the ack wait. Each report is upserted into
//! PostgreSQL by its identity (fleet, trailer, bridge, entry time) and acknowledged only after
//! the commit: a redelivery finds its row and changes nothing, so every report is stored
//! exactly once. A message that is not a report is kept in `rejected_messages` with the reason,
//! never dropped. A batch is stored by one multi-row statement (arrays unnested), which queues
//! its bridges for evaluation in the same transaction; the next batch is fetched and decoded
//! while one commits (it waits for its own commit before it is acknowledged). Each worker's
//! evaluator, a task on a
//! PostgreSQL connection of its own, evaluates the queued bridges while the worker goes on
//! storing: woken by each commit, at most every [`EVALUATE_EVERY`], so a bridge many trailers
//! cross is evaluated once for all the reports queued since its last evaluation
//! (crate::evaluate).

use std::collections::{BTreeSet, HashSet};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use async_nats::jetstream::{
    self, AckKind,
    consumer::{AckPolicy, DeliverPolicy, PullConsumer, pull},
    stream,
};
use futures_util::StreamExt;
use tokio::sync::{Notify, watch};
use tokio_postgres::Client;

use crate::config::FleetConfig;
use crate::connect::connect;
use crate::envelope::ReportEnvelope;
use crate::error::{FleetError, Result};
use crate::subjects::{ALL_REPORTS, STREAM, stream_config};

/// Counters of one worker.
#[derive(Debug, Default)]
pub struct IngestStats {
    /// Reports stored (new rows).
    pub stored: AtomicU64,
    /// Reports whose row was there already (redelivered, or sent twice past the window).
    pub duplicates: AtomicU64,
    /// Messages kept in `rejected_messages`.
    pub rejected: AtomicU64,
    /// Fetches or commits that failed (and were retried).
    pub errors: AtomicU64,
    /// Workers past their start (migrations, stream, consumer) and consuming.
    pub consuming: AtomicU64,
    /// Bridge evaluations written.
    pub evaluations: AtomicU64,
    /// Where a worker's time goes, in nanoseconds: waiting for and decoding messages, storing
    /// and committing batches, acknowledging them, and evaluating bridges (its evaluator, which
    /// runs alongside the rest).
    pub fetch_ns: AtomicU64,
    pub store_ns: AtomicU64,
    pub ack_ns: AtomicU64,
    pub evaluate_ns: AtomicU64,
}

impl IngestStats {
    pub fn stored(&self) -> u64 {
        self.stored.load(Ordering::Relaxed)
    }
    pub fn duplicates(&self) -> u64 {
        self.duplicates.load(Ordering::Relaxed)
    }
    pub fn rejected(&self) -> u64 {
        self.rejected.load(Ordering::Relaxed)
    }
    pub fn consuming(&self) -> u64 {
        self.consuming.load(Ordering::Relaxed)
    }
    /// Seconds spent fetching, storing, acknowledging and evaluating (see the fields).
    pub fn stage_seconds(&self) -> [f64; 4] {
        [
            &self.fetch_ns,
            &self.store_ns,
            &self.ack_ns,
            &self.evaluate_ns,
        ]
        .map(|c| c.load(Ordering::Relaxed) as f64 * 1e-9)
    }
}

fn add_elapsed(counter: &AtomicU64, since: Instant) {
    counter.fetch_add(since.elapsed().as_nanos() as u64, Ordering::Relaxed);
}

/// Creates the stream if it does not exist (and returns it as it is if it does).
pub async fn ensure_stream(js: &jetstream::Context, replicas: usize) -> Result<stream::Stream> {
    js.get_or_create_stream(stream_config(replicas))
        .await
        .map_err(|e| FleetError::nats(format!("creating stream {STREAM}"), e))
}

/// How long the stream waits for a delivered message's ack before it delivers it again: the
/// time a killed worker's batch, or a delivery lost with a NATS node on its way to a worker,
/// takes to come back.
pub const ACK_WAIT: Duration = Duration::from_secs(30);

/// The shared durable consumer of every trailer's reports.
pub async fn ensure_consumer(stream: &stream::Stream, durable: &str) -> Result<PullConsumer> {
    stream
        .get_or_create_consumer(
            durable,
            pull::Config {
                durable_name: Some(durable.to_owned()),
                filter_subject: ALL_REPORTS.into(),
                deliver_policy: DeliverPolicy::All,
                ack_policy: AckPolicy::Explicit,
                ack_wait: ACK_WAIT,
                max_ack_pending: 20_000,
                ..Default::default()
            },
        )
        .await
        .map_err(|e| FleetError::nats(format!("creating consumer {durable} on {STREAM}"), e))
}

/// Retries `f` with backoff until it succeeds or `stop` turns true (`None`).
async fn retry<T, F, Fut>(what: &str, stop: &watch::Receiver<bool>, mut f: F) -> Option<T>
where
    F: FnMut() -> Fut,
    Fut: std::future::Future<Output = Result<T>>,
{
    let mut delay = Duration::from_millis(100);
    loop {
        match f().await {
            Ok(v) => return Some(v),
            Err(e) => tracing::warn!(error = %e, retry_in_s = delay.as_secs_f64(), "{what}"),
        }
        if *stop.borrow() {
            return None;
        }
        let mut stop = stop.clone();
        tokio::select! {
            () = tokio::time::sleep(delay) => {}
            _ = stop.changed() => {}
        }
        delay = (delay * 2).min(Duration::from_secs(5));
    }
}

/// One message's fate in a batch.
enum Parsed {
    Report(Box<ReportEnvelope>),
    Rejected(String),
}

const INSERT_CROSSING: &str = "INSERT INTO crossings
    (fleet, trailer, bridge_id, t_enter_ns, t_exit_ns, outcome, complete, speed_mps, report,
     source_row, stream_seq, stat_read, stat_kind, stat_value, stat_expected_fall)
    VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9::text::jsonb, $10, $11, true, $12, $13, $14)
    ON CONFLICT ON CONSTRAINT crossings_identity DO NOTHING";

/// A whole batch of reports in one statement: one array per column, unnested into rows. The
/// rows it stored are returned by their stream sequence; the others were there already.
const INSERT_CROSSINGS: &str = "INSERT INTO crossings
    (fleet, trailer, bridge_id, t_enter_ns, t_exit_ns, outcome, complete, speed_mps, report,
     source_row, stream_seq, stat_read, stat_kind, stat_value, stat_expected_fall)
    SELECT f, t, b, te, tx, o, c, s, r::jsonb, sr, sq, true, k, v, e
    FROM unnest($1::text[], $2::text[], $3::text[], $4::int8[], $5::int8[], $6::text[],
                $7::bool[], $8::float8[], $9::text[], $10::int8[], $11::int8[],
                $12::text[], $13::float8[], $14::float8[])
        AS u(f, t, b, te, tx, o, c, s, r, sr, sq, k, v, e)
    ON CONFLICT ON CONSTRAINT crossings_identity DO NOTHING
    RETURNING stream_seq";

/// The bridges of a batch's stored reports queued in one statement, in key order (two
/// workers' transactions take their row locks in the same order); an existing row is locked
/// by an update for the reason crate::evaluate::ENQUEUE gives.
const ENQUEUE_MANY: &str = "INSERT INTO evaluation_queue AS q (fleet, bridge_id)
    SELECT f, b FROM unnest($1::text[], $2::text[]) AS u(f, b) ORDER BY f, b
    ON CONFLICT (fleet, bridge_id) DO UPDATE SET queued_at = q.queued_at";

/// A worker's evaluator starts a round over the queued bridges at most this often.
pub const EVALUATE_EVERY: Duration = Duration::from_secs(1);

const INSERT_REJECTED: &str = "INSERT INTO rejected_messages (subject, stream_seq, reason, payload)
    VALUES ($1, $2, $3, $4) ON CONFLICT (stream_seq) DO NOTHING";

/// A report's `stat_kind`, `stat_value` and `stat_expected_fall` (migration 0016): all null
/// when it is not usable.
fn stat_columns(
    usable: &Option<(String, crate::statistic::Usable)>,
) -> (Option<String>, Option<f64>, Option<f64>) {
    match usable {
        Some((kind, u)) => (Some(kind.clone()), Some(u.value), Some(u.expected_fall)),
        None => (None, None, None),
    }
}

/// What a committed message did: stored new, found already stored, or rejected.
#[derive(Clone, Copy)]
enum Outcome {
    Stored,
    Duplicate,
    Rejected,
}

async fn store_one<C: tokio_postgres::GenericClient>(
    c: &C,
    msg: &jetstream::Message,
    seq: i64,
    parsed: &Parsed,
) -> std::result::Result<Outcome, tokio_postgres::Error> {
    match parsed {
        Parsed::Report(env) => {
            let cols = env.columns();
            let t_exit_ns = cols.t_exit_ns.and_then(|v| i64::try_from(v).ok());
            let (outcome, complete, speed_mps) = (cols.outcome, cols.complete, cols.speed_mps);
            let (kind, value, fall) = stat_columns(&cols.usable);
            let report = env.report.get();
            let n = c
                .execute(
                    INSERT_CROSSING,
                    &[
                        &env.fleet,
                        &env.trailer,
                        &env.bridge_id,
                        &(env.t_enter_ns as i64),
                        &t_exit_ns,
                        &outcome,
                        &complete,
                        &speed_mps,
                        &report,
                        &env.source_row,
                        &seq,
                        &kind,
                        &value,
                        &fall,
                    ],
                )
                .await?;
            if n == 1 {
                c.execute(crate::evaluate::ENQUEUE, &[&env.fleet, &env.bridge_id])
                    .await?;
            }
            Ok(if n == 1 {
                Outcome::Stored
            } else {
                Outcome::Duplicate
            })
        }
        Parsed::Rejected(reason) => {
            c.execute(
                INSERT_REJECTED,
                &[&msg.subject.as_str(), &seq, reason, &msg.payload.as_ref()],
            )
            .await?;
            Ok(Outcome::Rejected)
        }
    }
}

/// Stores a batch's reports with one statement and queues their bridges with another; the
/// messages that are no report go to `rejected_messages` one by one (they are rare).
async fn store_batch<C: tokio_postgres::GenericClient>(
    c: &C,
    batch: &[Fetched],
) -> std::result::Result<Vec<Outcome>, tokio_postgres::Error> {
    let n = batch.len();
    let (mut fleet, mut trailer, mut bridge) = (
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
    );
    let (mut t_enter, mut t_exit, mut outcome) = (
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
    );
    let (mut complete, mut speed, mut report) = (
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
    );
    let (mut source_row, mut stream_seq) = (Vec::with_capacity(n), Vec::with_capacity(n));
    let (mut stat_kind, mut stat_value, mut stat_fall) = (
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
    );
    for (_, seq, parsed) in batch {
        if let Parsed::Report(env) = parsed {
            let cols = env.columns();
            fleet.push(env.fleet.as_str());
            trailer.push(env.trailer.as_str());
            bridge.push(env.bridge_id.as_str());
            t_enter.push(env.t_enter_ns as i64);
            t_exit.push(cols.t_exit_ns.and_then(|v| i64::try_from(v).ok()));
            outcome.push(cols.outcome);
            complete.push(cols.complete);
            speed.push(cols.speed_mps);
            report.push(env.report.get());
            source_row.push(env.source_row);
            stream_seq.push(*seq);
            let (k, v, e) = stat_columns(&cols.usable);
            stat_kind.push(k);
            stat_value.push(v);
            stat_fall.push(e);
        }
    }
    let mut inserted: HashSet<i64> = HashSet::new();
    if !fleet.is_empty() {
        let rows = c
            .query(
                INSERT_CROSSINGS,
                &[
                    &fleet,
                    &trailer,
                    &bridge,
                    &t_enter,
                    &t_exit,
                    &outcome,
                    &complete,
                    &speed,
                    &report,
                    &source_row,
                    &stream_seq,
                    &stat_kind,
                    &stat_value,
                    &stat_fall,
                ],
            )
            .await?;
        inserted = rows.iter().map(|r| r.get::<_, i64>(0)).collect();
    }
    let mut out = Vec::with_capacity(n);
    let mut queued: BTreeSet<(&str, &str)> = BTreeSet::new();
    for (msg, seq, parsed) in batch {
        out.push(match parsed {
            // A sequence is counted once: a second message of it in the batch is a duplicate.
            Parsed::Report(env) if inserted.remove(seq) => {
                queued.insert((env.fleet.as_str(), env.bridge_id.as_str()));
                Outcome::Stored
            }
            Parsed::Report(_) => Outcome::Duplicate,
            Parsed::Rejected(_) => store_one(c, msg, *seq, parsed).await?,
        });
    }
    if !queued.is_empty() {
        let (f, b): (Vec<&str>, Vec<&str>) = queued.into_iter().unzip();
        c.execute(ENQUEUE_MANY, &[&f, &b]).await?;
    }
    Ok(out)
}

/// Commits a batch in one transaction; if that fails on the data (one bad report, say),
/// each message is tried on its own and one that still fails is rejected with the reason.
async fn commit_batch(
    pg: &mut Client,
    batch: &[Fetched],
) -> std::result::Result<Vec<Outcome>, tokio_postgres::Error> {
    let whole = async {
        let tx = pg.transaction().await?;
        let out = store_batch(&tx, batch).await?;
        tx.commit().await?;
        Ok::<_, tokio_postgres::Error>(out)
    }
    .await;
    match whole {
        Ok(out) => return Ok(out),
        Err(e) if pg.is_closed() => return Err(e),
        Err(e) => tracing::warn!(error = %e, "batch commit failed; storing one by one"),
    }
    let mut out = Vec::with_capacity(batch.len());
    for (msg, seq, parsed) in batch {
        match store_one(&*pg, msg, *seq, parsed).await {
            Ok(o) => out.push(o),
            Err(e) if pg.is_closed() => return Err(e),
            Err(e) => {
                let reason = format!("postgres refused the report: {e}");
                tracing::error!(subject = %msg.subject, stream_seq = seq, %reason, "report rejected");
                out.push(store_one(&*pg, msg, *seq, &Parsed::Rejected(reason)).await?);
            }
        }
    }
    Ok(out)
}

/// Evaluates the bridges queued by stored reports (this worker's or any other's, a killed
/// one's included). A failure leaves them queued for the next round.
async fn evaluate_queued(pg: &mut Client, cfg: &FleetConfig, stats: &IngestStats) {
    let started = Instant::now();
    let drained = crate::evaluate::drain(pg, &cfg.statistic).await;
    add_elapsed(&stats.evaluate_ns, started);
    match drained {
        Ok(done) => {
            stats.evaluations.fetch_add(
                done.iter().filter(|e| e.written).count() as u64,
                Ordering::Relaxed,
            );
        }
        Err(e) => {
            stats.errors.fetch_add(1, Ordering::Relaxed);
            tracing::warn!(error = %e, "bridge evaluation failed; the bridges stay queued");
        }
    }
}

/// A worker's evaluator: a round over the queued bridges each time the worker commits (or
/// every few seconds, for other workers' bridges and failed rounds), rounds at least
/// [`EVALUATE_EVERY`] apart, until `stop` turns true.
async fn run_evaluator(
    cfg: FleetConfig,
    stats: Arc<IngestStats>,
    wake: Arc<Notify>,
    mut stop: watch::Receiver<bool>,
) {
    let mut pg: Option<Client> = None;
    while !*stop.borrow() {
        let started = Instant::now();
        if pg.as_ref().is_none_or(|c| c.is_closed()) {
            pg = match crate::pg::connect(&cfg.postgres).await {
                Ok(c) => Some(c),
                Err(e) => {
                    stats.errors.fetch_add(1, Ordering::Relaxed);
                    tracing::warn!(error = %e, "evaluator: postgres unreachable");
                    None
                }
            };
        }
        if let Some(c) = pg.as_mut() {
            evaluate_queued(c, &cfg, &stats).await;
        }
        tokio::select! {
            () = wake.notified() => {}
            () = tokio::time::sleep(Duration::from_secs(5)) => {}
            _ = stop.changed() => return,
        }
        let rest = EVALUATE_EVERY.saturating_sub(started.elapsed());
        tokio::select! {
            () = tokio::time::sleep(rest) => {}
            _ = stop.changed() => return,
        }
    }
}

/// A fetched message: its stream sequence and what it decoded to.
type Fetched = (jetstream::Message, i64, Parsed);

/// Fetches and decodes up to `max` messages: a waiting pull for the first (an idle worker
/// waits there, half a second at a time; `fetch` alone returns at once when nothing is there
/// and would spin), then, without waiting, whatever else is there. A trickle of reports is
/// therefore stored as it comes, not after a half-second pull has run out, and a backlog
/// still comes `max` at a time. A failed pull request is counted, waited out with a doubling
/// `delay`, and returns what came before it; a pull broken off midway (counted) keeps what
/// came, as a pull that ran out does, and so does a pull left unanswered for
/// [`PULL_SILENCE`].
async fn fetch_batch(
    consumer: &PullConsumer,
    max: usize,
    stats: &IngestStats,
    delay: &mut Duration,
) -> Vec<Fetched> {
    let started = Instant::now();
    let mut batch = Vec::new();
    let first = consumer
        .batch()
        .max_messages(1)
        .expires(Duration::from_millis(500))
        .messages()
        .await;
    let mut ok = take_pull(first, &mut batch, stats, PULL_SILENCE).await;
    if ok && !batch.is_empty() && max > 1 {
        let rest = consumer.fetch().max_messages(max - 1).messages().await;
        ok = take_pull(rest, &mut batch, stats, PULL_SILENCE).await;
    }
    if ok {
        *delay = Duration::from_millis(100);
    } else {
        tokio::time::sleep(*delay).await;
        *delay = (*delay * 2).min(Duration::from_secs(5));
    }
    add_elapsed(&stats.fetch_ns, started);
    batch
}

/// How long a pull may go without a message or its end before it is given up. A pull request
/// whose server went down before answering is never answered: the client reconnects to another
/// node, and a no-wait fetch has no expiry of its own to end it, so without this a worker would
/// wait on it for ever, its last commit neither counted nor acknowledged.
pub const PULL_SILENCE: Duration = Duration::from_secs(5);

/// Decodes one pull's messages into `batch`; false when the pull request failed (counted and
/// logged). A pull broken off midway, or silent for `silence`, is counted and logged and keeps
/// what came.
async fn take_pull<S, E, F>(
    pulled: std::result::Result<S, E>,
    batch: &mut Vec<Fetched>,
    stats: &IngestStats,
    silence: Duration,
) -> bool
where
    S: futures_util::Stream<Item = std::result::Result<jetstream::Message, F>> + Unpin,
    E: std::fmt::Display,
    F: std::fmt::Display,
{
    let mut messages = match pulled {
        Ok(m) => m,
        Err(e) => {
            stats.errors.fetch_add(1, Ordering::Relaxed);
            tracing::warn!(error = %e, "fetch failed; retrying");
            return false;
        }
    };
    loop {
        let Ok(next) = tokio::time::timeout(silence, messages.next()).await else {
            stats.errors.fetch_add(1, Ordering::Relaxed);
            tracing::warn!(
                silent_s = silence.as_secs_f64(),
                kept = batch.len(),
                "pull unanswered (its server likely went down); keeping what came"
            );
            break;
        };
        let Some(m) = next else { break };
        match m {
            Ok(msg) => {
                let seq = msg.info().map(|i| i.stream_sequence as i64).unwrap_or(-1);
                let parsed = match ReportEnvelope::decode(msg.subject.as_str(), &msg.payload) {
                    Ok(env) => Parsed::Report(Box::new(env)),
                    Err(e) => {
                        tracing::error!(subject = %msg.subject, stream_seq = seq, error = %e,
                            "message is not a storable report");
                        Parsed::Rejected(e.to_string())
                    }
                };
                batch.push((msg, seq, parsed));
            }
            Err(e) => {
                stats.errors.fetch_add(1, Ordering::Relaxed);
                tracing::warn!(error = %e, "fetch interrupted");
                break;
            }
        }
    }
    true
}

/// Hands a batch back for redelivery in a second (to this worker or another).
async fn nak(batch: &[Fetched]) {
    for (msg, _, _) in batch {
        let _ = msg
            .ack_with(AckKind::Nak(Some(Duration::from_secs(1))))
            .await;
    }
}

/// Runs one worker until `stop` turns true. PostgreSQL must be reachable at start (its
/// migrations run first); NATS may come later, and both may drop and come back while it runs.
pub async fn run_worker(
    cfg: &FleetConfig,
    name: &str,
    stats: Arc<IngestStats>,
    stop: watch::Receiver<bool>,
) -> Result<()> {
    let mut pg = crate::pg::connect(&cfg.postgres).await?;
    crate::pg::migrate(&mut pg).await?;
    let (client, _events) = connect(&cfg.nats, &format!("driveby-ingest {name}")).await?;
    let nats = client.clone();
    let js = jetstream::new(client);
    let Some(stream) = retry("stream not ready", &stop, || {
        ensure_stream(&js, cfg.replicas)
    })
    .await
    else {
        return Ok(());
    };
    let Some(consumer) = retry("consumer not ready", &stop, || {
        ensure_consumer(&stream, &cfg.durable)
    })
    .await
    else {
        return Ok(());
    };
    // Health summaries on a consumer of their own, so they never wait behind reports.
    if let Some(hc) = retry("health consumer not ready", &stop, || {
        crate::ingest_health::ensure_consumer(&stream, &cfg.durable)
    })
    .await
    {
        tokio::spawn(crate::ingest_health::run(
            cfg.clone(),
            hc,
            nats.clone(),
            stop.clone(),
        ));
    }
    tracing::info!(worker = name, durable = %cfg.durable, "ingest worker consuming");
    stats.consuming.fetch_add(1, Ordering::Relaxed);
    let wake = Arc::new(Notify::new());
    let evaluator = tokio::spawn(run_evaluator(
        cfg.clone(),
        Arc::clone(&stats),
        Arc::clone(&wake),
        stop.clone(),
    ));
    let mut delay = Duration::from_millis(100);
    // The next batch is fetched and decoded while the previous one commits: it is only
    // acknowledged after its own commit, so nothing changes for exactly-once.
    let mut fetched: Option<Vec<Fetched>> = None;
    while !*stop.borrow() {
        let batch = match fetched.take() {
            Some(b) => b,
            None => fetch_batch(&consumer, cfg.batch, &stats, &mut delay).await,
        };
        if batch.is_empty() {
            continue;
        }
        let store = async {
            let started = Instant::now();
            let committed = commit_batch(&mut pg, &batch).await;
            add_elapsed(&stats.store_ns, started);
            committed
        };
        let (committed, next) =
            tokio::join!(store, fetch_batch(&consumer, cfg.batch, &stats, &mut delay));
        fetched = Some(next);
        match committed {
            Ok(outcomes) => {
                let ack_started = Instant::now();
                for ((msg, _, _), o) in batch.iter().zip(outcomes) {
                    match o {
                        Outcome::Stored => stats.stored.fetch_add(1, Ordering::Relaxed),
                        Outcome::Duplicate => stats.duplicates.fetch_add(1, Ordering::Relaxed),
                        Outcome::Rejected => stats.rejected.fetch_add(1, Ordering::Relaxed),
                    };
                    if let Err(e) = msg.ack().await {
                        // Redelivered after the ack wait, and then found stored.
                        tracing::warn!(error = %e, "ack failed after commit");
                    }
                }
                add_elapsed(&stats.ack_ns, ack_started);
                wake.notify_one();
            }
            Err(e) => {
                stats.errors.fetch_add(1, Ordering::Relaxed);
                tracing::error!(error = %e, "postgres commit failed; messages will be redelivered");
                nak(&batch).await;
                if pg.is_closed() {
                    let conn = cfg.postgres.clone();
                    match retry("postgres unreachable", &stop, || crate::pg::connect(&conn)).await {
                        Some(c) => pg = c,
                        None => break,
                    }
                }
            }
        }
    }
    // A batch fetched but not stored goes back to the stream at once, for the other workers.
    if let Some(b) = fetched {
        nak(&b).await;
    }
    // The evaluator sees the same stop and ends after its round.
    let _ = evaluator.await;
    flush_before_leaving(&nats, name).await;
    Ok(())
}

/// Writes out what the client has queued (the last acks and naks) before its last handle is
/// dropped: a client dropped with commands queued closes without writing them, and an ack
/// lost so is a redelivery after [`ACK_WAIT`], a nak lost so a batch held back as long.
pub(crate) async fn flush_before_leaving(nats: &async_nats::Client, who: &str) {
    match tokio::time::timeout(Duration::from_secs(5), nats.flush()).await {
        Ok(Ok(())) => {}
        Ok(Err(e)) => tracing::warn!(worker = who, error = %e, "last acks not flushed"),
        Err(_) => tracing::warn!(worker = who, "last acks not flushed within 5 s"),
    }
}

/// Runs `workers` workers on one small runtime until `stop` turns true.
pub fn run_blocking(
    cfg: &FleetConfig,
    workers: usize,
    stats: Arc<IngestStats>,
    stop: watch::Receiver<bool>,
) -> Result<()> {
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .map_err(FleetError::Runtime)?;
    rt.block_on(async {
        let mut tasks = Vec::new();
        for i in 0..workers.max(1) {
            let cfg = cfg.clone();
            let stats = Arc::clone(&stats);
            let stop = stop.clone();
            tasks.push(tokio::spawn(async move {
                run_worker(&cfg, &format!("worker-{i}"), stats, stop).await
            }));
        }
        for t in tasks {
            t.await
                .map_err(|e| FleetError::nats("ingest worker task", e))??;
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A pull whose answer never comes (its server died with the request) must end, counted,
    /// so that the worker goes on and acknowledges the batch it committed meanwhile.
    #[tokio::test]
    async fn a_pull_left_unanswered_ends_and_is_counted() {
        let stats = IngestStats::default();
        let mut batch = Vec::new();
        let never = futures_util::stream::pending::<
            std::result::Result<jetstream::Message, std::io::Error>,
        >();
        let pulled = Ok::<_, std::io::Error>(never);
        let silence = Duration::from_millis(200);
        let ended = tokio::time::timeout(
            Duration::from_secs(30),
            take_pull(pulled, &mut batch, &stats, silence),
        )
        .await;
        assert_eq!(ended.ok(), Some(true), "the silent pull never ended");
        assert_eq!(stats.errors.load(Ordering::Relaxed), 1);
        assert!(batch.is_empty());
    }
}
