//! Vehicle models against closed forms (quarter-car eigenproblem, static axle loads) and a
//! sprung mass crossing against an independent modal solution of the same coupled problem.

use driveby_vbi::{
    Bridge, BridgeConfig, RoadProfile, RunSpan, SolverSettings, SpeedProfile, VehicleBlock,
    VehiclePreset, modal_analysis, run,
};
use std::f64::consts::PI;

#[test]
fn quarter_car_frequencies_solve_its_two_by_two_eigenproblem() {
    let model = VehiclePreset::Quarter.model().expect("preset");
    let m = model.matrices().expect("matrices");
    let modes = modal_analysis(&m.stiffness, &m.mass).expect("modes");
    let (ms, mu, ks, kt): (f64, f64, f64, f64) = (9300.0, 700.0, 400e3, 1750e3);
    // m_s m_u w^4 - (m_s (k_s + k_t) + m_u k_s) w^2 + k_s k_t = 0
    let (a, b, c) = (ms * mu, -(ms * (ks + kt) + mu * ks), ks * kt);
    let disc = (b * b - 4.0 * a * c).sqrt();
    let exact = [
        ((-b - disc) / (2.0 * a)).sqrt(),
        ((-b + disc) / (2.0 * a)).sqrt(),
    ];
    for (got, want) in modes.circular_frequencies_rad_s.iter().zip(exact) {
        assert!((got - want).abs() / want < 1e-10, "{got} vs {want} rad/s");
    }
    // Body bounce near 1 Hz, axle hop near 9 Hz: the range the paper's discussion assumes.
    let f = modes.frequencies_hz();
    assert!(
        (0.8..1.5).contains(&f[0]) && (8.0..11.0).contains(&f[1]),
        "{f:?}"
    );
}

#[test]
fn static_axle_loads_carry_the_whole_weight() {
    let truck = VehiclePreset::TruckTrailer.model().expect("preset");
    let m = truck.matrices().expect("matrices");
    // 30 t truck plus a 6.4 t trailer (5 t body, two 700 kg axles).
    let total: f64 = m.static_loads_n.iter().sum();
    assert!(
        (total - 36_400.0 * 9.81).abs() < 1e-6 * total,
        "total {total}"
    );
    // Trailer CG midway between its axles: each carries half its body plus its own axle.
    for i in [3, 4] {
        let want = (2500.0 + 700.0) * 9.81;
        assert!(
            (m.static_loads_n[i] - want).abs() < 1e-6 * want,
            "axle {}",
            i + 1
        );
    }
    // Truck body on three axles is statically indeterminate: the body settles as a plane,
    // d_i = d0 + theta x_i, onto suspensions in series with tyres already squeezed by their
    // unsprung weight u_i, so its share on axle i is k_i (d0 + theta x_i - u_i); force and
    // moment balance about the CG fix d0 and theta.
    let x = [0.0, 4.0, 5.3];
    let unsprung = [700.0, 1100.0, 1100.0];
    let (ks, kt) = ([400e3, 1000e3, 1000e3], [1750e3, 3500e3, 3500e3]);
    let k: Vec<f64> = (0..3).map(|i| ks[i] * kt[i] / (ks[i] + kt[i])).collect();
    let u: Vec<f64> = (0..3).map(|i| unsprung[i] * 9.81 / kt[i]).collect();
    let (w, xcg) = (27_100.0 * 9.81, 3.1);
    let sum = |f: &dyn Fn(usize) -> f64| (0..3).map(f).sum::<f64>();
    let (a11, a12, b1) = (
        sum(&|i| k[i]),
        sum(&|i| k[i] * x[i]),
        w + sum(&|i| k[i] * u[i]),
    );
    let a21 = sum(&|i| k[i] * (x[i] - xcg));
    let a22 = sum(&|i| k[i] * x[i] * (x[i] - xcg));
    let b2 = sum(&|i| k[i] * u[i] * (x[i] - xcg));
    let det = a11 * a22 - a12 * a21;
    let d0 = (b1 * a22 - a12 * b2) / det;
    let theta = (a11 * b2 - a21 * b1) / det;
    for i in 0..3 {
        let want = k[i] * (d0 + theta * x[i] - u[i]) + unsprung[i] * 9.81;
        let got = m.static_loads_n[i];
        assert!(
            (got - want).abs() < 1e-9 * want,
            "axle {}: {got} vs {want}",
            i + 1
        );
    }
    let pair = VehiclePreset::QuarterPair.model().expect("preset");
    for load in pair.matrices().expect("matrices").static_loads_n {
        assert!(
            (load - 98_100.0).abs() < 1e-6 * load,
            "quarter car load {load}"
        );
    }
}

