//! How strongly a crossing at a given speed excites the bridge's first mode, predicted from the
//! vehicle's axle loads and spacings alone (moving constant forces on a simply supported span),
//! so that a measured peak can be divided by what that speed alone would have produced.
//!
//! Over one bridge the difference-PSD peak swings by more than an order of magnitude with speed
//! (the vehicle's axles pump the first mode in or out of phase: the "cancellation speeds" of
//! moving-load theory), dwarfing the effect of a damping change. The prediction uses a fixed,
//! assumed damping, so it carries the speed effect but not the bridge's state.
//!
//! Model: `q'' + 2 xi w q' + w^2 q = sum_j P_j sin(pi x_j(t) / L)` for the axles j on the deck
//! (modal mass folded into the arbitrary scale), from rest when the first axle enters; the
//! sensor pair then sees the deck move by `phi(x_r) (q(t) - q(t - tau))` (rear wheel at x_r now,
//! front wheel at the same point tau earlier), and its second derivative is the predicted
//! difference acceleration over the rear sensor's time on the deck.

use serde::{Deserialize, Serialize};

use crate::error::{DspError, Result, check_fs};

/// The bridge's first mode as the registry knows it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ModeOne {
    pub span_m: f64,
    pub f1_hz: f64,
    /// Assumed damping ratio (0.02 = 2 %): a fixed design value, not the state being watched.
    pub damping_ratio: f64,
}

/// Axle offsets behind the first axle and their static loads (any consistent scale).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MovingLoads {
    pub offsets_m: Vec<f64>,
    pub loads_n: Vec<f64>,
}

fn check(mode: &ModeOne, loads: &MovingLoads, speed_mps: f64, fs_hz: f64) -> Result<()> {
    check_fs(fs_hz)?;
    for (what, v) in [
        ("span_m", mode.span_m),
        ("f1_hz", mode.f1_hz),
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
    if !(mode.damping_ratio.is_finite() && (0.0..1.0).contains(&mode.damping_ratio)) {
        return Err(DspError::InvalidParameter {
            what: "damping_ratio",
            value: mode.damping_ratio,
            reason: "must lie in [0, 1)",
        });
    }
    if loads.offsets_m.is_empty() {
        return Err(DspError::Empty { what: "offsets_m" });
    }
    if loads.loads_n.len() != loads.offsets_m.len() {
        return Err(DspError::LengthMismatch {
            what: "loads_n",
            expected: loads.offsets_m.len(),
            found: loads.loads_n.len(),
        });
    }
    crate::error::check_finite("offsets_m", &loads.offsets_m)?;
    crate::error::check_finite("loads_n", &loads.loads_n)
}

/// Modal coordinate `q` of mode 1 sampled at `fs_hz` from the moment the first axle enters the
/// deck (t = 0) for `samples` samples (RK4, exact enough at 1 kHz for modes below 50 Hz).
pub fn modal_response(
    mode: &ModeOne,
    loads: &MovingLoads,
    speed_mps: f64,
    fs_hz: f64,
    samples: usize,
) -> Result<Vec<f64>> {
    check(mode, loads, speed_mps, fs_hz)?;
    let w = 2.0 * std::f64::consts::PI * mode.f1_hz;
    let (c, k) = (2.0 * mode.damping_ratio * w, w * w);
    let l = mode.span_m;
    let force = |t: f64| -> f64 {
        loads
            .offsets_m
            .iter()
            .zip(&loads.loads_n)
            .map(|(d, p)| {
                let x = speed_mps * t - d;
                if (0.0..=l).contains(&x) {
                    p * (std::f64::consts::PI * x / l).sin()
                } else {
                    0.0
                }
            })
            .sum()
    };
    let deriv = |t: f64, q: f64, v: f64| (v, force(t) - c * v - k * q);
    let h = 1.0 / fs_hz;
    let (mut q, mut v) = (0.0, 0.0);
    let mut out = Vec::with_capacity(samples);
    for i in 0..samples {
        out.push(q);
        let t = i as f64 * h;
        let (a1, b1) = deriv(t, q, v);
        let (a2, b2) = deriv(t + 0.5 * h, q + 0.5 * h * a1, v + 0.5 * h * b1);
        let (a3, b3) = deriv(t + 0.5 * h, q + 0.5 * h * a2, v + 0.5 * h * b2);
        let (a4, b4) = deriv(t + h, q + h * a3, v + h * b3);
        q += h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4);
        v += h / 6.0 * (b1 + 2.0 * b2 + 2.0 * b3 + b4);
    }
    Ok(out)
}

