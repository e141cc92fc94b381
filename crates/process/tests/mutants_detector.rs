//! The crossing detector's rules pinned one by one, on exact fixes along decks laid out in
//! local metres (found by mutation testing of `detector.rs`; each test names the rule it
//! holds): whether a crossing is in progress and since when, which of two side-by-side decks a
//! crossing starts on (and a tie), a short stop on the deck, a crawl at exactly the stop speed,
//! the course ignored at walking pace, a fix returning behind a fast wheel speed's dead
//! reckoning, a course across the deck, fixes exactly `REACQUIRE_AFTER_S` apart, a trailer on
//! the corridor's edge, and a fix falling back by exactly the reverse tolerance.

use driveby_process::detector::{CrossingDetector, CrossingEvent, DetectorOutput, Outcome};
use driveby_wire::config::bridges::EARTH_RADIUS_M;
use driveby_wire::config::{AntennaOffset, BridgeEntry, DetectorConfig, LatLon};
use driveby_wire::gnss::GnssFix;

const SPACING_M: f64 = 2.0;

const ORIGIN: LatLon = LatLon {
    lat_deg: 52.0,
    lon_deg: 5.0,
};

/// A point `east_m`, `north_m` from the origin.
fn at(east_m: f64, north_m: f64) -> LatLon {
    LatLon {
        lat_deg: ORIGIN.lat_deg + (north_m / EARTH_RADIUS_M).to_degrees(),
        lon_deg: ORIGIN.lon_deg
            + (east_m / (EARTH_RADIUS_M * ORIGIN.lat_deg.to_radians().cos())).to_degrees(),
    }
}

/// A 15 m deck from `start` to `end` (east, north from the origin, m).
fn deck(id: &str, start: (f64, f64), end: (f64, f64)) -> BridgeEntry {
    BridgeEntry {
        id: id.into(),
        name: id.into(),
        span_m: 15.0,
        deck_start: at(start.0, start.1),
        deck_end: at(end.0, end.1),
        expected_f1_hz: Some(5.0),
        band_hz: None,
    }
}

/// A detector with the antenna on the front trailer axle (positions are the axle's).
fn detector(bridges: &[BridgeEntry]) -> CrossingDetector {
    let antenna = AntennaOffset {
        forward_m: 0.0,
        left_m: 0.0,
        up_m: 0.0,
    };
    CrossingDetector::new(bridges, SPACING_M, antenna, DetectorConfig::default())
}

/// Nanoseconds of `t_s` seconds into a run (runs start at 1 s).
fn ns(t_s: f64) -> u64 {
    (t_s * 1e9).round() as u64 + 1_000_000_000
}

/// One 50 ms step `k` of a drive: even steps are a 3D fix at (east, north) heading `heading`,
/// odd steps a wheel speed sample.
fn step(
    det: &mut CrossingDetector,
    k: usize,
    (east, north): (f64, f64),
    speed: f64,
    heading_deg: f64,
    out: &mut Vec<DetectorOutput>,
) {
    let t_ns = ns(k as f64 * 0.05);
    if k % 2 == 1 {
        det.push_speed(t_ns, speed, out);
        return;
    }
    let p = at(east, north);
    let fix = GnssFix {
        t_ns,
        lat_deg: p.lat_deg,
        lon_deg: p.lon_deg,
        speed_mps: speed,
        heading_deg,
        fix: 3,
        satellites: 12,
    };
    det.push_fix(&fix, out);
}

fn crossings(out: &[DetectorOutput]) -> Vec<CrossingEvent> {
    out.iter()
        .filter_map(|o| match o {
            DetectorOutput::Crossing(c) => Some(c.clone()),
            DetectorOutput::Axle(_) => None,
        })
        .collect()
}

