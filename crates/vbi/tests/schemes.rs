//! Wilson-theta and Newmark average acceleration on a single DOF against the exact solution,
//! including their second-order convergence.

use driveby_vbi::Scheme;
use driveby_vbi::integrator::step_sdof;

const M: f64 = 2.0;
const K: f64 = 800.0; // w = 20 rad/s
const C: f64 = 1.6; // xi = 2 %
const F0: f64 = 50.0;
const OM: f64 = 13.0;

fn exact(t: f64) -> f64 {
    let w = (K / M).sqrt();
    let xi = C / (2.0 * (K * M).sqrt());
    let wd = w * (1.0 - xi * xi).sqrt();
    let f0 = F0 / M;
    let d = (w * w - OM * OM).powi(2) + (2.0 * xi * w * OM).powi(2);
    let qp = f0 * ((w * w - OM * OM) * (OM * t).sin() - 2.0 * xi * w * OM * (OM * t).cos()) / d;
    // Start from x0 = 0.01, v0 = 0.
    let qp0 = -f0 * 2.0 * xi * w * OM / d;
    let vp0 = f0 * OM * (w * w - OM * OM) / d;
    let a = 0.01 - qp0;
    let b = (0.0 - vp0 + xi * w * a) / wd;
    qp + (-xi * w * t).exp() * (a * (wd * t).cos() + b * (wd * t).sin())
}

fn max_error(scheme: Scheme, dt: f64) -> f64 {
    let steps = (2.0 / dt).round() as usize;
    let x = step_sdof(
        scheme,
        dt,
        (M, C, K),
        (0.01, 0.0),
        |t| F0 * (OM * t).sin(),
        steps,
    );
    x.iter()
        .enumerate()
        .map(|(n, xn)| (xn - exact(n as f64 * dt)).abs())
        .fold(0.0, f64::max)
}

#[test]
fn both_schemes_follow_the_exact_solution() {
    let amplitude = (0..2000)
        .map(|n| exact(n as f64 * 1e-3).abs())
        .fold(0.0, f64::max);
    for scheme in [Scheme::default(), Scheme::NewmarkAverage] {
        let rel = max_error(scheme, 1e-3) / amplitude;
        eprintln!("{scheme:?}: max error {rel:.2e} of the amplitude at w dt = 0.02");
        // Period error of both schemes is O((w dt)^2) = 4e-4 per cycle; six cycles accumulate.
        // Measured 6.3e-4 (Wilson-theta) and 2.6e-4 (Newmark).
        let tol = match scheme {
            Scheme::NewmarkAverage => 8e-4,
            _ => 1.5e-3,
        };
        assert!(rel < tol, "{scheme:?}: max error {rel:e} of the amplitude");
    }
}

#[test]
fn both_schemes_are_second_order() {
    for scheme in [Scheme::default(), Scheme::NewmarkAverage] {
        let e1 = max_error(scheme, 4e-3);
        let e2 = max_error(scheme, 2e-3);
        let order = (e1 / e2).log2();
        eprintln!("{scheme:?}: observed order {order:.3}");
        assert!(
            // Measured 1.998 (Wilson-theta) and 2.000 (Newmark).
            (1.99..2.01).contains(&order),
            "{scheme:?}: observed order {order:.2}"
        );
    }
}
