//! Retention of recordings: keeps a recording folder under a disk quota and its filesystem above
//! a free-space floor by deleting the oldest finished recordings first. The file being written is
//! never deleted, and only files the recorder names (`PREFIX-UTC-NNN.mcap`) are touched.

use std::path::{Path, PathBuf};

/// What to keep.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Retention {
    /// Keep the folder's recordings under this many bytes; `None` no quota.
    pub quota_bytes: Option<u64>,
    /// Keep at least this many bytes free on the folder's filesystem; `None` no floor.
    pub min_free_bytes: Option<u64>,
}

impl Retention {
    /// Neither a quota nor a floor.
    pub fn is_off(&self) -> bool {
        self.quota_bytes.is_none() && self.min_free_bytes.is_none()
    }
}

/// What one sweep did.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Sweep {
    /// Files deleted, oldest first.
    pub deleted: Vec<PathBuf>,
    /// Bytes those files held.
    pub freed_bytes: u64,
    /// Bytes the folder's recordings hold after the sweep (the open file included).
    pub usage_bytes: u64,
}

/// Why a sweep could not run or a file could not be deleted.
#[derive(Debug, thiserror::Error)]
pub enum RetentionError {
    /// Listing the folder failed.
    #[error("cannot list recordings in {path}")]
    List {
        /// The folder.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// Free space could not be read.
    #[error("cannot read the free space of {path}")]
    Statvfs {
        /// The folder.
        path: PathBuf,
        /// The underlying error.
        source: nix::Error,
    },
    /// A file could not be deleted.
    #[error("cannot delete old recording {path}")]
    Delete {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
}

/// Bytes available to an unprivileged writer on the filesystem holding `dir`.
pub fn free_bytes(dir: &Path) -> Result<u64, RetentionError> {
    let s = nix::sys::statvfs::statvfs(dir).map_err(|source| RetentionError::Statvfs {
        path: dir.to_owned(),
        source,
    })?;
    // Both are u64 here but 32 bits wide on 32-bit targets.
    #[allow(clippy::useless_conversion)]
    let (blocks, size) = (
        u64::from(s.blocks_available()),
        u64::from(s.fragment_size()),
    );
    Ok(blocks.saturating_mul(size))
}

/// The recordings in `dir` named `PREFIX-*.mcap`, oldest first, with their sizes. Names carry
/// the UTC creation time and a file index, so name order is age order.
pub fn recordings(dir: &Path, prefix: &str) -> Result<Vec<(PathBuf, u64)>, RetentionError> {
    let list_err = |source| RetentionError::List {
        path: dir.to_owned(),
        source,
    };
    let start = format!("{prefix}-");
    let mut files = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(list_err)? {
        let entry = entry.map_err(list_err)?;
        let name = entry.file_name();
        let Some(name) = name.to_str() else { continue };
        if !(name.starts_with(&start) && name.ends_with(".mcap")) {
            continue;
        }
        // A file deleted between the listing and here is simply gone.
        let Ok(meta) = entry.metadata() else { continue };
        if meta.is_file() {
            files.push((entry.path(), meta.len()));
        }
    }
    files.sort();
    Ok(files)
}

/// Deletes the oldest recordings of `dir` (never `open`) until the policy holds or only the
/// open file is left. `free` reads the filesystem's free bytes (tests pass their own).
pub fn sweep(
    dir: &Path,
    prefix: &str,
    open: Option<&Path>,
    policy: &Retention,
    free: &mut dyn FnMut(&Path) -> Result<u64, RetentionError>,
) -> Result<Sweep, RetentionError> {
    let files = recordings(dir, prefix)?;
    let mut usage_bytes: u64 = files.iter().map(|f| f.1).sum();
    let mut out = Sweep::default();
    let mut free_now = match policy.min_free_bytes {
        Some(_) => Some(free(dir)?),
        None => None,
    };
    for (path, size) in files {
        let over_quota = policy.quota_bytes.is_some_and(|q| usage_bytes > q);
        let under_floor = policy
            .min_free_bytes
            .zip(free_now)
            .is_some_and(|(floor, f)| f < floor);
        if !(over_quota || under_floor) {
            break;
        }
        if open.is_some_and(|o| o == path) {
            continue;
        }
        std::fs::remove_file(&path).map_err(|source| RetentionError::Delete {
            path: path.clone(),
            source,
        })?;
        tracing::info!(path = %path.display(), bytes = size, "deleted an old recording");
        usage_bytes = usage_bytes.saturating_sub(size);
        out.freed_bytes += size;
        if free_now.is_some() {
            // Read again: a file someone still holds open frees nothing yet.
            free_now = Some(free(dir)?);
        }
        out.deleted.push(path);
    }
    out.usage_bytes = usage_bytes;
    Ok(out)
}
