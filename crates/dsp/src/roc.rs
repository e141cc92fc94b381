//! How well a change statistic separates "no change" from "changed": ROC area, the threshold
//! that holds a chosen false-alarm rate, the detection rate at that threshold, and Wilson score
//! intervals for rates estimated from repeated trials.
//!
//! Convention: a larger statistic means "more evidence of change" and an alarm is raised when
//! the statistic is strictly above the threshold. A NaN statistic (an estimator that found
//! nothing) never raises an alarm and ranks below every number.

use serde::{Deserialize, Serialize};

use crate::error::{DspError, Result};
use crate::stats::special::normal_sf;

/// A rate estimated from `hits` successes out of `trials`, with its Wilson score interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Proportion {
    /// Successes.
    pub hits: usize,
    /// Trials.
    pub trials: usize,
    /// `hits / trials`.
    pub rate: f64,
    /// Lower end of the interval.
    pub lo: f64,
    /// Upper end of the interval.
    pub hi: f64,
}

impl Proportion {
    /// The rate of `hits` in `trials` with a Wilson interval at `confidence` (e.g. 0.95).
    pub fn wilson(hits: usize, trials: usize, confidence: f64) -> Result<Self> {
        let (lo, hi) = wilson_interval(hits, trials, confidence)?;
        Ok(Self {
            hits,
            trials,
            rate: hits as f64 / trials as f64,
            lo,
            hi,
        })
    }
}

/// The operating point of a statistic at a fixed false-alarm rate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct OperatingPoint {
    /// Alarm when the statistic exceeds this.
    pub threshold: f64,
    /// False alarms of the null trials at that threshold.
    pub false_alarm: Proportion,
    /// Detections of the changed trials at that threshold.
    pub detection: Proportion,
}

fn rank_key(x: f64) -> f64 {
    if x.is_nan() { f64::NEG_INFINITY } else { x }
}

fn sorted_keys(x: &[f64]) -> Vec<f64> {
    let mut v: Vec<f64> = x.iter().map(|&v| rank_key(v)).collect();
    v.sort_by(f64::total_cmp);
    v
}

fn check_trials(what: &'static str, x: &[f64]) -> Result<()> {
    if x.is_empty() {
        return Err(DspError::Empty { what });
    }
    Ok(())
}

/// Area under the ROC curve: P(alt > null) + P(alt = null) / 2, the Mann-Whitney estimate.
pub fn auc(null: &[f64], alt: &[f64]) -> Result<f64> {
    check_trials("null", null)?;
    check_trials("alt", alt)?;
    let sorted = sorted_keys(null);
    let mut score = 0.0;
    for &a in alt {
        let a = rank_key(a);
        let below = sorted.partition_point(|&v| v < a);
        let not_above = sorted.partition_point(|&v| v <= a);
        score += below as f64 + 0.5 * (not_above - below) as f64;
    }
    Ok(score / (null.len() as f64 * alt.len() as f64))
}

/// The smallest null value `t` such that at most `far * n` null trials lie strictly above it:
/// alarming on `stat > t` keeps the empirical false-alarm rate at or below `far`.
pub fn threshold_at_far(null: &[f64], far: f64) -> Result<f64> {
    check_trials("null", null)?;
    if !(far.is_finite() && (0.0..1.0).contains(&far)) {
        return Err(DspError::InvalidParameter {
            what: "far",
            value: far,
            reason: "must lie in [0, 1)",
        });
    }
    let sorted = sorted_keys(null);
    let allowed = (far * sorted.len() as f64 + 1e-9).floor() as usize;
    Ok(sorted[sorted.len() - 1 - allowed.min(sorted.len() - 1)])
}

/// Number of trials whose statistic is strictly above `threshold` (NaN never is).
pub fn count_above(x: &[f64], threshold: f64) -> usize {
    x.iter().filter(|&&v| v > threshold).count()
}

/// Threshold at `far` from the null trials and the detection rate it gives on the changed ones,
/// both with Wilson intervals at `confidence`.
pub fn operating_point(
    null: &[f64],
    alt: &[f64],
    far: f64,
    confidence: f64,
) -> Result<OperatingPoint> {
    check_trials("alt", alt)?;
    let threshold = threshold_at_far(null, far)?;
    Ok(OperatingPoint {
        threshold,
        false_alarm: Proportion::wilson(count_above(null, threshold), null.len(), confidence)?,
        detection: Proportion::wilson(count_above(alt, threshold), alt.len(), confidence)?,
    })
}

