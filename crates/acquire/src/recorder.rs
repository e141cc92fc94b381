//! MCAP recorder: raw frames (batched, about ten messages a second) and decoded topics through
//! wire's one recording writer (the sample topics as protobuf, the rest as JSON), compressed
//! chunks, rotation by size and age, and
//! retention of old files.
//!
//! Durability: a new file's header, metadata, schemas and channels are written, fdatasync'd and
//! its folder entry fsync'd before any message, so a file killed at any moment recovers to a
//! valid recording. Chunks are assembled in memory and reach the file whole; a periodic flush
//! closes the open chunk, writes it and fdatasyncs the file, once a flush interval of wall time
//! or of stream time has passed (a burst after a stall holds more stream than wall time). A
//! kill or a power cut therefore loses at most one flush interval of a stream arriving in real
//! time, and [`RecordCounters::frames_durable`] counts only frames in synced chunks.

use std::cell::Cell;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::rc::Rc;
use std::time::{Duration, Instant, SystemTime};

use driveby_wire::config::{Compression, RecordConfig};
use driveby_wire::mcap_write::{RecordingWriter, WriteError, WriterOptions};
use driveby_wire::topics::{self, CanFrameMsg, CanFramesMsg, Encode, Topic};
use mcap::records::Metadata;

use crate::error::RecordError;
use crate::health::RecordCounters;
use crate::retention::{self, Retention};
use crate::utc::utc_stamp;

/// Most frames in one `/can/frames` message.
pub const BATCH_FRAMES: usize = 128;
/// Longest time between a batch's first and last frame, ns.
pub const BATCH_SPAN_NS: u64 = 100_000_000;

/// How recording files are named: `PREFIX-UTC-NNN.mcap`.
const PREFIX: &str = "driveby";

/// Recorder settings in plain units (acquire.toml's `[record]` converts into this).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RecorderOptions {
    /// Start a new file once the current one reaches this many bytes.
    pub rotate_size_bytes: u64,
    /// Start a new file after this long; `None` never.
    pub rotate_interval: Option<Duration>,
    /// Uncompressed chunk size, bytes.
    pub chunk_size_bytes: u64,
    /// Close the open chunk, write it out and fdatasync the file at least this often, in wall
    /// time and in the messages' time (at most a hundred times as often in wall time).
    pub flush_interval: Duration,
    /// Chunk compression.
    pub compression: Compression,
}

impl From<&RecordConfig> for RecorderOptions {
    fn from(c: &RecordConfig) -> Self {
        Self {
            rotate_size_bytes: c.rotate_size_mib.saturating_mul(1 << 20),
            rotate_interval: (c.rotate_interval_s > 0)
                .then(|| Duration::from_secs(c.rotate_interval_s)),
            chunk_size_bytes: c.chunk_size_kib.saturating_mul(1024),
            flush_interval: Duration::from_secs_f64(c.flush_interval_s),
            compression: c.compression,
        }
    }
}

impl From<&RecordConfig> for Retention {
    fn from(c: &RecordConfig) -> Self {
        let mib = |v: u64| (v > 0).then(|| v.saturating_mul(1 << 20));
        Self {
            quota_bytes: mib(c.quota_mib),
            min_free_bytes: mib(c.min_free_mib),
        }
    }
}

/// Counts the bytes that reach the file (its size, since the writer only seeks back to patch).
struct Counting {
    inner: BufWriter<File>,
    pos: u64,
    size: Rc<Cell<u64>>,
}

