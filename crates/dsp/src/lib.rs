//! Signal chain for drive-by bridge monitoring: align the two trailer axles by
//! travelled distance, subtract, take the PSD of the difference, and read
//! damping indicators from its peak near the bridge frequency.
//!
//! A pure library: no I/O, no threads, no global state. Every function that
//! takes external input validates it and returns a typed [`DspError`] naming
//! the argument at fault; nothing here panics on bad data.
//!
//! | module | job |
//! |---|---|
//! | [`align`] | distance tracks (speed, positions), fractional-delay alignment, the difference signal |
//! | [`psd`] | periodogram and Welch, windows, detrending, FFT-length policy; scaled exactly as `scipy.signal` (`scaling='density'`, one-sided) |
//! | [`indicators`] | peak PSD and frequency in a band, band power, half-power damping, difference-to-single-axle ratio |
//! | [`stats`] | summaries over many crossings, Welch's t and Mann-Whitney U tests with p-values |
//!
//! # Example: one crossing, align → PSD → indicators
//!
//! ```
//! use driveby_dsp::align::{align_by_distance, distance_from_speed};
//! use driveby_dsp::indicators::{Band, IndicatorOptions, indicators};
//! use driveby_dsp::psd::{PeriodogramOptions, periodogram};
//! use std::f64::consts::PI;
//!
//! let (fs_hz, spacing_m, speed_mps, bridge_hz) = (1000.0, 2.0, 20.0, 5.65);
//! let n = 2000; // 2 s of data
//! // Road profile seen by an axle at position s (0.3 cycle/m is 6 Hz at
//! // 20 m/s, right beside the bridge mode), and a bridge vibration the two
//! // axles sample at different points (so it does not cancel).
//! let road = |s: f64| 0.02 * (2.0 * PI * 0.3 * s).sin() + 0.01 * (2.0 * PI * 1.1 * s + 1.0).sin();
//! let bridge = |t: f64, phase: f64| 1e-3 * (2.0 * PI * bridge_hz * t + phase).sin();
//!
//! let distance_m = distance_from_speed(&vec![speed_mps; n], fs_hz)?;
//! let t = |k: usize| k as f64 / fs_hz;
//! let front: Vec<f64> = (0..n).map(|k| road(distance_m[k]) + bridge(t(k), 0.0)).collect();
//! let rear: Vec<f64> = (0..n)
//!     .map(|k| road(distance_m[k] - spacing_m) + bridge(t(k), 1.2))
//!     .collect();
//!
//! // diff(t) = rear(t) - front(tau(t)), s(tau) = s(t) - spacing: the road cancels.
//! let aligned = align_by_distance(&front, &rear, fs_hz, spacing_m, &distance_m)?;
//!
//! // The paper's PSD: whole window, no taper, zero-padded to a power of two.
//! let diff_psd = periodogram(&aligned.diff, fs_hz, &PeriodogramOptions::paper())?;
//! let rear_psd = periodogram(&rear[aligned.valid_range()], fs_hz, &PeriodogramOptions::paper())?;
//!
//! let band = Band::around(bridge_hz, 2.0)?;
//! let ind = indicators(&diff_psd, Some(&rear_psd), band, &IndicatorOptions::default())?;
//! assert!((ind.peak_freq_hz - bridge_hz).abs() < ind.df_hz);
//! // 2 s cannot resolve a peak's width: no damping estimate is invented.
//! assert!(ind.damping_ratio.is_none());
//! // The road dominated the single axle's band; only the bridge survives.
//! assert!(ind.band_power_ratio.expect("single-axle spectrum given") < 0.05);
//! # Ok::<(), driveby_dsp::DspError>(())
//! ```

pub mod align;
pub mod contact;
pub mod ensemble;
pub mod error;
pub mod excitation;
pub mod indicators;
pub mod modal_fit;
pub mod normalise;
pub mod psd;
pub mod roc;
pub mod stats;

pub use error::{DspError, Result};
