//! The studies' "as shipped" numbers are the processor's: a simulated crossing recorded as the
//! acquisition streams carry it (`driveby_process::testing::streams`: axle batches, GNSS fixes,
//! speed) and fed through `driveby analyze`'s own path (recording::feed_message into a
//! Processor, GNSS crossing detector included) gives the same damping indicator, to 1e-12, as
//! the study's adapter (`driveby_study::shipped`) on the same crossing.

use driveby_process::processor::{Output, Processor};
use driveby_process::recording::feed_message;
use driveby_process::testing::{self, Run};
use driveby_study::shipped::{ShippedDesign, analyze};
use driveby_wire::config::{ProcessConfig, TrailerConfig};

fn processor_reports(run: &Run) -> (driveby_vbi::Crossing, Vec<driveby_process::CrossingReport>) {
    let crossing = testing::simulate(run);
    let bridge = testing::demo_bridge();
    let trailer = TrailerConfig::default();
    let msgs = testing::streams(&crossing, run, &bridge, &trailer, testing::T0_NS);
    let mut p = Processor::new(&[bridge], &trailer, &ProcessConfig::default());
    for m in &msgs {
        feed_message(m.topic().name, &m.json(), &mut p);
    }
    p.finish();
    let reports = p
        .take_outputs()
        .into_iter()
        .filter_map(|o| match o {
            Output::Report(r) => Some(*r),
            _ => None,
        })
        .collect();
    (crossing, reports)
}

#[test]
fn the_study_reads_a_crossing_exactly_as_the_processor_does() {
    for run in [
        Run {
            smooth: false,
            ..Run::default()
        },
        Run {
            smooth: false,
            damping_percent: 4.0,
            speed_mps: 17.0,
            seed: 3,
            noise_percent: 2.0,
            ..Run::default()
        },
    ] {
        let (crossing, reports) = processor_reports(&run);
        assert_eq!(reports.len(), 1, "{run:?}: one crossing, one report");
        let live = &reports[0];
        let live_damping = live
            .damping
            .unwrap_or_else(|| panic!("{run:?}: no damping indicator: {:?}", live.error));
        let design = ShippedDesign {
            bridge: testing::demo_bridge(),
            trailer: TrailerConfig::default(),
            analysis: ProcessConfig::default().analysis,
        };
        let study = analyze(&crossing, &design).expect("the study's reading");
        let study_damping = study
            .damping
            .unwrap_or_else(|| panic!("{run:?}: the study has no indicator: {:?}", study.error));
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * a.abs().max(b.abs());
        assert_eq!(study_damping.kind, live_damping.kind);
        assert_eq!(study_damping.samples, live_damping.samples, "{run:?}");
        for (what, a, b) in [
            ("value", study_damping.value, live_damping.value),
            ("peak", study_damping.peak_psd, live_damping.peak_psd),
            (
                "fall",
                study_damping.expected_fall,
                live_damping.expected_fall,
            ),
        ] {
            assert!(close(a, b), "{run:?} {what}: study {a} vs processor {b}");
        }
        assert_eq!(study.samples, live.samples, "{run:?}: the window");
        let (a, b) = (
            study.peak_psd.unwrap_or(f64::NAN),
            live.peak_psd.unwrap_or(f64::NAN),
        );
        assert!(
            close(a, b),
            "{run:?} window peak: study {a} vs processor {b}"
        );
        assert_eq!(study.quality.flags, live.quality.flags, "{run:?}");
    }
}
