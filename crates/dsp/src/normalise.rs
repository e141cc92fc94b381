//! Removing crossing-to-crossing variation of the excitation before comparing crossings.
//!
//! Two tools:
//! - [`spacing_gain`]: the difference `a(t) - a(t - d / v)` multiplies every component at
//!   frequency f by `|1 - exp(-i 2 pi f d / v)|^2 = 4 sin^2(pi f d / v)`, which changes with the
//!   speed; dividing a peak by it removes that part of the speed effect exactly.
//! - [`speed_compensated_change`]: the baseline crossings fix a straight line of an indicator
//!   (typically its logarithm) against speed; a current crossing is judged by its residual from
//!   that line, so a month of slower traffic does not look like a change of the bridge.
//! - [`speed_matched_change`]: the same against the baseline read off at each current crossing's
//!   speed without assuming a shape, and [`split_null`] / [`split_null_by`], the distribution of
//!   such a change under "no change" from splits of a set of crossings (the processor splits
//!   baseline and current set together: a permutation test, its per-bridge alarm threshold).
//! - [`speed_weighted_change`]: the speed-matched residuals averaged with weights that trust
//!   each current crossing as much as the baseline's own scatter at that speed allows (near a
//!   cancellation speed the indicator scatters several times more than elsewhere).
//! - [`gross_outliers`]: the baseline crossings far outside the scatter of their neighbours in
//!   speed, to be kept out of a baseline.

use serde::{Deserialize, Serialize};

use crate::error::{DspError, Result, check_finite};

/// Power gain of the axle-spacing difference at `freq_hz`: `4 sin^2(pi f d / v)`.
pub fn spacing_gain(freq_hz: f64, spacing_m: f64, speed_mps: f64) -> Result<f64> {
    for (what, v) in [
        ("freq_hz", freq_hz),
        ("spacing_m", spacing_m),
        ("speed_mps", speed_mps),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return Err(DspError::InvalidParameter {
                what,
                value: v,
                reason: "must be positive and finite",
            });
        }
    }
    let s = (std::f64::consts::PI * freq_hz * spacing_m / speed_mps).sin();
    Ok(4.0 * s * s)
}

/// A non-empty, finite set of values with one speed each; `what` names both in errors.
fn check_pairs(what: [&'static str; 2], values: &[f64], speeds_mps: &[f64]) -> Result<()> {
    if values.is_empty() {
        return Err(DspError::Empty { what: what[0] });
    }
    if speeds_mps.len() != values.len() {
        return Err(DspError::LengthMismatch {
            what: what[1],
            expected: values.len(),
            found: speeds_mps.len(),
        });
    }
    check_finite(what[0], values)?;
    check_finite(what[1], speeds_mps)
}

fn check_current(current_values: &[f64], current_speeds_mps: &[f64]) -> Result<()> {
    check_pairs(
        ["current_values", "current_speeds_mps"],
        current_values,
        current_speeds_mps,
    )
}

/// Least-squares line `y = intercept + slope * x`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LineFit {
    pub intercept: f64,
    pub slope: f64,
    /// Mean of x.
    pub x_mean: f64,
    /// Sum of (x - mean)^2.
    pub sxx: f64,
    /// Residual standard deviation with n - 2 degrees of freedom (NaN for n < 3).
    pub residual_std: f64,
    pub n: usize,
}

impl LineFit {
    /// The line at `x`.
    pub fn predict(&self, x: f64) -> f64 {
        self.intercept + self.slope * x
    }
}

