//! Linearity and road cancellation with two identical quarter cars (the paper's checks), and
//! cross-checks of the coupled run: Newmark against Wilson-theta, variable speed.

use driveby_vbi::{
    Bridge, BridgeConfig, RoadClass, RoadProfile, RunSpan, Scenario, Scheme, SolverSettings,
    SpeedProfile, VehicleBlock, VehicleConfig, VehiclePreset, run,
};

fn rms(x: &[f64]) -> f64 {
    (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt()
}

fn road_a(seed: u64) -> RoadProfile {
    RoadProfile::iso8608(RoadClass::A, seed, -400.0, 100.0, &Default::default()).expect("road")
}

#[test]
fn difference_of_two_cars_is_one_car_driven_by_the_difference_of_their_inputs() {
    let mut cfg = BridgeConfig::paper();
    cfg.damping.ratio_percent = 2.0;
    let bridge = Bridge::build(&cfg).expect("bridge");
    let pair = VehicleBlock::from_model(&VehiclePreset::QuarterPair.model().expect("pair"))
        .expect("block");
    let motion = SpeedProfile::constant(20.0);
    // Both start quasi-static (no settling drive): by linearity their start states then also
    // differ by exactly the single car's.
    let settings = SolverSettings {
        settle_s: Some(0.0),
        ..Default::default()
    };
    let span = RunSpan {
        x_start_front_m: -20.0,
        duration_s: 2.8,
    };
    let both = run(&bridge, &pair, &road_a(5), motion, span, &settings).expect("pair run");
    let input = |i: usize| -> Vec<f64> {
        let a = &both.axles[i];
        a.road_m
            .iter()
            .zip(&a.bridge_defl_m)
            .map(|(r, w)| r + w)
            .collect()
    };
    let (e1, e2) = (input(0), input(1));
    // One car on a rigid road far from any bridge, whose profile is the input difference.
    let x_ref = -10_000.0;
    let profile = RoadProfile::Samples {
        x_m: both.t_s.iter().map(|t| x_ref + 20.0 * t).collect(),
        h_m: e1.iter().zip(&e2).map(|(a, b)| a - b).collect(),
    };
    let one =
        VehicleBlock::from_model(&VehiclePreset::Quarter.model().expect("car")).expect("block");
    let single = run(
        &bridge,
        &one,
        &profile,
        motion,
        RunSpan {
            x_start_front_m: x_ref,
            ..span
        },
        &settings,
    )
    .expect("single run");
    let diff: Vec<f64> = both.axles[0]
        .accel_mps2
        .iter()
        .zip(&both.axles[1].accel_mps2)
        .map(|(a, b)| a - b)
        .collect();
    let err: Vec<f64> = diff
        .iter()
        .zip(&single.axles[0].accel_mps2)
        .map(|(a, b)| a - b)
        .collect();
    // The first second holds the start transient of the initial velocity, which the single car
    // takes from its piecewise-linear input rather than the road's exact slope.
    let (tail_err, tail_diff) = (&err[1000..], &diff[1000..]);
    let rel = rms(tail_err) / rms(tail_diff);
    eprintln!("linearity: rms mismatch {rel:.2e} of the difference signal (bridge and after)");
    // Not exactly zero: the coupled solve imposes the bridge deflection at t + theta dt, the
    // single car sees its linear extrapolation from the step values.
    // Measured 2.3e-3.
    assert!(rel < 3e-3, "mismatch {rel:e}");
}

#[test]
fn on_a_stiff_bridge_the_time_shifted_difference_cancels_the_road() {
    let mut cfg = BridgeConfig::paper();
    cfg.youngs_modulus_pa = Some(3.5e14);
    cfg.damping.ratio_percent = 2.0;
    let bridge = Bridge::build(&cfg).expect("stiff bridge");
    let pair = VehicleBlock::from_model(&VehiclePreset::QuarterPair.model().expect("pair"))
        .expect("block");
    let span = RunSpan {
        x_start_front_m: -100.0,
        duration_s: 6.6,
    };
    let out = run(
        &bridge,
        &pair,
        &road_a(9),
        SpeedProfile::constant(20.0),
        span,
        &SolverSettings::default(),
    )
    .expect("run");
    // 2 m at 20 m/s is exactly 100 steps of 1 ms.
    let lag = 100;
    let on_bridge: Vec<usize> = (lag..out.len())
        .filter(|&k| (0.0..=17.0).contains(&out.x_front_m[k]))
        .collect();
    let front: Vec<f64> = on_bridge
        .iter()
        .map(|&k| out.axles[0].accel_mps2[k - lag])
        .collect();
    let diff: Vec<f64> = on_bridge
        .iter()
        .map(|&k| out.axles[1].accel_mps2[k] - out.axles[0].accel_mps2[k - lag])
        .collect();
    let rel = rms(&diff) / rms(&front);
    eprintln!("road cancellation on a stiff bridge: {rel:.2e} of one car's rms acceleration");
    // Measured 4.1e-6.
    assert!(rel < 2e-5, "residual {rel:e}");
    // And on the real bridge the difference is not small: the bridge is what remains.
    let real = Bridge::build(&BridgeConfig::paper()).expect("bridge");
    let out = run(
        &real,
        &pair,
        &road_a(9),
        SpeedProfile::constant(20.0),
        span,
        &SolverSettings::default(),
    )
    .expect("run");
    let diff: Vec<f64> = on_bridge
        .iter()
        .map(|&k| out.axles[1].accel_mps2[k] - out.axles[0].accel_mps2[k - lag])
        .collect();
    let bridge_part = rms(&diff) / rms(&front);
    eprintln!("real bridge: difference {bridge_part:.2e} of one car's rms acceleration");
    assert!(
        bridge_part > 20.0 * rel,
        "the bridge must stand out of the residual"
    );
}

fn truck_scenario(scheme: Scheme) -> Scenario {
    let mut s = Scenario::default_crossing().expect("default");
    s.vehicle = VehicleConfig::preset(VehiclePreset::TruckTrailer);
    s.road.approach_m = 20.0;
    s.solver.scheme = scheme;
    s
}

#[test]
fn newmark_and_wilson_agree_on_a_truck_trailer_crossing() {
    let w = truck_scenario(Scheme::default())
        .simulate(None)
        .expect("wilson")
        .crossing;
    let n = truck_scenario(Scheme::NewmarkAverage)
        .simulate(None)
        .expect("newmark")
        .crossing;
    for i in [3, 4] {
        let e: Vec<f64> = w.axles[i]
            .accel_mps2
            .iter()
            .zip(&n.axles[i].accel_mps2)
            .map(|(a, b)| a - b)
            .collect();
        let rel = rms(&e) / rms(&w.axles[i].accel_mps2);
        eprintln!("axle {}: Newmark vs Wilson rms difference {rel:.2e}", i + 1);
        // Measured 1.26e-2 (axle 4) and 1.82e-2 (axle 5).
        assert!(rel < 0.02, "axle {}: {rel:e}", i + 1);
    }
    let e: Vec<f64> = w
        .midspan_disp_m
        .iter()
        .zip(&n.midspan_disp_m)
        .map(|(a, b)| a - b)
        .collect();
    let rel = rms(&e) / rms(&w.midspan_disp_m);
    eprintln!("midspan: Newmark vs Wilson rms difference {rel:.2e}");
    // Measured 1.5e-4.
    assert!(rel < 5e-4, "midspan: {rel:e}");
}

#[test]
fn variable_speed_follows_its_profile_and_a_stop_is_an_error() {
    let mut s = truck_scenario(Scheme::default());
    s.motion = SpeedProfile {
        speed_mps: 22.0,
        accel_mps2: -2.0,
    };
    let c = s.simulate(None).expect("braking run").crossing;
    let k = c.len() - 1;
    let t = c.t_s[k];
    assert!((c.x_front_m[k] - (-20.0 + 22.0 * t - t * t)).abs() < 1e-9);
    assert!((c.speed_mps[k] - (22.0 - 2.0 * t)).abs() < 1e-9);
    assert!(
        (c.x_front_m[k] - (15.0 + 10.3)).abs() < 0.03,
        "ends when the last axle leaves"
    );
    s.motion = SpeedProfile {
        speed_mps: 5.0,
        accel_mps2: -2.0,
    };
    let err = s.simulate(None).expect_err("stops on the approach");
    assert!(err.to_string().contains("motion.accel_mps2"), "{err}");
}

#[test]
fn a_seed_fixes_the_crossing() {
    let mut s = truck_scenario(Scheme::default());
    s.noise.percent = 2.0;
    let a = s.simulate(None).expect("run").crossing;
    let b = s.simulate(None).expect("run").crossing;
    assert_eq!(a, b);
    s.seed = 2;
    let c = s.simulate(None).expect("run").crossing;
    assert_ne!(a.axles[3].accel_mps2, c.axles[3].accel_mps2);
}