/// Independent reference: the sprung mass on the beam's analytic modes, integrated with RK4.
fn sprung_mass_modal(speed: f64, x0: f64, duration: f64, dt: f64) -> Vec<(f64, f64, f64)> {
    let (e, mu, j, l): (f64, f64, f64, f64) = (3.5e10, 28_125.0, 0.5273, 15.0);
    let (mv, kv, cv, g): (f64, f64, f64, f64) = (10_000.0, 325.6e3, 10e3, 9.81);
    const N: usize = 10;
    let w: Vec<f64> = (1..=N)
        .map(|k| (k as f64 * PI / l).powi(2) * (e * j / mu).sqrt())
        .collect();
    let phi = |k: usize, x: f64| {
        if (0.0..=l).contains(&x) {
            ((k + 1) as f64 * PI * x / l).sin()
        } else {
            0.0
        }
    };
    // State: q[0..N], qd[0..N], y, yd.
    let deriv = |t: f64, s: &[f64]| -> Vec<f64> {
        let x = x0 + speed * t;
        let wc: f64 = (0..N).map(|k| s[k] * phi(k, x)).sum();
        let wcd: f64 = (0..N).map(|k| s[N + k] * phi(k, x)).sum();
        let (y, yd) = (s[2 * N], s[2 * N + 1]);
        let on = (0.0..=l).contains(&x);
        let force = mv * g + kv * (wc - y) + cv * (wcd - yd);
        let mut d = vec![0.0; 2 * N + 2];
        for k in 0..N {
            d[k] = s[N + k];
            d[N + k] = -w[k] * w[k] * s[k]
                - if on {
                    2.0 / (mu * l) * phi(k, x) * force
                } else {
                    0.0
                };
        }
        d[2 * N] = yd;
        d[2 * N + 1] = (kv * (wc - y) + cv * (wcd - yd)) / mv;
        d
    };
    let mut s = vec![0.0; 2 * N + 2];
    let steps = (duration / dt).round() as usize;
    let mut out = Vec::with_capacity(steps + 1);
    let mid = |s: &[f64]| (0..N).map(|k| s[k] * phi(k, l / 2.0)).sum::<f64>();
    out.push((mid(&s), s[2 * N], deriv(0.0, &s)[2 * N + 1]));
    for n in 0..steps {
        let t = n as f64 * dt;
        let k1 = deriv(t, &s);
        let s2: Vec<f64> = s.iter().zip(&k1).map(|(a, b)| a + 0.5 * dt * b).collect();
        let k2 = deriv(t + 0.5 * dt, &s2);
        let s3: Vec<f64> = s.iter().zip(&k2).map(|(a, b)| a + 0.5 * dt * b).collect();
        let k3 = deriv(t + 0.5 * dt, &s3);
        let s4: Vec<f64> = s.iter().zip(&k3).map(|(a, b)| a + dt * b).collect();
        let k4 = deriv(t + dt, &s4);
        for i in 0..s.len() {
            s[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        out.push((mid(&s), s[2 * N], deriv(t + dt, &s)[2 * N + 1]));
    }
    out
}

#[test]
fn sprung_mass_crossing_matches_an_independent_modal_solution() {
    let speed = 20.0;
    let (x0, duration) = (-2.0, 1.5);
    let bridge = Bridge::build(&BridgeConfig::paper()).expect("bridge");
    let model = VehiclePreset::Sprung.model().expect("preset");
    let fe = run(
        &bridge,
        &VehicleBlock::from_model(&model).expect("block"),
        &RoadProfile::Smooth,
        SpeedProfile::constant(speed),
        RunSpan {
            x_start_front_m: x0,
            duration_s: duration,
        },
        &SolverSettings::default(),
    )
    .expect("run");
    let sub = 20;
    let reference = sprung_mass_modal(speed, x0, duration, 1e-3 / sub as f64);
    let peak = |v: &[f64]| v.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
    let ref_mid: Vec<f64> = reference.iter().step_by(sub).map(|r| r.0).collect();
    let ref_a: Vec<f64> = reference.iter().step_by(sub).map(|r| r.2).collect();
    let err = |a: &[f64], b: &[f64]| {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max)
            / peak(b)
    };
    let e_mid = err(&fe.midspan_disp_m, &ref_mid);
    let e_a = err(&fe.axles[0].accel_mps2, &ref_a);
    eprintln!("sprung mass vs modal RK4: midspan {e_mid:.2e}, mass acceleration {e_a:.2e} of peak");
    // Measured 2.3e-3 and 9.8e-3.
    assert!(
        e_mid < 5e-3,
        "midspan deflection differs by {e_mid:.2e} of its peak"
    );
    assert!(
        e_a < 0.02,
        "mass acceleration differs by {e_a:.2e} of its peak"
    );
}