/// Fits a line through (x, y); with fewer than two distinct x the slope is zero.
pub fn fit_line(x: &[f64], y: &[f64]) -> Result<LineFit> {
    if x.is_empty() {
        return Err(DspError::Empty { what: "x" });
    }
    if y.len() != x.len() {
        return Err(DspError::LengthMismatch {
            what: "y",
            expected: x.len(),
            found: y.len(),
        });
    }
    check_finite("x", x)?;
    check_finite("y", y)?;
    let n = x.len() as f64;
    let x_mean = x.iter().sum::<f64>() / n;
    let y_mean = y.iter().sum::<f64>() / n;
    let sxx: f64 = x.iter().map(|v| (v - x_mean).powi(2)).sum();
    let sxy: f64 = x
        .iter()
        .zip(y)
        .map(|(a, b)| (a - x_mean) * (b - y_mean))
        .sum();
    let slope = if sxx > 1e-12 * n * (1.0 + x_mean * x_mean) {
        sxy / sxx
    } else {
        0.0
    };
    let intercept = y_mean - slope * x_mean;
    let residual_std = if x.len() >= 3 {
        let ss: f64 = x
            .iter()
            .zip(y)
            .map(|(a, b)| (b - intercept - slope * a).powi(2))
            .sum();
        (ss / (n - 2.0)).sqrt()
    } else {
        f64::NAN
    };
    Ok(LineFit {
        intercept,
        slope,
        x_mean,
        sxx,
        residual_std,
        n: x.len(),
    })
}

/// A change of the current crossings against the baseline's speed line.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SpeedCompensated {
    /// The baseline's line (indicator against speed).
    pub baseline: LineFit,
    /// Mean residual of the current crossings from that line (current minus expected).
    pub shift: f64,
    /// `shift` over its standard error under "no change"; NaN when the baseline has fewer than
    /// three crossings. Compare with a Student t of `n_baseline - 2` degrees of freedom.
    pub t: f64,
}

/// Fits the baseline's indicator against speed and measures the current crossings' mean
/// residual; the slope is used only when the baseline holds at least `min_for_slope` crossings
/// (below that a line through few points adds more noise than it removes; the slope is then 0).
pub fn speed_compensated_change(
    baseline_values: &[f64],
    baseline_speeds_mps: &[f64],
    current_values: &[f64],
    current_speeds_mps: &[f64],
    min_for_slope: usize,
) -> Result<SpeedCompensated> {
    check_current(current_values, current_speeds_mps)?;
    let mut line = fit_line(baseline_speeds_mps, baseline_values)?;
    if baseline_values.len() < min_for_slope.max(2) {
        let mean = baseline_values.iter().sum::<f64>() / baseline_values.len() as f64;
        line.intercept = mean;
        line.slope = 0.0;
        line.residual_std = if baseline_values.len() >= 2 {
            let ss: f64 = baseline_values.iter().map(|y| (y - mean).powi(2)).sum();
            (ss / (baseline_values.len() as f64 - 1.0)).sqrt()
        } else {
            f64::NAN
        };
    }
    let m = current_values.len() as f64;
    let shift = current_values
        .iter()
        .zip(current_speeds_mps)
        .map(|(y, v)| y - line.predict(*v))
        .sum::<f64>()
        / m;
    let v_mean = current_speeds_mps.iter().sum::<f64>() / m;
    let nb = line.n as f64;
    let lever = if line.slope != 0.0 && line.sxx > 0.0 {
        (v_mean - line.x_mean).powi(2) / line.sxx
    } else {
        0.0
    };
    let se = line.residual_std * (1.0 / m + 1.0 / nb + lever).sqrt();
    let t = if se.is_finite() && se > 0.0 {
        shift / se
    } else {
        f64::NAN
    };
    Ok(SpeedCompensated {
        baseline: line,
        shift,
        t,
    })
}

/// The baseline's indicator at `speed_mps`, read off the straight segments joining its
/// crossings sorted by speed (crossings at one speed averaged; constant beyond the ends).
///
/// No shape is assumed: over one road profile the response is a smooth but far from linear
/// function of speed (the road's spectrum is sampled at f / v), and a nearby baseline crossing
/// is the best predictor of a current one.
pub fn speed_matched_baseline(
    baseline_values: &[f64],
    baseline_speeds_mps: &[f64],
) -> Result<impl Fn(f64) -> f64> {
    check_pairs(
        ["baseline_values", "baseline_speeds_mps"],
        baseline_values,
        baseline_speeds_mps,
    )?;
    let (knots, _) = speed_knots(baseline_values, baseline_speeds_mps);
    Ok(move |v: f64| interpolate(&knots, v))
}

