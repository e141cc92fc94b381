//! The baselines' rules pinned one by one (found by mutation testing of `baseline.rs`; each
//! test names the rule it holds): which crossings may enter a baseline or a comparison, and
//! the alarm's refusal of columns that do not line up.

mod support;

use driveby_process::baseline::{Baselines, change_alarm};
use driveby_process::damping::IndicatorKind;
use driveby_process::report::{CrossingReport, QualityFlag};
use driveby_wire::config::{BaselineConfig, VehicleConfig};
use support::clean_report::clean_report as report;

/// A way to make a good report unusable, and what it is.
type Spoil = (&'static str, fn(&mut CrossingReport));

/// A set's values, speeds and expected falls.
type Columns = [Vec<f64>; 3];

fn baselines() -> Baselines {
    Baselines::new(
        BaselineConfig::default(),
        Some(VehicleConfig::truck_trailer()),
    )
}

#[test]
fn only_complete_clean_finite_crossings_that_moved_are_usable() {
    let b = baselines();
    let good = report(0, -24.0, 20.0, 0.2);
    assert_eq!(b.usable(&good), Some((-24.0, 20.0, 0.2)));
    let mut slow = good.clone();
    slow.speed_mps = 1e-3;
    assert_eq!(
        b.usable(&slow),
        Some((-24.0, 1e-3, 0.2)),
        "any speed above 0"
    );
    let spoil: [Spoil; 9] = [
        ("standing", |r| r.speed_mps = 0.0),
        ("speed NaN", |r| r.speed_mps = f64::NAN),
        ("incomplete", |r| r.complete = false),
        ("a quality flag", |r| {
            r.quality.flags.push(QualityFlag::GnssQuality);
        }),
        ("no damping indicator", |r| r.damping = None),
        ("value NaN", |r| {
            if let Some(d) = r.damping.as_mut() {
                d.value = f64::NAN;
            }
        }),
        ("value infinite", |r| {
            if let Some(d) = r.damping.as_mut() {
                d.value = f64::NEG_INFINITY;
            }
        }),
        ("expected fall NaN", |r| {
            if let Some(d) = r.damping.as_mut() {
                d.expected_fall = f64::NAN;
            }
        }),
        ("the paper's peak, not the shipped indicator", |r| {
            if let Some(d) = r.damping.as_mut() {
                d.kind = IndicatorKind::PaperPeak;
            }
        }),
    ];
    for (what, f) in spoil {
        let mut r = good.clone();
        f(&mut r);
        assert_eq!(b.usable(&r), None, "{what}");
    }
}

#[test]
fn the_alarm_refuses_columns_that_do_not_line_up() {
    let n = 12;
    let col = |k: usize, x: f64| -> Vec<f64> { (0..k).map(|i| x + 0.01 * i as f64).collect() };
    let (v, s, f) = (col(n, -24.0), col(n, 18.0), col(n, 0.2));
    let (cv, cs, cf) = (col(5, -24.2), col(5, 18.0), col(5, 0.2));
    let alarm = |base: [&[f64]; 3], cur: [&[f64]; 3]| change_alarm("demo-15m", base, cur, 0.05);
    assert!(alarm([&v, &s, &f], [&cv, &cs, &cf]).is_some(), "lined up");
    let short = |x: &[f64]| x[1..].to_vec();
    let cases: [(&str, Columns, Columns); 4] = [
        (
            "baseline speeds",
            [v.clone(), short(&s), f.clone()],
            [cv.clone(), cs.clone(), cf.clone()],
        ),
        (
            "baseline falls",
            [v.clone(), s.clone(), short(&f)],
            [cv.clone(), cs.clone(), cf.clone()],
        ),
        (
            "current speeds",
            [v.clone(), s.clone(), f.clone()],
            [cv.clone(), short(&cs), cf.clone()],
        ),
        (
            "current falls",
            [v.clone(), s.clone(), f.clone()],
            [cv.clone(), cs.clone(), short(&cf)],
        ),
    ];
    for (what, [a, b, c], [x, y, z]) in cases {
        assert_eq!(alarm([&a, &b, &c], [&x, &y, &z]), None, "{what} one short");
    }
}