/// East-bound at `north_m`, the front axle at `east(t)` with speed `speed(t)`, for
/// `duration_s`; every output, the stream finished at the end.
fn drive_east(
    bridges: &[BridgeEntry],
    north_m: f64,
    duration_s: f64,
    east: impl Fn(f64) -> f64,
    speed: impl Fn(f64) -> f64,
) -> Vec<DetectorOutput> {
    let mut det = detector(bridges);
    let mut out = Vec::new();
    for k in 0..(duration_s * 20.0).round() as usize {
        let t = k as f64 * 0.05;
        step(&mut det, k, (east(t), north_m), speed(t), 90.0, &mut out);
    }
    det.finish(ns(duration_s), &mut out);
    out
}

#[test]
fn in_crossing_holds_from_the_front_axles_entry_to_the_rear_axles_exit() {
    let bridge = deck("a", (0.0, 0.0), (15.0, 0.0));
    let mut det = detector(std::slice::from_ref(&bridge));
    let mut out = Vec::new();
    let v = 10.0;
    let mut seen = Vec::new();
    // From 20 m before the deck to 20 m past it: on it (front at 0 to rear at 17 m) 1.7 s.
    for k in 0..110 {
        let t = k as f64 * 0.05;
        let front = -20.0 + v * t;
        step(&mut det, k, (front, 0.0), v, 90.0, &mut out);
        seen.push((front, det.in_crossing(), det.earliest_active_ns()));
    }
    assert!(matches!(
        crossings(&out)[..],
        [CrossingEvent {
            outcome: Outcome::Complete,
            ..
        }]
    ));
    let t_enter = crossings(&out)[0].t_front_enter_ns;
    for (front, active, earliest) in seen {
        // Updates land every 0.5 m: the state changes at the first update past each edge.
        let on = (0.0..=17.0).contains(&front);
        if (0.25..16.75).contains(&front) {
            assert!(active, "front axle at {front} m: in a crossing");
            assert_eq!(earliest, Some(t_enter), "front axle at {front} m");
        } else if !on {
            assert!(!active, "front axle at {front} m: no crossing");
            assert_eq!(earliest, None, "front axle at {front} m");
        }
    }
}

/// Two parallel east-bound decks 4 m apart, the second `offset_m` further west, driven 1 m
/// from the second deck's centreline: a crossing starts on the first deck only if, when the
/// front axle reaches it, the trailer is no longer on the second (its progress there is past
/// the second deck's end plus the axle spacing).
fn first_deck_crossed(offset_m: f64) -> bool {
    let a = deck("a", (0.0, 0.0), (15.0, 0.0));
    let b = deck("b", (-offset_m, 4.0), (15.0 - offset_m, 4.0));
    let v = 10.0;
    let out = drive_east(&[a, b], 3.0, 8.0, |t| -offset_m - 20.0 + v * t, |_| v);
    let c = crossings(&out);
    assert!(
        c.iter()
            .any(|c| c.bridge_id == "b" && c.outcome == Outcome::Complete),
        "the nearer deck is crossed: {c:#?}"
    );
    c.iter().any(|c| c.bridge_id == "a")
}

#[test]
fn a_nearer_deck_shadows_another_while_the_trailer_is_on_it() {
    // At the first deck's start the trailer is 14 m along the second: its rear axle is still
    // on that deck, which holds it, so no crossing of the first deck starts.
    assert!(!first_deck_crossed(14.0));
    // 20 m along, it has left the second deck (15 m + 2 m axle spacing): the first deck's
    // crossing starts.
    assert!(first_deck_crossed(20.0));
}

#[test]
fn a_short_stop_on_the_deck_is_not_a_stopped_crossing() {
    let bridge = deck("a", (0.0, 0.0), (15.0, 0.0));
    // 10 m/s to 6 m onto the deck (t = 2 s), standing 2 s there (below max_stop_s = 5 s),
    // then 10 m/s on.
    let east = |t: f64| {
        if t < 2.0 {
            -14.0 + 10.0 * t
        } else if t < 4.0 {
            6.0
        } else {
            6.0 + 10.0 * (t - 4.0)
        }
    };
    let speed = |t: f64| if (2.0..4.0).contains(&t) { 0.0 } else { 10.0 };
    let out = drive_east(&[bridge], 0.0, 7.0, east, speed);
    let c = crossings(&out);
    assert_eq!(c.len(), 1, "{c:#?}");
    assert_eq!(c[0].outcome, Outcome::Complete, "{c:#?}");
}