impl Write for Counting {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.pos += n as u64;
        self.size.set(self.size.get().max(self.pos));
        Ok(n)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

impl Seek for Counting {
    fn seek(&mut self, to: SeekFrom) -> std::io::Result<u64> {
        self.pos = self.inner.seek(to)?;
        Ok(self.pos)
    }
}

struct OpenFile {
    writer: RecordingWriter<Counting>,
    /// The same open file, for fdatasync (the writer owns the buffered handle).
    sync: File,
    /// Frames not yet written, the next `/can/frames` message.
    batch: CanFramesMsg,
    /// Frames and messages written since the last sync (a frame counts as a message).
    pending_frames: u64,
    pending_messages: u64,
    /// Data time of the first and the last message written since the last sync, ns.
    pending_span_ns: Option<(u64, u64)>,
    path: PathBuf,
    size: Rc<Cell<u64>>,
    opened: Instant,
    last_flush: Instant,
}

impl OpenFile {
    /// Writes the pending frames as one `/can/frames` message.
    fn write_batch(&mut self) -> Result<(), RecordError> {
        let Some(first) = self.batch.frames.first() else {
            return Ok(());
        };
        self.writer
            .write(topics::CAN_FRAMES, first.t_ns, &self.batch)
            .map_err(|source| RecordError::Write {
                path: self.path.clone(),
                source,
            })?;
        let n = self.batch.frames.len() as u64;
        self.pending_frames += n;
        self.pending_messages += n;
        self.batch.frames.clear();
        Ok(())
    }
}

enum Target {
    /// Rotating files `PREFIX-UTC-NNN.mcap` in a folder.
    Dir { dir: PathBuf, prefix: String },
    /// Exactly one file, never rotated.
    File(PathBuf),
}

/// The recorder.
pub struct Recorder {
    target: Target,
    opts: RecorderOptions,
    open: Option<OpenFile>,
    files: Vec<PathBuf>,
    source: String,
    retention: Retention,
    counters: RecordCounters,
}

impl Recorder {
    /// Records into rotating files in `dir` (created if missing).
    pub fn in_dir(dir: &Path, opts: RecorderOptions, source: &str) -> Result<Self, RecordError> {
        std::fs::create_dir_all(dir).map_err(|e| RecordError::Create {
            path: dir.to_owned(),
            source: e,
        })?;
        remove_parts(dir, PREFIX);
        Ok(Self::new(
            Target::Dir {
                dir: dir.to_owned(),
                prefix: PREFIX.to_owned(),
            },
            opts,
            source,
        ))
    }

    /// Records into exactly `path`, with no rotation.
    pub fn single_file(path: &Path, opts: RecorderOptions, source: &str) -> Self {
        Self::new(Target::File(path.to_owned()), opts, source)
    }

    fn new(target: Target, opts: RecorderOptions, source: &str) -> Self {
        Self {
            target,
            opts,
            open: None,
            files: Vec::new(),
            source: source.to_owned(),
            retention: Retention::default(),
            counters: RecordCounters::default(),
        }
    }

    /// Deletes the oldest recordings of the folder by `policy` (only for [`Recorder::in_dir`]),
    /// before each new file and at each flush.
    pub fn with_retention(mut self, policy: Retention) -> Self {
        self.retention = policy;
        self
    }

    /// What reached the disk so far, and what retention removed.
    pub fn counters(&self) -> RecordCounters {
        self.counters
    }

    /// Applies the retention policy now. A failure is counted and logged, never fatal: the
    /// stream matters more than old files.
    pub fn apply_retention(&mut self) {
        // Without a policy the sweep deletes nothing but still measures the folder's usage.
        let Target::Dir { dir, prefix } = &self.target else {
            return;
        };
        let open = self.open.as_ref().map(|f| f.path.as_path());
        match retention::sweep(
            dir,
            prefix,
            open,
            &self.retention,
            &mut retention::free_bytes,
        ) {
            Ok(s) => {
                self.counters.files_deleted += s.deleted.len() as u64;
                self.counters.bytes_freed += s.freed_bytes;
                self.counters.usage_bytes = s.usage_bytes;
            }
            Err(e) => {
                self.counters.retention_errors += 1;
                if self.counters.retention_errors.is_power_of_two() {
                    tracing::error!(error = %e, total = self.counters.retention_errors,
                        "retention sweep failed");
                }
            }
        }
    }

    /// Files written so far (the open one last).
    pub fn files(&self) -> &[PathBuf] {
        &self.files
    }

    /// The file being written, if one is open.
    pub fn open_file(&self) -> Option<&Path> {
        self.open.as_ref().map(|f| f.path.as_path())
    }

    /// The folder recordings go to.
    pub fn dir(&self) -> &Path {
        match &self.target {
            Target::Dir { dir, .. } => dir,
            Target::File(p) => p.parent().unwrap_or(Path::new(".")),
        }
    }

    /// The retention policy.
    pub fn retention(&self) -> Retention {
        self.retention
    }

