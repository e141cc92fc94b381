//! The road is anchored to the bridge: a scenario's ISO profile at a given distance from the
//! bridge entry is the same whatever the approach length, so a study that lengthens the
//! approach (to let the vehicle settle) measures the same road on the deck.

use driveby_vbi::{RoadClass, RoadSurface, Scenario};

fn heights(approach_m: f64, xs: &[f64]) -> Vec<f64> {
    let mut s = Scenario::default_crossing().expect("default scenario");
    s.road.class = RoadSurface::Iso(RoadClass::A);
    s.road.approach_m = approach_m;
    let vehicle = s.vehicle.resolve().expect("vehicle");
    let road = s.road_profile(vehicle.length_m(), None).expect("road");
    xs.iter().map(|&x| road.height(x)).collect()
}

#[test]
fn the_profile_near_and_on_the_bridge_does_not_depend_on_the_approach_length() {
    let span_m = Scenario::default_crossing()
        .expect("scenario")
        .bridge
        .span_m;
    // From 90 m before the entry (inside the shortest approach) to 20 m past the exit.
    let xs: Vec<f64> = (0..=((span_m + 110.0) * 20.0) as usize)
        .map(|k| -90.0 + k as f64 * 0.05)
        .collect();
    let short = heights(100.0, &xs);
    let rms = (short.iter().map(|h| h * h).sum::<f64>() / short.len() as f64).sqrt();
    assert!(rms > 1e-4, "a class A road, not a flat one: rms {rms} m");
    for approach_m in [20.0, 400.0] {
        let other = heights(approach_m, &xs);
        for ((x, a), b) in xs.iter().zip(&short).zip(&other) {
            if *x >= -approach_m {
                assert_eq!(a, b, "approach {approach_m} m, x = {x} m");
            }
        }
    }
}