#[test]
fn crawling_at_exactly_the_stop_speed_is_moving() {
    let bridge = deck("a", (0.0, 0.0), (15.0, 0.0));
    let crawl = DetectorConfig::default().stop_speed_mps;
    // 5 m/s to 2 m before the deck (a course the fixes' heading gives), then 0.5 m/s, the stop
    // speed itself, to past its end: 38 s on the deck, far longer than max_stop_s.
    let east = |t: f64| {
        if t < 1.6 {
            -10.0 + 5.0 * t
        } else {
            -2.0 + crawl * (t - 1.6)
        }
    };
    let speed = |t: f64| if t < 1.6 { 5.0 } else { crawl };
    let out = drive_east(&[bridge], 0.0, 42.0, east, speed);
    let c = crossings(&out);
    assert_eq!(c.len(), 1, "{c:#?}");
    assert_eq!(c[0].outcome, Outcome::Complete, "{c:#?}");
}

#[test]
fn a_fix_returning_behind_a_fast_wheel_speed_restarts_the_progress_from_itself() {
    // A 40 m deck at 10 m/s. The fixes drop out for 1 s from 5 m onto it, while the wheel
    // speed reads 15 m/s: the dead reckoning (15.25 m from the last fix) runs 4.25 m ahead of
    // the truth. The returning fix may fall behind by the tolerance (1 m) + the GNSS error (3 m)
    // + 5 % of the distance dead-reckoned, 4.76 m, so it is no reversal (a bound of 1 m + 3 m,
    // or one that did not grow with the distance, would call it one); and from then on the
    // progress is the fix's, so the next fixes, each 1 m further but still behind the
    // dead-reckoned furthest point, are no reversal either.
    let bridge = deck("a", (0.0, 0.0), (40.0, 0.0));
    let mut det = detector(std::slice::from_ref(&bridge));
    let mut out = Vec::new();
    // Fixes and unusable ones pushed while a crossing was in progress.
    let (mut fixes, mut poor) = (0u32, 0u32);
    for k in 0..120 {
        let t = k as f64 * 0.05;
        let front = -10.0 + 10.0 * t;
        let dropout = (5.0..15.0).contains(&front);
        let t_ns = ns(t);
        if k % 2 == 0 && det.in_crossing() {
            fixes += 1;
            poor += u32::from(dropout);
        }
        if k % 2 == 1 {
            det.push_speed(t_ns, if front > 5.0 { 15.0 } else { 10.0 }, &mut out);
            continue;
        }
        let p = at(front, 0.0);
        let fix = GnssFix {
            t_ns,
            lat_deg: p.lat_deg,
            lon_deg: p.lon_deg,
            speed_mps: 10.0,
            heading_deg: 90.0,
            fix: if dropout { 0 } else { 3 },
            satellites: 12,
        };
        det.push_fix(&fix, &mut out);
    }
    det.finish(ns(6.0), &mut out);
    let c = crossings(&out);
    assert_eq!(c.len(), 1, "{c:#?}");
    assert_eq!(c[0].outcome, Outcome::Complete, "{c:#?}");
    // The fixes at 1 m to 42 m (the first after the front axle's entry at 0 m, to the one the
    // rear axle leaves at), the ten at 5 m to 14 m unusable.
    assert_eq!(
        (poor, fixes),
        (10, 42),
        "the crossing's fixes (the test's own count)"
    );
    assert_eq!(
        (c[0].gnss.poor_fixes, c[0].gnss.fixes),
        (poor, fixes),
        "{:?}",
        c[0].gnss
    );
    // Dead reckoned from the last fix before the dropout (front at 4 m, 1.4 s) to the last
    // speed sample before the fix returned (2.45 s).
    let dr = c[0].gnss.max_dead_reckoning_s;
    assert!((dr - 1.05).abs() < 1e-6, "{:?}", c[0].gnss);
    // The rear axle leaves at the true 42 m, 5.2 s in, to the fix interval.
    let rear_exit = (c[0].t_rear_exit_ns.expect("rear exit") - ns(0.0)) as f64 * 1e-9;
    assert!((rear_exit - 5.2).abs() < 0.1, "{rear_exit}");
}

