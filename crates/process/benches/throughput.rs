//! The processor's three performance claims, measured and printed (no assertions on time):
//!
//! 1. offline `analyze` of a one-hour recording (two axles at 1 kHz, GNSS and speed at
//!    10 Hz, six simulated crossings) through `recording::feed_bytes` / `feed_file`, as a
//!    factor of real time;
//! 2. the live processor's CPU time per second of real-rate data: the state machine alone
//!    (the hour, typed messages) and the whole live loop receiving through iceoryx2 from a
//!    publisher pacing the stream in real time (CPU of the processing thread from
//!    `/proc/thread-self/schedstat`);
//! 3. report latency: from the moment the last data of a crossing's window was published to
//!    the `CrossingReport` being emitted (live, through iceoryx2), and the push that closes
//!    the window in the state machine.
//!
//! `cargo bench -p driveby-process --bench throughput`; `DRIVEBY_BENCH_LIVE_BLOCKS` (default 9,
//! 6.4 s each) sets the length of the real-time run, `DRIVEBY_BENCH_ANALYZE_ROUNDS` (default 7)
//! the rounds of 1. (memory and file interleaved, best of each printed), and
//! `DRIVEBY_BENCH_ANALYZE_ONLY` (set) stops after 1., `DRIVEBY_BENCH_ANALYZE_KEEP=DIR` keeps
//! the hour's recordings in DIR (for timing `driveby analyze` on them).

mod route;

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use driveby_process::live::{self, LiveHooks, LiveStats};
use driveby_process::processor::{Output, Processor};
use driveby_process::recording::{feed_bytes, feed_file};
use driveby_process::report::CrossingReport;
use driveby_testkit::publisher::{SimPublisher, unique_services};
use driveby_testkit::{McapSink, Msg, T0_NS, demo_bridge};
use driveby_wire::config::{ProcessConfig, TrailerConfig};
use driveby_wire::mcap_read::{McapItem, McapReader, ReadOptions};
use driveby_wire::topics::{self, Decode, TrailerAccelMsg};
use route::Route;

/// CPU time of the calling thread, ns.
fn thread_cpu_ns() -> u64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next()?.parse().ok())
        .unwrap_or(0)
}

