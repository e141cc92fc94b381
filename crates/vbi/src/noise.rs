//! Measurement noise after the paper (eqs. 15-16): A_noisy = A + E_noise N(0, 1).
//!
//! Convention (REFERENCE section 3): a level of p percent means the noise standard deviation is
//! p / 100 of the clean channel's standard deviation over the record, so 2 % is the paper's
//! "SNR 50" and 10 % its "SNR 10" (SNR = 100 / p as an amplitude ratio). The paper's printed dB
//! formula does not match those pairs and is not used.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::error::{Result, VbiError};

/// Adds noise of `percent` of the channel's standard deviation, seeded, in place.
pub fn add_noise(signal: &mut [f64], percent: f64, seed: u64) -> Result<()> {
    if !(percent.is_finite() && (0.0..=100.0).contains(&percent)) {
        return Err(VbiError::config(
            "noise.percent",
            format!("must lie in [0, 100], got {percent}"),
        ));
    }
    if percent == 0.0 || signal.len() < 2 {
        return Ok(());
    }
    let sigma = percent / 100.0 * std_dev(signal);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    for x in signal.iter_mut() {
        let z: f64 = StandardNormal.sample(&mut rng);
        *x += sigma * z;
    }
    Ok(())
}

/// Population standard deviation.
pub fn std_dev(x: &[f64]) -> f64 {
    if x.is_empty() {
        return 0.0;
    }
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn noise_level_is_the_stated_fraction_of_the_signal_spread() {
        let clean: Vec<f64> = (0..20_000).map(|i| (i as f64 * 0.01).sin()).collect();
        let mut noisy = clean.clone();
        add_noise(&mut noisy, 10.0, 7).expect("valid level");
        let diff: Vec<f64> = noisy.iter().zip(&clean).map(|(a, b)| a - b).collect();
        let ratio = std_dev(&diff) / std_dev(&clean);
        assert!((ratio - 0.10).abs() < 0.003, "ratio {ratio}");
    }

    #[test]
    fn same_seed_same_noise_and_bad_level_rejected() {
        let mut a = vec![0.0, 1.0, 0.0, -1.0];
        let mut b = a.clone();
        add_noise(&mut a, 2.0, 3).expect("valid");
        add_noise(&mut b, 2.0, 3).expect("valid");
        assert_eq!(a, b);
        let err = add_noise(&mut a, -1.0, 3).expect_err("negative level");
        assert!(err.to_string().contains("noise.percent"));
    }
}