#[test]
fn two_decks_equally_near_are_both_crossed() {
    // The same deck listed twice (as two bridge entries for one structure would be): the
    // trailer is exactly as near to each, so neither shadows the other.
    let a = deck("a", (0.0, 0.0), (15.0, 0.0));
    let b = BridgeEntry {
        id: "b".into(),
        ..a.clone()
    };
    let v = 10.0;
    let out = drive_east(&[a, b], 1.0, 5.0, |t| -20.0 + v * t, |_| v);
    let got: Vec<_> = crossings(&out)
        .iter()
        .map(|c| (c.bridge_id.clone(), c.outcome))
        .collect();
    assert_eq!(
        got,
        vec![
            ("a".to_owned(), Outcome::Complete),
            ("b".to_owned(), Outcome::Complete)
        ]
    );
}

#[test]
fn the_course_at_1_m_s_or_slower_is_ignored() {
    // A receiver's course over ground is noise at walking pace: from 2 m onto the deck the
    // trailer rolls on at exactly 1 m/s with the course reading backwards. Only a course at
    // more than 1 m/s counts, so this is no reversal.
    let bridge = deck("a", (0.0, 0.0), (15.0, 0.0));
    let mut det = detector(std::slice::from_ref(&bridge));
    let mut out = Vec::new();
    for k in 0..(25.0_f64 * 20.0) as usize {
        let t = k as f64 * 0.05;
        let (front, speed) = if t < 2.4 {
            (-10.0 + 5.0 * t, 5.0)
        } else {
            (2.0 + (t - 2.4), 1.0)
        };
        let heading = if speed > 1.0 { 90.0 } else { 270.0 };
        step(&mut det, k, (front, 0.0), speed, heading, &mut out);
    }
    det.finish(ns(25.0), &mut out);
    let c = crossings(&out);
    assert_eq!(c.len(), 1, "{c:#?}");
    assert_eq!(c[0].outcome, Outcome::Complete, "{c:#?}");
}

#[test]
fn a_crossing_is_stopped_at_the_first_update_past_max_stop_s() {
    let bridge = deck("a", (0.0, 0.0), (15.0, 0.0));
    let mut det = detector(std::slice::from_ref(&bridge));
    let mut out = Vec::new();
    // 10 m/s to 6 m onto the deck at step 40 (2 s), standing from then on.
    for k in 0..200 {
        let (front, speed) = if k < 40 {
            (-14.0 + 0.5 * k as f64, 10.0)
        } else {
            (6.0, 0.0)
        };
        step(&mut det, k, (front, 0.0), speed, 90.0, &mut out);
    }
    let c = crossings(&out);
    assert_eq!(c.len(), 1, "{c:#?}");
    assert_eq!(c[0].outcome, Outcome::Stopped, "{c:#?}");
    // Standing since 2 s: exactly max_stop_s (5 s) later is not more than it; the next update,
    // 50 ms on, is.
    assert_eq!(c[0].t_end_ns, ns(7.05), "{c:#?}");
}

