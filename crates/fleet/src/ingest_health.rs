//! The ingest workers' second durable consumer: the trailers' health summaries
//! (`driveby.v1.*.*.health`) into `trailer_health`, one row per (fleet, trailer, summary
//! time), acknowledged after the commit. Shared by the workers like the report consumer; a
//! summary that does not read is logged and acknowledged (the next one replaces it).

use std::time::Duration;

use async_nats::jetstream::{
    consumer::{AckPolicy, DeliverPolicy, PullConsumer, pull},
    stream,
};
use futures_util::StreamExt;
use tokio::sync::watch;

use crate::config::FleetConfig;
use crate::envelope::HealthEnvelope;
use crate::error::{FleetError, Result};
use crate::subjects::{ALL_HEALTH, STREAM};

const INSERT_HEALTH: &str = "INSERT INTO trailer_health (fleet, trailer, at, payload)
    VALUES ($1, $2, to_timestamp($3::float8 / 1000.0), $4::text::jsonb)
    ON CONFLICT (fleet, trailer, at) DO NOTHING";

/// The shared durable consumer of every trailer's health summaries (`<durable>-health`).
pub async fn ensure_consumer(stream: &stream::Stream, durable: &str) -> Result<PullConsumer> {
    let name = format!("{durable}-health");
    stream
        .get_or_create_consumer(
            &name,
            pull::Config {
                durable_name: Some(name.clone()),
                filter_subject: ALL_HEALTH.into(),
                deliver_policy: DeliverPolicy::All,
                ack_policy: AckPolicy::Explicit,
                ack_wait: crate::ingest::ACK_WAIT,
                ..Default::default()
            },
        )
        .await
        .map_err(|e| FleetError::nats(format!("creating consumer {name} on {STREAM}"), e))
}

/// Stores health summaries until `stop` turns true; failures are retried. Its last acks are
/// flushed through `nats` (the consumer's client) before it ends.
pub async fn run(
    cfg: FleetConfig,
    consumer: PullConsumer,
    nats: async_nats::Client,
    stop: watch::Receiver<bool>,
) {
    let mut pg = None;
    while !*stop.borrow() {
        if pg.is_none() {
            match crate::pg::connect(&cfg.postgres).await {
                Ok(c) => pg = Some(c),
                Err(e) => {
                    tracing::warn!(error = %e, "health ingest: postgres unreachable");
                    tokio::time::sleep(Duration::from_secs(1)).await;
                    continue;
                }
            }
        }
        let Some(client) = pg.as_ref() else { continue };
        let mut messages = match consumer
            .batch()
            .max_messages(64)
            .expires(Duration::from_millis(500))
            .messages()
            .await
        {
            Ok(m) => m,
            Err(e) => {
                tracing::warn!(error = %e, "health fetch failed; retrying");
                tokio::time::sleep(Duration::from_millis(500)).await;
                continue;
            }
        };
        let mut lost = false;
        while let Some(Ok(msg)) = messages.next().await {
            let stored = match HealthEnvelope::decode(msg.subject.as_str(), &msg.payload) {
                Err(e) => {
                    tracing::error!(subject = %msg.subject, error = %e,
                        "message is not a health summary; dropped");
                    true
                }
                Ok(h) => {
                    let payload = String::from_utf8_lossy(&msg.payload);
                    match client
                        .execute(
                            INSERT_HEALTH,
                            &[
                                &h.fleet,
                                &h.trailer,
                                &(h.at_unix_ms as f64),
                                &payload.as_ref(),
                            ],
                        )
                        .await
                    {
                        Ok(_) => true,
                        Err(e) => {
                            tracing::warn!(error = %e, "health summary not stored; redelivered later");
                            false
                        }
                    }
                }
            };
            if stored {
                if let Err(e) = msg.ack().await {
                    tracing::warn!(error = %e, "health ack failed after commit");
                }
            } else if client.is_closed() {
                lost = true;
                break;
            }
        }
        if lost {
            pg = None;
        }
    }
    crate::ingest::flush_before_leaving(&nats, "health ingest").await;
}