/// The distinct speeds, ascending, each with the mean value of its crossings, and the knot of
/// each input crossing.
fn speed_knots(values: &[f64], speeds_mps: &[f64]) -> (Vec<(f64, f64)>, Vec<usize>) {
    let mut order: Vec<usize> = (0..values.len()).collect();
    order.sort_by(|&a, &b| speeds_mps[a].total_cmp(&speeds_mps[b]));
    let mut sums: Vec<(f64, f64, usize)> = Vec::new();
    let mut knot_of = vec![0; values.len()];
    for &i in &order {
        match sums.last_mut() {
            Some(k) if (speeds_mps[i] - k.0).abs() < 1e-9 => {
                k.1 += values[i];
                k.2 += 1;
            }
            _ => sums.push((speeds_mps[i], values[i], 1)),
        }
        knot_of[i] = sums.len() - 1;
    }
    let knots = sums.iter().map(|k| (k.0, k.1 / k.2 as f64)).collect();
    (knots, knot_of)
}

/// The straight segments joining `knots` (ascending, non-empty) at `v`; constant beyond the ends.
fn interpolate(knots: &[(f64, f64)], v: f64) -> f64 {
    let k = knots.partition_point(|p| p.0 < v);
    match k {
        0 => knots[0].1,
        k if k == knots.len() => knots[k - 1].1,
        k => {
            let (a, b) = (knots[k - 1], knots[k]);
            a.1 + (b.1 - a.1) * (v - a.0) / (b.0 - a.0)
        }
    }
}

/// Mean residual of the current crossings from [`speed_matched_baseline`] (current minus
/// expected at the same speed).
pub fn speed_matched_change(
    baseline_values: &[f64],
    baseline_speeds_mps: &[f64],
    current_values: &[f64],
    current_speeds_mps: &[f64],
) -> Result<f64> {
    check_current(current_values, current_speeds_mps)?;
    let expected = speed_matched_baseline(baseline_values, baseline_speeds_mps)?;
    let sum: f64 = current_values
        .iter()
        .zip(current_speeds_mps)
        .map(|(y, v)| y - expected(*v))
        .sum();
    Ok(sum / current_values.len() as f64)
}

/// What `change(pseudo-baseline values, speeds, pseudo-current values, speeds)` (for example
/// [`speed_matched_change`]) gives when nothing changed, for `current_n` current crossings,
/// estimated from the baseline alone: each draw splits the baseline crossings into a
/// pseudo-current set of `current_n` and a pseudo-baseline of the rest and takes the change
/// between them. When the baseline has at most `draws` distinct splits every split is taken
/// once, in a fixed order; otherwise `draws` random splits are drawn from `seed`. Either way the
/// result depends only on the inputs.
///
/// The pseudo-baseline is `current_n` crossings smaller than the real one, so this null is a
/// little wider than the true one: a threshold read from it errs towards fewer alarms.
pub fn split_null(
    baseline_values: &[f64],
    baseline_speeds_mps: &[f64],
    current_n: usize,
    draws: usize,
    seed: u64,
    change: impl Fn(&[f64], &[f64], &[f64], &[f64]) -> Result<f64>,
) -> Result<Vec<f64>> {
    let n = baseline_values.len();
    if baseline_speeds_mps.len() != n {
        return Err(DspError::LengthMismatch {
            what: "baseline_speeds_mps",
            expected: n,
            found: baseline_speeds_mps.len(),
        });
    }
    check_finite("baseline_values", baseline_values)?;
    check_finite("baseline_speeds_mps", baseline_speeds_mps)?;
    split_null_by(n, current_n, draws, seed, |in_current| {
        let (base_v, cur_v) = partition(baseline_values, in_current);
        let (base_s, cur_s) = partition(baseline_speeds_mps, in_current);
        change(&base_v, &base_s, &cur_v, &cur_s)
    })
}