#[test]
fn rolling_back_slowly_is_reversed_by_the_fixes_alone() {
    // Forward to 6 m onto the deck, then rolling back at 0.8 m/s (above the stop speed, below
    // the 1 m/s a course counts at; the wheel speed, a magnitude, says nothing of direction):
    // only the fixes falling back by more than reverse_tolerance_m (1 m), two in a row, show it.
    let bridge = deck("a", (0.0, 0.0), (15.0, 0.0));
    let east = |t: f64| {
        if t < 2.0 {
            -14.0 + 10.0 * t
        } else {
            6.0 - 0.8 * (t - 2.0)
        }
    };
    let speed = |t: f64| if t < 2.0 { 10.0 } else { 0.8 };
    let out = drive_east(&[bridge], 0.0, 6.0, east, speed);
    let c = crossings(&out);
    assert_eq!(c.len(), 1, "{c:#?}");
    assert_eq!(c[0].outcome, Outcome::Reversed, "{c:#?}");
    // 1 m back takes 1.25 s; the second fix behind follows 0.1 s later.
    let t_end = (c[0].t_end_ns - ns(0.0)) as f64 * 1e-9;
    assert!((3.25..3.6).contains(&t_end), "{t_end}");
}

#[test]
fn the_antennas_lateral_offset_is_taken_off_either_way_round() {
    // The axle 7 m to the trailer's left of the centreline (inside the 8 m corridor), the
    // antenna 2 m further left (9 m: outside it on its own). East-bound the trailer's left is
    // north; west-bound it is south.
    let bridge = deck("a", (0.0, 0.0), (15.0, 0.0));
    let antenna = AntennaOffset {
        forward_m: 0.0,
        left_m: 2.0,
        up_m: 0.0,
    };
    for (heading, sign) in [(90.0, 1.0), (270.0, -1.0)] {
        let mut det = CrossingDetector::new(
            std::slice::from_ref(&bridge),
            SPACING_M,
            antenna,
            DetectorConfig::default(),
        );
        let mut out = Vec::new();
        for k in 0..100 {
            // From 20 m before the deck end it drives onto, at 10 m/s.
            let d = -20.0 + 0.5 * k as f64;
            let east = if sign > 0.0 { d } else { 15.0 - d };
            step(&mut det, k, (east, sign * 9.0), 10.0, heading, &mut out);
        }
        let c = crossings(&out);
        assert_eq!(c.len(), 1, "heading {heading}: {c:#?}");
        assert_eq!(
            (c[0].outcome, c[0].direction),
            (Outcome::Complete, sign as i8),
            "heading {heading}: {c:#?}"
        );
    }
}

#[test]
fn a_first_fix_exactly_on_the_deck_start_is_joined_late_and_nothing_more() {
    // The first position is the deck start itself (progress exactly 0): the crossing began
    // unseen, so it is joined late; the next fixes, from 0 on, start no crossing of their own.
    let bridge = deck("a", (0.0, 0.0), (15.0, 0.0));
    let out = drive_east(&[bridge], 0.0, 3.0, |t| 10.0 * t, |_| 10.0);
    let got: Vec<_> = crossings(&out).iter().map(|c| c.outcome).collect();
    assert_eq!(got, vec![Outcome::JoinedLate]);
    assert!(
        !out.iter().any(|o| matches!(o, DetectorOutput::Axle(_))),
        "no axle edges: {out:#?}"
    );
}

#[test]
fn the_reacquire_bound_grows_with_the_distance_dead_reckoned_not_the_samples() {
    // An 80 m deck at 25 m/s; no fix from 5 m to 30 m onto it (1 s) while the wheel speed
    // reads 32 m/s: 32.9 m dead-reckoned over eleven speed samples, 5.4 m ahead of the truth.
    // The bound, 1 m + 3 m + 5 % of 32.9 m = 5.645 m, forgives it; a bound grown by the number
    // of samples (5 % of about 14) would not.
    let bridge = deck("a", (0.0, 0.0), (80.0, 0.0));
    let mut det = detector(std::slice::from_ref(&bridge));
    let mut out = Vec::new();
    for k in 0..90 {
        let t = k as f64 * 0.05;
        let front = -10.0 + 25.0 * t;
        if k % 2 == 1 {
            let wheel = if front > 5.0 { 32.0 } else { 25.0 };
            det.push_speed(ns(t), wheel, &mut out);
            continue;
        }
        let p = at(front, 0.0);
        let fix = GnssFix {
            t_ns: ns(t),
            lat_deg: p.lat_deg,
            lon_deg: p.lon_deg,
            speed_mps: 25.0,
            heading_deg: 90.0,
            fix: if (5.0..30.0).contains(&front) { 0 } else { 3 },
            satellites: 12,
        };
        det.push_fix(&fix, &mut out);
    }
    det.finish(ns(4.5), &mut out);
    let c = crossings(&out);
    assert_eq!(c.len(), 1, "{c:#?}");
    assert_eq!(c[0].outcome, Outcome::Complete, "{c:#?}");
}