/// The empirical ROC curve: (false-alarm rate, detection rate) at every distinct threshold,
/// from (1, 1) down to (0, 0) in order of rising threshold.
pub fn roc_curve(null: &[f64], alt: &[f64]) -> Result<Vec<(f64, f64)>> {
    check_trials("null", null)?;
    check_trials("alt", alt)?;
    let (sn, sa) = (sorted_keys(null), sorted_keys(alt));
    let mut thresholds: Vec<f64> = sn.iter().chain(&sa).copied().collect();
    thresholds.sort_by(f64::total_cmp);
    thresholds.dedup();
    let (nn, na) = (sn.len() as f64, sa.len() as f64);
    let mut out = vec![(1.0, 1.0)];
    for t in thresholds {
        let fa = (sn.len() - sn.partition_point(|&v| v <= t)) as f64 / nn;
        let pd = (sa.len() - sa.partition_point(|&v| v <= t)) as f64 / na;
        out.push((fa, pd));
    }
    Ok(out)
}

/// Wilson score interval of a binomial rate at `confidence` (two-sided).
pub fn wilson_interval(hits: usize, trials: usize, confidence: f64) -> Result<(f64, f64)> {
    if trials == 0 {
        return Err(DspError::Empty { what: "trials" });
    }
    if hits > trials {
        return Err(DspError::InvalidParameter {
            what: "hits",
            value: hits as f64,
            reason: "must not exceed the number of trials",
        });
    }
    if !(confidence.is_finite() && confidence > 0.0 && confidence < 1.0) {
        return Err(DspError::InvalidParameter {
            what: "confidence",
            value: confidence,
            reason: "must lie in (0, 1)",
        });
    }
    let z = normal_quantile(0.5 + 0.5 * confidence);
    let n = trials as f64;
    let p = hits as f64 / n;
    let z2 = z * z;
    let centre = (p + z2 / (2.0 * n)) / (1.0 + z2 / n);
    let half = z / (1.0 + z2 / n) * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt();
    Ok(((centre - half).max(0.0), (centre + half).min(1.0)))
}

/// Inverse of the standard normal CDF (Acklam's rational approximation, then one Halley step
/// against [`normal_sf`]); NaN outside (0, 1).
pub fn normal_quantile(p: f64) -> f64 {
    if !(p > 0.0 && p < 1.0) {
        return f64::NAN;
    }
    const A: [f64; 6] = [
        -3.969_683_028_665_376e1,
        2.209_460_984_245_205e2,
        -2.759_285_104_469_687e2,
        1.383_577_518_672_69e2,
        -3.066_479_806_614_716e1,
        2.506_628_277_459_239,
    ];
    const B: [f64; 5] = [
        -5.447_609_879_822_406e1,
        1.615_858_368_580_409e2,
        -1.556_989_798_598_866e2,
        6.680_131_188_771_972e1,
        -1.328_068_155_288_572e1,
    ];
    const C: [f64; 6] = [
        -7.784_894_002_430_293e-3,
        -3.223_964_580_411_365e-1,
        -2.400_758_277_161_838,
        -2.549_732_539_343_734,
        4.374_664_141_464_968,
        2.938_163_982_698_783,
    ];
    const D: [f64; 4] = [
        7.784_695_709_041_462e-3,
        3.224_671_290_700_398e-1,
        2.445_134_137_142_996,
        3.754_408_661_907_416,
    ];
    let tail = |q: f64| {
        let r = (-2.0 * q.ln()).sqrt();
        (((((C[0] * r + C[1]) * r + C[2]) * r + C[3]) * r + C[4]) * r + C[5])
            / ((((D[0] * r + D[1]) * r + D[2]) * r + D[3]) * r + 1.0)
    };
    let x = if p < 0.02425 {
        tail(p)
    } else if p > 1.0 - 0.02425 {
        -tail(1.0 - p)
    } else {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    };
    // One Halley step: e = Phi(x) - p.
    let e = (1.0 - normal_sf(x)) - p;
    let u = e * (2.0 * std::f64::consts::PI).sqrt() * (0.5 * x * x).exp();
    x - u / (1.0 + 0.5 * x * u)
}
