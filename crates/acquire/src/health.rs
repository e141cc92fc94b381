//! Health counters of a run, and their two published forms: the `/acquire/health` MCAP message
//! and one iceoryx2 `NodeHealth` per node.

use driveby_wire::axle::Axle;
use driveby_wire::can::NodeStatus;
use driveby_wire::ipc::{AXLE_UNKNOWN, DaemonHealth, NodeHealth, status_conflict};
use driveby_wire::topics::{AcquireHealthMsg, NodeHealthMsg};

/// Counters since the run started.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Counters {
    /// Frames received (data and error frames).
    pub frames: u64,
    /// Data frames with an id the DBC does not know.
    pub unknown_ids: u64,
    /// Data frames whose length differs from the DBC.
    pub bad_lengths: u64,
    /// Frames the codec rejected for another reason (a value out of range).
    pub decode_errors: u64,
    /// Remote transmission requests (carry no data).
    pub remote_frames: u64,
    /// CAN error frames.
    pub error_frames: u64,
    /// Error frames reporting bus-off.
    pub bus_off: u64,
    /// Sample counter discontinuities, all nodes.
    pub counter_gaps: u64,
    /// Samples lost in those discontinuities, all nodes.
    pub missing_samples: u64,
    /// Samples not delivered because a subscriber's buffer was full.
    pub ipc_overruns: u64,
    /// Records the source could not parse.
    pub malformed: u64,
    /// Vehicle speed frames dropped because they came from a sender other than the chosen one.
    pub speed_other_sources: u64,
    /// Times the chosen speed sender changed (the first choice included).
    pub speed_source_switches: u64,
    /// Status frames not taken as our node's (see [`StatusConflict`]).
    pub status_rejected: u64,
    /// Steps of the frames' time the run clock ignored.
    pub time_jumps: u64,
}

/// Why a status frame on one of our node's ids was not taken as the node's.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StatusConflict {
    /// Error bits the DBC reserves (always 0 from our nodes) are set.
    ReservedBits(u8),
    /// A value our node cannot report (named).
    Implausible(&'static str),
    /// A value that cannot change without a reset differs from the node's earlier status.
    Changed(&'static str),
    /// Sooner after the previous status than the node sends them.
    TooFrequent,
    /// Status frames arrive but the node sends no samples.
    NoSamples,
}

impl StatusConflict {
    /// Its [`status_conflict`] code on iceoryx2.
    pub fn code(&self) -> u8 {
        match self {
            Self::ReservedBits(_) => status_conflict::RESERVED_BITS,
            Self::Implausible(_) => status_conflict::IMPLAUSIBLE,
            Self::Changed(_) => status_conflict::CHANGED,
            Self::TooFrequent => status_conflict::TOO_FREQUENT,
            Self::NoSamples => status_conflict::NO_SAMPLES,
        }
    }
}

impl std::fmt::Display for StatusConflict {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::ReservedBits(b) => write!(f, "reserved error bits set (flags {b})"),
            Self::Implausible(what) => write!(f, "implausible {what}"),
            Self::Changed(what) => write!(f, "{what} changed without a reset"),
            Self::TooFrequent => f.write_str("status sent faster than its cycle time"),
            Self::NoSamples => f.write_str("status frames but no samples"),
        }
    }
}

/// The recorder's counters: what reached the disk, and what retention removed.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RecordCounters {
    /// CAN frames handed to the recorder (`/can/frames` messages).
    pub frames_written: u64,
    /// Of those, frames in chunks that were written, flushed and fdatasync'd: a kill or a
    /// power cut cannot lose them.
    pub frames_durable: u64,
    /// Messages of every topic handed to the recorder.
    pub messages_written: u64,
    /// Of those, messages on disk as `frames_durable`.
    pub messages_durable: u64,
    /// Recordings deleted by retention.
    pub files_deleted: u64,
    /// Bytes those files held.
    pub bytes_freed: u64,
    /// Bytes the recording folder holds, at the last retention sweep.
    pub usage_bytes: u64,
    /// Retention sweeps that failed (listing, free space or a delete).
    pub retention_errors: u64,
}

/// What is known about one accelerometer node.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NodeStats {
    /// Node id.
    pub node: u8,
    /// Axle from trailer.toml.
    pub axle: Option<Axle>,
    /// Accel frames received.
    pub frames: u64,
    /// Counter discontinuities.
    pub counter_gaps: u64,
    /// Samples lost in them.
    pub missing_samples: u64,
    /// Receive time of the node's last accel frame, ns (frame time).
    pub last_frame_t_ns: Option<u64>,
    /// Run-clock time of the node's last accel frame, ns: what silence is measured on.
    pub last_seen_ns: Option<u64>,
    /// The last status frame taken as the node's.
    pub status: Option<NodeStatus>,
    /// Status frames on the node's ids, taken or not.
    pub status_frames: u64,
    /// Of those, not taken as the node's.
    pub status_rejected: u64,
    /// Why the last one not taken was refused, or that the node sends status but no samples.
    pub conflict: Option<StatusConflict>,
    /// Run-clock time of the first status frame, ns.
    pub first_status_ns: Option<u64>,
}

impl NodeStats {
    /// Nothing received yet.
    pub fn new(node: u8, axle: Option<Axle>) -> Self {
        Self {
            node,
            axle,
            frames: 0,
            counter_gaps: 0,
            missing_samples: 0,
            last_frame_t_ns: None,
            last_seen_ns: None,
            status: None,
            status_frames: 0,
            status_rejected: 0,
            conflict: None,
            first_status_ns: None,
        }
    }