#[test]
fn a_silence_of_max_gap_s_is_bridged_and_a_longer_one_is_a_gap() {
    let bridge = deck("a", (0.0, 0.0), (40.0, 0.0));
    let cfg = DetectorConfig::default();
    let run = |silent_steps: usize| {
        let mut det = detector(std::slice::from_ref(&bridge));
        let mut out = Vec::new();
        // 10 m/s; from 5 m onto the deck (step 30) nothing for `silent_steps` steps of 50 ms.
        for k in (0..120).filter(|&k| k <= 30 || k > 30 + silent_steps) {
            let front = -10.0 + 0.5 * k as f64;
            step(&mut det, k, (front, 0.0), 10.0, 90.0, &mut out);
        }
        det.finish(ns(6.0), &mut out);
        crossings(&out)
    };
    // Updates 2 s apart (steps 30 and 70): exactly max_gap_s, bridged.
    assert_eq!(cfg.max_gap_s, 2.0);
    let c = run(39);
    assert_eq!(c.len(), 1, "{c:#?}");
    assert_eq!(c[0].outcome, Outcome::Complete, "{c:#?}");
    // 2.05 s apart: a data gap.
    let c = run(40);
    assert_eq!(
        c.first().map(|c| c.outcome),
        Some(Outcome::DataGap),
        "{c:#?}"
    );
}

#[test]
fn joining_late_needs_an_axle_still_on_the_deck() {
    let bridge = deck("a", (0.0, 0.0), (15.0, 0.0));
    let first_at = |m: f64| {
        let out = drive_east(
            std::slice::from_ref(&bridge),
            0.0,
            1.0,
            |t| m + 10.0 * t,
            |_| 10.0,
        );
        crossings(&out)
            .iter()
            .map(|c| c.outcome)
            .collect::<Vec<_>>()
    };
    // First seen with the front axle 16 m along: the rear axle (2 m behind) is still on the
    // 15 m deck.
    assert_eq!(first_at(16.0), vec![Outcome::JoinedLate]);
    // 20 m along, both axles are off it: nothing to report.
    assert_eq!(first_at(20.0), vec![]);
}

#[test]
fn a_negative_wheel_speed_is_ignored() {
    // Good fixes at 10 m/s, every wheel speed sample negative (a sign error upstream): the
    // samples carry nothing, so the edges are the fixes' own, interpolated to the true times.
    let bridge = deck("a", (0.0, 0.0), (15.0, 0.0));
    let mut det = detector(std::slice::from_ref(&bridge));
    let mut out = Vec::new();
    for k in 0..80 {
        let front = -10.05 + 0.5 * k as f64;
        let speed = if k % 2 == 1 { -10.0 } else { 10.0 };
        step(&mut det, k, (front, 0.0), speed, 90.0, &mut out);
    }
    let c = crossings(&out);
    assert_eq!(c.len(), 1, "{c:#?}");
    assert_eq!(c[0].outcome, Outcome::Complete, "{c:#?}");
    // Front in at 10.05 m / 10 m/s, rear out 17 m later.
    let s = |t_ns: u64| (t_ns - ns(0.0)) as f64 * 1e-9;
    let front_in = s(c[0].t_front_enter_ns);
    let rear_out = s(c[0].t_rear_exit_ns.expect("rear exit"));
    assert!((front_in - 1.005).abs() < 1e-4, "{front_in}");
    assert!((rear_out - 2.705).abs() < 1e-4, "{rear_out}");
}

