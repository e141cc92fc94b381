//! Helpers shared by the integration tests: the shipped codec, a short simulated crossing, and
//! a run of the whole pipeline into a recorder.

#![allow(dead_code)]

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use driveby_acquire::core::{AcquireCore, CoreConfig};
use driveby_acquire::daemon::{NoSupervisor, RunOptions, RunSummary, Sinks, run};
use driveby_acquire::recorder::{Recorder, RecorderOptions};
use driveby_acquire::source::FrameSource;
use driveby_acquire::source::sim::{SimCrossing, SimSettings, SimSource};
use driveby_vbi::Scenario;
use driveby_wire::can::TypedCodec;
use driveby_wire::config::{BridgesConfig, Compression, Iceoryx2Config, TrailerConfig};

/// Start of simulated time in the tests: 2024-01-01T00:00:00Z.
pub const T0_NS: u64 = 1_704_067_200_000_000_000;

/// iceoryx2 settings whose service and node names are this test process's own (`tag` tells
/// the tests of one binary apart).
pub fn unique_ipc_config(tag: &str) -> Iceoryx2Config {
    let mut cfg = Iceoryx2Config::default();
    let tag = format!("{tag}-{}", std::process::id());
    for s in [
        &mut cfg.accel,
        &mut cfg.gnss,
        &mut cfg.speed,
        &mut cfg.health,
    ] {
        s.service = format!("{tag}/{}", s.service);
        s.event = format!("{tag}/{}", s.event);
    }
    cfg.node_name = format!("{tag}-acquire");
    cfg
}

pub fn codec() -> TypedCodec {
    static CODEC: std::sync::OnceLock<TypedCodec> = std::sync::OnceLock::new();
    CODEC
        .get_or_init(|| TypedCodec::from_dbc_str(driveby_wire::DRIVEBY_DBC).expect("shipped DBC"))
        .clone()
}

/// The default crossing with a 10 m approach (about 2 s), so debug-build tests stay quick.
pub fn short_scenario(seed: u64) -> Scenario {
    let mut s = Scenario::default_crossing().expect("default scenario");
    s.road.approach_m = 10.0;
    s.seed = seed;
    s
}

pub fn sim_settings(gap_s: f64) -> SimSettings {
    SimSettings {
        codec: codec(),
        trailer: TrailerConfig::default(),
        bridge: BridgesConfig::default().bridges[0].clone(),
        start_t_ns: T0_NS,
        gap_s,
        latency_ns: CoreConfig::default().clock.latency_ns,
        counter_start: 65_000,
    }
}

pub fn sim_source(seeds: &[u64], gap_s: f64) -> SimSource {
    let crossings = seeds
        .iter()
        .map(|&s| SimCrossing {
            scenario: short_scenario(s),
            road_csv: None,
        })
        .collect();
    SimSource::new(crossings, sim_settings(gap_s)).expect("sim source")
}

pub fn recorder_options() -> RecorderOptions {
    RecorderOptions {
        rotate_size_bytes: 512 << 20,
        rotate_interval: None,
        chunk_size_bytes: 64 * 1024,
        flush_interval: std::time::Duration::from_millis(200),
        compression: Compression::Zstd,
    }
}

pub fn core() -> AcquireCore {
    AcquireCore::new(codec(), &TrailerConfig::default(), CoreConfig::default())
}

/// Runs `source` through the pipeline into one recording file at `path`.
pub fn record(source: &mut dyn FrameSource, path: &Path) -> RunSummary {
    let mut core = core();
    let mut sinks = Sinks {
        recorder: Some(Recorder::single_file(path, recorder_options(), "test")),
        ipc: None,
    };
    let opts = RunOptions {
        realtime: false,
        health_interval_ns: 1_000_000_000,
        stop: Arc::new(AtomicBool::new(false)),
    };
    run(source, &mut core, &mut sinks, &opts, &mut NoSupervisor).expect("run")
}

