//! A single-mode fit to a spectral peak: natural frequency and damping ratio from the shape of
//! the peak rather than from its half-power points.
//!
//! Model: `P(f) = A / ((1 - r^2)^2 + (2 xi r)^2) + B`, `r = f / f_n`, the power response of one
//! viscously damped mode over a flat background. For fixed `(f_n, xi)` the amplitude `A` and
//! background `B` follow by linear least squares, so the search runs over two parameters only:
//! a coarse grid, then two finer grids around the best point.
//!
//! Limitation, stated where it matters: a spectrum from a record of duration T is the true one
//! smeared by the window, so a peak narrower than about 1/T is fitted with the window's width.
//! The fit measures damping only when `2 xi f_n` exceeds the resolution.

use serde::{Deserialize, Serialize};

use crate::error::{DspError, Result};
use crate::indicators::Band;
use crate::psd::Spectrum;

/// Search ranges of [`fit_mode`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FitOptions {
    /// Smallest and largest damping ratio tried (0.01 = 1 %).
    pub xi_min: f64,
    pub xi_max: f64,
    /// Grid points per parameter in each pass.
    pub grid: usize,
}

impl Default for FitOptions {
    fn default() -> Self {
        Self {
            xi_min: 0.002,
            xi_max: 0.5,
            grid: 16,
        }
    }
}

/// The fitted mode.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ModeFit {
    pub natural_freq_hz: f64,
    pub damping_ratio: f64,
    /// Peak amplitude factor A.
    pub amplitude: f64,
    /// Flat background B.
    pub background: f64,
    /// RMS of the residual relative to the mean density in the band.
    pub relative_rms: f64,
}

/// Power response shape of one mode at frequency ratio `r`.
pub fn mode_shape(r: f64, xi: f64) -> f64 {
    1.0 / ((1.0 - r * r).powi(2) + (2.0 * xi * r).powi(2))
}

/// Linear least squares of `y = A g + B` with `A, B >= 0`; returns (A, B, sum of squares).
fn amplitude_and_background(g: &[f64], y: &[f64]) -> (f64, f64, f64) {
    let n = g.len() as f64;
    let (sg, sy) = (g.iter().sum::<f64>(), y.iter().sum::<f64>());
    let sgg: f64 = g.iter().map(|v| v * v).sum();
    let sgy: f64 = g.iter().zip(y).map(|(a, b)| a * b).sum();
    let det = n * sgg - sg * sg;
    let (mut a, mut b) = if det.abs() > 1e-300 {
        ((n * sgy - sg * sy) / det, (sgg * sy - sg * sgy) / det)
    } else {
        (0.0, sy / n)
    };
    if b < 0.0 {
        b = 0.0;
        a = if sgg > 0.0 { sgy / sgg } else { 0.0 };
    }
    if a < 0.0 {
        a = 0.0;
        b = sy / n;
    }
    let ss = g
        .iter()
        .zip(y)
        .map(|(gv, yv)| (yv - a * gv - b).powi(2))
        .sum();
    (a, b, ss)
}

/// Fits one mode to the bins of `spec` inside `band`.
pub fn fit_mode(spec: &Spectrum, band: Band, options: &FitOptions) -> Result<ModeFit> {
    let range = band.bins(spec)?;
    if range.len() < 4 {
        return Err(DspError::TooShort {
            what: "bins in the fit band",
            needed: 4,
            found: range.len(),
        });
    }
    if !(options.xi_min > 0.0 && options.xi_max > options.xi_min && options.grid >= 3) {
        return Err(DspError::InvalidParameter {
            what: "fit options",
            value: options.xi_min,
            reason: "need 0 < xi_min < xi_max and grid >= 3",
        });
    }
    let f = &spec.freq_hz[range.clone()];
    let y = &spec.density[range];
    let mut g = vec![0.0; f.len()];
    let mut eval = |fn_hz: f64, xi: f64| {
        for (gv, fv) in g.iter_mut().zip(f) {
            *gv = mode_shape(fv / fn_hz, xi);
        }
        let (a, b, ss) = amplitude_and_background(&g, y);
        (ss, a, b)
    };
    // Frequency linear over the band, damping logarithmic over its range.
    let (mut f_lo, mut f_hi) = (band.lo_hz, band.hi_hz);
    let (mut l_lo, mut l_hi) = (options.xi_min.ln(), options.xi_max.ln());
    let m = options.grid;
    let mut best = (f64::INFINITY, 0.0, 0.0, 0.5 * (f_lo + f_hi), options.xi_min);
    for _pass in 0..3 {
        for i in 0..m {
            let fn_hz = f_lo + (f_hi - f_lo) * i as f64 / (m - 1) as f64;
            for j in 0..m {
                let xi = (l_lo + (l_hi - l_lo) * j as f64 / (m - 1) as f64).exp();
                let (ss, a, b) = eval(fn_hz, xi);
                if ss < best.0 {
                    best = (ss, a, b, fn_hz, xi);
                }
            }
        }
        let df = 2.0 * (f_hi - f_lo) / (m - 1) as f64;
        let dl = 2.0 * (l_hi - l_lo) / (m - 1) as f64;
        f_lo = (best.3 - df).max(band.lo_hz);
        f_hi = (best.3 + df).min(band.hi_hz);
        l_lo = (best.4.ln() - dl).max(options.xi_min.ln());
        l_hi = (best.4.ln() + dl).min(options.xi_max.ln());
    }
    let mean = y.iter().sum::<f64>() / y.len() as f64;
    let relative_rms = if mean > 0.0 {
        (best.0 / y.len() as f64).sqrt() / mean
    } else {
        f64::NAN
    };
    Ok(ModeFit {
        natural_freq_hz: best.3,
        damping_ratio: best.4,
        amplitude: best.1,
        background: best.2,
        relative_rms,
    })
}
