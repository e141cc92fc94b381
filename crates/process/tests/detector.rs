//! The crossing detector on synthetic GNSS and speed tracks along the demo bridge: complete,
//! partial (turned off), reversed, stopped, GNSS dropout with dead reckoning, data gap, two
//! bridges close together.

mod support;

use driveby_process::detector::{CrossingDetector, CrossingEvent, DetectorOutput, Fix, Outcome};
use driveby_wire::config::{BridgeEntry, DetectorConfig, TrailerConfig};
use support::demo_bridge;

const SPACING_M: f64 = 2.0;

/// A track: at time t (s), front trailer axle along the deck (m), lateral offset (m), speed
/// (m/s), fix type. Fixes and speed at 10 Hz, speed 50 ms after each fix.
fn run_track(
    bridges: &[BridgeEntry],
    duration_s: f64,
    state: impl Fn(f64) -> Option<(f64, f64, f64, u8)>,
) -> (Vec<CrossingEvent>, usize) {
    let trailer = TrailerConfig::default();
    let mut det = CrossingDetector::new(
        bridges,
        SPACING_M,
        trailer.gnss_antenna,
        DetectorConfig::default(),
    );
    let b = &bridges[0];
    let mut out = Vec::new();
    let steps = (duration_s * 20.0) as usize;
    let mut prev_along: Option<f64> = None;
    for k in 0..steps {
        let t = k as f64 * 0.05;
        let t_ns = (t * 1e9) as u64 + 1_000_000_000;
        let Some((along, left, speed, fix)) = state(t) else {
            continue;
        };
        if k % 2 == 0 {
            let ant = along + trailer.gnss_antenna.forward_m;
            let p = b.point_along(ant);
            // Offset laterally (left of an east-bound deck is north).
            let p = driveby_wire::config::LatLon {
                lat_deg: p.lat_deg
                    + (left / driveby_wire::config::bridges::EARTH_RADIUS_M).to_degrees(),
                lon_deg: p.lon_deg,
            };
            let heading = match prev_along {
                Some(a) if along < a - 1e-9 => (b.heading_deg() + 180.0) % 360.0,
                _ => b.heading_deg(),
            };
            prev_along = Some(along);
            det.push_fix(
                &Fix {
                    t_ns,
                    lat_deg: p.lat_deg,
                    lon_deg: p.lon_deg,
                    speed_mps: speed,
                    heading_deg: heading,
                    fix_type: fix,
                },
                &mut out,
            );
        } else {
            det.push_speed(t_ns, speed, &mut out);
        }
    }
    det.finish(u64::MAX / 2, &mut out);
    let axle_events = out
        .iter()
        .filter(|o| matches!(o, DetectorOutput::Axle(_)))
        .count();
    let crossings = out
        .into_iter()
        .filter_map(|o| match o {
            DetectorOutput::Crossing(c) => Some(c),
            DetectorOutput::Axle(_) => None,
        })
        .collect();
    (crossings, axle_events)
}

fn s(t_ns: u64) -> f64 {
    (t_ns - 1_000_000_000) as f64 * 1e-9
}

#[test]
fn complete_crossing_at_constant_speed() {
    let v = 15.0;
    let (c, axles) = run_track(&[demo_bridge()], 8.0, |t| Some((-50.0 + v * t, 0.0, v, 3)));
    assert_eq!(c.len(), 1, "{c:#?}");
    let c = &c[0];
    assert_eq!((c.outcome, c.direction, axles), (Outcome::Complete, 1, 4));
    // True times: front enters at 50/15 s, leaves at 65/15; rear at 52/15 and 67/15.
    let expect = [50.0 / v, 65.0 / v, 52.0 / v, 67.0 / v];
    let got = [
        s(c.t_front_enter_ns),
        s(c.t_front_exit_ns.expect("front exit")),
        s(c.t_rear_enter_ns.expect("rear enter")),
        s(c.t_rear_exit_ns.expect("rear exit")),
    ];
    for (g, e) in got.iter().zip(expect) {
        assert!((g - e).abs() < 2e-3, "{got:?} vs {expect:?}");
    }
}

