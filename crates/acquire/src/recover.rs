//! `driveby recover`: copies every readable message of a truncated or damaged recording, and
//! its `driveby.recording` metadata, into a new, properly finished MCAP file. The input is read
//! through wire's hardened reader: a recorder killed mid-run leaves its complete chunks intact,
//! and a chunk damaged in the middle costs only itself (reading resumes at the next chunk
//! that validates). Each damaged record is listed with its byte offset. A recording killed
//! before its first flush holds no message yet but is a recording (its header reached the disk
//! at creation): it recovers to a valid, empty file rather than an error; a file that is not
//! MCAP at all is refused. Messages keep their channels: a recording made with JSON sample
//! topics recovers with JSON sample topics. The output is written by wire's recording writer.

use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

use driveby_wire::mcap_read::{McapItem, McapReadError, McapReader, ReadOptions};
use driveby_wire::mcap_write::{RecordingWriter, WriterOptions};

use crate::error::RecoverError;

/// Damaged records listed in a report at most; the count is always complete.
const DAMAGE_LISTED: usize = 20;

/// What a recovery found.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RecoverReport {
    /// Messages copied.
    pub messages: u64,
    /// Metadata records copied.
    pub metadata: u64,
    /// Why reading first stopped or skipped, if it did (file, byte offset, what).
    pub stopped: Option<String>,
    /// Damaged records found.
    pub corrupt: u64,
    /// The first damaged records, each with its byte offset.
    pub damage: Vec<String>,
}

/// Copies the readable messages and metadata of `input` into `output`.
pub fn recover(input: &Path, output: &Path) -> Result<RecoverReport, RecoverError> {
    let reader = McapReader::open(input, ReadOptions::default()).map_err(|e| match e {
        McapReadError::Io { source, .. } => RecoverError::Open {
            path: input.to_owned(),
            source,
        },
        other => RecoverError::Empty {
            path: input.to_owned(),
            reason: other.to_string(),
        },
    })?;
    let write_err = |e: &dyn std::fmt::Display| RecoverError::Write {
        path: output.to_owned(),
        reason: e.to_string(),
    };
    let out = File::create(output).map_err(|e| write_err(&e))?;
    let mut writer = RecordingWriter::copying(BufWriter::new(out), WriterOptions::default())
        .map_err(|e| write_err(&e))?;
    let mut report = RecoverReport {
        messages: 0,
        metadata: 0,
        stopped: None,
        corrupt: 0,
        damage: Vec::new(),
    };
    for item in reader {
        match item {
            Ok(McapItem::Message(message)) => {
                writer.copy(&message).map_err(|e| write_err(&e))?;
                report.messages += 1;
            }
            Ok(McapItem::Metadata(m)) => {
                writer.write_metadata(&m).map_err(|e| write_err(&e))?;
                report.metadata += 1;
            }
            Err(e) => {
                let what = e.to_string();
                report.corrupt += 1;
                if report.damage.len() < DAMAGE_LISTED {
                    report.damage.push(what.clone());
                }
                report.stopped.get_or_insert(what);
            }
        }
    }
    writer.finish().map_err(|e| write_err(&e))?;
    Ok(report)
}