/// One split of [`split_null_by`] applied to a per-crossing quantity: (the pseudo-baseline's
/// entries, the pseudo-current set's), each in input order.
pub fn partition(x: &[f64], in_current: &[bool]) -> (Vec<f64>, Vec<f64>) {
    let (mut rest, mut current) = (Vec::new(), Vec::new());
    for (&v, &c) in x.iter().zip(in_current) {
        if c {
            current.push(v);
        } else {
            rest.push(v);
        }
    }
    (rest, current)
}

/// The splits of [`split_null`] for statistics that need more of each crossing than its value
/// and speed: `split_change(in_current)` gets, per baseline crossing, whether this split puts
/// it in the pseudo-current set, and returns the statistic of that split. Same splits, same
/// order, for the same `n`, `current_n`, `draws` and `seed`.
pub fn split_null_by(
    n: usize,
    current_n: usize,
    draws: usize,
    seed: u64,
    mut split_change: impl FnMut(&[bool]) -> Result<f64>,
) -> Result<Vec<f64>> {
    if current_n == 0 {
        return Err(DspError::Empty { what: "current_n" });
    }
    if n < current_n + 1 {
        return Err(DspError::TooShort {
            what: "baseline crossings (one more than the current set)",
            needed: current_n + 1,
            found: n,
        });
    }
    if draws == 0 {
        return Err(DspError::Empty { what: "draws" });
    }
    let mut in_current = vec![false; n];
    let mut change_of = |current: &[usize]| -> Result<f64> {
        in_current.iter_mut().for_each(|c| *c = false);
        for &i in current {
            in_current[i] = true;
        }
        split_change(&in_current)
    };
    let mut out = Vec::new();
    if binomial(n, current_n) <= draws as f64 {
        let mut combo: Vec<usize> = (0..current_n).collect();
        loop {
            out.push(change_of(&combo)?);
            // Next combination in lexicographic order.
            let Some(i) = (0..current_n).rev().find(|&i| combo[i] < n - current_n + i) else {
                break;
            };
            combo[i] += 1;
            for j in i + 1..current_n {
                combo[j] = combo[j - 1] + 1;
            }
        }
    } else {
        let mut state = seed;
        let mut order: Vec<usize> = (0..n).collect();
        out.reserve(draws);
        for _ in 0..draws {
            // Partial Fisher-Yates: the first current_n entries become a uniform random subset.
            for k in 0..current_n {
                let j = k + (splitmix64(&mut state) % (n - k) as u64) as usize;
                order.swap(k, j);
            }
            out.push(change_of(&order[..current_n])?);
        }
    }
    Ok(out)
}

/// `n` choose `k` as a float (exact while it fits in 53 bits, which is all a count test needs).
fn binomial(n: usize, k: usize) -> f64 {
    let k = k.min(n - k);
    (0..k).fold(1.0, |acc, i| acc * (n - i) as f64 / (i + 1) as f64)
}

/// The splitmix64 generator: a small, well-mixed 64-bit sequence (Steele, Lea and Flood 2014).
fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Each baseline crossing's residual from the speed-matched baseline of the others (crossings
/// at the same speed left out together), in the input order.
pub fn leave_one_out_residuals(values: &[f64], speeds_mps: &[f64]) -> Result<Vec<f64>> {
    if values.len() < 2 {
        return Err(DspError::TooShort {
            what: "baseline crossings",
            needed: 2,
            found: values.len(),
        });
    }
    check_pairs(["values", "speeds_mps"], values, speeds_mps)?;
    let (knots, knot_of) = speed_knots(values, speeds_mps);
    if knots.len() < 2 {
        // One speed: each crossing against the mean of the others.
        let n = values.len() as f64;
        let sum: f64 = values.iter().sum();
        return Ok(values.iter().map(|y| y - (sum - y) / (n - 1.0)).collect());
    }
    // Without its own knot, a crossing lies between the two neighbouring knots (or beyond one).
    Ok((0..values.len())
        .map(|i| {
            let k = knot_of[i];
            let neighbours: Vec<(f64, f64)> = [
                k.checked_sub(1).map(|j| knots[j]),
                knots.get(k + 1).copied(),
            ]
            .into_iter()
            .flatten()
            .collect();
            values[i] - interpolate(&neighbours, speeds_mps[i])
        })
        .collect())
}

