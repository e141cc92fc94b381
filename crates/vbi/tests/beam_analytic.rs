//! The FE beam against closed forms: static deflection, natural frequencies, and the crack model
//! against the paper's Table 3 "expected" frequencies.

use driveby_vbi::{Bridge, BridgeConfig, Crack};
use nalgebra::DVector;

const E: f64 = 3.5e10;
const MU: f64 = 28_125.0;
const J: f64 = 0.5273;
const L: f64 = 15.0;

#[test]
fn static_midspan_deflection_is_p_l3_over_48_e_j() {
    let bridge = Bridge::build(&BridgeConfig::paper()).expect("paper bridge");
    let beam = &bridge.beam;
    let p = 100e3;
    let mut f = DVector::zeros(beam.dofs());
    let mid = beam.shape_at(L / 2.0);
    for k in 0..4 {
        f[mid.dofs[k]] -= mid.weights[k] * p;
    }
    let y = beam.stiffness.clone().cholesky().expect("SPD").solve(&f);
    let w = beam.deflection_at(&y, L / 2.0);
    let exact = -p * L.powi(3) / (48.0 * E * J);
    // Hermite elements reproduce the cubic static solution exactly at the nodes.
    assert!(((w - exact) / exact).abs() < 1e-9, "FE {w} vs {exact}");
}

#[test]
fn first_three_frequencies_match_the_analytic_series() {
    let bridge = Bridge::build(&BridgeConfig::paper()).expect("paper bridge");
    let f = bridge.frequencies_hz();
    for j in 1..=3 {
        let jf = j as f64;
        let exact = jf * jf * std::f64::consts::PI / (2.0 * L * L) * (E * J / MU).sqrt();
        let rel = (f[j - 1] - exact) / exact;
        eprintln!("mode {j}: FE above the analytic series by {rel:.2e}");
        // Consistent mass converges from above. Measured 4.2e-7, 6.8e-6, 3.4e-5 for modes 1-3.
        let tol = [2e-6, 2e-5, 1e-4][j - 1];
        assert!(
            (0.0..tol).contains(&rel),
            "mode {j}: FE {} vs {exact} ({rel:e})",
            f[j - 1]
        );
    }
    // The independent eigen-solve recorded in REFERENCE section 1.
    for (got, want) in f.iter().zip([5.6553, 22.621, 50.899]) {
        eprintln!(
            "{got} Hz vs eigen-solve {want}: {:.2e}",
            (got - want).abs() / want
        );
        // Measured at most 1.2e-5; the references are rounded to 5 digits (up to 2.2e-5).
        assert!((got - want).abs() / want < 5e-5, "{got} vs {want}");
    }
}

#[test]
fn span_table_gives_the_papers_beams() {
    for (span, f_min, f_max) in [(10.0, 7.0, 11.0), (20.0, 3.5, 5.0), (25.0, 3.0, 4.5)] {
        let f1 = Bridge::build(&BridgeConfig::for_span(span))
            .expect("tabulated span")
            .frequencies_hz()[0];
        assert!((f_min..f_max).contains(&f1), "{span} m: f1 = {f1}");
    }
    let err = Bridge::build(&BridgeConfig::for_span(40.0)).expect_err("no section for 40 m");
    assert!(err.to_string().contains("bridge.span_m"), "{err}");
}

#[test]
fn crack_model_meets_table_3_within_two_percent() {
    let expected = [5.65, 5.53, 5.40, 5.26, 5.11, 4.97];
    let mut last = f64::INFINITY;
    for (k, want) in expected.iter().enumerate() {
        let mut cfg = BridgeConfig::paper();
        let delta = k as f64 / 10.0;
        if k > 0 {
            // Crack location and beam depth are not in the paper: quarter span and a 1.1 m
            // deep beam meet Table 3 best (a scan over 3.5-7.5 m and 0.4-2 m; midspan with a
            // 0.6 m beam also stays within 1.2 %).
            cfg.cracks.push(Crack::paper(delta));
        }
        let f1 = Bridge::build(&cfg)
            .expect("cracked bridge")
            .frequencies_hz()[0];
        let rel = (f1 - want) / want;
        eprintln!("delta {delta}: {f1:.3} Hz vs Table 3 {want} Hz ({rel:+.2e})");
        // The paper's claim; measured at most 6.8e-3 (delta 0.3).
        assert!(
            rel.abs() < 0.02,
            "delta {delta}: {f1:.3} Hz vs Table 3 {want} Hz"
        );
        assert!(f1 < last, "frequency must fall as the crack deepens");
        last = f1;
    }
}

#[test]
fn damping_ratio_is_met_on_modes_one_and_two() {
    let mut cfg = BridgeConfig::paper();
    cfg.damping.ratio_percent = 3.0;
    let b = Bridge::build(&cfg).expect("damped bridge");
    for j in 0..2 {
        let phi = b.modes.shapes.column(j);
        let m = (phi.transpose() * &b.beam.mass * phi)[(0, 0)];
        let c = (phi.transpose() * &b.damping_matrix * phi)[(0, 0)];
        let xi = c / (2.0 * m * b.modes.circular_frequencies_rad_s[j]);
        assert!((xi - 0.03).abs() < 1e-9, "mode {}: xi = {xi}", j + 1);
    }
    cfg.damping.model = driveby_vbi::DampingModel::Hysteresis;
    let h = Bridge::build(&cfg).expect("hysteretic bridge");
    let phi = h.modes.shapes.column(0);
    let m = (phi.transpose() * &h.beam.mass * phi)[(0, 0)];
    let c = (phi.transpose() * &h.damping_matrix * phi)[(0, 0)];
    let xi1 = c / (2.0 * m * h.modes.circular_frequencies_rad_s[0]);
    assert!((xi1 - 0.03).abs() < 1e-9, "hysteresis mode 1: xi = {xi1}");
}