#[test]
fn a_course_across_the_deck_is_neither_way_along_it() {
    // One fix on the deck whose course is `off_deg` off the deck's (a heading glitch while
    // driving east at 10 m/s). The tolerance is 45 deg either side of each way along the
    // deck: a course more than 45 deg off both (across the deck) says nothing of the
    // direction, so the crossing goes on; one within 45 deg of the reverse turns it round.
    let bridge = deck("a", (0.0, 0.0), (15.0, 0.0));
    assert_eq!(DetectorConfig::default().heading_tolerance_deg, 45.0);
    let outcome = |off_deg: f64| {
        let mut det = detector(std::slice::from_ref(&bridge));
        let mut out = Vec::new();
        for k in 0..100 {
            let front = -20.0 + 0.5 * k as f64;
            // Step 50: a fix 5 m onto the deck.
            let heading = if k == 50 { 90.0 + off_deg } else { 90.0 };
            step(&mut det, k, (front, 0.0), 10.0, heading, &mut out);
        }
        det.finish(ns(5.0), &mut out);
        crossings(&out)
            .iter()
            .map(|c| c.outcome)
            .collect::<Vec<_>>()
    };
    for off_deg in [44.0, 46.0, 90.0, -90.0, 134.0, -134.0] {
        assert_eq!(
            outcome(off_deg),
            vec![Outcome::Complete],
            "{off_deg} deg off"
        );
    }
    for off_deg in [136.0, 180.0, -136.0] {
        assert_eq!(
            outcome(off_deg),
            vec![Outcome::Reversed],
            "{off_deg} deg off"
        );
    }
}

#[test]
fn fixes_exactly_reacquire_after_s_apart_are_no_reacquisition() {
    // A 2 Hz receiver stamps its fixes on whole epochs, exactly 0.5 s (REACQUIRE_AFTER_S)
    // apart: that is not "more than" it, so its fixes get no reacquire slack. Forward at
    // 10 m/s to 6 m onto the deck (at 2 s), then rolling back at 0.8 m/s, wheel speed every
    // 0.1 s between the fixes: the fixes at 2.5 s (5.6 m), 3.0 s (5.2 m) and 3.5 s (4.8 m)
    // against the furthest progress, 6.32 m (dead-reckoned to 2.4 s), are 0.72 m, 1.12 m and
    // 1.52 m behind; the last two are beyond the 1 m tolerance, so the crossing is reversed at
    // 3.5 s. With the 3 m slack of a reacquired fix it would go on to the end.
    let bridge = deck("a", (0.0, 0.0), (15.0, 0.0));
    let mut det = detector(std::slice::from_ref(&bridge));
    let mut out = Vec::new();
    let front = |t: f64| {
        if t < 2.0 {
            -14.0 + 10.0 * t
        } else {
            6.0 - 0.8 * (t - 2.0)
        }
    };
    let speed = |t: f64| if t < 2.0 { 10.0 } else { 0.8 };
    for k in 0..60 {
        let t = k as f64 * 0.1;
        let t_ns = ns(t);
        if k % 5 != 0 {
            det.push_speed(t_ns, speed(t), &mut out);
            continue;
        }
        let p = at(front(t), 0.0);
        let fix = GnssFix {
            t_ns,
            lat_deg: p.lat_deg,
            lon_deg: p.lon_deg,
            speed_mps: speed(t),
            heading_deg: 90.0,
            fix: 3,
            satellites: 12,
        };
        det.push_fix(&fix, &mut out);
    }
    det.finish(ns(6.0), &mut out);
    let c = crossings(&out);
    assert_eq!(c.len(), 1, "{c:#?}");
    assert_eq!(c[0].outcome, Outcome::Reversed, "{c:#?}");
    assert_eq!(c[0].t_end_ns, ns(3.5), "{c:#?}");
}

