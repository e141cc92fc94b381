//! Band-limited fractional-sample interpolation (windowed sinc).
//!
//! The kernel is the ideal sinc truncated to 32 taps and shaped by a 4-term
//! Blackman–Harris window. Measured accuracy (|H(f) - 1|, worst case over the
//! fractional position): below 3e-6 for f <= 0.2 fs, below 6e-6 for
//! f <= 0.3 fs, about 1e-3 at 0.4 fs; 5e-8 for sines up to 0.05 fs (50 Hz at
//! 1 kHz, `tests/alignment.rs`). Drive-by signals of interest (bridge and
//! vehicle modes, a few Hz to tens of Hz at fs ~ 1 kHz) sit far inside the
//! flat part.

use std::f64::consts::PI;

/// Taps on each side of the interpolation point; total support is `2 * HALF_TAPS`.
pub const HALF_TAPS: usize = 16;

/// 4-term Blackman–Harris coefficients (92 dB side lobes): low side lobes keep
/// the truncated sinc's pass-band ripple at the few-ppm level.
const BH: [f64; 4] = [0.35875, 0.48829, 0.14128, 0.01168];

/// Windowed-sinc evaluator of a uniformly sampled signal at fractional indices.
///
/// Holds per-tap tables (window phase offsets and sinc signs), so that each
/// evaluation costs two transcendental calls regardless of the tap count and
/// the taps are independent of each other (no serial recurrence to wait on).
#[derive(Debug, Clone, Copy)]
pub struct SincInterpolator {
    /// `cos(j pi / M)`, `sin(j pi / M)` and `(-1)^(M - 1 + j)` for tap `j`.
    offset_cos: [f64; 2 * HALF_TAPS],
    offset_sin: [f64; 2 * HALF_TAPS],
    sign: [f64; 2 * HALF_TAPS],
}

impl Default for SincInterpolator {
    fn default() -> Self {
        Self::new()
    }
}

impl SincInterpolator {
    /// Builds the interpolator (precomputes the per-tap tables).
    pub fn new() -> Self {
        let mut offset_cos = [0.0; 2 * HALF_TAPS];
        let mut offset_sin = [0.0; 2 * HALF_TAPS];
        let mut sign = [0.0; 2 * HALF_TAPS];
        for j in 0..2 * HALF_TAPS {
            let (s, c) = (j as f64 * PI / HALF_TAPS as f64).sin_cos();
            offset_cos[j] = c;
            offset_sin[j] = s;
            // The first tap sits at offset m = 1 - M from the base sample, and
            // sin(pi (frac - m)) = (-1)^m sin(pi frac).
            sign[j] = if (HALF_TAPS - 1 + j).is_multiple_of(2) {
                1.0
            } else {
                -1.0
            };
        }
        Self {
            offset_cos,
            offset_sin,
            sign,
        }
    }

    /// Smallest fractional index the kernel can be evaluated at in a signal.
    pub fn min_index() -> f64 {
        (HALF_TAPS - 1) as f64
    }

    /// Whether `index` has the whole kernel support inside a signal of `len` samples.
    pub fn in_support(index: f64, len: usize) -> bool {
        index.is_finite()
            && index >= Self::min_index()
            && (index.floor() as usize).saturating_add(HALF_TAPS) < len
    }

    /// Value of `x` at fractional sample `index`, or `None` if the kernel would
    /// reach past either end of `x`.
    pub fn eval(&self, x: &[f64], index: f64) -> Option<f64> {
        Self::in_support(index, x.len()).then(|| self.eval_unchecked(x, index))
    }

