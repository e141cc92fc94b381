//! The baselines' rules pinned one by one (found by mutation testing of `baseline.rs`; each
//! test names the rule it holds): which crossings may enter a baseline or a comparison, the
//! alarm's refusal of columns that do not line up, a stored baseline's band (mean and sample
//! standard deviation), the share of a baseline that may ever be excluded as outliers and when
//! it is screened, the alarm threshold against the test's own enumeration of the pool's splits,
//! and the splits' dependence on the bridge.

mod support;

use driveby_process::baseline::{
    BaselineSnapshot, Baselines, MAX_EXCLUDED_SHARE, change_alarm, change_statistic,
};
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

/// A snapshot holding only `values` (speeds and falls to match).
fn snapshot_of(values: &[f64]) -> BaselineSnapshot {
    BaselineSnapshot {
        bridge_id: "demo-15m".into(),
        indicator: IndicatorKind::ExcitationNorm,
        vehicle: Some(VehicleConfig::truck_trailer()),
        values: values.to_vec(),
        speeds_mps: vec![20.0; values.len()],
        expected_falls: vec![0.2; values.len()],
        recent: Vec::new(),
        recent_speeds_mps: Vec::new(),
        recent_expected_falls: Vec::new(),
        excluded: 0,
        band_hz: None,
    }
}

#[test]
fn a_baselines_band_is_its_mean_and_sample_standard_deviation() {
    // 2, 4, 4, 4, 5, 5, 7, 9: mean 5, squared deviations summing to 32, so a sample standard
    // deviation (n - 1 = 7) of sqrt(32 / 7).
    let (mean, sd) = snapshot_of(&[2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0])
        .band()
        .expect("a band");
    assert!((mean - 5.0).abs() < 1e-12, "{mean}");
    assert!((sd - (32.0f64 / 7.0).sqrt()).abs() < 1e-12, "{sd}");
    // Negative indicator values (the shipped ln ratio) keep their sign.
    let (mean, sd) = snapshot_of(&[-24.5, -23.5]).band().expect("a band");
    assert!((mean + 24.0).abs() < 1e-12, "{mean}");
    assert!((sd - 0.5f64.sqrt()).abs() < 1e-12, "{sd}");
    // One value has no spread, none has no mean.
    assert_eq!(snapshot_of(&[-24.0]).band(), None);
    assert_eq!(snapshot_of(&[]).band(), None);
}