/// Predicted difference acceleration of the sensor pair (axles `front_offset_m` and
/// `rear_offset_m` behind the first axle) over the rear sensor's time on the deck.
pub fn predicted_difference(
    mode: &ModeOne,
    loads: &MovingLoads,
    speed_mps: f64,
    fs_hz: f64,
    front_offset_m: f64,
    rear_offset_m: f64,
) -> Result<Vec<f64>> {
    check(mode, loads, speed_mps, fs_hz)?;
    let spacing_m = rear_offset_m - front_offset_m;
    if !(spacing_m.is_finite() && spacing_m > 0.0 && front_offset_m >= 0.0) {
        return Err(DspError::InvalidParameter {
            what: "rear_offset_m - front_offset_m",
            value: spacing_m,
            reason: "the rear sensor must follow the front one",
        });
    }
    let h = 1.0 / fs_hz;
    let t_enter = rear_offset_m / speed_mps;
    let t_leave = (rear_offset_m + mode.span_m) / speed_mps;
    let samples = (t_leave * fs_hz).ceil() as usize + 3;
    let q = modal_response(mode, loads, speed_mps, fs_hz, samples)?;
    let lag = spacing_m / speed_mps * fs_hz;
    let q_at = |s: f64| -> f64 {
        let s = s.max(0.0);
        let i = s.floor() as usize;
        let f = s - i as f64;
        let a = q.get(i).copied().unwrap_or(0.0);
        let b = q.get(i + 1).copied().unwrap_or(a);
        a + f * (b - a)
    };
    let d = |i: usize| -> f64 {
        let t = i as f64 * h;
        let x = speed_mps * t - rear_offset_m;
        let shape = if (0.0..=mode.span_m).contains(&x) {
            (std::f64::consts::PI * x / mode.span_m).sin()
        } else {
            0.0
        };
        shape * (q[i] - q_at(i as f64 - lag))
    };
    let first = (t_enter * fs_hz).ceil() as usize;
    let last = ((t_leave * fs_hz).floor() as usize).min(samples - 2);
    if last <= first + 2 {
        return Err(DspError::TooShort {
            what: "rear sensor time on the deck",
            needed: 3,
            found: last.saturating_sub(first),
        });
    }
    Ok((first.max(1)..last)
        .map(|i| (d(i + 1) - 2.0 * d(i) + d(i - 1)) * fs_hz * fs_hz)
        .collect())
}

/// Damping ratio that makes the moving-load prediction best match a measured difference.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PredictionFit {
    pub damping_ratio: f64,
    /// |a| of the best complex scale a (measured ~ a * predicted in the band).
    pub amplitude: f64,
    /// Residual power over measured power in the band at the best damping (0 = perfect).
    pub misfit: f64,
}

