//! The processor's damping indicator and change alarm, on simulated crossings: dividing the
//! peak by the moving-load prediction removes most of the speed effect; a damping step at
//! varying speeds raises an alarm only after the step; a restored baseline judges the next
//! crossing exactly as the running one; and without the vehicle's axles the paper's peak is used.
//! The expected fall each crossing carries (the moving-load prediction at 2 % and 3 % damping)
//! is checked against the simulator's own crossings at 2 % and 3 %.

mod support;

use driveby_process::baseline::Baselines;
use driveby_process::damping::IndicatorKind;
use driveby_process::processor::{Output, Processor};
use driveby_process::recording::feed_message;
use driveby_process::report::CrossingReport;
use driveby_wire::config::{BaselineConfig, ProcessConfig, TrailerConfig};
use support::{Run, T0_NS, demo_bridge, simulate, streams};

/// Each run through one processor, 30 s apart; the reports in order.
fn reports(p: &mut Processor, trailer: &TrailerConfig, runs: &[Run]) -> Vec<CrossingReport> {
    let bridge = demo_bridge();
    let mut out = Vec::new();
    for (i, run) in runs.iter().enumerate() {
        let c = simulate(run);
        for m in streams(&c, run, &bridge, trailer, T0_NS + i as u64 * 30_000_000_000) {
            feed_message(m.topic().name, &m.json(), p);
        }
        p.finish();
        for o in p.take_outputs() {
            if let Output::Report(r) = o {
                assert!(r.complete && r.error.is_none(), "{r:#?}");
                out.push(*r);
            }
        }
    }
    out
}

fn spread(x: &[f64]) -> f64 {
    let (lo, hi) = x
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(*v), b.max(*v))
        });
    hi - lo
}

#[test]
fn excitation_norm_removes_most_of_the_speed_effect() {
    let trailer = TrailerConfig::default();
    let cfg = ProcessConfig::default();
    let mut p = Processor::new(&[demo_bridge()], &trailer, &cfg);
    let speeds = [18.0, 19.0, 20.0, 21.0, 22.0];
    let runs: Vec<Run> = speeds
        .iter()
        .map(|&speed_mps| Run {
            speed_mps,
            ..Run::default()
        })
        .collect();
    let r = reports(&mut p, &trailer, &runs);
    let ln_peak: Vec<f64> = r.iter().map(|r| r.peak_psd.expect("peak").ln()).collect();
    let norm: Vec<f64> = r
        .iter()
        .map(|r| {
            let d = r.damping.expect("damping indicator");
            assert_eq!(d.kind, IndicatorKind::ExcitationNorm);
            d.value
        })
        .collect();
    eprintln!("speeds {speeds:?}\nln peak {ln_peak:.3?}\nln(peak / predicted) {norm:.3?}");
    eprintln!(
        "spread over 18-22 m/s: ln peak {:.3}, excitation-normalised {:.3}",
        spread(&ln_peak),
        spread(&norm)
    );
    // The smooth road leaves only the bridge's response to the moving loads: the prediction
    // carries its speed dependence, so the ratio must vary far less than the raw peak.
    assert!(spread(&ln_peak) > 1.0, "the raw peak moves with speed");
    assert!(
        spread(&norm) < 0.25 * spread(&ln_peak),
        "normalised spread {} against raw {}",
        spread(&norm),
        spread(&ln_peak)
    );
}

