//! Special functions behind the p-values: log-gamma, the regularised
//! incomplete beta function, erfc, and the normal and Student-t tails.
//!
//! Written here rather than pulled in as a dependency; each is checked against
//! scipy.special / scipy.stats values in `tests/reference/stats_reference.json`
//! to a relative error below 1e-12 (see `tests/scipy_stats.rs`).

use std::f64::consts::PI;

/// Lanczos approximation (g = 7, nine terms), good to about 1e-15 relative.
const LANCZOS_G: f64 = 7.0;
const LANCZOS: [f64; 9] = [
    0.999_999_999_999_809_9,
    676.520_368_121_885_1,
    -1_259.139_216_722_402_8,
    771.323_428_777_653_1,
    -176.615_029_162_140_6,
    12.507_343_278_686_905,
    -0.138_571_095_265_720_12,
    9.984_369_578_019_572e-6,
    1.505_632_735_149_311_6e-7,
];

/// Iteration cap for the continued fractions; convergence takes
/// `O(sqrt(max(a, b)))` steps, so this covers parameters up to ~1e7.
const MAX_ITER: usize = 10_000;

/// `ln Γ(x)` for `x > 0` (NaN otherwise).
pub fn ln_gamma(x: f64) -> f64 {
    if x.is_nan() || x <= 0.0 {
        return f64::NAN;
    }
    if x < 0.5 {
        // Reflection keeps the series in its accurate range.
        return (PI / (PI * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let z = x - 1.0;
    let mut sum = LANCZOS[0];
    for (i, &c) in LANCZOS.iter().enumerate().skip(1) {
        sum += c / (z + i as f64);
    }
    let t = z + LANCZOS_G + 0.5;
    0.5 * (2.0 * PI).ln() + (z + 0.5) * t.ln() - t + sum.ln()
}

/// `ln Γ(x) - [(x - 1/2) ln x - x + ln(2 pi) / 2]`, the Stirling remainder,
/// for `x >= 10` (eight terms of the asymptotic series, error below 1e-16).
fn stirling_remainder(x: f64) -> f64 {
    // B_2k / (2k (2k - 1)) for k = 1..8.
    const C: [f64; 8] = [
        1.0 / 12.0,
        -1.0 / 360.0,
        1.0 / 1260.0,
        -1.0 / 1680.0,
        1.0 / 1188.0,
        -691.0 / 360_360.0,
        1.0 / 156.0,
        -3617.0 / 122_400.0,
    ];
    let inv2 = 1.0 / (x * x);
    let mut acc = 0.0;
    for &c in C.iter().rev() {
        acc = acc * inv2 + c;
    }
    acc / x
}

/// `ln B(a, b) = ln Γ(a) + ln Γ(b) - ln Γ(a + b)`.
///
/// For a large argument the three log-gammas are each large and nearly
/// cancel; there `ln Γ(big) - ln Γ(big + small)` is formed directly from the
/// Stirling form, which keeps the absolute error near 1e-15 (Welch's test
/// reaches `a = df / 2` in the thousands).
pub fn ln_beta(a: f64, b: f64) -> f64 {
    let (big, small) = if a >= b { (a, b) } else { (b, a) };
    if small.is_nan() || small <= 0.0 {
        return f64::NAN;
    }
    if big < 10.0 {
        return ln_gamma(a) + ln_gamma(b) - ln_gamma(a + b);
    }
    let sum = big + small;
    let diff =
        -(big - 0.5) * (small / big).ln_1p() - small * sum.ln() + small + stirling_remainder(big)
            - stirling_remainder(sum);
    ln_gamma(small) + diff
}

/// Regularised incomplete beta function `I_x(a, b)` for `a, b > 0`,
/// `0 <= x <= 1` (NaN outside).
pub fn betainc_regularized(a: f64, b: f64, x: f64) -> f64 {
    let y = 1.0 - x;
    betainc_split(a, b, x, y, x.ln(), y.ln())
}

/// `I_x(a, b)` with `y = 1 - x` and the logarithms of both supplied by the
/// caller, who can often form them without the cancellation that `1 - x` and
/// `ln x` suffer when `x` is close to 1.
fn betainc_split(a: f64, b: f64, x: f64, y: f64, ln_x: f64, ln_y: f64) -> f64 {
    if !(a > 0.0 && b > 0.0 && (0.0..=1.0).contains(&x) && (0.0..=1.0).contains(&y)) {
        return f64::NAN;
    }
    if x == 0.0 {
        return 0.0;
    }
    if y == 0.0 {
        return 1.0;
    }
    let ln_front = a * ln_x + b * ln_y - ln_beta(a, b);
    let front = ln_front.exp();
    // The continued fraction converges fast on the side of the mean.
    if x < (a + 1.0) / (a + b + 2.0) {
        front * beta_continued_fraction(a, b, x) / a
    } else {
        1.0 - front * beta_continued_fraction(b, a, y) / b
    }
}

/// Continued fraction for `I_x(a, b)` (modified Lentz evaluation).
fn beta_continued_fraction(a: f64, b: f64, x: f64) -> f64 {
    const TINY: f64 = 1e-300;
    let mut c = 1.0;
    let mut d = 1.0 - (a + b) * x / (a + 1.0);
    if d.abs() < TINY {
        d = TINY;
    }
    d = 1.0 / d;
    let mut h = d;
    for m in 1..=MAX_ITER {
        let m = m as f64;
        // Even and odd coefficients of the fraction, one step of each.
        for coeff in [
            m * (b - m) * x / ((a + 2.0 * m - 1.0) * (a + 2.0 * m)),
            -(a + m) * (a + b + m) * x / ((a + 2.0 * m) * (a + 2.0 * m + 1.0)),
        ] {
            d = 1.0 + coeff * d;
            if d.abs() < TINY {
                d = TINY;
            }
            c = 1.0 + coeff / c;
            if c.abs() < TINY {
                c = TINY;
            }
            d = 1.0 / d;
            h *= d * c;
        }
        if (d * c - 1.0).abs() < 1e-16 {
            break;
        }
    }
    h
}

/// Complementary error function `erfc(x) = 1 - erf(x)`, full relative
/// accuracy in the upper tail.
pub fn erfc(x: f64) -> f64 {
    if x.is_nan() {
        return f64::NAN;
    }
    if x < 0.0 {
        return 2.0 - erfc(-x);
    }
    if x < 1.0 {
        // erfc >= 0.157 here, so 1 - erf loses at most a few ulp.
        1.0 - erf_series(x)
    } else if x > 27.3 {
        // erfc(27.3) ~ 1e-325: below the smallest subnormal.
        0.0
    } else {
        // exp(-x^2) with x^2 split exactly into hi + lo: the rounding of x^2
        // alone would cost ~x^2 ulp in the tail.
        let hi = x * x;
        let lo = x.mul_add(x, -hi);
        (-hi).exp() * (1.0 - lo) / (PI.sqrt() * erfc_continued_fraction(x))
    }
}

/// `erf(x) = 2/sqrt(pi) exp(-x^2) sum (2x^2)^n x / (1*3*...*(2n+1))`: every
/// term positive, so no cancellation for the moderate `x` it is used for.
fn erf_series(x: f64) -> f64 {
    let two_x2 = 2.0 * x * x;
    let mut term = x;
    let mut sum = x;
    let mut n = 0.0;
    while term > 1e-17 * sum {
        n += 1.0;
        term *= two_x2 / (2.0 * n + 1.0);
        sum += term;
    }
    2.0 / PI.sqrt() * (-x * x).exp() * sum
}

/// The continued fraction `x + (1/2)/(x + 1/(x + (3/2)/(x + ...)))`, equal to
/// `exp(-x^2) / (sqrt(pi) erfc(x))`; converges quickly for `x >= 1`.
fn erfc_continued_fraction(x: f64) -> f64 {
    const TINY: f64 = 1e-300;
    let mut f = x;
    let mut c = x;
    let mut d = 0.0;
    for n in 1..=MAX_ITER {
        let a = 0.5 * n as f64;
        d = x + a * d;
        if d.abs() < TINY {
            d = TINY;
        }
        c = x + a / c;
        if c.abs() < TINY {
            c = TINY;
        }
        d = 1.0 / d;
        let delta = c * d;
        f *= delta;
        if (delta - 1.0).abs() < 1e-16 {
            break;
        }
    }
    f
}

/// Upper tail `P(Z > z)` of the standard normal distribution.
pub fn normal_sf(z: f64) -> f64 {
    let x = z / std::f64::consts::SQRT_2;
    if !(1.0..=27.3).contains(&x) {
        return 0.5 * erfc(x);
    }
    // exp(-z^2 / 2) from z itself: forming x = z / sqrt(2) first would round
    // the exponent and cost ~z^2 ulp in the far tail.
    let hi = z * z;
    let lo = z.mul_add(z, -hi);
    0.5 * (-0.5 * hi).exp() * (1.0 - 0.5 * lo) / (PI.sqrt() * erfc_continued_fraction(x))
}

/// Upper tail `P(T > t)` of Student's t with `df > 0` degrees of freedom
/// (non-integer `df`, as Welch's test produces, is fine).
pub fn student_t_sf(t: f64, df: f64) -> f64 {
    if t.is_nan() || df.is_nan() || df <= 0.0 {
        return f64::NAN;
    }
    if t < 0.0 {
        return 1.0 - student_t_sf(-t, df);
    }
    let t2 = t * t;
    if t2.is_infinite() {
        return 0.0;
    }
    // x = df / (df + t^2) and 1 - x = t^2 / (df + t^2), both without cancellation.
    let x = df / (df + t2);
    let y = t2 / (df + t2);
    let ln_x = -(t2 / df).ln_1p();
    let ln_y = (t2 / (df + t2)).ln();
    0.5 * betainc_split(0.5 * df, 0.5, x, y, ln_x, ln_y)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_values() {
        // Γ(5) = 24, Γ(1/2) = sqrt(pi).
        assert!((ln_gamma(5.0) - 24f64.ln()).abs() < 1e-14);
        assert!((ln_gamma(0.5) - 0.5 * PI.ln()).abs() < 1e-14);
        // I_x(1, 1) = x; I_x(a, 1) = x^a.
        assert!((betainc_regularized(1.0, 1.0, 0.3) - 0.3).abs() < 1e-15);
        assert!((betainc_regularized(2.5, 1.0, 0.4) - 0.4f64.powf(2.5)).abs() < 1e-15);
        assert_eq!(erfc(0.0), 1.0);
        assert!((erfc(-1.0) + erfc(1.0) - 2.0).abs() < 1e-15);
        // t with one degree of freedom is Cauchy: sf(1) = 1/4.
        assert!((student_t_sf(1.0, 1.0) - 0.25).abs() < 1e-15);
        assert!((normal_sf(0.0) - 0.5).abs() < 1e-16);
        // The Stirling path of ln B against the plain sum where both are fine.
        for (a, b) in [(12.0, 0.5), (40.0, 3.5), (15.0, 15.0)] {
            let plain = ln_gamma(a) + ln_gamma(b) - ln_gamma(a + b);
            assert!((ln_beta(a, b) - plain).abs() < 1e-13, "{a} {b}");
        }
        assert!(ln_gamma(-1.0).is_nan());
        assert!(betainc_regularized(1.0, 1.0, 1.5).is_nan());
        assert!(student_t_sf(1.0, 0.0).is_nan());
    }
}
