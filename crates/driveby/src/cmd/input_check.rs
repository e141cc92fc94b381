//! The question `driveby analyze` asks of each recording before analysing it: is there anything
//! in it to analyse? A file that is not MCAP, holds no message, or holds none on the topics the
//! analysis reads is bad input (exit 65) with a one-line answer naming the file, rather than a
//! quiet "no crossings found". The check stops at the first message on an analysed topic, so
//! on a good recording it reads only the file's start.

use std::collections::BTreeSet;
use std::path::Path;

use driveby_wire::mcap_read::{McapItem, McapReadError, McapReader, ReadOptions};
use driveby_wire::topics;

use crate::exit_code::{Code, Failure};

/// The topics the analysis reads.
pub const ANALYSED: [&str; 3] = [
    topics::TRAILER_ACCEL.name,
    topics::GNSS_FIX.name,
    topics::VEHICLE_SPEED.name,
];

/// Ok if `path` holds at least one message on an analysed topic.
pub fn has_analysed_topics(path: &Path) -> anyhow::Result<()> {
    let name = path.display();
    if std::fs::metadata(path).is_ok_and(|m| m.is_file() && m.len() == 0) {
        fail!(
            Code::DataErr,
            "{name}: an empty file (0 bytes), not an MCAP recording"
        );
    }
    let reader = McapReader::open(path, ReadOptions::default()).map_err(|e| match e {
        McapReadError::Io { source, .. } => {
            anyhow::Error::new(source).context(format!("cannot read {name}"))
        }
        other => Failure::error(Code::DataErr, other.to_string()),
    })?;
    let mut messages = 0u64;
    let mut seen = BTreeSet::new();
    let mut first_damage = None;
    for item in reader {
        match item {
            Ok(McapItem::Message(m)) => {
                messages += 1;
                if ANALYSED.contains(&m.channel.topic.as_str()) {
                    return Ok(());
                }
                if seen.len() < 8 {
                    seen.insert(m.channel.topic.clone());
                }
            }
            Ok(McapItem::Metadata(_)) => {}
            Err(e) => {
                first_damage.get_or_insert_with(|| e.to_string());
            }
        }
    }
    let damage = first_damage.map_or_else(String::new, |d| format!("; first damage: {d}"));
    if messages == 0 {
        fail!(
            Code::DataErr,
            "{name}: an MCAP file with no messages, nothing to analyse{damage}"
        );
    }
    fail!(
        Code::DataErr,
        "{name}: no driveby topics ({messages} messages, on {}); analyze reads {}{damage}",
        seen.into_iter().collect::<Vec<_>>().join(", "),
        ANALYSED.join(", ")
    )
}