#[test]
fn expected_fall_follows_the_simulated_fall_from_2_to_3_percent_damping() {
    let trailer = TrailerConfig::default();
    let cfg = ProcessConfig::default();
    let speeds = [18.0, 19.0, 20.0, 21.0, 22.0];
    let at = |damping_percent: f64| -> Vec<(f64, f64)> {
        let mut p = Processor::new(&[demo_bridge()], &trailer, &cfg);
        let runs: Vec<Run> = speeds
            .iter()
            .map(|&speed_mps| Run {
                speed_mps,
                damping_percent,
                ..Run::default()
            })
            .collect();
        reports(&mut p, &trailer, &runs)
            .iter()
            .map(|r| {
                let d = r.damping.expect("damping indicator");
                (d.value, d.expected_fall)
            })
            .collect()
    };
    let (two, three) = (at(2.0), at(3.0));
    let simulated: Vec<f64> = two.iter().zip(&three).map(|(a, b)| a.0 - b.0).collect();
    let expected: Vec<f64> = two.iter().map(|a| a.1).collect();
    eprintln!("speeds {speeds:?}\nsimulated fall {simulated:.3?}\nexpected fall {expected:.3?}");
    // The prediction's falls at 2 % and 3 % runs are the same numbers (they depend on speed
    // only), and the simulator's falls follow them speed by speed, the sign flip near the
    // 18 m/s cancellation speed included (seen: within 0.07), and on average within a quarter.
    for (a, b) in two.iter().zip(&three) {
        assert_eq!(a.1, b.1);
    }
    for (s, e) in simulated.iter().zip(&expected) {
        assert!((s - e).abs() < 0.1, "simulated {s} against expected {e}");
    }
    assert!(expected[0] < 0.0 && expected[4] > 0.2, "{expected:?}");
    let mean = |x: &[f64]| x.iter().sum::<f64>() / x.len() as f64;
    let (ms, me) = (mean(&simulated), mean(&expected));
    assert!(
        (ms - me).abs() < 0.25 * me.abs(),
        "mean simulated fall {ms} against expected {me}"
    );
}

#[test]
fn damping_step_at_varying_speed_alarms_only_after_the_step() {
    let trailer = TrailerConfig::default();
    let cfg = ProcessConfig {
        baseline: BaselineConfig {
            crossings: 5,
            sliding: 3,
            false_alarm_rate: 0.05,
        },
        ..ProcessConfig::default()
    };
    let mut p = Processor::new(&[demo_bridge()], &trailer, &cfg);
    // Baseline at five speeds; two unchanged crossings between them; then three at 5 %.
    let plan = [
        (18.0, 2.0),
        (19.0, 2.0),
        (20.0, 2.0),
        (21.0, 2.0),
        (22.0, 2.0),
        (19.5, 2.0),
        (21.5, 2.0),
        (18.5, 5.0),
        (21.0, 5.0),
        (20.0, 5.0),
    ];
    let runs: Vec<Run> = plan
        .iter()
        .enumerate()
        .map(|(i, &(speed_mps, damping_percent))| Run {
            speed_mps,
            damping_percent,
            noise_percent: 2.0,
            seed: 100 + i as u64,
            ..Run::default()
        })
        .collect();
    let r = reports(&mut p, &trailer, &runs);
    assert_eq!(r.len(), plan.len());
    for (i, r) in r.iter().enumerate() {
        eprintln!(
            "crossing {i}: {:.1} m/s, damping {:.0} %, ln peak {:.3}, indicator {:.3}, change {:?}",
            plan[i].0,
            plan[i].1,
            r.peak_psd.unwrap_or(f64::NAN).ln(),
            r.damping.map_or(f64::NAN, |d| d.value),
            r.change
                .as_ref()
                .map(|c| (c.sliding_n, c.statistic, c.threshold, c.warning))
        );
    }
    assert!(
        r[..5].iter().all(|r| r.change.is_none()),
        "baseline being built"
    );
    let change = |i: usize| r[i].change.as_ref().expect("compared");
    assert!(!change(5).warning && !change(6).warning, "no alarm before");
    let last = change(9);
    assert!(last.warning, "alarm after the step: {last:?}");
    assert!(last.statistic > 0.0, "the indicator fell as damping rose");
    assert_eq!((last.baseline_n, last.sliding_n), (5, 3));
    // The raw peak alone, at these speeds, cannot tell the step apart: its swing with speed
    // inside the baseline exceeds the step.
    let ln_peak: Vec<f64> = r.iter().map(|r| r.peak_psd.expect("peak").ln()).collect();
    let base_swing = spread(&ln_peak[..5]);
    let step = ln_peak[..7].iter().sum::<f64>() / 7.0 - ln_peak[7..].iter().sum::<f64>() / 3.0;
    eprintln!("raw ln peak: baseline swing {base_swing:.3}, step {step:.3}");
    assert!(base_swing > step.abs(), "swing {base_swing}, step {step}");
}

