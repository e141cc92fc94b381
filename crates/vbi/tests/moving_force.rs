//! A constant force crossing a simply supported beam against Fryba's closed-form modal solution,
//! undamped and damped, during the crossing and in free vibration after it.

use driveby_vbi::{
    Bridge, BridgeConfig, DampingModel, RoadProfile, RunSpan, SolverSettings, SpeedProfile,
    VehicleBlock, damping::rayleigh_coefficients, run,
};
use std::f64::consts::PI;

const E: f64 = 3.5e10;
const MU: f64 = 28_125.0;
const J: f64 = 0.5273;
const L: f64 = 15.0;
const P: f64 = 100e3;

/// Response of one mode q'' + 2 xi w q' + w^2 q = f0 sin(Om t) from rest, and free vibration
/// after the force leaves at t_exit.
fn modal_response(w: f64, xi: f64, om: f64, f0: f64, t_exit: f64, t: f64) -> f64 {
    let wd = w * (1.0 - xi * xi).sqrt();
    let d = (w * w - om * om).powi(2) + (2.0 * xi * w * om).powi(2);
    let forced = |t: f64| -> (f64, f64) {
        let qp = f0 * ((w * w - om * om) * (om * t).sin() - 2.0 * xi * w * om * (om * t).cos()) / d;
        let vp =
            f0 * om * ((w * w - om * om) * (om * t).cos() + 2.0 * xi * w * om * (om * t).sin()) / d;
        let a = -f0 * (-2.0 * xi * w * om) / d;
        let b = (-(f0 * om * (w * w - om * om) / d) + xi * w * a) / wd;
        let e = (-xi * w * t).exp();
        let (c, s) = ((wd * t).cos(), (wd * t).sin());
        let qh = e * (a * c + b * s);
        let vh = e * (-xi * w * (a * c + b * s) + wd * (-a * s + b * c));
        (qp + qh, vp + vh)
    };
    if t <= t_exit {
        return forced(t).0;
    }
    let (q0, v0) = forced(t_exit);
    let tau = t - t_exit;
    let e = (-xi * w * tau).exp();
    e * (q0 * (wd * tau).cos() + (v0 + xi * w * q0) / wd * (wd * tau).sin())
}

fn fryba_midspan(t: f64, v: f64, xi_of: &dyn Fn(f64) -> f64) -> f64 {
    let t_exit = L / v;
    // Eight modes: the rest add under 2e-4 of the peak and are overdamped under 5 % Rayleigh.
    (1..=8)
        .map(|j| {
            let jf = j as f64;
            let w = (jf * PI / L).powi(2) * (E * J / MU).sqrt();
            let om = jf * PI * v / L;
            let q = modal_response(w, xi_of(w), om, 2.0 * P / (MU * L), t_exit, t);
            q * (jf * PI / 2.0).sin()
        })
        .sum::<f64>()
}

fn check(damping_percent: f64, speed: f64) -> (f64, f64) {
    let mut cfg = BridgeConfig::paper();
    cfg.damping.ratio_percent = damping_percent;
    cfg.damping.model = DampingModel::Rayleigh;
    let bridge = Bridge::build(&cfg).expect("bridge");
    let settings = SolverSettings::default();
    let span = RunSpan {
        x_start_front_m: 0.0,
        duration_s: L / speed + 1.0,
    };
    let out = run(
        &bridge,
        &VehicleBlock::moving_forces(&[(0.0, P)]),
        &RoadProfile::Smooth,
        SpeedProfile::constant(speed),
        span,
        &settings,
    )
    .expect("run");
    let w = &bridge.modes.circular_frequencies_rad_s;
    let (a, b) = rayleigh_coefficients(damping_percent / 100.0, w[0], w[1]);
    let xi_of = move |wj: f64| a / (2.0 * wj) + b * wj / 2.0;
    let peak = P * L.powi(3) / (48.0 * E * J);
    let (mut max_during, mut max_after) = (0.0_f64, 0.0_f64);
    for (t, got) in out.t_s.iter().zip(&out.midspan_disp_m) {
        // Up is positive in driveby, down in Fryba.
        let want = -fryba_midspan(*t, speed, &xi_of);
        assert!(
            got.is_finite() && want.is_finite(),
            "t = {t}: FE {got}, Fryba {want}"
        );
        let err = (got - want).abs() / peak;
        if *t <= L / speed {
            max_during = max_during.max(err);
        } else {
            max_after = max_after.max(err);
        }
    }
    (max_during, max_after)
}

#[test]
fn undamped_moving_force_matches_fryba() {
    let (during, after) = check(0.0, 20.0);
    eprintln!("undamped: max error {during:.2e} during, {after:.2e} after (of P L^3 / 48 E J)");
    // Measured 1.5e-3 during, 2.8e-3 after.
    assert!(
        during < 4e-3 && after < 5e-3,
        "errors {during:.2e} during, {after:.2e} after"
    );
}

#[test]
fn damped_moving_force_matches_fryba() {
    for (xi, v) in [(2.0, 20.0), (5.0, 28.0)] {
        let (during, after) = check(xi, v);
        eprintln!("xi {xi} %, {v} m/s: max error {during:.2e} during, {after:.2e} after");
        // Measured at most 5.4e-4 during, 7.4e-4 after.
        assert!(
            during < 2e-3 && after < 2e-3,
            "xi {xi} %: {during:.2e} during, {after:.2e} after"
        );
    }
}
