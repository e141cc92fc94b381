//! Offline path: a recording produced here analysed through `recording::feed_file` gives the
//! same reports as feeding the messages directly and as calling `analyze_crossing` on the raw
//! simulated arrays; a truncated recording yields what is readable and says where it stopped.

mod support;

use driveby_process::analysis::{CrossingInput, analyze_crossing};
use driveby_process::processor::{Output, Processor};
use driveby_process::recording::{feed_bytes, feed_encoded, feed_file};
use driveby_process::report::CrossingReport;
use driveby_process::series::AxleSeries;
use driveby_wire::config::{ProcessConfig, TrailerConfig};
use support::{Run, T0_NS, demo_bridge, scratch, simulate, streams, write_mcap};

fn reports(p: &mut Processor) -> Vec<CrossingReport> {
    p.take_outputs()
        .into_iter()
        .filter_map(|o| match o {
            Output::Report(r) => Some(*r),
            _ => None,
        })
        .collect()
}

#[test]
fn recording_matches_direct_feed_and_direct_call() {
    let bridge = demo_bridge();
    let trailer = TrailerConfig::default();
    let cfg = ProcessConfig::default();
    let run = Run::default();
    let c = simulate(&run);
    let msgs = streams(&c, &run, &bridge, &trailer, T0_NS);
    let dir = scratch("offline");
    let path = dir.join("crossing.mcap");
    write_mcap(&path, &msgs);

    let mut from_file = Processor::new(std::slice::from_ref(&bridge), &trailer, &cfg);
    let summary = feed_file(&path, &mut from_file).expect("readable");
    assert_eq!(summary.truncated, None);
    assert_eq!(
        (summary.messages, summary.bad_messages),
        (msgs.len() as u64, 0)
    );
    from_file.finish();
    let file_reports = reports(&mut from_file);

    let mut direct = Processor::new(std::slice::from_ref(&bridge), &trailer, &cfg);
    // The messages as the file holds them (accelerations as float32).
    for m in &msgs {
        let (encoding, data) = m.encoded();
        feed_encoded(m.topic().name, encoding, &data, &mut direct);
    }
    direct.finish();
    let direct_reports = reports(&mut direct);
    assert_eq!(file_reports, direct_reports);
    assert_eq!(file_reports.len(), 1);
    let r = &file_reports[0];
    assert!(r.complete);

    // The function itself on the simulator's own arrays over the same window.
    let event = driveby_process::detector::CrossingEvent {
        bridge_id: r.bridge_id.clone(),
        direction: 1,
        outcome: driveby_process::detector::Outcome::Complete,
        t_front_enter_ns: r.t_enter_ns,
        t_front_exit_ns: r.t_front_exit_ns,
        t_rear_enter_ns: r.t_rear_enter_ns,
        t_rear_exit_ns: Some(r.t_exit_ns),
        t_end_ns: r.t_exit_ns,
        gnss: r.quality.gnss,
    };
    let (w0, w1) = driveby_process::analysis::window_ns(&event, &cfg.analysis);
    let k0 = ((w0 - T0_NS) as f64 / 1e6).ceil() as usize;
    let k1 = (((w1 - T0_NS) as f64 / 1e6).ceil() as usize).min(c.len());
    let series = |idx: usize| AxleSeries {
        t0_ns: T0_NS + k0 as u64 * 1_000_000,
        rate_hz: 1000.0,
        samples_mps2: c.axles[idx].accel_mps2[k0..k1].to_vec(),
        missing: 0,
        longest_gap_s: 0.0,
    };
    // The speed samples from the last one at or before the window to the first at or after it
    // (float rounding in the alignment's edge test would otherwise move its first valid sample).
    let all: Vec<(u64, f64)> = (0..c.len())
        .filter(|k| k % 100 == 50)
        .map(|k| (T0_NS + k as u64 * 1_000_000, c.speed_mps[k]))
        .collect();
    let first = all.iter().rposition(|&(t, _)| t <= w0).unwrap_or(0);
    let last = all
        .iter()
        .position(|&(t, _)| t >= w1)
        .unwrap_or(all.len() - 1);
    let speed = all[first..=last].to_vec();
    let (front, rear) = (series(3), series(4));
    let mut call = analyze_crossing(&CrossingInput {
        event: &event,
        front: Some(&front),
        rear: Some(&rear),
        speed: &speed,
        bridge: &bridge,
        axle_spacing_m: trailer.axle_spacing_m,
        vehicle: trailer.vehicle.as_ref(),
        resonances: trailer.resonances.as_ref(),
        config: &cfg.analysis,
    });
    call.truth = r.truth.clone();
    call.change = r.change.clone();
    let rel = |a: Option<f64>, b: Option<f64>| {
        let (a, b) = (a.expect("value"), b.expect("value"));
        ((a - b) / b).abs()
    };
    eprintln!(
        "recording vs direct call: peak_psd rel diff {:.2e}, peak_freq {:.2e}, band_power {:.2e}",
        rel(r.peak_psd, call.peak_psd),
        rel(r.peak_freq_hz, call.peak_freq_hz),
        rel(r.band_power, call.band_power)
    );
    assert!(rel(r.peak_psd, call.peak_psd) < 1e-9);
    assert!(rel(r.peak_freq_hz, call.peak_freq_hz) < 1e-9);
    assert!(rel(r.band_power, call.band_power) < 1e-9);
    let value = |r: &driveby_process::CrossingReport| r.damping.map(|d| d.value.exp());
    assert!(rel(value(r), value(&call)) < 1e-9);
    assert_eq!(r.samples, call.samples);
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn truncated_recording_is_read_up_to_the_damage() {
    let bridge = demo_bridge();
    let trailer = TrailerConfig::default();
    let run = Run::default();
    let c = simulate(&run);
    // Two crossings 20 s apart; the file is cut inside the second.
    let mut msgs = streams(&c, &run, &bridge, &trailer, T0_NS);
    msgs.extend(streams(&c, &run, &bridge, &trailer, T0_NS + 20_000_000_000));
    let dir = scratch("truncated");
    let path = dir.join("cut.mcap");
    write_mcap(&path, &msgs);
    let bytes = std::fs::read(&path).expect("read");
    // Four fifths into the data section (the summary after it is no stream).
    let data_end = mcap::read::footer(&bytes)
        .expect("a finished file")
        .summary_start as usize;
    let cut = &bytes[..data_end * 4 / 5];
    let mut p = Processor::new(
        std::slice::from_ref(&bridge),
        &trailer,
        &ProcessConfig::default(),
    );
    let summary = feed_bytes(cut, "cut.mcap", &mut p).expect("header readable");
    p.finish();
    let rs = reports(&mut p);
    let why = summary.truncated.expect("reported as truncated");
    eprintln!("{why}; {} messages, {} reports", summary.messages, rs.len());
    assert!(
        why.starts_with("cut.mcap: unreadable after message"),
        "{why}"
    );
    assert!(summary.messages > 0 && summary.messages < msgs.len() as u64);
    assert!(rs[0].complete, "{:#?}", rs[0]);
    assert!(rs.iter().skip(1).all(|r| !r.complete));
    let _ = std::fs::remove_dir_all(dir);
}

/// Writes a three-crossing demo recording (damping 2, 2, 5 %) to `$DRIVEBY_WRITE_MCAP` for
/// command-line checks; does nothing without it.
#[test]
fn write_demo_recording_on_request() {
    let Ok(path) = std::env::var("DRIVEBY_WRITE_MCAP") else {
        return;
    };
    let bridge = demo_bridge();
    let trailer = TrailerConfig::default();
    let mut msgs = Vec::new();
    for (i, d) in [2.0, 2.0, 5.0].into_iter().enumerate() {
        let run = Run {
            damping_percent: d,
            ..Run::default()
        };
        let c = simulate(&run);
        msgs.extend(streams(
            &c,
            &run,
            &bridge,
            &trailer,
            T0_NS + i as u64 * 20_000_000_000,
        ));
    }
    write_mcap(std::path::Path::new(&path), &msgs);
}
