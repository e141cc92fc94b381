//! Baselines and change: a short series of simulated crossings (smooth road, 20 m/s, 5 %
//! measurement noise with a different seed each time) with the bridge's damping stepping from 2 % to 5 % raises a warning only
//! after the step.

mod support;

use driveby_process::processor::{Output, Processor};
use driveby_process::recording::feed_message;
use driveby_wire::config::{ProcessConfig, TrailerConfig};
use support::{Run, T0_NS, demo_bridge, simulate, streams};

#[test]
fn damping_step_raises_a_warning() {
    let bridge = demo_bridge();
    let trailer = TrailerConfig::default();
    let mut cfg = ProcessConfig::default();
    cfg.baseline.crossings = 5;
    cfg.baseline.sliding = 3;
    let mut p = Processor::new(std::slice::from_ref(&bridge), &trailer, &cfg);
    let mut changes = Vec::new();
    for i in 0..10u64 {
        let run = Run {
            damping_percent: if i < 7 { 2.0 } else { 5.0 },
            seed: 100 + i,
            noise_percent: 5.0,
            ..Run::default()
        };
        let c = simulate(&run);
        for m in streams(&c, &run, &bridge, &trailer, T0_NS + i * 30_000_000_000) {
            feed_message(m.topic().name, &m.json(), &mut p);
        }
        p.finish();
        for o in p.take_outputs() {
            if let Output::Report(r) = o {
                assert!(r.complete, "{r:#?}");
                eprintln!(
                    "crossing {i}: damping {:.0} %, peak_psd {:.3e}, change {:?}",
                    run.damping_percent,
                    r.peak_psd.unwrap_or(0.0),
                    r.change
                        .as_ref()
                        .map(|c| (c.shift_log10, c.p_value, c.warning))
                );
                changes.push(r.change.clone());
            }
        }
    }
    assert_eq!(changes.len(), 10);
    assert!(
        changes[..5].iter().all(Option::is_none),
        "baseline being built"
    );
    let warn = |i: usize| changes[i].as_ref().is_some_and(|c| c.warning);
    assert!(!warn(5) && !warn(6), "no warning before the step");
    assert!(warn(9), "warning after the step");
    let last = changes[9].as_ref().expect("change");
    assert!(last.shift_log10 < 0.0, "peak fell as damping rose");
}
