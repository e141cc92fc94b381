//! iceoryx2 payload types from `driveby acquire` to `driveby process`: `#[repr(C)]`, fixed
//! size, no heap, so they can live in shared memory. Axles and sources travel as small integer
//! codes (see [`Axle::code`], [`speed_source`]); "unknown" values use documented sentinels.

use iceoryx2::prelude::ZeroCopySend;

use crate::axle::Axle;

/// Samples one [`AccelBatch`] can hold.
pub const ACCEL_BATCH_CAPACITY: usize = 64;
/// [`AccelBatch::axle`] / [`NodeHealth::axle`] of a node trailer.toml does not list.
pub const AXLE_UNKNOWN: u8 = 0xFF;

/// Consecutive samples of one axle with their reconstructed time.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("driveby::AccelBatch")]
#[repr(C)]
pub struct AccelBatch {
    /// Reconstructed time of the first sample (node clock model), ns.
    pub t_ns: u64,
    /// Unwrapped node sample counter of the first sample.
    pub first_seq: u64,
    /// Sample rate, Hz: sample i is at `t_ns + i * 1e9 / rate_hz`.
    pub rate_hz: f64,
    /// Bit field, see [`AccelBatch::GAP_BEFORE`].
    pub flags: u32,
    /// Valid entries of `samples_mps2`.
    pub count: u16,
    /// Node id.
    pub node: u8,
    /// [`Axle::code`], or [`AXLE_UNKNOWN`].
    pub axle: u8,
    /// Calibrated vertical accelerations, m/s²; entries past `count` are zero.
    pub samples_mps2: [f64; ACCEL_BATCH_CAPACITY],
}

impl AccelBatch {
    /// Samples were lost between the previous batch of this node and this one.
    pub const GAP_BEFORE: u32 = 1 << 0;

    /// An empty batch.
    pub fn new(axle: Option<Axle>, node: u8, first_seq: u64, t_ns: u64, rate_hz: f64) -> Self {
        Self {
            t_ns,
            first_seq,
            rate_hz,
            flags: 0,
            count: 0,
            node,
            axle: axle.map_or(AXLE_UNKNOWN, Axle::code),
            samples_mps2: [0.0; ACCEL_BATCH_CAPACITY],
        }
    }

    /// Appends a sample; `false` (and nothing stored) when the batch is full.
    pub fn push(&mut self, sample_mps2: f64) -> bool {
        let n = usize::from(self.count);
        if n >= ACCEL_BATCH_CAPACITY {
            return false;
        }
        self.samples_mps2[n] = sample_mps2;
        self.count += 1;
        true
    }

    /// The valid samples.
    pub fn samples(&self) -> &[f64] {
        &self.samples_mps2[..usize::from(self.count).min(ACCEL_BATCH_CAPACITY)]
    }

    /// The axle, if known.
    pub fn axle(&self) -> Option<Axle> {
        Axle::from_code(self.axle)
    }

    /// Time of sample `i`, ns.
    pub fn sample_t_ns(&self, i: usize) -> u64 {
        self.t_ns + (i as f64 * 1e9 / self.rate_hz).round() as u64
    }
}

/// A GNSS epoch.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("driveby::GnssFix")]
#[repr(C)]
pub struct GnssFix {
    /// Receive time, ns.
    pub t_ns: u64,
    /// WGS84 latitude, deg.
    pub lat_deg: f64,
    /// WGS84 longitude, deg.
    pub lon_deg: f64,
    /// Ground speed, m/s.
    pub speed_mps: f64,
    /// Course over ground, deg clockwise from north.
    pub heading_deg: f64,
    /// Fix type code (`can::fix_type`).
    pub fix: u8,
    /// Satellites used.
    pub satellites: u8,
}

/// Codes of [`SpeedSample::source`].
pub mod speed_source {
    /// Truck wheel-based speed (J1939 CCVS1).
    pub const CCVS: u8 = 0;
    /// GNSS ground speed.
    pub const GNSS: u8 = 1;
    /// Simulator truth.
    pub const SIM: u8 = 2;
}

/// One vehicle speed sample.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("driveby::SpeedSample")]
#[repr(C)]
pub struct SpeedSample {
    /// Receive time, ns.
    pub t_ns: u64,
    /// Speed, m/s.
    pub speed_mps: f64,
    /// One of [`speed_source`].
    pub source: u8,
}

/// Health of one accelerometer node, published every health interval.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("driveby::NodeHealth")]
#[repr(C)]
pub struct NodeHealth {
    /// Time of the report, ns.
    pub t_ns: u64,
    /// Time of the node's last frame, ns; 0 before the first.
    pub last_frame_t_ns: u64,
    /// Accel frames received.
    pub frames: u64,
    /// Sample counter discontinuities.
    pub counter_gaps: u64,
    /// Samples lost in those gaps.
    pub missing_samples: u64,
    /// Last reported temperature, °C; NaN before the first status frame.
    pub temperature_c: f64,
    /// Last reported sample rate, Hz; 0 before the first status frame.
    pub sample_rate_hz: f64,
    /// Node id.
    pub node: u8,
    /// [`Axle::code`], or [`AXLE_UNKNOWN`].
    pub axle: u8,
    /// Last reported error bits (`can::NodeErrorFlags`).
    pub error_flags: u8,
    /// No frame for longer than the configured silence limit.
    pub silent: bool,
    /// Firmware major, minor, patch.
    pub firmware: [u8; 3],
}

/// Bytes of JSON one [`CrossingReportJson`] can carry.
pub const CROSSING_REPORT_JSON_CAPACITY: usize = 8192;

/// `/crossing/report`: one crossing report of `driveby process`, as the same JSON object
/// `driveby analyze` prints (the report struct has strings and options, so it travels as text).
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[type_name("driveby::CrossingReportJson")]
#[repr(C)]
pub struct CrossingReportJson {
    /// When the rear trailer axle left the deck (or the crossing was aborted), ns.
    pub t_ns: u64,
    /// Valid bytes of `json`.
    pub len: u32,
    /// UTF-8 JSON; bytes past `len` are zero.
    pub json: [u8; CROSSING_REPORT_JSON_CAPACITY],
}

impl CrossingReportJson {
    /// Wraps `json`; `None` when it does not fit.
    pub fn new(t_ns: u64, json: &str) -> Option<Self> {
        let bytes = json.as_bytes();
        if bytes.len() > CROSSING_REPORT_JSON_CAPACITY {
            return None;
        }
        let mut out = Self {
            t_ns,
            len: bytes.len() as u32,
            json: [0; CROSSING_REPORT_JSON_CAPACITY],
        };
        out.json[..bytes.len()].copy_from_slice(bytes);
        Some(out)
    }

    /// The JSON text, if valid UTF-8.
    pub fn text(&self) -> Option<&str> {
        let n = (self.len as usize).min(CROSSING_REPORT_JSON_CAPACITY);
        std::str::from_utf8(&self.json[..n]).ok()
    }
}
