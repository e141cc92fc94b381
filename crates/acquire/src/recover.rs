//! `driveby recover`: copies every readable message of a truncated or damaged recording into a
//! new, properly finished MCAP file. A recorder killed mid-run leaves its complete chunks
//! intact; the reader stops at the first record it cannot parse. A recording killed before its
//! first flush holds no message yet but is a recording (its header reached the disk at
//! creation): it recovers to a valid, empty file rather than an error.

use std::fs::File;
use std::io::{BufReader, BufWriter};
use std::path::Path;

use mcap::sans_io::LinearReaderOptions;

use crate::error::RecoverError;

/// What a recovery found.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RecoverReport {
    /// Messages copied.
    pub messages: u64,
    /// Why reading stopped early, if it did.
    pub stopped: Option<String>,
}

/// Copies the readable messages of `input` into `output`.
pub fn recover(input: &Path, output: &Path) -> Result<RecoverReport, RecoverError> {
    let file = File::open(input).map_err(|source| RecoverError::Open {
        path: input.to_owned(),
        source,
    })?;
    let options = LinearReaderOptions::default().with_skip_end_magic(true);
    let reader = mcap::io::MessageReader::new_with_options(BufReader::new(file), options);
    let write_err = |e: &dyn std::fmt::Display| RecoverError::Write {
        path: output.to_owned(),
        reason: e.to_string(),
    };
    let out = File::create(output).map_err(|e| write_err(&e))?;
    let mut writer = mcap::WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        .profile("driveby")
        .create(BufWriter::new(out))
        .map_err(|e| write_err(&e))?;
    let mut messages = 0;
    let mut stopped = None;
    for m in reader {
        match m {
            Ok(message) => {
                writer.write(&message).map_err(|e| write_err(&e))?;
                messages += 1;
            }
            Err(e) => {
                stopped = Some(e.to_string());
                break;
            }
        }
    }
    if messages == 0 && !starts_as_mcap(input) {
        drop(writer);
        let _ = std::fs::remove_file(output);
        return Err(RecoverError::Empty {
            path: input.to_owned(),
            reason: stopped.unwrap_or_else(|| "no messages".to_owned()),
        });
    }
    writer.finish().map_err(|e| write_err(&e))?;
    Ok(RecoverReport { messages, stopped })
}

/// The file begins with the MCAP magic.
fn starts_as_mcap(path: &Path) -> bool {
    use std::io::Read;
    let mut magic = [0u8; 8];
    File::open(path)
        .and_then(|mut f| f.read_exact(&mut magic))
        .is_ok_and(|()| &magic == b"\x89MCAP0\r\n")
}
