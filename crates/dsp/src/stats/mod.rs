//! Statistics over many crossings: per-set summaries and two-sample tests.
//!
//! One crossing gives one indicator value; a monitoring decision compares
//! sets of them (this month's crossings against the baseline).

mod hypothesis;
pub mod special;

pub use hypothesis::{MannWhitney, WelchTTest, mann_whitney_u, welch_t_test};

use serde::{Deserialize, Serialize};

use crate::error::{DspError, Result, check_finite};

/// Location and spread of one set of values.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Number of values.
    pub n: usize,
    /// Arithmetic mean.
    pub mean: f64,
    /// Sample standard deviation (ddof = 1); `None` for a single value.
    pub std: Option<f64>,
    /// Standard error of the mean, `std / sqrt(n)`; `None` for a single value.
    pub sem: Option<f64>,
    /// Median (mean of the two middle values for even `n`).
    pub median: f64,
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
}

/// Summarises a non-empty set of finite values.
pub fn summarize(values: &[f64]) -> Result<Summary> {
    if values.is_empty() {
        return Err(DspError::Empty { what: "values" });
    }
    check_finite("values", values)?;
    let n = values.len();
    let (mean, var) = hypothesis::mean_var(values);
    let std = (n > 1).then(|| var.sqrt());
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let median = if n % 2 == 1 {
        sorted[n / 2]
    } else {
        0.5 * (sorted[n / 2 - 1] + sorted[n / 2])
    };
    Ok(Summary {
        n,
        mean,
        std,
        sem: std.map(|s| s / (n as f64).sqrt()),
        median,
        min: sorted[0],
        max: sorted[n - 1],
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn summary_of_small_sets() {
        let s = summarize(&[4.0, 1.0, 3.0, 2.0]).expect("valid");
        assert_eq!(s.n, 4);
        assert_eq!(s.mean, 2.5);
        assert_eq!(s.median, 2.5);
        assert_eq!((s.min, s.max), (1.0, 4.0));
        let std = s.std.expect("n > 1");
        assert!((std - (5.0f64 / 3.0).sqrt()).abs() < 1e-15);
        assert!((s.sem.expect("n > 1") - std / 2.0).abs() < 1e-15);
        let one = summarize(&[7.0]).expect("valid");
        assert_eq!((one.median, one.std, one.sem), (7.0, None, None));
        assert_eq!(summarize(&[]), Err(DspError::Empty { what: "values" }));
    }
}