    fn open_next(&mut self) -> Result<&mut OpenFile, RecordError> {
        self.apply_retention();
        let path = match &self.target {
            Target::File(p) => p.clone(),
            Target::Dir { dir, prefix } => {
                let stamp = utc_stamp(SystemTime::now());
                dir.join(format!("{prefix}-{stamp}-{:03}.mcap", self.files.len()))
            }
        };
        let create_err = |source| RecordError::Create {
            path: path.clone(),
            source,
        };
        // Written under a temporary name until its header is on disk: a kill during creation
        // leaves no file, or a valid one, never a torn header under the recording's name.
        let part = part_path(&path);
        let file = File::create(&part).map_err(create_err)?;
        let sync = file.try_clone().map_err(create_err)?;
        let size = Rc::new(Cell::new(0));
        let sink = Counting {
            inner: BufWriter::with_capacity(256 * 1024, file),
            pos: 0,
            size: size.clone(),
        };
        let write_err = |source| RecordError::Write {
            path: path.clone(),
            source,
        };
        // Every topic's schema and channel comes with the header.
        let options = WriterOptions {
            compression: self.opts.compression,
            chunk_size: self.opts.chunk_size_bytes,
            zstd_level: driveby_wire::mcap_write::ZSTD_LEVEL,
            // Chunks are built in memory and written whole: the file only ever grows by
            // complete records, so a kill cuts it between (or inside the last of) them.
            no_seek: true,
        };
        let mut writer = RecordingWriter::new(sink, options).map_err(write_err)?;
        let metadata = BTreeMap::from([
            ("started_utc".to_owned(), utc_stamp(SystemTime::now())),
            ("source".to_owned(), self.source.clone()),
            ("file_index".to_owned(), self.files.len().to_string()),
        ]);
        writer
            .write_metadata(&Metadata {
                name: "driveby.recording".to_owned(),
                metadata,
            })
            .map_err(write_err)?;
        // Header, metadata, schemas and channels on disk, and the file in its folder, before
        // the first message: an early kill leaves a valid, empty recording.
        writer.flush().map_err(write_err)?;
        sync.sync_data().map_err(create_err)?;
        std::fs::rename(&part, &path).map_err(create_err)?;
        sync_dir(&path).map_err(create_err)?;
        tracing::info!(path = %path.display(), "recording to a new file");
        self.files.push(path.clone());
        let now = Instant::now();
        Ok(self.open.insert(OpenFile {
            writer,
            sync,
            batch: CanFramesMsg::default(),
            pending_frames: 0,
            pending_messages: 0,
            pending_span_ns: None,
            path,
            size,
            opened: now,
            last_flush: now,
        }))
    }

    fn due_rotation(&self) -> bool {
        let (Some(f), Target::Dir { .. }) = (&self.open, &self.target) else {
            return false;
        };
        f.size.get() >= self.opts.rotate_size_bytes
            || self
                .opts
                .rotate_interval
                .is_some_and(|i| f.opened.elapsed() >= i)
    }

    /// Writes one message in its topic's format; `t_ns` becomes its log and publish time. Raw
    /// frames are batched: consecutive frames of an interface, up to [`BATCH_FRAMES`] or
    /// [`BATCH_SPAN_NS`] apart, become one `/can/frames` message, written at the latest when
    /// the chunk is synced.
    pub fn write<T: Encode>(
        &mut self,
        topic: Topic,
        t_ns: u64,
        msg: &T,
    ) -> Result<(), RecordError> {
        if let Some(frame) = msg.as_frame() {
            return self.put_frame(frame);
        }
        self.put(topic, t_ns, |w| w.write(topic, t_ns, msg))
    }

    /// Writes one message already encoded in `topic`'s format.
    pub fn write_raw(&mut self, topic: Topic, t_ns: u64, data: &[u8]) -> Result<(), RecordError> {
        self.put(topic, t_ns, |w| w.write_encoded(topic, t_ns, data))
    }

    /// The open file, after a rotation if one is due.
    fn current(&mut self) -> Result<&mut OpenFile, RecordError> {
        if self.due_rotation() {
            self.close()?;
        }
        match self.open.take() {
            Some(f) => Ok(self.open.insert(f)),
            None => self.open_next(),
        }
    }

    fn put(
        &mut self,
        topic: Topic,
        t_ns: u64,
        write: impl FnOnce(&mut RecordingWriter<Counting>) -> Result<(), WriteError>,
    ) -> Result<(), RecordError> {
        let f = self.current()?;
        write(&mut f.writer).map_err(|source| RecordError::Write {
            path: f.path.clone(),
            source,
        })?;
        let frame = u64::from(topic.name == topics::CAN_FRAMES.name);
        f.pending_messages += 1;
        f.pending_frames += frame;
        let span = f.pending_span_ns.get_or_insert((t_ns, t_ns));
        span.1 = span.1.max(t_ns);
        self.counters.messages_written += 1;
        self.counters.frames_written += frame;
        Ok(())
    }

