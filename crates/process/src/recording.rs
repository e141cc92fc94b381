//! Offline input: reads an MCAP recording written in the `wire::topics` format and feeds its
//! messages, in file order, to a [`Processor`]. A truncated file is read up to its last good
//! message; the summary says where it stopped.

use std::path::Path;

use driveby_wire::topics::{self, GnssFixMsg, SimTruthMsg, TrailerAccelMsg, VehicleSpeedMsg};
use mcap::read::{MessageStream, Options};

use crate::detector::Fix;
use crate::error::{ProcessError, Result};
use crate::processor::Processor;
use crate::report::Truth;

/// What reading one recording found.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ReadSummary {
    /// Messages fed to the processor.
    pub messages: u64,
    /// Messages on known topics that did not decode.
    pub bad_messages: u64,
    /// Log time of the last good message, ns.
    pub last_log_time_ns: Option<u64>,
    /// Where and why reading stopped early, if it did.
    pub truncated: Option<String>,
}

/// Feeds every message of the MCAP file `path` to `processor` (not finishing it, so several
/// files can form one stream).
pub fn feed_file(path: &Path, processor: &mut Processor) -> Result<ReadSummary> {
    let bytes = std::fs::read(path).map_err(|source| ProcessError::Io {
        what: format!("reading {}", path.display()),
        source,
    })?;
    feed_bytes(&bytes, &path.display().to_string(), processor)
}

/// As [`feed_file`], from bytes; `origin` names them in errors.
pub fn feed_bytes(bytes: &[u8], origin: &str, processor: &mut Processor) -> Result<ReadSummary> {
    let stream =
        MessageStream::new_with_options(bytes, Options::IgnoreEndMagic.into()).map_err(|e| {
            ProcessError::Recording {
                path: origin.to_owned(),
                what: format!("not an MCAP file: {e}"),
            }
        })?;
    let mut summary = ReadSummary::default();
    for item in stream {
        let msg = match item {
            Ok(m) => m,
            Err(e) => {
                summary.truncated = Some(format!(
                    "{origin}: unreadable after message {} (last log time {} ns): {e}",
                    summary.messages,
                    summary
                        .last_log_time_ns
                        .map_or_else(|| "none".to_owned(), |t| t.to_string())
                ));
                break;
            }
        };
        summary.messages += 1;
        summary.last_log_time_ns = Some(msg.log_time);
        if !feed_message(&msg.channel.topic, &msg.data, processor) {
            summary.bad_messages += 1;
        }
    }
    Ok(summary)
}

/// Decodes one JSON message of `topic` and feeds it; `false` if it did not decode.
pub fn feed_message(topic: &str, data: &[u8], processor: &mut Processor) -> bool {
    match topic {
        t if t == topics::TRAILER_ACCEL.name => {
            match serde_json::from_slice::<TrailerAccelMsg>(data) {
                Ok(m) => {
                    processor.push_accel(m.axle, m.t_ns, m.rate_hz, &m.samples_mps2);
                    true
                }
                Err(_) => false,
            }
        }
        t if t == topics::GNSS_FIX.name => match serde_json::from_slice::<GnssFixMsg>(data) {
            Ok(m) => {
                processor.push_fix(&Fix {
                    t_ns: m.t_ns,
                    lat_deg: m.lat_deg,
                    lon_deg: m.lon_deg,
                    speed_mps: m.speed_mps,
                    heading_deg: m.heading_deg,
                    fix_type: m.fix,
                });
                true
            }
            Err(_) => false,
        },
        t if t == topics::VEHICLE_SPEED.name => {
            match serde_json::from_slice::<VehicleSpeedMsg>(data) {
                Ok(m) => {
                    processor.push_speed(m.t_ns, m.speed_mps);
                    true
                }
                Err(_) => false,
            }
        }
        t if t == topics::SIM_TRUTH.name => match serde_json::from_slice::<SimTruthMsg>(data) {
            Ok(m) => {
                processor.set_truth(
                    m.t_ns,
                    Truth {
                        damping: m.damping,
                        damping_model: m.damping_model,
                        road: m.road,
                        seed: m.seed,
                    },
                );
                true
            }
            Err(_) => false,
        },
        // Raw frames and health are for other readers.
        _ => true,
    }
}
