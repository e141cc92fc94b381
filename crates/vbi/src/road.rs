//! Road profiles: ISO 8608 random roads (classes A to H), a smooth road, and a measured profile
//! given as (x_m, h_m) samples.
//!
//! The ISO road is a sum of sinusoids with random phases,
//! h(x) = sum_i sqrt(2 Gd(n_i) dn) cos(2 pi n_i x + phi_i), Gd(n) = Gd(n0) (n / n0)^-2,
//! n0 = 0.1 cycle/m, on a uniform grid of spatial frequencies n_i = i / L_p. Because the grid is
//! uniform it is evaluated for all x at once with one inverse real FFT (and once more for the
//! slope); heights between grid points use cubic Hermite interpolation of those exact values and
//! slopes. The period L_p is at least 1024 m, so for a given seed the profile does not depend on
//! how long a scenario is, and its variance over the period equals sum Gd(n_i) dn exactly.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use realfft::RealFftPlanner;
use realfft::num_complex::Complex64;
use serde::{Deserialize, Serialize};

use crate::error::{Result, VbiError};

/// Reference spatial frequency of ISO 8608, cycle/m.
pub const ISO_N0: f64 = 0.1;

/// ISO 8608 roughness class.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum RoadClass {
    A,
    B,
    C,
    D,
    E,
    F,
    G,
    H,
}

impl RoadClass {
    /// All classes, smoothest first.
    pub const ALL: [RoadClass; 8] = [
        Self::A,
        Self::B,
        Self::C,
        Self::D,
        Self::E,
        Self::F,
        Self::G,
        Self::H,
    ];

    /// Geometric-mean displacement PSD at n0, m^3 (A: 16e-6, each class four times the last).
    pub fn gd_n0_m3(self) -> f64 {
        let k = Self::ALL.iter().position(|&c| c == self).unwrap_or(0) as i32;
        16e-6 * 4f64.powi(k)
    }

    /// The class letter.
    pub fn letter(self) -> char {
        (b'A' + Self::ALL.iter().position(|&c| c == self).unwrap_or(0) as u8) as char
    }
}

impl std::str::FromStr for RoadClass {
    type Err = VbiError;
    fn from_str(s: &str) -> Result<Self> {
        let upper = s.trim().to_ascii_uppercase();
        Self::ALL
            .iter()
            .copied()
            .find(|c| upper.len() == 1 && upper.starts_with(c.letter()))
            .ok_or_else(|| {
                VbiError::config(
                    "road.class",
                    format!("unknown road class `{s}`; allowed: A, B, C, D, E, F, G, H"),
                )
            })
    }
}

/// Spectral band and synthesis settings of an ISO road.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IsoSynthesis {
    pub n_min_cycle_per_m: f64,
    pub n_max_cycle_per_m: f64,
    /// Smallest period of the synthesised profile; doubled until the scenario fits.
    pub min_period_m: f64,
    /// Grid spacing of the synthesised profile.
    pub grid_step_m: f64,
}

impl Default for IsoSynthesis {
    fn default() -> Self {
        Self {
            n_min_cycle_per_m: 0.01,
            n_max_cycle_per_m: 4.0,
            min_period_m: 1024.0,
            grid_step_m: 1.0 / 32.0,
        }
    }
}

/// A road height profile h(x), positive upward, in metres.
#[derive(Debug, Clone, PartialEq)]
pub enum RoadProfile {
    /// Perfectly smooth: h = 0 everywhere.
    Smooth,
    /// Periodic grid of exact heights and slopes (ISO synthesis).
    Grid {
        origin_m: f64,
        step_m: f64,
        heights_m: Vec<f64>,
        slopes: Vec<f64>,
        /// Sum of Gd(n_i) dn: the profile's exact variance.
        variance_m2: f64,
    },
    /// Measured samples, linearly interpolated; flat (the end heights) outside their range.
    Samples { x_m: Vec<f64>, h_m: Vec<f64> },
}