#[test]
fn restored_baseline_judges_the_next_crossing_like_the_running_one() {
    let trailer = TrailerConfig::default();
    let cfg = ProcessConfig {
        baseline: BaselineConfig {
            crossings: 4,
            sliding: 2,
            false_alarm_rate: 0.05,
        },
        ..ProcessConfig::default()
    };
    let runs: Vec<Run> = [18.5, 19.5, 20.5, 21.5, 20.0, 19.0]
        .iter()
        .enumerate()
        .map(|(i, &speed_mps)| Run {
            speed_mps,
            noise_percent: 2.0,
            seed: 40 + i as u64,
            ..Run::default()
        })
        .collect();
    let mut running = Processor::new(&[demo_bridge()], &trailer, &cfg);
    let all = reports(&mut running, &trailer, &runs);
    let mut first = Processor::new(&[demo_bridge()], &trailer, &cfg);
    reports(&mut first, &trailer, &runs[..5]);
    let snapshot = first.baseline("demo-15m").expect("baseline");
    let mut restored = Processor::new(&[demo_bridge()], &trailer, &cfg);
    assert!(
        restored
            .restore_baselines(std::slice::from_ref(&snapshot))
            .is_empty()
    );
    let last = reports(&mut restored, &trailer, &runs[5..]);
    assert_eq!(last[0].change, all[5].change);
    assert!(all[5].change.is_some());
    // A baseline of the other indicator, or made with another vehicle, is refused, by name.
    let mut other = snapshot.clone();
    other.indicator = IndicatorKind::PaperPeak;
    let mut heavier = snapshot;
    if let Some(v) = heavier.vehicle.as_mut() {
        v.axle_loads_kn[1] += 20.0;
    }
    let refused = restored.restore_baselines(&[other, heavier]);
    assert_eq!(refused.len(), 2);
    assert!(
        refused[0].to_string().contains("paper_peak"),
        "{}",
        refused[0]
    );
    assert!(
        refused[1].to_string().contains("another vehicle"),
        "{}",
        refused[1]
    );
}

#[test]
fn without_the_vehicle_the_paper_peak_is_the_indicator() {
    let trailer = TrailerConfig {
        vehicle: None,
        ..TrailerConfig::default()
    };
    let mut p = Processor::new(&[demo_bridge()], &trailer, &ProcessConfig::default());
    assert_eq!(p.indicator(), IndicatorKind::PaperPeak);
    let r = reports(&mut p, &trailer, &[Run::default()]);
    let d = r[0].damping.expect("indicator");
    assert_eq!(d.kind, IndicatorKind::PaperPeak);
    assert_eq!(d.value, r[0].peak_psd.expect("peak").ln());
    let b = Baselines::new(
        ProcessConfig::default().baseline,
        TrailerConfig::default().vehicle,
    );
    assert_eq!(
        b.usable(&r[0]),
        None,
        "another indicator never enters a baseline"
    );
}

#[test]
fn a_window_that_clips_the_rear_axles_deck_passage_gets_no_indicator() {
    // Without a margin before the front axle's entry the aligned difference starts after the
    // rear axle has entered (the alignment needs the lag and the interpolator's taps).
    let trailer = TrailerConfig::default();
    let mut cfg = ProcessConfig::default();
    cfg.analysis.margin_before_s = 0.0;
    let mut p = Processor::new(&[demo_bridge()], &trailer, &cfg);
    let bridge = demo_bridge();
    let run = Run::default();
    for m in streams(&simulate(&run), &run, &bridge, &trailer, T0_NS) {
        feed_message(m.topic().name, &m.json(), &mut p);
    }
    p.finish();
    let r = p
        .take_outputs()
        .into_iter()
        .find_map(|o| match o {
            Output::Report(r) => Some(r),
            _ => None,
        })
        .expect("a report");
    assert!(
        r.complete && r.peak_psd.is_some(),
        "the paper's indicators stay"
    );
    assert_eq!(r.damping, None);
    let error = r.error.unwrap_or_default();
    assert!(error.contains("does not cover"), "{error}");
}