/// Mean of the current crossings' speed-matched residuals (as [`speed_matched_change`]), each
/// weighted by the inverse of the baseline's residual variance near its speed: the mean square
/// of the leave-one-out residuals of the `max(5, n / 5)` baseline crossings nearest in speed,
/// floored at a tenth of their overall mean square (so a lucky quiet stretch cannot take all
/// the weight).
pub fn speed_weighted_change(
    baseline_values: &[f64],
    baseline_speeds_mps: &[f64],
    current_values: &[f64],
    current_speeds_mps: &[f64],
) -> Result<f64> {
    // Equal sensitivities: the fitted amplitude is the weighted mean, term for term.
    sensitivity_weighted_change(
        baseline_values,
        baseline_speeds_mps,
        current_values,
        current_speeds_mps,
        &vec![1.0; current_values.len()],
    )
}

/// The matched-filter form of [`speed_weighted_change`] when each current crossing's expected
/// response to the change is known up to one factor, `sensitivity[i]` (for example the
/// moving-load prediction's change at that speed): the least-squares amplitude
/// `sum(w s r) / sum(w s^2)` with `w` the inverse local variance. It is in units of the
/// change that `sensitivity` describes (1 = that change). Errors when every sensitivity is 0.
pub fn sensitivity_weighted_change(
    baseline_values: &[f64],
    baseline_speeds_mps: &[f64],
    current_values: &[f64],
    current_speeds_mps: &[f64],
    sensitivity: &[f64],
) -> Result<f64> {
    check_current(current_values, current_speeds_mps)?;
    check_pairs(
        ["current_values", "sensitivity"],
        current_values,
        sensitivity,
    )?;
    let (residuals, variances) = weighted_residuals(
        baseline_values,
        baseline_speeds_mps,
        current_values,
        current_speeds_mps,
    )?;
    let (mut num, mut den) = (0.0, 0.0);
    for ((r, var), s) in residuals.iter().zip(&variances).zip(sensitivity) {
        // A baseline without scatter: every crossing counts the same.
        let weight = if *var > 0.0 { 1.0 / var } else { 1.0 };
        num += weight * s * r;
        den += weight * s * s;
    }
    if !den.is_finite() || den <= 0.0 {
        return Err(DspError::InvalidParameter {
            what: "sensitivity",
            value: den,
            reason: "no current crossing responds to the change",
        });
    }
    Ok(num / den)
}

/// Each current crossing's speed-matched residual and the baseline's local residual variance
/// at its speed (floored), as [`speed_weighted_change`] describes.
fn weighted_residuals(
    baseline_values: &[f64],
    baseline_speeds_mps: &[f64],
    current_values: &[f64],
    current_speeds_mps: &[f64],
) -> Result<(Vec<f64>, Vec<f64>)> {
    let loo = leave_one_out_residuals(baseline_values, baseline_speeds_mps)?;
    let expected = speed_matched_baseline(baseline_values, baseline_speeds_mps)?;
    let n = loo.len();
    let k = (n / 5).max(5).min(n);
    let overall = loo.iter().map(|r| r * r).sum::<f64>() / n as f64;
    let floor = 0.1 * overall;
    let mut by_distance: Vec<(f64, f64)> = Vec::with_capacity(n);
    let mut residuals = Vec::with_capacity(current_values.len());
    let mut variances = Vec::with_capacity(current_values.len());
    for (&y, &v) in current_values.iter().zip(current_speeds_mps) {
        by_distance.clear();
        by_distance.extend(
            baseline_speeds_mps
                .iter()
                .zip(&loo)
                .map(|(s, r)| ((s - v).abs(), r * r)),
        );
        by_distance.select_nth_unstable_by(k - 1, |a, b| a.0.total_cmp(&b.0));
        let local = by_distance[..k].iter().map(|p| p.1).sum::<f64>() / k as f64;
        residuals.push(y - expected(v));
        variances.push(local.max(floor));
    }
    Ok((residuals, variances))
}

