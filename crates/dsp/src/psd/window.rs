//! Spectral windows and detrending, defined exactly as scipy.signal uses them.

use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Taper applied to each segment before the FFT.
///
/// All tapers are the *periodic* (DFT-even) variants, which is what
/// `scipy.signal.get_window(name, n)` returns by default (`fftbins=True`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Window {
    /// All ones (scipy `'boxcar'`), the periodogram default.
    #[default]
    Rectangular,
    /// Periodic Hann, `0.5 - 0.5 cos(2 pi k / n)`.
    Hann,
    /// Periodic Hamming, `0.54 - 0.46 cos(2 pi k / n)`.
    Hamming,
    /// Periodic Blackman, `0.42 - 0.5 cos(2 pi k / n) + 0.08 cos(4 pi k / n)`.
    Blackman,
}

impl Window {
    /// Cosine-sum coefficients `a_j` in `w[k] = sum_j (-1)^j a_j cos(2 pi j k / n)`.
    fn coefficients(self) -> &'static [f64] {
        match self {
            Window::Rectangular => &[1.0],
            Window::Hann => &[0.5, 0.5],
            Window::Hamming => &[0.54, 0.46],
            Window::Blackman => &[0.42, 0.5, 0.08],
        }
    }

    /// Half-power (-3 dB) width of the window's power response main lobe, in
    /// bins of `fs / n` (large-`n` values, computed numerically and checked in this
    /// module's tests).
    pub fn half_power_width_bins(self) -> f64 {
        match self {
            Window::Rectangular => 0.8859,
            Window::Hann => 1.4406,
            Window::Hamming => 1.3030,
            Window::Blackman => 1.6437,
        }
    }

    /// Writes the `n`-point window into `out` (resized to `n`).
    pub fn fill(self, n: usize, out: &mut Vec<f64>) {
        out.clear();
        // scipy returns ones for n <= 1 rather than evaluating the formula.
        if n <= 1 {
            out.resize(n, 1.0);
            return;
        }
        let a = self.coefficients();
        out.extend((0..n).map(|k| {
            let phase = 2.0 * PI * k as f64 / n as f64;
            a.iter()
                .enumerate()
                .map(|(j, &aj)| {
                    let sign = if j % 2 == 0 { 1.0 } else { -1.0 };
                    sign * aj * (j as f64 * phase).cos()
                })
                .sum::<f64>()
        }));
    }

    /// The `n`-point window as a new vector.
    pub fn samples(self, n: usize) -> Vec<f64> {
        let mut w = Vec::with_capacity(n);
        self.fill(n, &mut w);
        w
    }
}

/// Trend removed from each segment before windowing (scipy's `detrend=`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Detrend {
    /// Leave the data as is (scipy `detrend=False`).
    None,
    /// Subtract the mean (scipy `'constant'`, its default).
    #[default]
    Constant,
    /// Subtract the least-squares straight line (scipy `'linear'`).
    Linear,
}

impl Detrend {
    /// Removes the trend from `x` in place.
    pub fn apply(self, x: &mut [f64]) {
        let n = x.len();
        if n == 0 || self == Detrend::None {
            return;
        }
        let mean = x.iter().sum::<f64>() / n as f64;
        let slope = match self {
            Detrend::Linear if n > 1 => {
                // Centred abscissa decouples slope from intercept, so the fit
                // needs no matrix solve.
                let centre = (n - 1) as f64 / 2.0;
                let sxy: f64 = x
                    .iter()
                    .enumerate()
                    .map(|(k, &v)| (k as f64 - centre) * (v - mean))
                    .sum();
                let nf = n as f64;
                let sxx = nf * (nf * nf - 1.0) / 12.0;
                sxy / sxx
            }
            _ => 0.0,
        };
        let centre = (n - 1) as f64 / 2.0;
        for (k, v) in x.iter_mut().enumerate() {
            *v -= mean + slope * (k as f64 - centre);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn periodic_hann_is_symmetric_hann_of_n_plus_one_truncated() {
        let n = 8;
        let w = Window::Hann.samples(n);
        for (k, &wk) in w.iter().enumerate() {
            let sym = 0.5 - 0.5 * (2.0 * PI * k as f64 / n as f64).cos();
            assert!((wk - sym).abs() < 1e-15);
        }
        assert_eq!(w[0], 0.0);
        assert!((w[4] - 1.0).abs() < 1e-15);
    }

    #[test]
    fn linear_detrend_removes_line_exactly() {
        let mut x: Vec<f64> = (0..7).map(|k| 3.0 - 0.25 * k as f64).collect();
        Detrend::Linear.apply(&mut x);
        assert!(x.iter().all(|v| v.abs() < 1e-14), "{x:?}");
        let mut one = vec![5.0];
        Detrend::Linear.apply(&mut one);
        assert_eq!(one, vec![0.0]);
    }

    /// `|W(nu)|^2 / |W(0)|^2` of an `n`-point window at `nu` bins off centre.
    fn power_response(w: &[f64], nu_bins: f64) -> f64 {
        let n = w.len() as f64;
        let (mut re, mut im) = (0.0, 0.0);
        for (k, &wk) in w.iter().enumerate() {
            let phase = 2.0 * PI * nu_bins * k as f64 / n;
            re += wk * phase.cos();
            im -= wk * phase.sin();
        }
        let dc: f64 = w.iter().sum();
        (re * re + im * im) / (dc * dc)
    }

    #[test]
    fn half_power_widths_match_main_lobes() {
        for window in [
            Window::Rectangular,
            Window::Hann,
            Window::Hamming,
            Window::Blackman,
        ] {
            let w = window.samples(1024);
            // Bisection on the falling main-lobe flank between 0 and 1.5 bins.
            let (mut lo, mut hi) = (0.0, 1.5);
            for _ in 0..40 {
                let mid = 0.5 * (lo + hi);
                if power_response(&w, mid) > 0.5 {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            let width = 2.0 * lo;
            let table = window.half_power_width_bins();
            assert!(
                (width - table).abs() < 2e-4,
                "{window:?}: {width} vs {table}"
            );
        }
    }
}