    /// Evaluation without the support check; callers must have established
    /// `in_support(index, x.len())`.
    pub(crate) fn eval_unchecked(&self, x: &[f64], index: f64) -> f64 {
        let base = index.floor();
        let i = base as usize;
        let frac = index - base;
        if frac == 0.0 {
            // sinc(0)/0 would be 0/0; an integer index is exactly the sample.
            return x[i];
        }
        let m_half = HALF_TAPS as f64;
        // sin(pi frac) from the nearer integer: an index a hair below an
        // integer (frac = 1 - 1e-12, common after rounding) would otherwise
        // lose most digits of this tiny sine, and with them the whole sum.
        let sin_pi_frac = if frac <= 0.5 {
            (PI * frac).sin()
        } else {
            (PI * (1.0 - frac)).sin()
        };
        // Window phase of the first tap (distance frac + M - 1 from the
        // point); tap j lies j samples further on, phase j pi / M earlier.
        let (s0, c0) = (PI * (frac + m_half - 1.0) / m_half).sin_cos();
        let first = i + 1 - HALF_TAPS;
        let taps = &x[first..first + 2 * HALF_TAPS];
        // Weights first, in a loop free of any carried dependency (it
        // vectorises), then a dot product over four partial sums.
        let mut weights = [0.0; 2 * HALF_TAPS];
        for (j, w) in weights.iter_mut().enumerate() {
            let c = c0 * self.offset_cos[j] + s0 * self.offset_sin[j];
            // Formed afresh per tap, not by decrementing: frac - 1 is exact
            // for frac >= 1/2, so the near-singular tap keeps its precision.
            let t = frac - (j as f64 + 1.0 - m_half);
            let c2 = 2.0 * c * c - 1.0;
            let c3 = c * (2.0 * c2 - 1.0);
            let window = BH[0] + BH[1] * c + BH[2] * c2 + BH[3] * c3;
            *w = self.sign[j] * window / t;
        }
        let mut partial = [0.0; 4];
        for (chunk_x, chunk_w) in taps.chunks_exact(4).zip(weights.chunks_exact(4)) {
            for ((p, &xv), &wv) in partial.iter_mut().zip(chunk_x).zip(chunk_w) {
                *p += xv * wv;
            }
        }
        let acc = (partial[0] + partial[1]) + (partial[2] + partial[3]);
        acc * sin_pi_frac / PI
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sine(freq_cycles_per_sample: f64, phase: f64) -> impl Fn(f64) -> f64 {
        move |k: f64| (2.0 * PI * freq_cycles_per_sample * k + phase).sin()
    }

    /// Worst absolute error over a grid of fractional positions for a unit sine.
    fn worst_error(f: f64) -> f64 {
        let n = 200;
        let g = sine(f, 0.3);
        let x: Vec<f64> = (0..n).map(|k| g(k as f64)).collect();
        let interp = SincInterpolator::new();
        let mut worst: f64 = 0.0;
        for step in 0..400 {
            let idx = 60.0 + step as f64 * 0.2137;
            let got = interp.eval(&x, idx).expect("index inside support");
            worst = worst.max((got - g(idx)).abs());
        }
        worst
    }

    #[test]
    fn accuracy_matches_documented_bounds() {
        assert!(worst_error(0.01) < 3e-6, "{}", worst_error(0.01));
        assert!(worst_error(0.05) < 3e-6, "{}", worst_error(0.05));
        assert!(worst_error(0.2) < 3e-6, "{}", worst_error(0.2));
        assert!(worst_error(0.3) < 6e-6, "{}", worst_error(0.3));
        // Near Nyquist the window's transition band shows: the bound is real.
        assert!(worst_error(0.45) > 1e-3, "{}", worst_error(0.45));
    }

    #[test]
    fn index_a_hair_off_an_integer_is_the_sample() {
        let x: Vec<f64> = (0..64).map(|k| (k as f64 * 0.7).cos()).collect();
        let interp = SincInterpolator::new();
        for eps in [1e-15, 1e-12, 1e-9] {
            for idx in [20.0 - eps, 20.0 + eps] {
                let got = interp.eval(&x, idx).expect("inside support");
                assert!((got - x[20]).abs() < 1e-8, "{idx}: {got} vs {}", x[20]);
            }
        }
    }

    #[test]
    fn integer_index_returns_sample() {
        let x: Vec<f64> = (0..64).map(|k| (k as f64 * 0.7).cos()).collect();
        let interp = SincInterpolator::new();
        assert_eq!(interp.eval(&x, 20.0), Some(x[20]));
    }

    #[test]
    fn support_edges() {
        let x = vec![0.0; 40];
        let interp = SincInterpolator::new();
        assert!(interp.eval(&x, 14.99).is_none());
        assert!(interp.eval(&x, 15.0).is_some());
        // floor(23.5) + 16 = 39 is the last sample.
        assert!(interp.eval(&x, 23.5).is_some());
        assert!(interp.eval(&x, 24.0).is_none());
        assert!(interp.eval(&x, f64::NAN).is_none());
    }
}
