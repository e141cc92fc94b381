//! Alignment of the two axle signals by travelled distance.
//!
//! The rear axle passes every road point one axle spacing after the front
//! axle. Subtracting the front signal taken at that earlier moment from the
//! rear signal cancels the road-profile excitation common to both axles:
//! `diff(t) = a_rear(t) - a_front(tau(t))` with `s(tau) = s(t) - spacing_m`.
//!
//! Accuracy budget (both terms are tested):
//! - fractional delay: the 32-tap windowed sinc of [`SincInterpolator`]
//!   reproduces a sinusoid to a few parts per million of its amplitude up to
//!   0.2 fs (200 Hz at 1 kHz), far inside the 1e-3 required up to 50 Hz;
//! - passage time: the distance track is inverted piecewise-linearly, which
//!   errs by at most `|accel| dt^2 / (8 v)` seconds (5e-8 s for 3 m/s^2 at
//!   8 m/s and 1 kHz); at constant speed the inversion is exact.

mod interp;
mod track;

pub use interp::{HALF_TAPS, SincInterpolator};
pub use track::{
    distance_from_positions, distance_from_speed, distance_from_speed_samples, resample_to_grid,
};

use std::ops::Range;

use crate::error::{DspError, Result, check_fs, check_positive, check_signal};

/// Output of an alignment: the samples where the difference is defined.
#[derive(Debug, Clone, PartialEq)]
pub struct Aligned {
    /// Index (into the input records) of the first valid sample. Samples
    /// before it were recorded before the front axle had travelled one
    /// spacing, or lie too close to a record edge for the interpolator.
    pub first_valid: usize,
    /// Sampling rate of the inputs, carried for conversions to time.
    pub fs_hz: f64,
    /// `rear[k] - front(tau_k)` for `k` in [`Aligned::valid_range`].
    pub diff: Vec<f64>,
    /// `front(tau_k)`: the front signal delayed onto the rear axle's position.
    pub front_delayed: Vec<f64>,
    /// `tau_k`, seconds from the record start: when the front axle stood where
    /// the rear axle stands at sample `k`.
    pub tau_s: Vec<f64>,
}

impl Aligned {
    /// Input sample indices covered by `diff` and `front_delayed`.
    pub fn valid_range(&self) -> Range<usize> {
        self.first_valid..self.first_valid + self.diff.len()
    }

    /// Time of the first valid sample, in seconds from the record start.
    pub fn start_s(&self) -> f64 {
        self.first_valid as f64 / self.fs_hz
    }
}

/// Aligns the axles using the travelled-distance track `distance_m`
/// (trailer distance at each sample, non-decreasing, same sampling as the signals).
///
/// For each sample `k` the front axle's passage time `tau_k` over the rear
/// axle's current position solves `s(tau_k) = s(t_k) - spacing_m`; the track is
/// inverted piecewise-linearly and, where it is flat (standstill), `tau_k` is
/// the first moment the distance was reached. `front` is then evaluated at
/// `tau_k` with [`SincInterpolator`].
pub fn align_by_distance(
    front: &[f64],
    rear: &[f64],
    fs_hz: f64,
    spacing_m: f64,
    distance_m: &[f64],
) -> Result<Aligned> {
    check_pair(front, rear, fs_hz, spacing_m)?;
    check_signal("distance_m", distance_m)?;
    if distance_m.len() != front.len() {
        return Err(DspError::LengthMismatch {
            what: "distance_m",
            expected: front.len(),
            found: distance_m.len(),
        });
    }
    if let Some(w) = distance_m.windows(2).position(|w| w[1] < w[0]) {
        return Err(DspError::DistanceDecreasing { index: w + 1 });
    }
    // Targets s[k] - d are non-decreasing in k, so one forward sweep finds the
    // first sample at or beyond each target: O(n) overall.
    let mut j = 0usize;
    let passage_index = move |k: usize| -> Option<f64> {
        let target = distance_m[k] - spacing_m;
        while distance_m[j] < target {
            j += 1;
        }
        if j == 0 {
            // The front axle stood there before the record began, unless the
            // target is exactly the starting point.
            return (distance_m[0] == target).then_some(0.0);
        }
        let (s0, s1) = (distance_m[j - 1], distance_m[j]);
        Some((j - 1) as f64 + (target - s0) / (s1 - s0))
    };
    align_with(front, rear, fs_hz, passage_index)
}

