//! Reusable PSD engine: keeps FFT plans, the window and work buffers between calls.

use std::sync::Arc;

use realfft::num_complex::Complex;
use realfft::{RealFftPlanner, RealToComplex};

use super::{Detrend, PeriodogramOptions, Spectrum, WelchOptions, Window};
use crate::error::{DspError, Result, check_fs, check_signal};

/// Computes many spectra without re-planning FFTs or re-allocating buffers.
///
/// A processor that analyses thousands of crossings of similar length should
/// hold one engine: after the first call for a given length the hot path does
/// no planning, no window evaluation and (with the `_into` methods) no allocation.
pub struct PsdEngine {
    planner: RealFftPlanner<f64>,
    plan: Option<Arc<dyn RealToComplex<f64>>>,
    window: CachedWindow,
    frame: Vec<f64>,
    bins: Vec<Complex<f64>>,
    scratch: Vec<Complex<f64>>,
}

struct CachedWindow {
    kind: Window,
    samples: Vec<f64>,
    sum_sq: f64,
}

/// One segmentation of the record, shared by periodogram and Welch.
struct Plan {
    nperseg: usize,
    step: usize,
    nseg: usize,
    nfft: usize,
    window: Window,
    detrend: Detrend,
}

impl Default for PsdEngine {
    fn default() -> Self {
        Self::new()
    }
}

impl std::fmt::Debug for PsdEngine {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PsdEngine")
            .field("nfft", &self.plan.as_ref().map(|p| p.len()))
            .finish_non_exhaustive()
    }
}

impl PsdEngine {
    /// An engine with no cached plan yet.
    pub fn new() -> Self {
        Self {
            planner: RealFftPlanner::new(),
            plan: None,
            // Empty samples never match a real segment length, so the first
            // call always fills the cache.
            window: CachedWindow {
                kind: Window::Rectangular,
                samples: Vec::new(),
                sum_sq: 0.0,
            },
            frame: Vec::new(),
            bins: Vec::new(),
            scratch: Vec::new(),
        }
    }

    /// See [`crate::psd::periodogram`].
    pub fn periodogram(
        &mut self,
        x: &[f64],
        fs_hz: f64,
        options: &PeriodogramOptions,
    ) -> Result<Spectrum> {
        let mut out = Spectrum::default();
        self.periodogram_into(x, fs_hz, options, &mut out)?;
        Ok(out)
    }

    /// Periodogram written into `out`, reusing its allocations.
    pub fn periodogram_into(
        &mut self,
        x: &[f64],
        fs_hz: f64,
        options: &PeriodogramOptions,
        out: &mut Spectrum,
    ) -> Result<()> {
        check_signal("x", x)?;
        let plan = Plan {
            nperseg: x.len(),
            step: x.len(),
            nseg: 1,
            nfft: options.nfft.resolve(x.len())?,
            window: options.window,
            detrend: options.detrend,
        };
        self.run(x, fs_hz, &plan, out)
    }

    /// See [`crate::psd::welch`].
    pub fn welch(&mut self, x: &[f64], fs_hz: f64, options: &WelchOptions) -> Result<Spectrum> {
        let mut out = Spectrum::default();
        self.welch_into(x, fs_hz, options, &mut out)?;
        Ok(out)
    }

    /// Welch estimate written into `out`, reusing its allocations.
    pub fn welch_into(
        &mut self,
        x: &[f64],
        fs_hz: f64,
        options: &WelchOptions,
        out: &mut Spectrum,
    ) -> Result<()> {
        check_signal("x", x)?;
        let nperseg = options.nperseg;
        if nperseg == 0 {
            return Err(DspError::InvalidParameter {
                what: "nperseg",
                value: 0.0,
                reason: "must be at least 1",
            });
        }
        if x.len() < nperseg {
            return Err(DspError::TooShort {
                what: "x",
                needed: nperseg,
                found: x.len(),
            });
        }
        let noverlap = options.noverlap.unwrap_or(nperseg / 2);
        if noverlap >= nperseg {
            return Err(DspError::OverlapTooLarge { noverlap, nperseg });
        }
        let step = nperseg - noverlap;
        let plan = Plan {
            nperseg,
            step,
            // Trailing samples that do not fill a whole segment are dropped,
            // as scipy does.
            nseg: (x.len() - nperseg) / step + 1,
            nfft: options.nfft.resolve(nperseg)?,
            window: options.window,
            detrend: options.detrend,
        };
        self.run(x, fs_hz, &plan, out)
    }