#[test]
fn a_trailer_exactly_on_the_corridors_edge_is_on_the_deck() {
    // Driving east 3 m north of a due-east deck's centreline: every fix is the same distance
    // left of it (the deck's own projection). With the corridor's half width exactly that
    // distance ("the largest distance that still counts as on it") the crossing is made; with
    // a half width a micrometre smaller, the trailer is beside the deck and nothing is made.
    let bridge = deck("a", (0.0, 0.0), (15.0, 0.0));
    let left = bridge.position(at(0.0, 3.0)).left_m;
    assert!((left - 3.0).abs() < 1e-6, "{left}");
    let run = |corridor_half_width_m: f64| {
        let cfg = DetectorConfig {
            corridor_half_width_m,
            ..DetectorConfig::default()
        };
        let antenna = AntennaOffset {
            forward_m: 0.0,
            left_m: 0.0,
            up_m: 0.0,
        };
        let mut det = CrossingDetector::new(std::slice::from_ref(&bridge), SPACING_M, antenna, cfg);
        let mut out = Vec::new();
        for k in 0..100 {
            step(
                &mut det,
                k,
                (-20.0 + 0.5 * k as f64, 3.0),
                10.0,
                90.0,
                &mut out,
            );
        }
        det.finish(ns(5.0), &mut out);
        crossings(&out)
            .iter()
            .map(|c| c.outcome)
            .collect::<Vec<_>>()
    };
    assert_eq!(run(left), vec![Outcome::Complete]);
    assert_eq!(run(left - 1e-6), vec![]);
}

#[test]
fn falling_back_by_exactly_the_reverse_tolerance_is_no_reversal() {
    // A crossing "is reversed when two fixes in a row fall back by more than
    // reverse_tolerance_m" (1 m). On the deck, fixes 0.1 s apart keep returning to the same
    // point 5 m along while the wheel speed sample between them (10 m/s over 0.1 s) carries
    // the progress exactly 1 m further: each fix is then exactly the tolerance behind the
    // furthest progress, never more, so after five of them the trailer drives on and the
    // crossing completes.
    let bridge = deck("a", (0.0, 0.0), (15.0, 0.0));
    let mut det = detector(std::slice::from_ref(&bridge));
    let mut out = Vec::new();
    let fix_at = |t_ns: u64, east: f64| {
        let p = at(east, 0.0);
        GnssFix {
            t_ns,
            lat_deg: p.lat_deg,
            lon_deg: p.lon_deg,
            speed_mps: 10.0,
            heading_deg: 90.0,
            fix: 3,
            satellites: 12,
        }
    };
    // Every 0.1 s (exact in ns): a fix, then a wheel speed sample 0.1 s later, alternately.
    let mut t_ns = ns(0.0);
    let mut tick = |det: &mut CrossingDetector, east: Option<f64>, out: &mut Vec<_>| {
        match east {
            Some(e) => det.push_fix(&fix_at(t_ns, e), out),
            None => det.push_speed(t_ns, 10.0, out),
        }
        t_ns += 100_000_000;
    };
    // Up to 5 m along, a fix every metre (every other tick a speed sample).
    for m in -6..=5 {
        tick(&mut det, Some(f64::from(m)), &mut out);
        tick(&mut det, None, &mut out);
    }
    // Five fixes back at 5 m, each after a speed sample that carried the progress to 6 m.
    for _ in 0..5 {
        tick(&mut det, Some(5.0), &mut out);
        tick(&mut det, None, &mut out);
    }
    assert!(det.in_crossing(), "{out:#?}");
    for m in 7..=25 {
        tick(&mut det, Some(f64::from(m)), &mut out);
        tick(&mut det, None, &mut out);
    }
    let c = crossings(&out);
    assert_eq!(c.len(), 1, "{c:#?}");
    assert_eq!(c[0].outcome, Outcome::Complete, "{c:#?}");
}
