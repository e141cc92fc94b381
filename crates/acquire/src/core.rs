//! The sans-io heart of the daemon: received frames in, decoded and time-stamped outputs out.
//! Decodes by the DBC, runs each node's clock model, applies calibration, gathers axle samples
//! into batches, pairs GNSS position with velocity, and counts everything that goes wrong.
//! No sockets, files or clocks: the adapters around it provide those.

use driveby_wire::axle::Axle;
use driveby_wire::can::{CodecError, GnssPosition, Record, TypedCodec};
use driveby_wire::config::{Calibration, TrailerConfig};
use driveby_wire::ipc::{ACCEL_BATCH_CAPACITY, AccelBatch, GnssFix, SpeedSample, speed_source};

use crate::clock::{ClockConfig, Discontinuity, NodeClock};
use crate::health::{Counters, HealthReport, NodeStats};
use crate::source::{CAN_ERR_BUSOFF, RxFrame, RxKind};

/// A GNSS velocity frame pairs with a position frame at most this much older, ns.
const GNSS_PAIR_NS: u64 = 200_000_000;

/// Something the core produced from a frame.
// Batches are the common output; boxing them would allocate per batch on the hot path.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Output {
    /// A full (or closed) batch of one axle's samples.
    Accel(AccelBatch),
    /// A GNSS epoch.
    Gnss(GnssFix),
    /// A vehicle speed sample.
    Speed(SpeedSample),
    /// A counter discontinuity, reported where it happened.
    Gap {
        /// Node id.
        node: u8,
        /// Receive time of the frame after the gap, ns.
        t_ns: u64,
        /// What happened.
        what: Discontinuity,
    },
}

struct NodeState {
    stats: NodeStats,
    calibration: Calibration,
    clock: NodeClock,
    batch: Option<AccelBatch>,
    gap_pending: bool,
}

/// Settings of the core.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoreConfig {
    /// Node clock model.
    pub clock: ClockConfig,
    /// A node with no frame for this long is silent, ns.
    pub silent_after_ns: u64,
}

impl Default for CoreConfig {
    fn default() -> Self {
        Self {
            clock: ClockConfig::default(),
            silent_after_ns: 2_000_000_000,
        }
    }
}

/// Frames to outputs.
pub struct AcquireCore {
    codec: TypedCodec,
    cfg: CoreConfig,
    nodes: Vec<NodeState>,
    index: [u8; 256],
    counters: Counters,
    position: Option<(u64, GnssPosition)>,
    start_ns: Option<u64>,
    now_ns: u64,
}

const NO_NODE: u8 = u8::MAX;

impl AcquireCore {
    /// A core for the trailer's nodes (others are tracked too, with no axle).
    pub fn new(codec: TypedCodec, trailer: &TrailerConfig, cfg: CoreConfig) -> Self {
        let mut core = Self {
            codec,
            cfg,
            nodes: Vec::new(),
            index: [NO_NODE; 256],
            counters: Counters::default(),
            position: None,
            start_ns: None,
            now_ns: 0,
        };
        for n in &trailer.nodes {
            core.add_node(n.id, Some(n.axle), n.calibration);
        }
        core
    }

    fn add_node(&mut self, id: u8, axle: Option<Axle>, calibration: Calibration) -> usize {
        let i = self.nodes.len();
        self.nodes.push(NodeState {
            stats: NodeStats::new(id, axle),
            calibration,
            clock: NodeClock::new(self.cfg.clock),
            batch: None,
            gap_pending: false,
        });
        // More than 255 distinct nodes cannot happen with u8 ids minus the sentinel.
        self.index[usize::from(id)] = i.min(254) as u8;
        i
    }

    fn node_index(&mut self, id: u8) -> usize {
        match self.index[usize::from(id)] {
            NO_NODE => self.add_node(id, None, Calibration::default()),
            i => usize::from(i),
        }
    }

    /// The counters so far.
    pub fn counters(&self) -> &Counters {
        &self.counters
    }

    /// Mutable counters, for sinks that count (IPC overruns, malformed records).
    pub fn counters_mut(&mut self) -> &mut Counters {
        &mut self.counters
    }

    /// Per-node statistics.
    pub fn nodes(&self) -> impl Iterator<Item = &NodeStats> {
        self.nodes.iter().map(|n| &n.stats)
    }

    /// Latest time seen (frame or idle tick), ns.
    pub fn now_ns(&self) -> u64 {
        self.now_ns
    }

    /// Advances the core's notion of "now" without a frame (a live source's idle tick).
    pub fn tick(&mut self, now_ns: u64) {
        self.start_ns.get_or_insert(now_ns);
        self.now_ns = self.now_ns.max(now_ns);
    }

