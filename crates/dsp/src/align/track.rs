//! Travelled-distance tracks: how far the trailer has gone at each sample.
//!
//! Alignment needs the distance `s(t_k)` on the accelerometers' sample grid.
//! It comes from a speed signal integrated over time or from positions; both
//! may arrive on their own (slower, irregular) clock, so this module also
//! resamples a track onto the grid `t_k = k / fs_hz`.

use crate::error::{DspError, Result, check_fs, check_signal};

/// Travelled distance by cumulative trapezoidal integration of a speed signal
/// sampled on the accelerometer grid (`fs_hz`).
///
/// `s[0] = 0`. The trapezoid is exact for speed that is piecewise linear in
/// time, so a constant acceleration integrates without error. Negative speeds
/// integrate to a decreasing track, which the alignment functions reject.
pub fn distance_from_speed(speed_mps: &[f64], fs_hz: f64) -> Result<Vec<f64>> {
    check_signal("speed_mps", speed_mps)?;
    check_fs(fs_hz)?;
    let half_dt_s = 0.5 / fs_hz;
    let mut s_m = Vec::with_capacity(speed_mps.len());
    let mut acc_m = 0.0;
    s_m.push(acc_m);
    for w in speed_mps.windows(2) {
        acc_m += half_dt_s * (w[0] + w[1]);
        s_m.push(acc_m);
    }
    Ok(s_m)
}

/// Travelled distance by trapezoidal integration of speed samples taken at
/// their own times `t_s` (strictly increasing, e.g. a J1939 speed message).
///
/// Returns the distance at each `t_s[i]`, starting from 0; resample it onto the
/// accelerometer grid with [`resample_to_grid`].
pub fn distance_from_speed_samples(t_s: &[f64], speed_mps: &[f64]) -> Result<Vec<f64>> {
    check_signal("t_s", t_s)?;
    check_signal("speed_mps", speed_mps)?;
    check_same_len("speed_mps", t_s.len(), speed_mps.len())?;
    check_increasing("t_s", t_s)?;
    let mut s_m = Vec::with_capacity(t_s.len());
    let mut acc_m = 0.0;
    s_m.push(acc_m);
    for (tw, vw) in t_s.windows(2).zip(speed_mps.windows(2)) {
        acc_m += 0.5 * (tw[1] - tw[0]) * (vw[0] + vw[1]);
        s_m.push(acc_m);
    }
    Ok(s_m)
}

/// Travelled distance as the cumulative path length of planar positions
/// (e.g. GNSS fixes projected to a local east/north frame, metres).
///
/// Chords underestimate a curved path by about `L^3 / (24 R^2)` per chord of
/// length `L` on radius `R`: negligible at bridge-approach curvatures.
pub fn distance_from_positions(east_m: &[f64], north_m: &[f64]) -> Result<Vec<f64>> {
    check_signal("east_m", east_m)?;
    check_signal("north_m", north_m)?;
    check_same_len("north_m", east_m.len(), north_m.len())?;
    let mut s_m = Vec::with_capacity(east_m.len());
    let mut acc_m = 0.0;
    s_m.push(acc_m);
    for (e, n) in east_m.windows(2).zip(north_m.windows(2)) {
        acc_m += (e[1] - e[0]).hypot(n[1] - n[0]);
        s_m.push(acc_m);
    }
    Ok(s_m)
}