/// Gross outliers of a baseline: each crossing's leave-one-out residual
/// ([`leave_one_out_residuals`]) over a robust local scale, the median absolute residual of the
/// `max(5, n / 3)` other crossings nearest in speed over 0.6745 (a normal's median absolute
/// value in sigmas), so a cancellation speed's wider scatter is not taken for outliers; the
/// local scale is floored at 0.7 of the whole baseline's (a median of a few residuals is
/// itself noisy, and a low one would make a normal crossing look far out). The worst crossing
/// beyond `cut_sigmas` is excluded and the rest screened again (an outlier also inflates its
/// neighbours' residuals, which its removal restores), at most `max_excluded` times. Returns
/// the excluded crossings' indices in the order found. Needs 10 crossings: with fewer there are
/// not enough neighbours for a local scale, and nothing is excluded.
pub fn gross_outliers(
    values: &[f64],
    speeds_mps: &[f64],
    cut_sigmas: f64,
    max_excluded: usize,
) -> Result<Vec<usize>> {
    check_pairs(["values", "speeds_mps"], values, speeds_mps)?;
    crate::error::check_positive("cut_sigmas", cut_sigmas)?;
    let mut keep: Vec<usize> = (0..values.len()).collect();
    let mut excluded = Vec::new();
    while excluded.len() < max_excluded && keep.len() >= MIN_SCREENED {
        let v: Vec<f64> = keep.iter().map(|&i| values[i]).collect();
        let s: Vec<f64> = keep.iter().map(|&i| speeds_mps[i]).collect();
        let r = leave_one_out_residuals(&v, &s)?;
        let m = r.len();
        let k = (m / 3).max(5).min(m - 1);
        let mut all: Vec<f64> = r.iter().map(|x| x.abs()).collect();
        all.sort_by(f64::total_cmp);
        let floor = LOCAL_SCALE_FLOOR * median_sorted(&all) / 0.6745;
        let mut worst: Option<(usize, f64)> = None;
        let mut near: Vec<(f64, f64)> = Vec::with_capacity(m);
        for i in 0..m {
            near.clear();
            near.extend(
                (0..m)
                    .filter(|&j| j != i)
                    .map(|j| ((s[j] - s[i]).abs(), r[j].abs())),
            );
            near.sort_by(|a, b| a.0.total_cmp(&b.0));
            let mut abs: Vec<f64> = near[..k].iter().map(|p| p.1).collect();
            abs.sort_by(f64::total_cmp);
            let scale = (median_sorted(&abs) / 0.6745).max(floor);
            let z = match (r[i].abs(), scale) {
                (0.0, _) => 0.0,
                (a, sc) if sc > 0.0 => a / sc,
                _ => f64::INFINITY,
            };
            if worst.is_none_or(|(_, w)| z > w) {
                worst = Some((i, z));
            }
        }
        match worst {
            Some((i, z)) if z > cut_sigmas => excluded.push(keep.remove(i)),
            _ => break,
        }
    }
    Ok(excluded)
}

/// Fewest crossings [`gross_outliers`] screens.
const MIN_SCREENED: usize = 10;

/// [`gross_outliers`]' local scale is at least this share of the whole baseline's.
const LOCAL_SCALE_FLOOR: f64 = 0.7;

/// The median of sorted, non-empty `x`.
fn median_sorted(x: &[f64]) -> f64 {
    let k = x.len();
    if k % 2 == 1 {
        x[k / 2]
    } else {
        0.5 * (x[k / 2 - 1] + x[k / 2])
    }
}
