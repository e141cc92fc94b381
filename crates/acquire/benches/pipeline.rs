//! Throughput of the daemon's hot path on one core: decode by the DBC + node clock model +
//! batching + iceoryx2 publish (with event notification), and separately with the MCAP
//! recorder added. Prints frames/s and the process's peak RSS (VmHWM). Not a timed test:
//! run with `cargo bench -p driveby-acquire --bench pipeline`.

use std::time::Instant;

use driveby_acquire::core::{AcquireCore, CoreConfig, Output};
use driveby_acquire::ipc::{IpcPublisher, WhenFull};
use driveby_acquire::recorder::{Recorder, RecorderOptions};
use driveby_acquire::source::{RxFrame, RxKind};
use driveby_wire::can::{AccelFrame, CanFrame, GnssPosition, GnssVelocity, Record, TypedCodec};
use driveby_wire::config::{Compression, Iceoryx2Config, TrailerConfig};
use driveby_wire::topics;

const FRAMES: u64 = 2_000_000;

/// Ticks of 3 ms in one generated cycle: 3 x 65536 samples, so counters wrap back to their
/// start and the cycle can be replayed seamlessly with shifted times.
const TICKS: u64 = 65_536;
const TICK_NS: u64 = 3_000_000;

/// One cycle of bus traffic in real proportions: two accel nodes at 333 frames/s, GNSS
/// position and velocity at about 10 Hz.
fn traffic(codec: &TypedCodec, gnss: [CanFrame; 2]) -> Vec<RxFrame> {
    let mut frames = Vec::with_capacity(2 * TICKS as usize + 4000);
    let t0 = 1_700_000_000_000_000_000u64;
    let rx = |t_ns: u64, frame: CanFrame| RxFrame {
        t_ns,
        kind: RxKind::Data(frame),
    };
    for tick in 0..TICKS {
        let k = 3 * tick;
        let t = t0 + (k + 2) * 1_000_000 + 150_000;
        for node in [1u8, 2] {
            let v = (k % 1000) as f64 * 0.001;
            let rec = AccelFrame::new(node, k as u16, &[v, -v, 0.5 * v]).expect("3 samples");
            let f = codec.encode(&Record::Accel(rec)).expect("encodes");
            frames.push(rx(t + 10_000 * u64::from(node), f));
        }
        if tick % 33 == 0 {
            frames.push(rx(t + 400_000, gnss[0]));
            frames.push(rx(t + 450_000, gnss[1]));
        }
    }
    frames
}

fn vm_hwm_kib() -> u64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .unwrap_or(0)
}

fn main() {
    let codec = TypedCodec::from_dbc_str(driveby_wire::DRIVEBY_DBC).expect("DBC");
    let gnss = [
        codec
            .encode(&Record::GnssPosition(GnssPosition {
                lat_deg: 53.3,
                lon_deg: -6.2,
            }))
            .expect("encodes"),
        codec
            .encode(&Record::GnssVelocity(GnssVelocity {
                speed_mps: 20.0,
                heading_deg: 90.0,
                fix: Some(driveby_wire::gnss::FixType::Fix3D),
                satellites: 12,
            }))
            .expect("encodes"),
    ];
    // Frames are encoded outside the timed loop: time only what the daemon does.
    let chunk = traffic(&codec, gnss);

    let mut ipc_cfg = Iceoryx2Config::default();
    let tag = format!("bench-{}", std::process::id());
    for s in [
        &mut ipc_cfg.accel,
        &mut ipc_cfg.gnss,
        &mut ipc_cfg.speed,
        &mut ipc_cfg.health,
    ] {
        s.service = format!("{tag}/{}", s.service);
        s.event = format!("{tag}/{}", s.event);
    }
    ipc_cfg.node_name = tag;
    // No subscriber: nothing is ever full, so the choice does not matter.
    let ipc = IpcPublisher::open(&ipc_cfg, WhenFull::Discard).expect("iceoryx2 publishers");

    for record in [false, true] {
        let mut core = AcquireCore::new(
            codec.clone(),
            &TrailerConfig::default(),
            CoreConfig::default(),
        );
        let dir = std::env::temp_dir().join(format!("driveby-bench-{}", std::process::id()));
        let mut recorder = record.then(|| {
            let opts = RecorderOptions {
                rotate_size_bytes: 64 << 20,
                rotate_interval: None,
                chunk_size_bytes: 1 << 20,
                flush_interval: std::time::Duration::from_secs(5),
                compression: Compression::Zstd,
            };
            Recorder::in_dir(&dir, opts, "bench").expect("recorder")
        });
        let frames = if record { FRAMES / 4 } else { FRAMES };
        let mut out = Vec::with_capacity(16);
        let (mut published, mut shift) = (0u64, 0u64);
        let started = Instant::now();
        for i in 0..frames {
            let j = (i % chunk.len() as u64) as usize;
            if j == 0 && i > 0 {
                shift += TICKS * TICK_NS;
            }
            let mut rx = chunk[j];
            rx.t_ns += shift;
            if let Some(r) = &mut recorder
                && let RxKind::Data(f) = &rx.kind
            {
                let msg = topics::CanFrameMsg {
                    t_ns: rx.t_ns,
                    iface: "bench".to_owned(),
                    id: f.id,
                    extended: f.extended,
                    fd: f.fd,
                    data_hex: f.data_hex(),
                };
                r.write(topics::CAN_FRAMES, rx.t_ns, &msg).expect("record");
            }
            core.push(&rx, &mut out);
            for o in out.drain(..) {
                published += 1;
                match o {
                    Output::Accel(b) => ipc.accel(&b).expect("publish"),
                    Output::Gnss(g) => ipc.gnss(&g).expect("publish"),
                    Output::Speed(s) => ipc.speed(&s).expect("publish"),
                    Output::Gap { .. } => {}
                }
            }
        }
        let elapsed_s = started.elapsed().as_secs_f64();
        if let Some(r) = recorder {
            r.finish().expect("finish");
            let _ = std::fs::remove_dir_all(&dir);
        }
        let what = if record {
            "decode + clock + publish + MCAP record (raw frames)"
        } else {
            "decode + clock model + publish"
        };
        println!(
            "{what}: {frames} frames in {elapsed_s:.3} s = {:.0} frames/s ({published} IPC samples, {} counter gaps)",
            frames as f64 / elapsed_s,
            core.counters().counter_gaps
        );
    }
    println!(
        "peak RSS (VmHWM) of the bench process: {} KiB",
        vm_hwm_kib()
    );
}
