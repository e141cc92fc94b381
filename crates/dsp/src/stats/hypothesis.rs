//! Two-sample tests: do two sets of crossings differ?
//!
//! Welch's t-test compares means without assuming equal variances; the
//! Mann-Whitney U test compares ranks and needs no normality, which suits
//! peak-PSD values (positive, often skewed). Both are two-sided and match
//! scipy.stats (`ttest_ind(equal_var=False)`, `mannwhitneyu(alternative=
//! 'two-sided', method='asymptotic', use_continuity=True)`).

use serde::{Deserialize, Serialize};

use super::special::{normal_sf, student_t_sf};
use crate::error::{DspError, Result, check_finite};

/// Result of [`welch_t_test`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WelchTTest {
    /// `(mean_a - mean_b) / sqrt(var_a / n_a + var_b / n_b)`.
    pub t: f64,
    /// Welch-Satterthwaite degrees of freedom.
    pub df: f64,
    /// Two-sided p-value.
    pub p_value: f64,
}

/// Result of [`mann_whitney_u`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MannWhitney {
    /// U statistic of the first sample: `R_a - n_a (n_a + 1) / 2`.
    pub u: f64,
    /// Normal score of `max(U_a, U_b)` with continuity and tie corrections.
    pub z: f64,
    /// Two-sided asymptotic p-value.
    pub p_value: f64,
}

fn check_sample(what: &'static str, x: &[f64], needed: usize) -> Result<()> {
    if x.len() < needed {
        return Err(DspError::TooShort {
            what,
            needed,
            found: x.len(),
        });
    }
    check_finite(what, x)
}

/// Welch's unequal-variance t-test of `a` against `b` (two-sided).
///
/// Needs two values in each sample; both samples having zero variance leaves
/// the statistic undefined and is an error.
pub fn welch_t_test(a: &[f64], b: &[f64]) -> Result<WelchTTest> {
    check_sample("a", a, 2)?;
    check_sample("b", b, 2)?;
    let (mean_a, var_a) = mean_var(a);
    let (mean_b, var_b) = mean_var(b);
    let (na, nb) = (a.len() as f64, b.len() as f64);
    let (qa, qb) = (var_a / na, var_b / nb);
    let se2 = qa + qb;
    if se2 == 0.0 {
        return Err(DspError::ZeroVariance {
            what: "welch_t_test",
        });
    }
    let t = (mean_a - mean_b) / se2.sqrt();
    let df = se2 * se2 / (qa * qa / (na - 1.0) + qb * qb / (nb - 1.0));
    let p_value = (2.0 * student_t_sf(t.abs(), df)).min(1.0);
    Ok(WelchTTest { t, df, p_value })
}

/// Mann-Whitney U test of `a` against `b` (two-sided, normal approximation
/// with continuity correction and tie-corrected variance).
///
/// All values tied leaves the variance zero and is an error.
pub fn mann_whitney_u(a: &[f64], b: &[f64]) -> Result<MannWhitney> {
    check_sample("a", a, 1)?;
    check_sample("b", b, 1)?;
    let (n1, n2) = (a.len(), b.len());
    let n = n1 + n2;
    let mut pooled: Vec<(f64, bool)> = a
        .iter()
        .map(|&v| (v, true))
        .chain(b.iter().map(|&v| (v, false)))
        .collect();
    pooled.sort_by(|x, y| x.0.total_cmp(&y.0));
    // Average ranks over runs of ties; accumulate sum(t^3 - t) for the variance.
    let mut rank_sum_a = 0.0;
    let mut tie_term = 0.0;
    let mut start = 0;
    while start < n {
        let mut end = start + 1;
        while end < n && pooled[end].0 == pooled[start].0 {
            end += 1;
        }
        let avg_rank = 0.5 * ((start + 1) + end) as f64;
        let in_a = pooled[start..end].iter().filter(|p| p.1).count();
        rank_sum_a += avg_rank * in_a as f64;
        let t = (end - start) as f64;
        tie_term += t * t * t - t;
        start = end;
    }
    let (n1f, n2f, nf) = (n1 as f64, n2 as f64, n as f64);
    let u1 = rank_sum_a - n1f * (n1f + 1.0) / 2.0;
    let u2 = n1f * n2f - u1;
    let mu = n1f * n2f / 2.0;
    let var = n1f * n2f / 12.0 * ((nf + 1.0) - tie_term / (nf * (nf - 1.0)));
    if var.is_nan() || var <= 0.0 {
        return Err(DspError::ZeroVariance {
            what: "mann_whitney_u",
        });
    }
    let z = (u1.max(u2) - mu - 0.5) / var.sqrt();
    let p_value = (2.0 * normal_sf(z)).clamp(0.0, 1.0);
    Ok(MannWhitney { u: u1, z, p_value })
}

/// Mean and unbiased (ddof = 1) variance, two-pass for accuracy.
pub(crate) fn mean_var(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    let ss: f64 = x.iter().map(|v| (v - mean) * (v - mean)).sum();
    (
        mean,
        if x.len() > 1 {
            ss / (n - 1.0)
        } else {
            f64::NAN
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clear_difference_is_significant() {
        let a = [1.0, 1.1, 0.9, 1.05, 0.95, 1.02];
        let b = [2.0, 2.1, 1.9, 2.05, 1.95, 2.02];
        let t = welch_t_test(&a, &b).expect("valid");
        assert!(t.t < 0.0 && t.p_value < 1e-8, "{t:?}");
        let u = mann_whitney_u(&a, &b).expect("valid");
        assert_eq!(u.u, 0.0);
        assert!(u.p_value < 0.01, "{u:?}");
        let same = welch_t_test(&a, &a).expect("valid");
        assert!((same.p_value - 1.0).abs() < 1e-12);
    }

    #[test]
    fn degenerate_inputs_are_errors() {
        assert_eq!(
            welch_t_test(&[1.0, 1.0], &[2.0, 2.0]),
            Err(DspError::ZeroVariance {
                what: "welch_t_test"
            })
        );
        assert!(matches!(
            welch_t_test(&[1.0], &[2.0, 3.0]),
            Err(DspError::TooShort { what: "a", .. })
        ));
        assert!(matches!(
            mann_whitney_u(&[3.0, 3.0], &[3.0]),
            Err(DspError::ZeroVariance { .. })
        ));
        assert!(matches!(
            mann_whitney_u(&[1.0, f64::NAN], &[3.0]),
            Err(DspError::NonFinite {
                what: "a",
                index: 1
            })
        ));
    }
}
