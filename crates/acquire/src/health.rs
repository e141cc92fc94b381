//! Health counters of a run, and their two published forms: the `/acquire/health` MCAP message
//! and one iceoryx2 `NodeHealth` per node.

use driveby_wire::axle::Axle;
use driveby_wire::can::NodeStatus;
use driveby_wire::ipc::{AXLE_UNKNOWN, NodeHealth};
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
    /// Receive time of the last frame of any kind from the node, ns.
    pub last_frame_t_ns: Option<u64>,
    /// The last status frame.
    pub status: Option<NodeStatus>,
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
            status: None,
        }
    }

    /// No frame for longer than `silent_after_ns` before `now_ns` (counting from `start_ns`
    /// for a node never heard).
    pub fn is_silent(&self, now_ns: u64, start_ns: u64, silent_after_ns: u64) -> bool {
        now_ns.saturating_sub(self.last_frame_t_ns.unwrap_or(start_ns)) > silent_after_ns
    }
}

/// One health report in both published forms.
#[derive(Debug, Clone, PartialEq)]
pub struct HealthReport {
    /// The `/acquire/health` message.
    pub msg: AcquireHealthMsg,
    /// One iceoryx2 payload per node.
    pub nodes: Vec<NodeHealth>,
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
                })
                .collect(),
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
            })
            .collect();
        Self { msg, nodes: ipc }
    }
}