/// Linear interpolation of a track `(t_s, value)` onto the grid
/// `t_k = k / fs_hz`, `k = 0 .. n_samples`.
///
/// `t_s` must be strictly increasing and cover the whole grid
/// (`t_s[0] <= 0` and `t_s[last] >= (n_samples - 1) / fs_hz`); extrapolating
/// a distance track would invent motion, so a short track is an error.
pub fn resample_to_grid(
    t_s: &[f64],
    value: &[f64],
    fs_hz: f64,
    n_samples: usize,
) -> Result<Vec<f64>> {
    check_signal("t_s", t_s)?;
    check_signal("value", value)?;
    check_same_len("value", t_s.len(), value.len())?;
    check_increasing("t_s", t_s)?;
    check_fs(fs_hz)?;
    if n_samples == 0 {
        return Ok(Vec::new());
    }
    if t_s.len() == 1 {
        // Coverage below then forces a one-sample grid at t = 0 = t_s[0].
        if n_samples > 1 || t_s[0] != 0.0 {
            return Err(DspError::TooShort {
                what: "t_s",
                needed: 2,
                found: 1,
            });
        }
        return Ok(vec![value[0]]);
    }
    let t_end_s = (n_samples - 1) as f64 / fs_hz;
    let (first_s, last_s) = (t_s[0], t_s[t_s.len() - 1]);
    if first_s > 0.0 {
        return Err(DspError::InvalidParameter {
            what: "t_s[0]",
            value: first_s,
            reason: "track starts after the first sample (must be <= 0 s)",
        });
    }
    if last_s < t_end_s {
        return Err(DspError::InvalidParameter {
            what: "t_s[last]",
            value: last_s,
            reason: "track ends before the last sample",
        });
    }
    let mut out = Vec::with_capacity(n_samples);
    let mut j = 0usize;
    for k in 0..n_samples {
        let t = k as f64 / fs_hz;
        // t_s covers [0, t_end], so j + 1 stays in range while t <= last_s.
        while j + 2 < t_s.len() && t_s[j + 1] < t {
            j += 1;
        }
        let (t0, t1) = (t_s[j], t_s[j + 1]);
        let w = ((t - t0) / (t1 - t0)).clamp(0.0, 1.0);
        out.push(value[j] + w * (value[j + 1] - value[j]));
    }
    Ok(out)
}

fn check_same_len(what: &'static str, expected: usize, found: usize) -> Result<()> {
    if expected == found {
        Ok(())
    } else {
        Err(DspError::LengthMismatch {
            what,
            expected,
            found,
        })
    }
}

fn check_increasing(what: &'static str, t_s: &[f64]) -> Result<()> {
    match t_s.windows(2).position(|w| w[1] <= w[0]) {
        Some(i) => Err(DspError::NotIncreasing { what, index: i + 1 }),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trapezoid_of_linear_speed_is_exact() {
        let fs = 100.0;
        let v: Vec<f64> = (0..101).map(|k| 10.0 + 2.0 * k as f64 / fs).collect();
        let s = distance_from_speed(&v, fs).expect("valid input");
        assert_eq!(s[0], 0.0);
        // s(1 s) = 10 * 1 + 2 * 1^2 / 2
        assert!((s[100] - 11.0).abs() < 1e-12, "{}", s[100]);
        let t: Vec<f64> = (0..11).map(|k| 0.1 * k as f64).collect();
        let v10: Vec<f64> = t.iter().map(|t| 10.0 + 2.0 * t).collect();
        let s10 = distance_from_speed_samples(&t, &v10).expect("valid input");
        assert!((s10[10] - 11.0).abs() < 1e-12, "{}", s10[10]);
    }

    #[test]
    fn positions_and_resampling() {
        let east = [0.0, 3.0, 3.0];
        let north = [0.0, 4.0, 6.0];
        assert_eq!(
            distance_from_positions(&east, &north).expect("valid"),
            vec![0.0, 5.0, 7.0]
        );
        // 10 Hz track of s = 20 t onto a 100 Hz grid: linear data is exact.
        let t: Vec<f64> = (0..11).map(|k| 0.1 * k as f64).collect();
        let s: Vec<f64> = t.iter().map(|t| 20.0 * t).collect();
        let grid = resample_to_grid(&t, &s, 100.0, 101).expect("covers grid");
        assert_eq!(grid.len(), 101);
        for (k, g) in grid.iter().enumerate() {
            assert!((g - 0.2 * k as f64).abs() < 1e-12, "{k}: {g}");
        }
        assert!(matches!(
            resample_to_grid(&t, &s, 100.0, 102),
            Err(DspError::InvalidParameter { .. })
        ));
        assert_eq!(
            resample_to_grid(&[0.0, 0.0], &[1.0, 2.0], 10.0, 1),
            Err(DspError::NotIncreasing {
                what: "t_s",
                index: 1
            })
        );
    }
}