    /// No accel frame for longer than `silent_after_ns` before run-clock time `now_ns`
    /// (counting from `start_ns` for a node never heard). Status frames do not count: a
    /// node is alive when its samples arrive.
    pub fn is_silent(&self, now_ns: u64, start_ns: u64, silent_after_ns: u64) -> bool {
        now_ns.saturating_sub(self.last_seen_ns.unwrap_or(start_ns)) > silent_after_ns
    }

    /// The conflict to report at `now_ns`: a refused status, or status frames for longer than
    /// `silent_after_ns` from a node that has sent no sample.
    pub fn conflict_at(&self, now_ns: u64, silent_after_ns: u64) -> Option<StatusConflict> {
        let status_only = self.frames == 0
            && self
                .first_status_ns
                .is_some_and(|t| now_ns.saturating_sub(t) > silent_after_ns);
        if status_only {
            Some(StatusConflict::NoSamples)
        } else {
            self.conflict
        }
    }
}

/// A node whose status ids carry frames that are not its own.
#[derive(Debug, Clone, PartialEq)]
pub struct NodeConflict {
    /// Node id.
    pub node: u8,
    /// Why.
    pub conflict: StatusConflict,
    /// Status frames refused so far.
    pub rejected: u64,
    /// Status frames seen so far.
    pub status_frames: u64,
}

/// One health report in both published forms.
#[derive(Debug, Clone, PartialEq)]
pub struct HealthReport {
    /// The `/acquire/health` message.
    pub msg: AcquireHealthMsg,
    /// One iceoryx2 payload per node.
    pub nodes: Vec<NodeHealth>,
    /// Nodes whose status ids carry someone else's frames.
    pub conflicts: Vec<NodeConflict>,
    /// The J1939 source address the vehicle speed comes from, once one is chosen.
    pub speed_source_address: Option<u8>,
    /// Counters beyond those in `msg`.
    pub counters: Counters,
}

impl HealthReport {
    /// Builds the report at `now_ns`.
    pub fn build(
        now_ns: u64,
        c: &Counters,
        nodes: &[NodeStats],
        start_ns: u64,
        silent_after_ns: u64,
    ) -> Self {
        let silent = |n: &NodeStats| n.is_silent(now_ns, start_ns, silent_after_ns);
        let msg = AcquireHealthMsg {
            t_ns: now_ns,
            frames: c.frames,
            unknown_ids: c.unknown_ids,
            bad_lengths: c.bad_lengths,
            error_frames: c.error_frames,
            bus_off: c.bus_off,
            counter_gaps: c.counter_gaps,
            ipc_overruns: c.ipc_overruns,
            remote_frames: c.remote_frames,
            malformed: c.malformed,
            time_jumps: c.time_jumps,
            speed_source_address: None,
            speed_other_sources: c.speed_other_sources,
            speed_source_switches: c.speed_source_switches,
            status_rejected: c.status_rejected,
            nodes: nodes
                .iter()
                .map(|n| NodeHealthMsg {
                    node: n.node,
                    axle: n.axle,
                    frames: n.frames,
                    counter_gaps: n.counter_gaps,
                    missing_samples: n.missing_samples,
                    silent: silent(n),
                    last_frame_t_ns: n.last_frame_t_ns,
                    temperature_c: n.status.map(|s| s.temperature_c),
                    error_flags: n.status.map_or(0, |s| s.error_flags.0),
                    status_conflict: n
                        .conflict_at(now_ns, silent_after_ns)
                        .map(|k| k.to_string()),
                })
                .collect(),
        };
        let daemon = DaemonHealth {
            run_ns: now_ns.saturating_sub(start_ns),
            frames: c.frames,
            error_frames: c.error_frames,
            bus_off: c.bus_off,
            malformed: c.malformed,
            unknown_ids: c.unknown_ids,
            bad_lengths: c.bad_lengths,
            time_jumps: c.time_jumps,
            ipc_overruns: c.ipc_overruns,
            speed_other_sources: c.speed_other_sources,
            speed_source_switches: c.speed_source_switches,
            ..DaemonHealth::default()
        };
        let ipc = nodes
            .iter()
            .map(|n| NodeHealth {
                t_ns: now_ns,
                last_frame_t_ns: n.last_frame_t_ns.unwrap_or(0),
                frames: n.frames,
                counter_gaps: n.counter_gaps,
                missing_samples: n.missing_samples,
                temperature_c: n.status.map_or(f64::NAN, |s| s.temperature_c),
                sample_rate_hz: n.status.map_or(0.0, |s| s.sample_rate_hz),
                node: n.node,
                axle: n.axle.map_or(AXLE_UNKNOWN, Axle::code),
                error_flags: n.status.map_or(0, |s| s.error_flags.0),
                silent: silent(n),
                firmware: n.status.map_or([0; 3], |s| {
                    [s.firmware.major, s.firmware.minor, s.firmware.patch]
                }),
                status_conflict: n
                    .conflict_at(now_ns, silent_after_ns)
                    .map_or(status_conflict::NONE, |k| k.code()),
                status_rejected: n.status_rejected,
                daemon,
            })
            .collect();
        let conflicts = nodes
            .iter()
            .filter_map(|n| {
                Some(NodeConflict {
                    node: n.node,
                    conflict: n.conflict_at(now_ns, silent_after_ns)?,
                    rejected: n.status_rejected,
                    status_frames: n.status_frames,
                })
            })
            .collect();
        Self {
            msg,
            nodes: ipc,
            conflicts,
            speed_source_address: None,
            counters: *c,
        }
    }
}