/// xorshift64* uniforms in [0, 1).
fn uniforms(seed: u64) -> impl FnMut() -> f64 {
    let mut x = seed;
    move || {
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        (x.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
    }
}

#[test]
fn at_most_a_tenth_of_a_baselines_size_is_ever_excluded() {
    // A 30-crossing baseline (so at most 3 excluded, MAX_EXCLUDED_SHARE) of a smooth speed
    // effect with a scatter of about 0.03 (uniform, +-0.05), and gross outliers 3 below it
    // (about 100 of its sigmas): three among the first 30 crossings, a fourth among the three
    // that refill the baseline after they are excluded. The first three are excluded; the
    // fourth is not, the budget being spent, and stays in the baseline.
    assert_eq!(MAX_EXCLUDED_SHARE, 0.1);
    let cfg = BaselineConfig {
        crossings: 30,
        sliding: 5,
        false_alarm_rate: 0.05,
    };
    let mut b = Baselines::new(cfg, Some(VehicleConfig::truck_trailer()));
    let mut u = uniforms(0x5eed_0000_0000_0030);
    let outliers = [(4, 18.6), (13, 19.7), (22, 20.8), (31, 21.4)];
    let mut fed = Vec::new();
    for i in 0..33 {
        let (speed, out) = match outliers.iter().find(|o| o.0 == i) {
            Some(&(_, s)) => (s, -3.0),
            None => (18.0 + 4.0 * u(), 0.0),
        };
        let value = -24.0 + 0.4 * (1.3 * speed).sin() + 0.1 * (u() - 0.5) + out;
        fed.push(value);
        assert_eq!(
            b.update(&report(i, value, speed, 0.2)),
            None,
            "still learning"
        );
    }
    let s = b.snapshot("demo-15m").expect("a baseline");
    assert_eq!(s.excluded, 3, "{:?}", s.values);
    assert_eq!(s.values.len(), 30);
    // Everything but the first three outliers, in the order fed.
    let kept: Vec<f64> = fed
        .iter()
        .enumerate()
        .filter(|(i, _)| ![4, 13, 22].contains(i))
        .map(|(_, &v)| v)
        .collect();
    assert_eq!(s.values, kept);
}

#[test]
fn a_baseline_is_screened_once_complete_not_while_it_is_built() {
    // A new bridge's first ten crossings all came at 18-18.9 m/s, the eleventh at 21.8 m/s;
    // the indicator rises 0.8 a metre per second. Against those ten alone the eleventh is
    // far out (the speed-matched baseline is constant beyond its fastest crossing: 2.3 below
    // it, some 80 of its sigmas), but by the time the baseline is complete the crossings that
    // followed cover 18-22 m/s and it fits among them: nothing is excluded.
    let cfg = BaselineConfig {
        crossings: 30,
        sliding: 5,
        false_alarm_rate: 0.05,
    };
    let mut b = Baselines::new(cfg, Some(VehicleConfig::truck_trailer()));
    let mut u = uniforms(0x5eed_0000_0000_0011);
    let mut fed = Vec::new();
    for i in 0..30 {
        let speed = match i {
            0..10 => 18.0 + 0.1 * i as f64,
            10 => 21.8,
            _ => 18.0 + 4.0 * u(),
        };
        let value = -24.0 + 0.8 * (speed - 18.0) + 0.1 * (u() - 0.5);
        fed.push(value);
        assert_eq!(
            b.update(&report(i, value, speed, 0.2)),
            None,
            "still learning"
        );
    }
    let s = b.snapshot("demo-15m").expect("a baseline");
    assert_eq!(s.excluded, 0);
    assert_eq!(s.values, fed);
}

/// Crossings of the model the screen tests use: `n` of them, `drop` below it.
fn model_columns(u: &mut impl FnMut() -> f64, n: usize, drop: f64) -> Columns {
    let mut cols: Columns = [Vec::new(), Vec::new(), Vec::new()];
    for _ in 0..n {
        let speed = 18.0 + 4.0 * u();
        let value = -24.0 + 0.4 * (1.3 * speed).sin() + 0.3 * (u() - 0.5) - drop;
        cols[0].push(value);
        cols[1].push(speed);
        cols[2].push(0.1 + 0.3 * (speed - 18.0) / 4.0);
    }
    cols
}

#[test]
fn the_threshold_is_the_upper_quantile_of_the_statistic_over_every_split_of_the_pool() {
    // A baseline of 10 and a current set of 3 (the current set 0.5 lower): the pool's
    // C(13, 3) = 286 splits into a baseline of 10 and a current set of 3, enumerated here
    // by the test itself, each judged by the public change_statistic. At a false-alarm rate
    // of 5 % at most 14 of the 286 (0.05 x 286 = 14.3) may lie above the threshold: it is
    // the smallest split statistic with at most 14 above it.
    let mut u = uniforms(0x5eed_0000_0000_0286);
    let base = model_columns(&mut u, 10, 0.0);
    let cur = model_columns(&mut u, 3, 0.5);
    let (stat, threshold) = change_alarm(
        "demo-15m",
        [&base[0], &base[1], &base[2]],
        [&cur[0], &cur[1], &cur[2]],
        0.05,
    )
    .expect("statistic and threshold");
    let own = change_statistic(&base[0], &base[1], &cur[0], &cur[1], &cur[2]).expect("stat");
    assert_eq!(stat, own);
    // The pool's crossings as (value, speed, fall), the baseline's first.
    let pool: Vec<[f64; 3]> = (0..10)
        .map(|k| [0, 1, 2].map(|c| base[c][k]))
        .chain((0..3).map(|k| [0, 1, 2].map(|c| cur[c][k])))
        .collect();
    let mut null = Vec::new();
    for a in 0..13 {
        for b in a + 1..13 {
            for c in b + 1..13 {
                let split = |current: bool| -> Columns {
                    let picked = pool
                        .iter()
                        .enumerate()
                        .filter(|(i, _)| [a, b, c].contains(i) == current)
                        .map(|(_, x)| *x);
                    let rows: Vec<[f64; 3]> = picked.collect();
                    [0, 1, 2].map(|k| rows.iter().map(|r| r[k]).collect())
                };
                let (pb, pc) = (split(false), split(true));
                null.push(change_statistic(&pb[0], &pb[1], &pc[0], &pc[1], &pc[2]).expect("split"));
            }
        }
    }
    assert_eq!(null.len(), 286);
    let above = |t: f64| null.iter().filter(|&&x| x > t).count();
    let expected = null
        .iter()
        .copied()
        .filter(|&t| above(t) <= 14)
        .fold(f64::INFINITY, f64::min);
    assert_eq!(threshold, expected);
    // Neither end of the null: 14 above it, 271 below.
    assert_eq!(above(threshold), 14);
    assert!(stat > 0.0, "the current set is lower: {stat}");
}

#[test]
fn each_bridge_draws_its_own_splits() {
    // 32 baseline crossings and 4 current: C(36, 4) = 58 905 splits, so 2000 are drawn, from a
    // seed fixed by the bridge. The same bridge gets the same threshold every time; other
    // bridges with the same crossings get the same statistic and, from other splits, other
    // thresholds (a continuous null read at its 95th percentile: equal only by chance). Five
    // bridges: a seed that kept only a few bits of the bridge's (here the two that the set
    // sizes' bits would leave) could not give five bridges splits of their own.
    let mut u = uniforms(0x5eed_0000_0000_0036);
    let base = model_columns(&mut u, 32, 0.0);
    let cur = model_columns(&mut u, 4, 0.0);
    let alarm = |bridge: &str| {
        change_alarm(
            bridge,
            [&base[0], &base[1], &base[2]],
            [&cur[0], &cur[1], &cur[2]],
            0.05,
        )
        .expect("statistic and threshold")
    };
    let first = alarm("demo-15m");
    assert_eq!(alarm("demo-15m"), first);
    let bridges = ["demo-15m", "canal-22m", "a", "b", "viaduct-120m"];
    let all: Vec<(f64, f64)> = bridges.iter().map(|id| alarm(id)).collect();
    for (i, x) in all.iter().enumerate() {
        assert_eq!(x.0, first.0, "the statistic does not depend on the splits");
        for (j, y) in all.iter().enumerate().skip(i + 1) {
            assert_ne!(
                x.1, y.1,
                "{} and {} drew the same splits",
                bridges[i], bridges[j]
            );
        }
    }
}

#[test]
fn a_statistic_exactly_at_the_threshold_raises_no_alarm() {
    // The real split is one of the pool's 286 (a baseline of 10, a current set of 3): it is
    // exactly at the threshold when 14 splits lie above it, the most the 5 % rate allows
    // above the threshold. Alarming there too would raise the rate to 15 / 286. Found by
    // bisection on how far the current set lies below the model; then judged through the
    // baselines as a processor does.
    let mut u = uniforms(0x5eed_0000_0000_0015);
    let base = model_columns(&mut u, 10, 0.0);
    let cur0 = model_columns(&mut u, 3, 0.0);
    let lowered = |drop: f64| -> Columns {
        [
            cur0[0].iter().map(|v| v - drop).collect(),
            cur0[1].clone(),
            cur0[2].clone(),
        ]
    };
    let alarm = |drop: f64| {
        let cur = lowered(drop);
        change_alarm(
            "demo-15m",
            [&base[0], &base[1], &base[2]],
            [&cur[0], &cur[1], &cur[2]],
            0.05,
        )
        .expect("statistic and threshold")
    };
    let (mut lo, mut hi) = (-2.0, 2.0);
    assert!(alarm(lo).0 < alarm(lo).1 && alarm(hi).0 > alarm(hi).1);
    let mut at = None;
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        let (stat, threshold) = alarm(mid);
        if stat == threshold {
            at = Some(mid);
            break;
        }
        if stat > threshold { hi = mid } else { lo = mid }
    }
    let drop = at.expect("a current set exactly at the threshold");
    let cfg = BaselineConfig {
        crossings: 10,
        sliding: 3,
        false_alarm_rate: 0.05,
    };
    let judge = |drop: f64| {
        let mut b = Baselines::new(cfg, Some(VehicleConfig::truck_trailer()));
        let crossings = base[0].iter().zip(&base[1]).zip(&base[2]);
        for (k, ((&v, &s), &f)) in crossings.enumerate() {
            assert_eq!(b.update(&report(k, v, s, f)), None);
        }
        let cur = lowered(drop);
        (0..3)
            .filter_map(|k| b.update(&report(10 + k, cur[0][k], cur[1][k], cur[2][k])))
            .last()
            .expect("compared")
    };
    let c = judge(drop);
    assert_eq!((c.baseline_n, c.sliding_n), (10, 3));
    assert_eq!(c.statistic, c.threshold);
    assert!(!c.warning, "{c:?}");
    // Lowered further, above the threshold: an alarm.
    let c = judge(hi + 0.5);
    assert!(c.statistic > c.threshold && c.warning, "{c:?}");
}