    /// Processes one frame, appending what it produced to `out`.
    pub fn push(&mut self, rx: &RxFrame, out: &mut Vec<Output>) {
        self.tick(rx.t_ns);
        self.counters.frames += 1;
        let frame = match rx.kind {
            RxKind::Data(f) => f,
            RxKind::Remote { .. } => {
                self.counters.remote_frames += 1;
                return;
            }
            RxKind::Error { class } => {
                self.counters.error_frames += 1;
                if class & CAN_ERR_BUSOFF != 0 {
                    self.counters.bus_off += 1;
                }
                return;
            }
        };
        let record = match self.codec.decode(frame.id, frame.extended, frame.data()) {
            Ok(Some(r)) => r,
            Ok(None) => return,
            Err(CodecError::UnknownId { .. }) => {
                self.counters.unknown_ids += 1;
                return;
            }
            Err(CodecError::WrongLength { .. } | CodecError::InvalidFrameLength { .. }) => {
                self.counters.bad_lengths += 1;
                return;
            }
            Err(_) => {
                self.counters.decode_errors += 1;
                return;
            }
        };
        let t_ns = rx.t_ns;
        match record {
            Record::Accel(a) => self.accel(t_ns, a.node, a.counter, a.samples_mps2(), out),
            Record::NodeStatus(s) => {
                let i = self.node_index(s.node);
                self.nodes[i].stats.status = Some(s);
                self.nodes[i].stats.last_frame_t_ns = Some(t_ns);
            }
            Record::GnssPosition(p) => self.position = Some((t_ns, p)),
            Record::GnssVelocity(v) => {
                if let Some((tp, p)) = self.position
                    && t_ns.saturating_sub(tp) <= GNSS_PAIR_NS
                {
                    out.push(Output::Gnss(GnssFix {
                        t_ns: tp,
                        lat_deg: p.lat_deg,
                        lon_deg: p.lon_deg,
                        speed_mps: v.speed_mps,
                        heading_deg: v.heading_deg,
                        fix: v.fix,
                        satellites: v.satellites,
                    }));
                    self.position = None;
                }
            }
            Record::WheelSpeed(w) => {
                if let Some(speed_mps) = w.speed_mps {
                    out.push(Output::Speed(SpeedSample {
                        t_ns,
                        speed_mps,
                        source: speed_source::CCVS,
                    }));
                }
            }
        }
    }

    fn accel(&mut self, t_ns: u64, node: u8, counter: u16, samples: &[f64], out: &mut Vec<Output>) {
        let i = self.node_index(node);
        let n = &mut self.nodes[i];
        n.stats.frames += 1;
        n.stats.last_frame_t_ns = Some(t_ns);
        let obs = n.clock.observe(counter, samples.len(), t_ns);
        if let Some(what) = obs.discontinuity {
            n.stats.counter_gaps += 1;
            n.stats.missing_samples += what.missing();
            self.counters.counter_gaps += 1;
            self.counters.missing_samples += what.missing();
            out.push(Output::Gap { node, t_ns, what });
            if let Some(b) = n.batch.take() {
                out.push(Output::Accel(b));
            }
            n.gap_pending = true;
        }
        let fits = n.batch.as_ref().is_some_and(|b| {
            usize::from(b.count) + samples.len() <= ACCEL_BATCH_CAPACITY
                && b.first_seq + u64::from(b.count) == obs.seq
        });
        if !fits {
            if let Some(b) = n.batch.take() {
                out.push(Output::Accel(b));
            }
            let t0 = n.clock.sample_t_ns(obs.seq).unwrap_or(t_ns);
            let mut b = AccelBatch::new(n.stats.axle, node, obs.seq, t0, n.clock.rate_hz());
            if n.gap_pending {
                b.flags |= AccelBatch::GAP_BEFORE;
                n.gap_pending = false;
            }
            n.batch = Some(b);
        }
        if let Some(b) = &mut n.batch {
            for &s in samples {
                b.push(n.calibration.apply(s));
            }
            if usize::from(b.count) + samples.len() > ACCEL_BATCH_CAPACITY {
                out.extend(n.batch.take().map(Output::Accel));
            }
        }
    }

    /// Closes every open batch (end of run, or before a report that must be complete).
    pub fn flush(&mut self, out: &mut Vec<Output>) {
        for n in &mut self.nodes {
            out.extend(n.batch.take().map(Output::Accel));
        }
    }

    /// The health report at the core's current time.
    pub fn health(&self) -> HealthReport {
        let stats: Vec<NodeStats> = self.nodes.iter().map(|n| n.stats).collect();
        HealthReport::build(
            self.now_ns,
            &self.counters,
            &stats,
            self.start_ns.unwrap_or(self.now_ns),
            self.cfg.silent_after_ns,
        )
    }
}
