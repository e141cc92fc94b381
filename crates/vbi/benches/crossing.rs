//! Benchmark of the simulator: one truck-trailer crossing (15 m bridge, 100 m approach, 20 m/s,
//! 1 kHz) and the paper's six-crossing damping sweep (quarter pair, 0-5 %).
//!
//! Run with `cargo bench -p driveby-vbi --bench crossing`. Prints the median and fastest of
//! repeated runs; the target for one crossing is 10 ms on one core.

use std::hint::black_box;
use std::time::{Duration, Instant};

use driveby_vbi::{Bridge, RoadProfile, Scenario, VehicleConfig, VehiclePreset};

fn time<T>(repeats: usize, mut f: impl FnMut() -> T) -> (Duration, Duration) {
    let mut samples: Vec<Duration> = (0..repeats)
        .map(|_| {
            let t = Instant::now();
            black_box(f());
            t.elapsed()
        })
        .collect();
    samples.sort();
    (samples[samples.len() / 2], samples[0])
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

fn main() -> Result<(), driveby_vbi::VbiError> {
    let scenario = Scenario::default_crossing()?;
    let (median, best) = time(30, || scenario.simulate(None));
    let sim = scenario.simulate(None)?;
    let steps = sim.crossing.len();
    println!(
        "truck-trailer crossing, everything (bridge, modes, road, settling, run): median {:.2} ms, best {:.2} ms, {steps} steps, {:.0}x real time",
        ms(median),
        ms(best),
        sim.crossing.t_s[steps - 1] / median.as_secs_f64()
    );
    let bridge = Bridge::build(&scenario.bridge)?;
    let vehicle = scenario.vehicle.resolve()?;
    let road = scenario.road_profile(vehicle.length_m(), None)?;
    let (median, best) = time(30, || scenario.simulate_with(&bridge, &vehicle, &road));
    println!(
        "truck-trailer crossing, stepping only (settling drive + coupled run): median {:.2} ms, best {:.2} ms",
        ms(median),
        ms(best)
    );
    let mut quiet = scenario.clone();
    quiet.solver.settle_s = Some(0.0);
    let (median, best) = time(30, || quiet.simulate_with(&bridge, &vehicle, &road));
    println!(
        "truck-trailer crossing, coupled run alone (no settling drive): median {:.2} ms, best {:.2} ms",
        ms(median),
        ms(best)
    );
    let smooth = RoadProfile::Smooth;
    let (median, _) = time(30, || quiet.simulate_with(&bridge, &vehicle, &smooth));
    println!(
        "  of which road evaluation (class A minus smooth): {:.2} ms",
        ms(time(30, || quiet.simulate_with(&bridge, &vehicle, &road)).0) - ms(median)
    );

    let mut sweep = scenario.clone();
    sweep.vehicle = VehicleConfig::preset(VehiclePreset::QuarterPair);
    let (median, best) = time(10, || {
        (0..=5)
            .map(|xi| {
                let mut s = sweep.clone();
                s.bridge.damping.ratio_percent = xi as f64;
                s.simulate(None).map(|r| r.crossing.len())
            })
            .collect::<Vec<_>>()
    });
    println!(
        "damping sweep, quarter pair, 0..5 % (six crossings, one core): median {:.2} ms, best {:.2} ms",
        ms(median),
        ms(best)
    );
    Ok(())
}