impl RoadProfile {
    /// An ISO 8608 profile of `class` covering at least [x_start_m, x_end_m], seeded.
    ///
    /// The profile is anchored at x = 0 (in a scenario, the bridge entry): its height at a
    /// given x depends on the class, the seed, the synthesis settings and x, not on the range
    /// asked for, as long as the range fits in `min_period_m` (beyond that the period doubles
    /// and the profile is a different draw).
    pub fn iso8608(
        class: RoadClass,
        seed: u64,
        x_start_m: f64,
        x_end_m: f64,
        synthesis: &IsoSynthesis,
    ) -> Result<Self> {
        Self::iso8608_with_gd(class.gd_n0_m3(), seed, x_start_m, x_end_m, synthesis)
    }

    /// As [`RoadProfile::iso8608`] with an explicit Gd(n0) in m^3.
    pub fn iso8608_with_gd(
        gd_n0_m3: f64,
        seed: u64,
        x_start_m: f64,
        x_end_m: f64,
        s: &IsoSynthesis,
    ) -> Result<Self> {
        if !(s.n_min_cycle_per_m > 0.0 && s.n_max_cycle_per_m > s.n_min_cycle_per_m) {
            return Err(VbiError::config(
                "road.n_min_cycle_per_m",
                "need 0 < n_min < n_max",
            ));
        }
        if !(s.grid_step_m > 0.0 && s.grid_step_m * s.n_max_cycle_per_m <= 0.25) {
            return Err(VbiError::config(
                "road.grid_step_m",
                "must be > 0 and give at least 4 points per shortest wavelength",
            ));
        }
        if !(x_end_m > x_start_m && (x_end_m - x_start_m).is_finite()) {
            return Err(VbiError::config(
                "road",
                "profile range must be finite and non-empty",
            ));
        }
        let mut n = (s.min_period_m / s.grid_step_m).ceil().max(16.0) as usize;
        n = n.next_power_of_two();
        while (n as f64) * s.grid_step_m < x_end_m - x_start_m {
            n *= 2;
        }
        let period = n as f64 * s.grid_step_m;
        let dn = 1.0 / period;
        let i_min = (s.n_min_cycle_per_m * period).ceil() as usize;
        let i_max = ((s.n_max_cycle_per_m * period).floor() as usize).min(n / 2 - 1);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut spec_h = vec![Complex64::new(0.0, 0.0); n / 2 + 1];
        let mut spec_s = spec_h.clone();
        let mut variance = 0.0;
        for i in i_min.max(1)..=i_max {
            let ni = i as f64 * dn;
            let gd = gd_n0_m3 * (ni / ISO_N0).powi(-2);
            variance += gd * dn;
            let amp = (2.0 * gd * dn).sqrt();
            let phi: f64 = rng.random::<f64>() * std::f64::consts::TAU;
            let c = Complex64::from_polar(0.5 * amp, phi);
            spec_h[i] = c;
            spec_s[i] = c * Complex64::new(0.0, std::f64::consts::TAU * ni);
        }
        let mut planner = RealFftPlanner::<f64>::new();
        let inverse = planner.plan_fft_inverse(n);
        let mut heights = inverse.make_output_vec();
        let mut slopes = inverse.make_output_vec();
        inverse
            .process(&mut spec_h, &mut heights)
            .map_err(|e| VbiError::numerical("road synthesis", e.to_string()))?;
        inverse
            .process(&mut spec_s, &mut slopes)
            .map_err(|e| VbiError::numerical("road synthesis", e.to_string()))?;
        // realfft's inverse sums both halves of the Hermitian spectrum: cos = (e^+ + e^-)/2 is
        // already accounted for by the 0.5 in each coefficient.
        // The grid is periodic, so anchoring it at 0 rather than at x_start_m still covers
        // the whole range; a range that starts earlier (a longer approach) then sees the same
        // road at the same x.
        Ok(Self::Grid {
            origin_m: 0.0,
            step_m: s.grid_step_m,
            heights_m: heights,
            slopes,
            variance_m2: variance,
        })
    }