/// The shortest of `n` timed runs of `f`, s.
fn best_of(n: usize, mut f: impl FnMut()) -> f64 {
    (0..n)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

fn reports(outs: Vec<Output>, into: &mut Vec<CrossingReport>) -> bool {
    let before = into.len();
    into.extend(outs.into_iter().filter_map(|o| match o {
        Output::Report(r) => Some(*r),
        _ => None,
    }));
    into.len() > before
}

fn summary(rs: &[CrossingReport]) -> String {
    let complete = rs.iter().filter(|r| r.complete).count();
    format!("{} reports, {complete} complete", rs.len())
}

fn push(p: &mut Processor, m: &Msg) {
    match m {
        Msg::Accel(a) => p.push_accel(a.axle, a.t_ns, a.rate_hz, &a.samples_mps2),
        Msg::Gnss(g) => p.push_fix(g),
        Msg::Speed(s) => p.push_speed(s.t_ns, s.speed_mps),
        Msg::Truth(_) => {}
    }
}

fn main() {
    let bridge = demo_bridge();
    let bridges = vec![bridge.clone()];
    let trailer = TrailerConfig::default();
    let cfg = ProcessConfig::default();
    let t = Instant::now();
    let sims = route::crossings();
    println!(
        "simulated {} crossings in {:.3} s",
        sims.len(),
        t.elapsed().as_secs_f64()
    );

    // --- 1. analyze, one hour --------------------------------------------------------------
    let hour_blocks = 3600 * 1000 / route::BLOCK + 1;
    let crossing_blocks = [40, 134, 228, 322, 416, 510];
    let new_hour = || Route::new(hour_blocks, &crossing_blocks, &sims, &bridge, &trailer);
    let mut hour = new_hour();
    let t = Instant::now();
    let mut sink = McapSink::new(std::io::Cursor::new(Vec::new()));
    hour.for_each_block(|msgs| msgs.iter().for_each(|m| sink.write(m)));
    let bytes = sink.finish().into_inner();
    println!(
        "\n[1] analyze: generated {:.0} s of stream with {} crossings as a {:.1} MB MCAP in {:.1} s",
        hour.seconds(),
        hour.crossing_count(),
        bytes.len() as f64 / 1e6,
        t.elapsed().as_secs_f64()
    );
    // The same hour with the samples as JSON, as recordings were before the protobuf sample
    // topics, timed in the same run for the ratio.
    let json = {
        use driveby_wire::mcap_write::{RecordingWriter, WriterOptions};
        let options = WriterOptions {
            chunk_size: 16 * 1024,
            ..WriterOptions::default()
        };
        let mut w =
            RecordingWriter::new(std::io::Cursor::new(Vec::new()), options).expect("writer");
        let mut hour = new_hour();
        hour.for_each_block(|msgs| {
            for m in msgs {
                let t = m.t_ns();
                match m {
                    Msg::Accel(a) => w.write(topics::TRAILER_ACCEL_JSON, t, a),
                    Msg::Gnss(g) => w.write(topics::GNSS_FIX, t, g),
                    Msg::Speed(v) => w.write(topics::VEHICLE_SPEED, t, v),
                    Msg::Truth(x) => w.write(topics::SIM_TRUTH, t, x),
                }
                .expect("write");
            }
        });
        w.finish().expect("finish");
        w.into_inner().into_inner()
    };
    let json_best = best_of(3, || {
        let mut p = Processor::new(&bridges, &trailer, &cfg);
        feed_bytes(&json, "hour-json.mcap", &mut p).expect("readable");
        p.finish();
    });
    println!(
        "    the same hour with JSON samples ({:.1} MB): best of 3 {:.3} s = {:.0}x real time",
        json.len() as f64 / 1e6,
        json_best,
        hour.seconds() / json_best
    );
    drop(json);
    // The same hour as the daemon records it: each sample a 16-bit count of the DBC's 1 mm/s²
    // (rounded here, as a node sends it) written as counts with their scale.
    let counts = {
        use driveby_wire::mcap_write::{RecordingWriter, WriterOptions};
        use driveby_wire::topics::{QuantizedAccel, Quantum};
        let q = Quantum {
            scale_mps2: 0.001,
            offset_mps2: 0.0,
        };
        let mut w =
            RecordingWriter::new(std::io::Cursor::new(Vec::new()), WriterOptions::default())
                .expect("writer");
        let mut hour = new_hour();
        hour.for_each_block(|msgs| {
            for m in msgs {
                let t = m.t_ns();
                match m {
                    Msg::Accel(a) => {
                        let mut a = a.clone();
                        for x in &mut a.samples_mps2 {
                            *x = ((*x * 1000.0).round() as i64) as f64 * 0.001 + 0.0;
                        }
                        let msg = QuantizedAccel {
                            msg: &a,
                            quantum: Some(q),
                        };
                        w.write(topics::TRAILER_ACCEL, t, &msg)
                    }
                    Msg::Gnss(g) => w.write(topics::GNSS_FIX, t, g),
                    Msg::Speed(v) => w.write(topics::VEHICLE_SPEED, t, v),
                    Msg::Truth(x) => w.write(topics::SIM_TRUTH, t, x),
                }
                .expect("write");
            }
        });
        w.finish().expect("finish");
        w.into_inner().into_inner()
    };
    // Each recording from memory (`feed_bytes`) and from a file (`feed_file`, what `driveby
    // analyze` calls), in interleaved rounds so that load on the machine falls on all alike.
    let keep = std::env::var_os("DRIVEBY_BENCH_ANALYZE_KEEP").map(std::path::PathBuf::from);
    let dir = keep.clone().unwrap_or_else(|| {
        std::env::temp_dir().join(format!("driveby-bench-{}", std::process::id()))
    });
    std::fs::create_dir_all(&dir).expect("temp dir");
    let rounds = std::env::var("DRIVEBY_BENCH_ANALYZE_ROUNDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(7usize);
    let mut rows = Vec::new();
    for (name, data) in [("float32 protobuf", bytes), ("16-bit counts", counts)] {
        let path = dir.join(format!("hour-{}.mcap", name.replace(' ', "-")));
        std::fs::write(&path, &data).expect("write recording");
        let (mut mem, mut file) = (Vec::new(), Vec::new());
        let mut last = Vec::new();
        for _ in 0..rounds {
            let t = Instant::now();
            let mut p = Processor::new(&bridges, &trailer, &cfg);
            let s = feed_bytes(&data, "hour.mcap", &mut p).expect("readable");
            p.finish();
            mem.push(t.elapsed().as_secs_f64());
            let from_memory = (s.messages, p.take_outputs().len());
            let t = Instant::now();
            let mut p = Processor::new(&bridges, &trailer, &cfg);
            let s = feed_file(&path, &mut p).expect("readable");
            p.finish();
            file.push(t.elapsed().as_secs_f64());
            last.clear();
            let outs = p.take_outputs();
            assert_eq!(
                from_memory,
                (s.messages, outs.len()),
                "file and memory differ"
            );
            reports(outs, &mut last);
        }
        let [m, f] = [&mem, &file].map(|v| v.iter().copied().fold(f64::INFINITY, f64::min));
        println!(
            "    {name} ({:.1} MB, {}): feed_bytes best of {rounds} {m:.3} s = {:.0}x, \
             feed_file {f:.3} s = {:.0}x real time; file / memory {:.2}",
            data.len() as f64 / 1e6,
            summary(&last),
            hour.seconds() / m,
            hour.seconds() / f,
            f / m
        );
        // The stages of the file path: the reader alone (chunks read, CRC-checked,
        // decompressed, messages parsed), then with the messages decoded, no processor.
        let read = best_of(rounds, || {
            let reader = McapReader::open(&path, ReadOptions::default()).expect("readable");
            let n: usize = reader
                .map(|m| match m {
                    Ok(McapItem::Message(m)) => m.data.len(),
                    _ => 0,
                })
                .sum();
            assert!(n > 0, "messages");
        });
        let decode = best_of(rounds, || {
            let reader = McapReader::open(&path, ReadOptions::default()).expect("readable");
            let mut samples = 0usize;
            for m in reader {
                let Ok(McapItem::Message(m)) = m else {
                    continue;
                };
                if m.channel.topic == topics::TRAILER_ACCEL.name {
                    let a = TrailerAccelMsg::decode(&m.channel.message_encoding, &m.data)
                        .expect("decodes");
                    samples += a.samples_mps2.len();
                }
            }
            assert!(samples > 0, "samples");
        });
        println!(
            "      stages through the file: reader {read:.3} s ({:.0}x), + decode {decode:.3} s \
             ({:.0}x), + processor {f:.3} s",
            hour.seconds() / read,
            hour.seconds() / decode
        );
        rows.push((name, f));
    }
    if keep.is_none() {
        let _ = std::fs::remove_dir_all(&dir);
    }
    for (name, f) in rows {
        println!(
            "RESULT analyze one hour through a file ({name}): best {f:.3} s = {:.0}x real time \
             (target >= 10000x)",
            hour.seconds() / f
        );
    }
    if std::env::var_os("DRIVEBY_BENCH_ANALYZE_ONLY").is_some() {
        return;
    }

    // --- 2a/3a. the state machine alone over the hour -------------------------------------
    let mut hour = new_hour();
    let mut p = Processor::new(&bridges, &trailer, &cfg);
    let mut busy = Duration::ZERO;
    let mut closing = Vec::new();
    let mut rs = Vec::new();
    hour.for_each_block(|msgs| {
        for m in msgs {
            let t = Instant::now();
            push(&mut p, m);
            let outs = p.take_outputs();
            let el = t.elapsed();
            busy += el;
            if reports(outs, &mut rs) {
                closing.push(el);
            }
        }
    });
    let pct = 100.0 * busy.as_secs_f64() / hour.seconds();
    let worst = closing.iter().max().copied().unwrap_or_default();
    println!(
        "\n[2a] state machine over the hour (typed messages): {}, {:.3} s busy = {pct:.5} % of one core",
        summary(&rs),
        busy.as_secs_f64()
    );
    println!(
        "[3a] push that closes a window -> report out: worst {:.2} ms over {} crossings",
        worst.as_secs_f64() * 1e3,
        closing.len()
    );

    // --- 4. the change alarm of one crossing, at the shipped 50 / 20 -----------------------
    alarm_cost(&cfg);

    // --- 2b/3b. live, real rate, through iceoryx2 -----------------------------------------
    let blocks = std::env::var("DRIVEBY_BENCH_LIVE_BLOCKS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(9u64);
    let crossing_blocks: Vec<u64> = (1..blocks).step_by(2).collect();
    let route = Route::new(blocks, &crossing_blocks, &sims, &bridge, &trailer);
    live_real_rate(route, &bridges, &trailer, &cfg);
}

/// The permutation alarm (`baseline::change_alarm`) runs once per compared crossing, over
/// NULL_DRAWS splits of baseline and sliding set: what one costs at the shipped sizes.
fn alarm_cost(cfg: &ProcessConfig) {
    let (n, m) = (cfg.baseline.crossings, cfg.baseline.sliding);
    // A smooth speed effect with scatter, as the shipped indicator has (exact values do not
    // matter for the cost).
    let draw = |i: usize| {
        let speed = 18.0 + 4.0 * ((i as f64 * 0.618_034) % 1.0);
        let noise = ((i as f64 * 12.9898).sin() * 43_758.545) % 1.0 * 0.2;
        (-23.5 + 0.05 * (speed - 20.0).powi(2) + noise, speed, 0.2)
    };
    let cols = |r: std::ops::Range<usize>| -> [Vec<f64>; 3] {
        let set: Vec<(f64, f64, f64)> = r.map(draw).collect();
        [0, 1, 2].map(|k| set.iter().map(|c| [c.0, c.1, c.2][k]).collect())
    };
    let [bv, bs, bf] = cols(0..n);
    let [cv, cs, cf] = cols(n..n + m);
    let mut times = Vec::new();
    for _ in 0..5 {
        let t = Instant::now();
        let out = driveby_process::baseline::change_alarm(
            "bench",
            [&bv, &bs, &bf],
            [&cv, &cs, &cf],
            cfg.baseline.false_alarm_rate,
        );
        times.push(t.elapsed().as_secs_f64());
        assert!(out.is_some(), "alarm");
    }
    let best = times.iter().copied().fold(f64::INFINITY, f64::min);
    println!(
        "\n[4] change alarm of one crossing ({n} baseline, {m} current, {} splits): best {:.1} ms of 5",
        driveby_process::baseline::NULL_DRAWS,
        best * 1e3
    );
}

/// What the publisher sent when: `(stream kind, stream time covered up to, wall time)`.
type Sent = Vec<(u8, u64, Instant)>;

struct Hooks {
    done: Arc<AtomicBool>,
    reports: Vec<(CrossingReport, Instant)>,
}

impl LiveHooks for Hooks {
    fn output(&mut self, output: &Output, _stats: &LiveStats) {
        if let Output::Report(r) = output {
            self.reports.push(((**r).clone(), Instant::now()));
        }
    }
    fn tick(&mut self, _stats: &LiveStats) -> bool {
        !self.done.load(Ordering::Relaxed)
    }
    fn input_gap(&mut self, _silent_s: f64, _stats: &LiveStats) {}
}

fn live_real_rate(
    mut route: Route,
    bridges: &[driveby_wire::config::BridgeEntry],
    trailer: &TrailerConfig,
    cfg: &ProcessConfig,
) {
    let ice = unique_services("bench");
    let done = Arc::new(AtomicBool::new(false));
    let (ice2, done2) = (ice.clone(), Arc::clone(&done));
    let (bridges, trailer, cfg2) = (bridges.to_vec(), trailer.clone(), cfg.clone());
    let seconds = route.seconds();
    let processing = std::thread::spawn(move || {
        let node = live::create_node("driveby-process-bench", &ice2).expect("node");
        let mut p = Processor::new(&bridges, &trailer, &cfg2);
        let mut hooks = Hooks {
            done: done2,
            reports: Vec::new(),
        };
        let (cpu0, wall0) = (thread_cpu_ns(), Instant::now());
        live::run(
            &node,
            &ice2,
            Duration::from_secs(5),
            Duration::from_millis(100),
            &mut p,
            &mut hooks,
        )
        .expect("live loop");
        let (cpu, wall) = (thread_cpu_ns() - cpu0, wall0.elapsed());
        (hooks.reports, cpu, wall)
    });
    std::thread::sleep(Duration::from_millis(300));
    let publisher = SimPublisher::new(&ice, "driveby-acquire-bench");
    let sent: Arc<Mutex<Sent>> = Arc::default();
    let start = Instant::now();
    route.for_each_block(|msgs| {
        // Published when complete: a batch after its last sample, a fix at its time.
        let mut by_avail: Vec<(u64, &Msg)> = msgs
            .iter()
            .map(|m| match m {
                Msg::Accel(a) => (a.t_ns + a.samples_mps2.len() as u64 * 1_000_000, m),
                _ => (m.t_ns(), m),
            })
            .collect();
        by_avail.sort_by_key(|&(t, _)| t);
        for (avail, m) in by_avail {
            let due = start + Duration::from_nanos(avail - T0_NS);
            if let Some(wait) = due.checked_duration_since(Instant::now()) {
                std::thread::sleep(wait);
            }
            publisher.send(m);
            let kind = match m {
                Msg::Accel(a) => a.axle.code(),
                Msg::Gnss(_) => 10,
                Msg::Speed(_) => 11,
                Msg::Truth(_) => continue,
            };
            sent.lock()
                .expect("lock")
                .push((kind, avail, Instant::now()));
        }
    });
    std::thread::sleep(Duration::from_millis(500));
    done.store(true, Ordering::Relaxed);
    let (reports, cpu_ns, wall) = processing.join().expect("processing thread");
    drop(publisher);
    let sent = sent.lock().expect("lock");
    let pct = 100.0 * cpu_ns as f64 / wall.as_nanos() as f64;
    println!(
        "\n[2b] live through iceoryx2 at the real rate: {seconds:.1} s of stream in {:.1} s wall, \
         {} reports ({} complete); processing thread CPU {:.1} ms = {pct:.3} % of one core",
        wall.as_secs_f64(),
        reports.len(),
        reports.iter().filter(|(r, _)| r.complete).count(),
        cpu_ns as f64 / 1e6
    );
    let after_ns = (cfg.analysis.margin_after_s * 1e9) as u64;
    let first_covering = |kinds: &[u8], end: u64| {
        sent.iter()
            .filter(|(k, t, _)| kinds.contains(k) && *t >= end)
            .map(|&(_, _, w)| w)
            .min()
    };
    let mut worst = 0.0f64;
    for (r, at) in reports.iter().filter(|(r, _)| r.complete) {
        let w1 = r.t_exit_ns + after_ns;
        let front = driveby_wire::axle::Axle::Front.code();
        let rear = driveby_wire::axle::Axle::Rear.code();
        // The processor closes a window once both axles and every streaming speed source
        // (GNSS and wheel speed) cover it.
        let closed = [
            first_covering(&[front], w1),
            first_covering(&[rear], w1),
            first_covering(&[10], w1),
            first_covering(&[11], w1),
        ]
        .into_iter()
        .max()
        .flatten();
        let Some(closed) = closed else { continue };
        let ms = at.saturating_duration_since(closed).as_secs_f64() * 1e3;
        worst = worst.max(ms);
        println!(
            "    crossing at {:.1} s: window closed -> report emitted {ms:.2} ms",
            (r.t_enter_ns - T0_NS) as f64 / 1e9
        );
    }
    println!(
        "RESULT live CPU: {pct:.3} % of one core (target < 2 %); report latency: worst {worst:.2} ms (target < 50 ms)"
    );
}
