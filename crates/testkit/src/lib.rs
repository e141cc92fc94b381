//! Test support, a dev-dependency only: simulated crossings of the demo bridge turned into the
//! streams acquisition produces (1 kHz axle batches, 10 Hz GNSS fixes placed along the deck,
//! 10 Hz speed, the simulation truth), as MCAP recordings in the `wire::topics` format, as
//! typed messages for a processor, or published through iceoryx2 by [`publisher`] as
//! `driveby acquire` would; with the feature `fleet`, the real servers of the fleet's and the
//! dashboard's tests ([`fleet`]). For tests and benchmarks only: it panics on failure.

#[cfg(feature = "fleet")]
pub mod fleet;
pub mod publisher;

use std::path::Path;

use driveby_vbi::{
    Crossing, Damping, DampingModel, RoadClass, RoadSurface, Scenario, SpeedProfile,
};
use driveby_wire::axle::Axle;
use driveby_wire::config::{BridgeEntry, BridgesConfig, TrailerConfig};
use driveby_wire::gnss::{FixType, GnssFix};
use driveby_wire::mcap_write::{RecordingWriter, WriterOptions};
use driveby_wire::topics::{self, SimTruthMsg, SpeedSource, TrailerAccelMsg, VehicleSpeedMsg};

/// Time of the first simulated sample in the streams, ns.
pub const T0_NS: u64 = 5_000_000_000;

/// One message of a stream, in time order.
#[derive(Debug, Clone, PartialEq)]
pub enum Msg {
    Accel(TrailerAccelMsg),
    Gnss(GnssFix),
    Speed(VehicleSpeedMsg),
    Truth(SimTruthMsg),
}

impl Msg {
    pub fn t_ns(&self) -> u64 {
        match self {
            Msg::Accel(m) => m.t_ns,
            Msg::Gnss(m) => m.t_ns,
            Msg::Speed(m) => m.t_ns,
            Msg::Truth(m) => m.t_ns,
        }
    }

    pub fn topic(&self) -> topics::Topic {
        match self {
            Msg::Accel(_) => topics::TRAILER_ACCEL,
            Msg::Gnss(_) => topics::GNSS_FIX,
            Msg::Speed(_) => topics::VEHICLE_SPEED,
            Msg::Truth(_) => topics::SIM_TRUTH,
        }
    }

    /// The message as a recording holds it: its topic's message encoding and bytes.
    pub fn encoded(&self) -> (&'static str, Vec<u8>) {
        use driveby_wire::topics::Encode;
        let topic = self.topic();
        let mut buf = Vec::new();
        match self {
            Msg::Accel(m) => m.encode(topic.format, &mut buf),
            Msg::Gnss(m) => m.encode(topic.format, &mut buf),
            Msg::Speed(m) => m.encode(topic.format, &mut buf),
            Msg::Truth(m) => m.encode(topic.format, &mut buf),
        }
        .expect("encodable");
        (topic.message_encoding(), buf)
    }

    pub fn json(&self) -> Vec<u8> {
        match self {
            Msg::Accel(m) => serde_json::to_vec(m),
            Msg::Gnss(m) => serde_json::to_vec(m),
            Msg::Speed(m) => serde_json::to_vec(m),
            Msg::Truth(m) => serde_json::to_vec(m),
        }
        .expect("serialisable")
    }
}

/// What to simulate.
#[derive(Debug, Clone, Copy)]
pub struct Run {
    pub damping_percent: f64,
    pub speed_mps: f64,
    pub accel_mps2: f64,
    pub smooth: bool,
    pub seed: u64,
    pub noise_percent: f64,
}

impl Default for Run {
    fn default() -> Self {
        Self {
            damping_percent: 2.0,
            speed_mps: 20.0,
            accel_mps2: 0.0,
            smooth: true,
            seed: 1,
            noise_percent: 0.0,
        }
    }
}

pub fn demo_bridge() -> BridgeEntry {
    BridgesConfig::default().bridges[0].clone()
}

/// Runs the truck-trailer over the 15 m bridge.
pub fn simulate(run: &Run) -> Crossing {
    let mut s = Scenario::default_crossing().expect("default scenario");
    s.seed = run.seed;
    s.bridge.damping = Damping {
        model: DampingModel::Rayleigh,
        ratio_percent: run.damping_percent,
    };
    s.road.approach_m = 30.0;
    s.road.class = if run.smooth {
        RoadSurface::Smooth
    } else {
        RoadSurface::Iso(RoadClass::A)
    };
    s.motion = SpeedProfile {
        speed_mps: run.speed_mps,
        accel_mps2: run.accel_mps2,
    };
    s.solver.tail_s = 0.4;
    s.noise.percent = run.noise_percent;
    s.simulate(None).expect("simulation runs").crossing
}