/// A fresh scratch folder under the system temp dir; a test removes it when it passes, so a
/// failed one leaves its files for inspection.
pub fn scratch(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("driveby-acquire-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

/// Messages per topic of an MCAP file read with the mcap crate (tolerating a missing end).
pub fn topic_counts(path: &Path) -> std::collections::BTreeMap<String, usize> {
    let bytes = std::fs::read(path).expect("read recording");
    let mut counts = std::collections::BTreeMap::new();
    let stream =
        mcap::MessageStream::new_with_options(&bytes, mcap::read::Options::IgnoreEndMagic.into())
            .expect("mcap stream");
    for m in stream {
        let Ok(m) = m else { break };
        *counts.entry(m.channel.topic.clone()).or_insert(0) += 1;
    }
    counts
}

/// What the daemon must pass on of `source`'s accel frames: per node id, every calibrated
/// sample in order, decoded here frame by frame from the frames the source emits (with the
/// shipped DBC and trailer.toml's calibration), and the receive time of each data frame.
pub struct Fed {
    pub samples: std::collections::BTreeMap<u8, Vec<f64>>,
    /// (receive time, id, extended, fd, data as hex) of every data frame, in order.
    pub frames: Vec<(u64, u32, bool, bool, String)>,
}

pub fn fed(source: &mut dyn FrameSource) -> Fed {
    use driveby_acquire::source::{RxKind, SourceEvent};
    use driveby_wire::can::Record;
    let codec = codec();
    let trailer = TrailerConfig::default();
    let mut fed = Fed {
        samples: Default::default(),
        frames: Vec::new(),
    };
    while let Some(ev) = source.next_event().expect("source") {
        let SourceEvent::Frame(rx) = ev else { continue };
        let RxKind::Data(f) = rx.kind else { continue };
        fed.frames
            .push((rx.t_ns, f.id, f.extended, f.fd, f.data_hex()));
        if let Ok(Some(Record::Accel(a))) = codec.decode(f.id, f.extended, f.data()) {
            let cal = trailer
                .nodes
                .iter()
                .find(|n| n.id == a.node)
                .map(|n| n.calibration)
                .expect("a node trailer.toml lists");
            fed.samples
                .entry(a.node)
                .or_default()
                .extend(a.samples_mps2().iter().map(|&x| cal.apply(x)));
        }
    }
    fed
}

/// Accel batches per node id: (time, unwrapped counter of the first sample, samples).
pub type AccelByNode = std::collections::BTreeMap<u8, Vec<(u64, u64, Vec<f64>)>>;

/// The /trailer/accel batches of a recording, as the Rust reader decodes them.
pub fn recorded_accel(path: &Path) -> AccelByNode {
    use driveby_wire::mcap_read::{McapItem, McapReader, ReadOptions};
    use driveby_wire::topics::{self, Decode, TrailerAccelMsg};
    let mut out = AccelByNode::new();
    for item in McapReader::open(path, ReadOptions::default()).expect("open recording") {
        let McapItem::Message(m) = item.expect("an intact recording") else {
            continue;
        };
        if m.channel.topic == topics::TRAILER_ACCEL.name {
            let a = TrailerAccelMsg::decode(&m.channel.message_encoding, &m.data).expect("accel");
            out.entry(a.node)
                .or_default()
                .push((a.t_ns, a.seq, a.samples_mps2));
        }
    }
    out
}

/// Checks `recorded` (from [`recorded_accel`]) against what was `fed`: every sample of every
/// node, in order, to the recording's float32 rounding at most, each batch at its first
/// sample's simulated time (T0 + k ms) within the 10 us the simulator puts between the two
/// nodes' frames on the bus.
pub fn assert_accel_is_fed(recorded: &AccelByNode, fed: &Fed, what: &str) {
    assert_eq!(
        recorded.keys().collect::<Vec<_>>(),
        fed.samples.keys().collect::<Vec<_>>(),
        "{what}: nodes"
    );
    for (node, want) in &fed.samples {
        let batches = &recorded[node];
        let got: Vec<f64> = batches.iter().flat_map(|b| b.2.iter().copied()).collect();
        assert_eq!(got.len(), want.len(), "{what}: node {node}: samples");
        for (k, (g, w)) in got.iter().zip(want).enumerate() {
            assert!(
                (g - w).abs() <= w.abs() * f64::from(f32::EPSILON),
                "{what}: node {node}: sample {k} is {g}, the frames fed carried {w}"
            );
        }
        let first = batches[0].1;
        for (t, seq, _) in batches {
            let sim = T0_NS + (seq - first) * 1_000_000;
            assert!(
                t.abs_diff(sim) <= 11_000,
                "{what}: node {node}: batch at {t}, its first sample at {sim}"
            );
        }
    }
}