    fn put_frame(&mut self, frame: &CanFrameMsg) -> Result<(), RecordError> {
        let f = self.current()?;
        if let Some(first) = f.batch.frames.first()
            && (first.iface != frame.iface
                || frame.t_ns.abs_diff(first.t_ns) >= BATCH_SPAN_NS
                || f.batch.frames.len() >= BATCH_FRAMES)
        {
            f.write_batch()?;
        }
        f.batch.frames.push(frame.clone());
        let span = f.pending_span_ns.get_or_insert((frame.t_ns, frame.t_ns));
        span.1 = span.1.max(frame.t_ns);
        self.counters.messages_written += 1;
        self.counters.frames_written += 1;
        Ok(())
    }

    /// Periodic work: flush the open chunk when due, rotate by age. Call often.
    pub fn tick(&mut self) -> Result<(), RecordError> {
        if self.due_rotation() {
            return self.close();
        }
        // A tenth early, so that closing, writing and syncing the chunk (and the wait for
        // this call) fit in the interval too.
        let due = self.opts.flush_interval.mul_f64(0.9);
        let min_spacing = self.opts.flush_interval / 100;
        if self.open.as_ref().is_some_and(|f| {
            let since = f.last_flush.elapsed();
            // By wall time, and by data time too: frames that arrive in a burst (a source or
            // the disk stalled, the kernel buffered them) hold more stream than the wall time
            // they took; a catch-up ten times faster than real time would otherwise leave
            // several intervals of stream unsynced. At most a hundred syncs per interval of
            // wall time: a replay run as fast as possible syncs once per interval of its own
            // time, and no faster.
            let data_ns = f.pending_span_ns.map_or(0, |(a, b)| b.saturating_sub(a));
            since >= due || (Duration::from_nanos(data_ns) >= due && since >= min_spacing)
        }) {
            self.sync()?;
            self.apply_retention();
        }
        Ok(())
    }

    /// Closes the open chunk, writes it and fdatasyncs the file; what was written before is
    /// then durable. Called by [`Recorder::tick`] every flush interval.
    pub fn sync(&mut self) -> Result<(), RecordError> {
        let Some(f) = &mut self.open else {
            return Ok(());
        };
        f.last_flush = Instant::now();
        f.write_batch()?;
        let write_err = |source| RecordError::Write {
            path: f.path.clone(),
            source,
        };
        f.writer.flush().map_err(write_err)?;
        f.sync
            .sync_data()
            .map_err(|e| write_err(WriteError::Mcap(e.into())))?;
        self.counters.frames_durable += std::mem::take(&mut f.pending_frames);
        self.counters.messages_durable += std::mem::take(&mut f.pending_messages);
        f.pending_span_ns = None;
        Ok(())
    }

    /// Finishes the open file (summary, footer); the next message opens a new one.
    pub fn close(&mut self) -> Result<(), RecordError> {
        let Some(mut f) = self.open.take() else {
            return Ok(());
        };
        f.write_batch()?;
        let write_err = |source| RecordError::Write {
            path: f.path.clone(),
            source,
        };
        f.writer.finish().map_err(write_err)?;
        let mut sink = f.writer.into_inner();
        let io_err = |e: std::io::Error| write_err(WriteError::Mcap(e.into()));
        sink.flush().map_err(io_err)?;
        f.sync.sync_data().map_err(io_err)?;
        self.counters.frames_durable += f.pending_frames;
        self.counters.messages_durable += f.pending_messages;
        Ok(())
    }

    /// Finishes the recording and returns the files written.
    pub fn finish(mut self) -> Result<Vec<PathBuf>, RecordError> {
        self.close()?;
        Ok(std::mem::take(&mut self.files))
    }
}

/// Removes what a recorder killed while creating a file left (`PREFIX-*.mcap.part`: a header at
/// most, never a message).
fn remove_parts(dir: &Path, prefix: &str) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let name = e.file_name();
        let name = name.to_string_lossy();
        if name.starts_with(prefix) && name.ends_with(".mcap.part") {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

/// The name a file has until its header is on disk.
fn part_path(path: &Path) -> PathBuf {
    let mut name = path.file_name().unwrap_or_default().to_os_string();
    name.push(".part");
    path.with_file_name(name)
}

/// fsyncs the folder holding `path`, so the new file's name survives a power cut.
fn sync_dir(path: &Path) -> std::io::Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    File::open(dir)?.sync_all()
}