    /// A measured profile from CSV text with columns x_m, h_m (a header line is allowed).
    pub fn from_csv(text: &str, source: &str) -> Result<Self> {
        let mut x_m = Vec::new();
        let mut h_m = Vec::new();
        for (lineno, line) in text.lines().enumerate() {
            let line = line.trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let mut cols = line.split(',').map(str::trim);
            let (Some(a), Some(b)) = (cols.next(), cols.next()) else {
                return Err(parse_err(source, lineno, "expected two columns x_m,h_m"));
            };
            match (a.parse::<f64>(), b.parse::<f64>()) {
                (Ok(x), Ok(h)) if x.is_finite() && h.is_finite() => {
                    if x_m.last().is_some_and(|&last| x <= last) {
                        return Err(parse_err(source, lineno, "x_m must increase strictly"));
                    }
                    x_m.push(x);
                    h_m.push(h);
                }
                _ if x_m.is_empty() && lineno == 0 => {} // header row
                _ => return Err(parse_err(source, lineno, "columns must be finite numbers")),
            }
        }
        if x_m.len() < 2 {
            return Err(VbiError::Parse {
                what: source.to_string(),
                reason: "a road profile needs at least two (x_m, h_m) rows".to_string(),
            });
        }
        Ok(Self::Samples { x_m, h_m })
    }

    /// The x range on which the profile is defined.
    pub fn range_m(&self) -> (f64, f64) {
        match self {
            Self::Smooth | Self::Grid { .. } => (f64::NEG_INFINITY, f64::INFINITY),
            Self::Samples { x_m, .. } => (x_m[0], x_m[x_m.len() - 1]),
        }
    }

    /// Height (m) and slope (dh/dx) at `x_m`.
    pub fn height_and_slope(&self, x_m: f64) -> (f64, f64) {
        match self {
            Self::Smooth => (0.0, 0.0),
            Self::Grid {
                origin_m,
                step_m,
                heights_m,
                slopes,
                ..
            } => {
                let n = heights_m.len();
                let u = (x_m - origin_m) / step_m;
                let j = u.floor();
                let t = u - j;
                let i0 = (j as i64).rem_euclid(n as i64) as usize;
                let i1 = (i0 + 1) % n;
                let (h0, h1) = (heights_m[i0], heights_m[i1]);
                let (d0, d1) = (slopes[i0] * step_m, slopes[i1] * step_m);
                let t2 = t * t;
                let t3 = t2 * t;
                let h = (2.0 * t3 - 3.0 * t2 + 1.0) * h0
                    + (t3 - 2.0 * t2 + t) * d0
                    + (-2.0 * t3 + 3.0 * t2) * h1
                    + (t3 - t2) * d1;
                let dh = (6.0 * t2 - 6.0 * t) * h0
                    + (3.0 * t2 - 4.0 * t + 1.0) * d0
                    + (-6.0 * t2 + 6.0 * t) * h1
                    + (3.0 * t2 - 2.0 * t) * d1;
                (h, dh / step_m)
            }
            Self::Samples { x_m: xs, h_m: hs } => {
                // Flat continuation outside the measured range (used only while settling).
                if x_m < xs[0] {
                    return (hs[0], 0.0);
                }
                if x_m > xs[xs.len() - 1] {
                    return (hs[hs.len() - 1], 0.0);
                }
                let k = match xs.binary_search_by(|v| v.total_cmp(&x_m)) {
                    Ok(k) => k.min(xs.len() - 2),
                    Err(k) => k.clamp(1, xs.len() - 1) - 1,
                };
                let slope = (hs[k + 1] - hs[k]) / (xs[k + 1] - xs[k]);
                (hs[k] + slope * (x_m - xs[k]), slope)
            }
        }
    }

    /// Height at `x_m`.
    pub fn height(&self, x_m: f64) -> f64 {
        self.height_and_slope(x_m).0
    }
}

fn parse_err(source: &str, lineno: usize, reason: &str) -> VbiError {
    VbiError::Parse {
        what: format!("{source} line {}", lineno + 1),
        reason: reason.to_string(),
    }
}
