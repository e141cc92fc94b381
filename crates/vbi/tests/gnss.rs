//! The simulator's GNSS error model against its own definition: the wandering error's spread
//! and correlation are those of a first-order Gauss-Markov process (variance sigma^2 plus the
//! jitter's, correlation exp(-lag / tau)), dropouts are where they are said to be, the wheel
//! speed reads its bias, a seed fixes the sequence and bad values name their key.

use driveby_vbi::{GnssErrorConfig, GnssErrors};

/// East errors of 10 Hz fixes over `seconds`, for `seeds` seeds.
fn east_errors(cfg: &GnssErrorConfig, seeds: u64, seconds: f64) -> Vec<Vec<f64>> {
    (0..seeds)
        .map(|seed| {
            let mut g = GnssErrors::new(cfg, seed).expect("valid");
            (0..(seconds * 10.0) as usize)
                .map(|k| g.fix(k as f64 * 0.1, 0.0).east_m)
                .collect()
        })
        .collect()
}

#[test]
fn the_wandering_error_is_gauss_markov_with_the_stated_spread_and_time() {
    let cfg = GnssErrorConfig::consumer();
    let runs = east_errors(&cfg, 400, 60.0);
    // Across seeds at fixed times: variance sigma^2 + jitter^2 at every time (stationary
    // start), covariance sigma^2 exp(-lag / tau) between times lag apart.
    let var_at = |k: usize| runs.iter().map(|r| r[k] * r[k]).sum::<f64>() / runs.len() as f64;
    let cov =
        |k: usize, l: usize| runs.iter().map(|r| r[k] * r[l]).sum::<f64>() / runs.len() as f64;
    let want_var = cfg.sigma_m.powi(2) + cfg.jitter_m.powi(2);
    // 400 draws: the sample variance has a relative standard error of sqrt(2 / 400) = 7 %.
    for k in [0, 100, 599] {
        let v = var_at(k);
        assert!(
            (v / want_var - 1.0).abs() < 0.25,
            "t = {} s: {v} vs {want_var}",
            k / 10
        );
    }
    // Pooled over 50 start times the estimates are much tighter.
    let pooled = |lag: usize| {
        let ks: Vec<usize> = (0..50).map(|i| i * 5).collect();
        let c: f64 = ks.iter().map(|&k| cov(k, k + lag)).sum::<f64>() / ks.len() as f64;
        let v: f64 = ks.iter().map(|&k| var_at(k)).sum::<f64>() / ks.len() as f64;
        c / v
    };
    let sigma2 = cfg.sigma_m.powi(2);
    for lag_s in [1.0, 10.0, 30.0] {
        let want = sigma2 * (-lag_s / cfg.correlation_s).exp() / want_var;
        let got = pooled((lag_s * 10.0) as usize);
        eprintln!("correlation at {lag_s} s: {got:.3} (Gauss-Markov {want:.3})");
        assert!((got - want).abs() < 0.08, "lag {lag_s} s: {got} vs {want}");
    }
}

#[test]
fn dropouts_bias_seeds_and_bad_values() {
    let cfg = GnssErrorConfig {
        dropouts_m: vec![[-2.0, 14.0], [30.0, 31.0]],
        wheel_speed_bias: 0.04,
        ..GnssErrorConfig::consumer()
    };
    let mut g = GnssErrors::new(&cfg, 7).expect("valid");
    for (k, x) in [-2.5, -2.0, 0.0, 13.9, 14.0, 29.0, 30.5, 31.0]
        .iter()
        .enumerate()
    {
        let inside = (-2.0..14.0).contains(x) || (30.0..31.0).contains(x);
        assert_eq!(g.fix(k as f64, *x).has_fix, !inside, "x = {x} m");
    }
    assert!((g.wheel_speed(20.0) - 20.8).abs() < 1e-12);
    let a = east_errors(&cfg, 3, 5.0);
    assert_eq!(a, east_errors(&cfg, 3, 5.0), "a seed fixes the errors");
    assert_ne!(a[0], a[1], "seeds differ");

    for (bad, key) in [
        (
            GnssErrorConfig {
                sigma_m: -1.0,
                ..GnssErrorConfig::default()
            },
            "gnss.sigma_m",
        ),
        (
            GnssErrorConfig {
                wheel_speed_bias: 0.7,
                ..GnssErrorConfig::default()
            },
            "gnss.wheel_speed_bias",
        ),
        (
            GnssErrorConfig {
                dropouts_m: vec![[0.0, 1.0], [5.0, 5.0]],
                ..GnssErrorConfig::default()
            },
            "gnss.dropouts_m[1]",
        ),
    ] {
        let err = GnssErrors::new(&bad, 1).expect_err("invalid").to_string();
        assert!(err.contains(key), "{err}");
    }
    // And through a scenario file.
    let text = format!(
        "{}\n[gnss]\nsigma_m = 2.0\ndropouts_m = [[0.0, 15.0]]\nwheel_speed_bias = 0.03\n",
        include_str!("../presets/default-scenario.toml")
    );
    let s = driveby_vbi::Scenario::from_toml(&text, "noisy.toml").expect("valid scenario");
    assert_eq!((s.gnss.sigma_m, s.gnss.wheel_speed_bias), (2.0, 0.03));
    assert_eq!(s.gnss.dropouts_m, vec![[0.0, 15.0]]);
}