    fn run(&mut self, x: &[f64], fs_hz: f64, plan: &Plan, out: &mut Spectrum) -> Result<()> {
        check_fs(fs_hz)?;
        let fft = self.prepare(plan);
        let nbins = plan.nfft / 2 + 1;
        out.density.clear();
        out.density.resize(nbins, 0.0);
        let window = &self.window;
        for seg in 0..plan.nseg {
            let start = seg * plan.step;
            let frame = &mut self.frame[..plan.nperseg];
            frame.copy_from_slice(&x[start..start + plan.nperseg]);
            plan.detrend.apply(frame);
            for (v, w) in frame.iter_mut().zip(&window.samples) {
                *v *= w;
            }
            // The FFT uses the frame as scratch, so the zero padding must be
            // restored for every segment.
            self.frame[plan.nperseg..].fill(0.0);
            fft.process_with_scratch(&mut self.frame, &mut self.bins, &mut self.scratch)
                .map_err(|_| DspError::LengthMismatch {
                    what: "fft buffers",
                    expected: plan.nfft,
                    found: self.frame.len(),
                })?;
            for (acc, b) in out.density.iter_mut().zip(&self.bins) {
                *acc += b.norm_sqr();
            }
        }
        let scale = 1.0 / (fs_hz * window.sum_sq * plan.nseg as f64);
        // DC and, for even nfft, Nyquist have no negative-frequency twin.
        let paired_end = if plan.nfft.is_multiple_of(2) {
            nbins - 1
        } else {
            nbins
        };
        for (k, p) in out.density.iter_mut().enumerate() {
            let fold = if k > 0 && k < paired_end { 2.0 } else { 1.0 };
            *p *= scale * fold;
        }
        let df_hz = fs_hz / plan.nfft as f64;
        out.resolution_hz = plan.window.half_power_width_bins() * fs_hz / plan.nperseg as f64;
        out.freq_hz.clear();
        out.freq_hz.extend((0..nbins).map(|k| k as f64 * df_hz));
        Ok(())
    }

    /// Makes the cached FFT plan, window and buffers fit `plan`; returns the FFT.
    fn prepare(&mut self, plan: &Plan) -> Arc<dyn RealToComplex<f64>> {
        let fft = match &self.plan {
            Some(fft) if fft.len() == plan.nfft => Arc::clone(fft),
            _ => {
                let fft = self.planner.plan_fft_forward(plan.nfft);
                self.frame = fft.make_input_vec();
                self.bins = fft.make_output_vec();
                self.scratch = fft.make_scratch_vec();
                self.plan = Some(Arc::clone(&fft));
                fft
            }
        };
        let w = &mut self.window;
        if w.kind != plan.window || w.samples.len() != plan.nperseg {
            plan.window.fill(plan.nperseg, &mut w.samples);
            w.kind = plan.window;
            w.sum_sq = w.samples.iter().map(|v| v * v).sum();
        }
        fft
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::psd::NfftPolicy;

    #[test]
    fn parseval_for_white_sequence() {
        // One-sided density integrates to the variance of a zero-mean record.
        let x: Vec<f64> = (0..1000)
            .map(|k| ((k * 7919) % 1000) as f64 / 1000.0 - 0.4995)
            .collect();
        let fs = 250.0;
        let spec = PsdEngine::new()
            .periodogram(&x, fs, &PeriodogramOptions::default())
            .expect("valid input");
        let power: f64 = spec.density.iter().sum::<f64>() * spec.df_hz();
        let var = x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64;
        assert!(
            (power - var).abs() < 1e-12 * var.max(1.0),
            "{power} vs {var}"
        );
    }

    #[test]
    fn engine_reuse_gives_identical_results() {
        let x: Vec<f64> = (0..300).map(|k| (k as f64 * 0.1).sin()).collect();
        let y: Vec<f64> = (0..513).map(|k| (k as f64 * 0.37).cos()).collect();
        let opts = PeriodogramOptions {
            window: Window::Hann,
            detrend: Detrend::Linear,
            nfft: NfftPolicy::NextPowerOfTwo,
        };
        let mut engine = PsdEngine::new();
        let a = engine.periodogram(&x, 100.0, &opts).expect("valid");
        let _ = engine.periodogram(&y, 100.0, &opts).expect("valid");
        let welch = WelchOptions {
            nperseg: 64,
            ..WelchOptions::default()
        };
        let _ = engine.welch(&y, 100.0, &welch).expect("valid");
        let b = engine.periodogram(&x, 100.0, &opts).expect("valid");
        assert_eq!(a, b);
    }

    #[test]
    fn rejects_bad_options() {
        let x = vec![1.0; 100];
        let fixed = PeriodogramOptions {
            nfft: NfftPolicy::Fixed(64),
            ..Default::default()
        };
        assert_eq!(
            super::super::periodogram(&x, 10.0, &fixed),
            Err(DspError::NfftTooSmall {
                nfft: 64,
                segment: 100
            })
        );
        let overlap = WelchOptions {
            nperseg: 50,
            noverlap: Some(50),
            ..Default::default()
        };
        assert!(matches!(
            super::super::welch(&x, 10.0, &overlap),
            Err(DspError::OverlapTooLarge { .. })
        ));
        let long = WelchOptions {
            nperseg: 101,
            ..Default::default()
        };
        assert!(matches!(
            super::super::welch(&x, 10.0, &long),
            Err(DspError::TooShort { .. })
        ));
        assert!(matches!(
            super::super::periodogram(&x, 0.0, &PeriodogramOptions::default()),
            Err(DspError::InvalidParameter { .. })
        ));
        assert!(matches!(
            super::super::periodogram(&[], 10.0, &PeriodogramOptions::default()),
            Err(DspError::Empty { .. })
        ));
    }
}