#[test]
fn turning_off_mid_deck_is_partial() {
    let v = 10.0;
    let (c, _) = run_track(&[demo_bridge()], 10.0, |t| {
        let along = -20.0 + v * t;
        let left = if along > 8.0 { 25.0 } else { 0.0 };
        Some((along, left, v, 3))
    });
    assert_eq!(c.len(), 1, "{c:#?}");
    assert_eq!(c[0].outcome, Outcome::TurnedOff);
    assert!(c[0].t_rear_exit_ns.is_none());
}

#[test]
fn reversing_on_the_deck_is_reported() {
    let (c, _) = run_track(&[demo_bridge()], 12.0, |t| {
        // Forward at 5 m/s to 6 m onto the deck (t = 4 s), then back at 3 m/s.
        let along = if t < 4.0 {
            -14.0 + 5.0 * t
        } else {
            6.0 - 3.0 * (t - 4.0)
        };
        let speed = if t < 4.0 { 5.0 } else { 3.0 };
        Some((along, 0.0, speed, 3))
    });
    assert!(!c.is_empty());
    assert_eq!(c[0].outcome, Outcome::Reversed, "{c:#?}");
    assert!(c.iter().all(|x| x.outcome != Outcome::Complete));
}

#[test]
fn standing_on_the_deck_is_stopped() {
    let (c, _) = run_track(&[demo_bridge()], 20.0, |t| {
        let along = if t < 3.0 { -15.0 + 7.0 * t } else { 6.0 };
        let speed = if t < 3.0 { 7.0 } else { 0.0 };
        Some((along, 0.0, speed, 3))
    });
    assert_eq!(c.len(), 1, "{c:#?}");
    assert_eq!(c[0].outcome, Outcome::Stopped);
}

#[test]
fn gnss_dropout_is_bridged_by_dead_reckoning() {
    let v = 12.0;
    let (c, _) = run_track(&[demo_bridge()], 8.0, |t| {
        let along = -30.0 + v * t;
        // No usable fix from 5 m before the deck to 25 m past its start (under the truss).
        let fix = if (-5.0..25.0).contains(&along) { 0 } else { 3 };
        Some((along, 0.0, v, fix))
    });
    assert_eq!(c.len(), 1, "{c:#?}");
    let c = &c[0];
    assert_eq!(c.outcome, Outcome::Complete);
    assert!(c.gnss.poor_fixes >= 12, "{:?}", c.gnss);
    assert!(c.gnss.max_dead_reckoning_s > 1.2, "{:?}", c.gnss);
    let rear_exit = s(c.t_rear_exit_ns.expect("rear exit"));
    assert!((rear_exit - 47.0 / v).abs() < 5e-3, "{rear_exit}");
}

#[test]
fn losing_all_input_is_a_data_gap() {
    let v = 10.0;
    let (c, _) = run_track(&[demo_bridge()], 10.0, |t| {
        let along = -10.0 + v * t;
        (!(2.0..5.0).contains(&t)).then_some((along, 0.0, v, 3))
    });
    assert_eq!(c[0].outcome, Outcome::DataGap, "{c:#?}");
}

#[test]
fn two_bridges_close_together_are_both_crossed() {
    let first = demo_bridge();
    // A second 15 m deck on the same line, 10 m after the first ends.
    let start = first.point_along(25.0);
    let end = first.point_along(40.0);
    let second = BridgeEntry {
        id: "second".into(),
        name: "second".into(),
        span_m: 15.0,
        deck_start: start,
        deck_end: end,
        expected_f1_hz: Some(5.0),
        band_hz: None,
    };
    let v = 20.0;
    let (c, axles) = run_track(&[first, second], 6.0, |t| Some((-20.0 + v * t, 0.0, v, 3)));
    assert_eq!(axles, 8);
    let ids: Vec<_> = c
        .iter()
        .map(|x| (x.bridge_id.as_str(), x.outcome))
        .collect();
    assert_eq!(
        ids,
        vec![
            ("demo-15m", Outcome::Complete),
            ("second", Outcome::Complete)
        ]
    );
    let gap_s = s(c[1].t_front_enter_ns) - s(c[0].t_front_enter_ns);
    assert!((gap_s - 25.0 / v).abs() < 2e-3, "{gap_s}");
}