/// Fits the damping of [`predicted_difference`] to `measured` (the sensor pair's difference
/// over the rear sensor's time on the deck, same sampling) by comparing their spectra between
/// `band_lo_hz` and `band_hi_hz` up to a free complex scale (which absorbs the trailer's gain
/// and phase and the vehicle's exact weight), over `xi_grid` (ascending). The shape of the
/// spectrum (how sharply the free vibration stands out of the forced response) carries the
/// damping; the crossing's speed is in the prediction, so it does not.
#[allow(clippy::too_many_arguments)]
pub fn fit_damping_to_prediction(
    measured: &[f64],
    mode: &ModeOne,
    loads: &MovingLoads,
    speed_mps: f64,
    fs_hz: f64,
    sensor_offsets_m: [f64; 2],
    band_hz: (f64, f64),
    xi_grid: &[f64],
) -> Result<PredictionFit> {
    crate::error::check_signal("measured", measured)?;
    if xi_grid.is_empty() {
        return Err(DspError::Empty { what: "xi_grid" });
    }
    let nfft = (8 * measured.len()).next_power_of_two().max(8192);
    let mut planner = realfft::RealFftPlanner::<f64>::new();
    let fft = planner.plan_fft_forward(nfft);
    let df = fs_hz / nfft as f64;
    let lo = (band_hz.0 / df).ceil() as usize;
    let hi = ((band_hz.1 / df).floor() as usize).min(nfft / 2);
    if hi <= lo + 2 {
        return Err(DspError::TooShort {
            what: "bins in the fit band",
            needed: 3,
            found: hi.saturating_sub(lo),
        });
    }
    let spectrum = |x: &[f64], len: usize| -> Result<Vec<realfft::num_complex::Complex64>> {
        let mean = x[..len].iter().sum::<f64>() / len as f64;
        let mut buf = vec![0.0; nfft];
        for (b, v) in buf.iter_mut().zip(&x[..len]) {
            *b = v - mean;
        }
        let mut out = fft.make_output_vec();
        fft.process(&mut buf, &mut out)
            .map_err(|_| DspError::TooShort {
                what: "fft buffer",
                needed: nfft,
                found: buf.len(),
            })?;
        Ok(out[lo..=hi].to_vec())
    };
    let [front, rear] = sensor_offsets_m;
    let mut best: Option<(f64, f64, f64)> = None;
    let mut meas: Option<Vec<realfft::num_complex::Complex64>> = None;
    let mut misfits = Vec::with_capacity(xi_grid.len());
    for &xi in xi_grid {
        let m1 = ModeOne {
            damping_ratio: xi,
            ..*mode
        };
        let pred = predicted_difference(&m1, loads, speed_mps, fs_hz, front, rear)?;
        let len = pred.len().min(measured.len());
        let m = match &meas {
            Some(m) => m.clone(),
            None => {
                let m = spectrum(measured, len)?;
                meas = Some(m.clone());
                m
            }
        };
        let p = spectrum(&pred, len)?;
        let pp: f64 = p.iter().map(|z| z.norm_sqr()).sum();
        let mm: f64 = m.iter().map(|z| z.norm_sqr()).sum();
        if pp <= 0.0 || mm <= 0.0 {
            return Err(DspError::InvalidParameter {
                what: "band power",
                value: pp.min(mm),
                reason: "the measured or predicted signal has no power in the band",
            });
        }
        let pm: realfft::num_complex::Complex64 = p.iter().zip(&m).map(|(a, b)| a.conj() * b).sum();
        let misfit = 1.0 - pm.norm_sqr() / (pp * mm);
        misfits.push(misfit);
        if best.is_none_or(|b| misfit < b.2) {
            best = Some((xi, pm.norm() / pp, misfit));
        }
    }
    let (mut xi, amplitude, misfit) = best.ok_or(DspError::Empty { what: "xi_grid" })?;
    // Parabolic refinement in ln(xi) around the grid minimum.
    if let Some(k) = xi_grid.iter().position(|&x| x == xi)
        && k > 0
        && k + 1 < xi_grid.len()
    {
        let (l0, l1, l2) = (xi_grid[k - 1].ln(), xi_grid[k].ln(), xi_grid[k + 1].ln());
        let (y0, y1, y2) = (misfits[k - 1], misfits[k], misfits[k + 1]);
        let denom = (l0 - l1) * (l0 - l2) * (l1 - l2);
        let a = (l2 * (y1 - y0) + l1 * (y0 - y2) + l0 * (y2 - y1)) / denom;
        let b = (l2 * l2 * (y0 - y1) + l1 * l1 * (y2 - y0) + l0 * l0 * (y1 - y2)) / denom;
        if a > 0.0 {
            xi = (-b / (2.0 * a)).clamp(l0, l2).exp();
        }
    }
    Ok(PredictionFit {
        damping_ratio: xi,
        amplitude,
        misfit,
    })
}
