//! ISO 8608 profiles: variance, PSD level and slope per class, determinism; CSV profiles.

use driveby_vbi::road::ISO_N0;
use driveby_vbi::{IsoSynthesis, RoadClass, RoadProfile};

fn grid(class: RoadClass, seed: u64) -> (Vec<f64>, f64, f64) {
    match RoadProfile::iso8608(class, seed, 0.0, 100.0, &IsoSynthesis::default()).expect("road") {
        RoadProfile::Grid {
            heights_m,
            step_m,
            variance_m2,
            ..
        } => (heights_m, step_m, variance_m2),
        other => panic!("expected a grid, got {other:?}"),
    }
}

#[test]
fn variance_equals_the_sum_of_gd_dn() {
    for class in [RoadClass::A, RoadClass::B, RoadClass::C] {
        let (h, dx, var) = grid(class, 3);
        let n = h.len() as f64;
        let mean = h.iter().sum::<f64>() / n;
        let sample = h.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n;
        // Measured 2.6e-15 (rounding).
        assert!(
            (sample - var).abs() < 1e-14 * var,
            "{class:?}: {sample} vs {var}"
        );
        // Analytic: the integral of Gd(n0) (n / n0)^-2 over the synthesised bins' cells.
        let period = h.len() as f64 * dx;
        let (first, last) = ((0.01 * period).ceil(), (4.0 * period).floor());
        let (na, nb) = ((first - 0.5) / period, (last + 0.5) / period);
        let gd = class.gd_n0_m3();
        let analytic = gd * ISO_N0 * ISO_N0 * (1.0 / na - 1.0 / nb);
        eprintln!(
            "{class:?}: sample vs stated variance {:.2e}, stated vs analytic {:.2e}",
            (sample - var).abs() / var,
            (var - analytic).abs() / analytic
        );
        // Measured 7.6e-4 for every class.
        assert!(
            (var - analytic).abs() < 2e-3 * analytic,
            "{class:?}: {var} vs {analytic}"
        );
    }
}

#[test]
fn displacement_psd_has_the_class_level_and_slope_minus_two() {
    // The synthesis puts one exact-amplitude cosine on every periodogram bin of its period, so
    // the one-sided periodogram equals Gd(n) bin for bin, up to rounding.
    let (h, dx, _) = grid(RoadClass::B, 0);
    let n = h.len();
    let length = n as f64 * dx;
    let fft = realfft::RealFftPlanner::<f64>::new().plan_fft_forward(n);
    let mut input = h.clone();
    let mut spec = fft.make_output_vec();
    fft.process(&mut input, &mut spec).expect("fft");
    let gd = RoadClass::B.gd_n0_m3();
    let (mut sx, mut sy, mut sxx, mut sxy, mut m) = (0.0, 0.0, 0.0, 0.0, 0.0);
    let mut worst = 0.0f64;
    for (k, c) in spec.iter().enumerate().skip(1) {
        let nk = k as f64 / length;
        if !(0.02..=3.9).contains(&nk) {
            continue;
        }
        let psd = 2.0 * c.norm_sqr() * dx * dx / length;
        let want = gd * (nk / ISO_N0).powi(-2);
        worst = worst.max((psd / want - 1.0).abs());
        // Measured at most 2.6e-14 (rounding).
        assert!(
            (psd / want - 1.0).abs() < 1e-13,
            "n = {nk}: {psd:e} vs {want:e}"
        );
        let (x, y) = (nk.ln(), psd.ln());
        sx += x;
        sy += y;
        sxx += x * x;
        sxy += x * y;
        m += 1.0;
    }
    let slope = (m * sxy - sx * sy) / (m * sxx - sx * sx);
    eprintln!("periodogram vs Gd: worst {worst:.2e}; slope {slope} ");
    // Measured 4.4e-16 off -2 (rounding).
    assert!((slope + 2.0).abs() < 2e-15, "slope {slope}");
}

#[test]
fn classes_step_by_a_factor_four_and_seeds_fix_the_profile() {
    for pair in RoadClass::ALL.windows(2) {
        assert!((pair[1].gd_n0_m3() / pair[0].gd_n0_m3() - 4.0).abs() < 1e-12);
    }
    assert_eq!(RoadClass::A.gd_n0_m3(), 16e-6);
    assert_eq!(grid(RoadClass::A, 42).0, grid(RoadClass::A, 42).0);
    assert_ne!(grid(RoadClass::A, 42).0, grid(RoadClass::A, 43).0);
}

#[test]
fn csv_profiles_interpolate_and_bad_lines_are_named() {
    let p = RoadProfile::from_csv("x_m,h_m\n0,0\n1,0.002\n2,0\n", "bumps.csv").expect("valid csv");
    assert!((p.height(0.5) - 0.001).abs() < 1e-12);
    let err = RoadProfile::from_csv("x_m,h_m\n0,0\n1,abc\n", "bumps.csv").expect_err("bad number");
    assert!(err.to_string().contains("bumps.csv line 3"), "{err}");
}