/// The streams of one simulated crossing starting at `t0_ns`.
pub fn streams(
    c: &Crossing,
    run: &Run,
    bridge: &BridgeEntry,
    trailer: &TrailerConfig,
    t0_ns: u64,
) -> Vec<Msg> {
    let trailer_offset_m = c.axle_offsets_m[3];
    let t_ns = |k: usize| t0_ns + (c.t_s[k] * 1e9).round() as u64;
    let mut out = vec![Msg::Truth(SimTruthMsg {
        t_ns: t0_ns,
        bridge: bridge.id.clone(),
        damping: run.damping_percent / 100.0,
        damping_model: "rayleigh".into(),
        road: if run.smooth {
            "smooth".into()
        } else {
            "A".into()
        },
        speed_mps: run.speed_mps,
        seed: run.seed,
        vehicle: "truck-trailer".into(),
        crack: None,
    })];
    let n = c.len();
    for k in 0..n {
        if k % 64 == 0 {
            let end = (k + 64).min(n);
            for (axle, idx, node) in [(Axle::Front, 3, 1u8), (Axle::Rear, 4, 2u8)] {
                out.push(Msg::Accel(TrailerAccelMsg {
                    t_ns: t_ns(k),
                    axle,
                    node,
                    seq: k as u64,
                    rate_hz: c.fs_hz(),
                    samples_mps2: c.axles[idx].accel_mps2[k..end].to_vec(),
                }));
            }
        }
        if k % 100 == 0 {
            let along = c.x_front_m[k] - trailer_offset_m + trailer.gnss_antenna.forward_m;
            let p = bridge.point_along(along);
            out.push(Msg::Gnss(GnssFix {
                t_ns: t_ns(k),
                lat_deg: p.lat_deg,
                lon_deg: p.lon_deg,
                speed_mps: c.speed_mps[k],
                heading_deg: bridge.heading_deg(),
                fix: FixType::Fix3D.code(),
                satellites: 12,
            }));
        }
        if k % 100 == 50 {
            out.push(Msg::Speed(VehicleSpeedMsg {
                t_ns: t_ns(k),
                speed_mps: c.speed_mps[k],
                source: SpeedSource::Sim,
            }));
        }
    }
    // Batches carry the time of their first sample; order everything by time as a recorder would.
    out.sort_by_key(Msg::t_ns);
    out
}

/// Writes messages as an MCAP recording in the `wire::topics` format to `path`.
pub fn write_mcap(path: &Path, msgs: &[Msg]) {
    let file = std::io::BufWriter::new(std::fs::File::create(path).expect("create mcap"));
    let mut sink = McapSink::new(file);
    for m in msgs {
        sink.write(m);
    }
    sink.finish();
}

/// An MCAP recording being written message by message (to a file or a `Cursor<Vec<u8>>`),
/// through wire's recording writer, with 16 KiB chunks (a crossing spans several).
pub struct McapSink<W: std::io::Write + std::io::Seek> {
    writer: RecordingWriter<W>,
}

impl<W: std::io::Write + std::io::Seek> McapSink<W> {
    /// A recording with every `wire::topics` channel.
    pub fn new(out: W) -> Self {
        let options = WriterOptions {
            chunk_size: 16 * 1024,
            ..WriterOptions::default()
        };
        Self {
            writer: RecordingWriter::new(out, options).expect("mcap writer"),
        }
    }

    /// Appends one message.
    pub fn write(&mut self, m: &Msg) {
        let t = m.t_ns();
        match m {
            Msg::Accel(a) => self.writer.write(topics::TRAILER_ACCEL, t, a),
            Msg::Gnss(g) => self.writer.write(topics::GNSS_FIX, t, g),
            Msg::Speed(s) => self.writer.write(topics::VEHICLE_SPEED, t, s),
            Msg::Truth(x) => self.writer.write(topics::SIM_TRUTH, t, x),
        }
        .expect("write message");
    }

    /// Writes the summary and returns the output.
    pub fn finish(mut self) -> W {
        self.writer.finish().expect("finish mcap");
        self.writer.into_inner()
    }
}

/// A fresh scratch directory under the system temp dir.
pub fn scratch(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("driveby-process-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}