/// Aligns the axles for a constant speed: a fixed lag of `spacing_m / speed_mps`.
pub fn align_constant_speed(
    front: &[f64],
    rear: &[f64],
    fs_hz: f64,
    spacing_m: f64,
    speed_mps: f64,
) -> Result<Aligned> {
    check_pair(front, rear, fs_hz, spacing_m)?;
    check_positive("speed_mps", speed_mps)?;
    let lag_samples = spacing_m / speed_mps * fs_hz;
    align_with(front, rear, fs_hz, |k| Some(k as f64 - lag_samples))
}

fn check_pair(front: &[f64], rear: &[f64], fs_hz: f64, spacing_m: f64) -> Result<()> {
    check_signal("front", front)?;
    check_signal("rear", rear)?;
    check_fs(fs_hz)?;
    check_positive("spacing_m", spacing_m)?;
    if rear.len() != front.len() {
        return Err(DspError::LengthMismatch {
            what: "rear",
            expected: front.len(),
            found: rear.len(),
        });
    }
    Ok(())
}

/// Shared core: `passage_index(k)` gives the fractional front-signal index for
/// rear sample `k` (non-decreasing in `k`, called once per `k` in order).
fn align_with(
    front: &[f64],
    rear: &[f64],
    fs_hz: f64,
    mut passage_index: impl FnMut(usize) -> Option<f64>,
) -> Result<Aligned> {
    let n = front.len();
    let interp = SincInterpolator::new();
    let mut first_valid = None;
    let mut diff = Vec::new();
    let mut front_delayed = Vec::new();
    let mut tau_s = Vec::new();
    for (k, &rear_k) in rear.iter().enumerate() {
        let idx = passage_index(k);
        let usable = idx.is_some_and(|i| SincInterpolator::in_support(i, n));
        match (usable, first_valid) {
            (true, None) => {
                first_valid = Some(k);
                diff.reserve(n - k);
                front_delayed.reserve(n - k);
                tau_s.reserve(n - k);
            }
            // Passage indices only grow, so once the kernel runs off the end
            // of the record no later sample can be valid either.
            (false, Some(_)) => break,
            _ => {}
        }
        if let (true, Some(i)) = (usable, idx) {
            let f = interp.eval_unchecked(front, i);
            front_delayed.push(f);
            diff.push(rear_k - f);
            tau_s.push(i / fs_hz);
        }
    }
    let first_valid = first_valid.ok_or(DspError::NoValidSamples)?;
    Ok(Aligned {
        first_valid,
        fs_hz,
        diff,
        front_delayed,
        tau_s,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_bad_inputs() {
        let x = vec![0.0; 100];
        let s: Vec<f64> = (0..100).map(|k| k as f64 * 0.02).collect();
        assert!(matches!(
            align_by_distance(&x, &x[..99], 1000.0, 1.0, &s),
            Err(DspError::LengthMismatch { .. })
        ));
        assert!(matches!(
            align_by_distance(&x, &x, f64::NAN, 1.0, &s),
            Err(DspError::InvalidParameter { .. })
        ));
        assert!(matches!(
            align_by_distance(&x, &x, 1000.0, 0.0, &s),
            Err(DspError::InvalidParameter { .. })
        ));
        let mut back = s.clone();
        back[50] = 0.5;
        assert_eq!(
            align_by_distance(&x, &x, 1000.0, 0.1, &back),
            Err(DspError::DistanceDecreasing { index: 50 })
        );
        assert!(matches!(
            align_by_distance(&[], &[], 1000.0, 0.1, &[]),
            Err(DspError::Empty { .. })
        ));
        // 100 samples cover 1.98 m: a 3 m spacing is never reached.
        assert_eq!(
            align_by_distance(&x, &x, 1000.0, 3.0, &s),
            Err(DspError::NoValidSamples)
        );
        let mut nan = x.clone();
        nan[3] = f64::NAN;
        assert_eq!(
            align_constant_speed(&nan, &x, 1000.0, 1.0, 10.0),
            Err(DspError::NonFinite {
                what: "front",
                index: 3
            })
        );
    }
}
