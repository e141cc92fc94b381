//! Contact-point response (after Yang et al.): from the two measured trailer-axle accelerations
//! and the trailer's known parameters, the vertical acceleration of each tyre's contact point
//! (road plus bridge under the wheel), with the trailer's own resonances removed.
//!
//! The trailer is a half car: a body (bounce, pitch) on two suspensions, each over an axle on a
//! tyre. In the frequency domain, with `z = k + i w c` for each spring-damper pair:
//! - body: `(-w^2 M_b + P^T Z P) [Y_s, Theta] = P^T Z Y_u`, with `P = [[1, a_f], [1, -a_r]]`,
//!   `Z = diag(z_s,f, z_s,r)` (suspension attachment points `Y_a = P [Y_s, Theta]`);
//! - axle i: `-w^2 m_i Y_u,i = z_s,i (Y_a,i - Y_u,i) - z_t,i (Y_u,i - R_i)`, so
//!   `R_i = Y_u,i - (w^2 m_i Y_u,i + z_s,i (Y_a,i - Y_u,i)) / z_t,i`.
//!
//! Both relations are linear in `Y_u`, so `R = T(w) Y_u` and, multiplying by `-w^2`, the same
//! `T` maps axle accelerations to contact accelerations. The inversion grows like
//! `w^2 m / k_t` at high frequency, so the result is band-limited (`ContactOptions`).

use realfft::RealFftPlanner;
use realfft::num_complex::Complex64;
use serde::{Deserialize, Serialize};

use crate::error::{DspError, Result, check_fs, check_signal};

/// One trailer axle: unsprung mass, suspension and tyre.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AxleParams {
    pub unsprung_mass_kg: f64,
    pub suspension_stiffness_npm: f64,
    pub suspension_damping_nspm: f64,
    pub tyre_stiffness_npm: f64,
    pub tyre_damping_nspm: f64,
}

/// The trailer as a half car; arms are distances from the body's centre of gravity.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HalfCar {
    pub body_mass_kg: f64,
    pub pitch_inertia_kgm2: f64,
    /// Centre of gravity to the front sensor axle, m.
    pub front_arm_m: f64,
    /// Centre of gravity to the rear sensor axle, m.
    pub rear_arm_m: f64,
    pub front: AxleParams,
    pub rear: AxleParams,
}

/// Band of the reconstruction: raised-cosine ramps from 0 at `highpass_hz / 2` to 1 at
/// `highpass_hz`, and from 1 at `lowpass_hz` to 0 at `lowpass_hz + taper_hz`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ContactOptions {
    pub highpass_hz: f64,
    pub lowpass_hz: f64,
    pub taper_hz: f64,
}

impl Default for ContactOptions {
    fn default() -> Self {
        Self {
            highpass_hz: 1.0,
            lowpass_hz: 30.0,
            taper_hz: 10.0,
        }
    }
}

/// Contact-point accelerations of the front and rear tyre, m/s^2.
#[derive(Debug, Clone, PartialEq)]
pub struct ContactResponse {
    pub front_mps2: Vec<f64>,
    pub rear_mps2: Vec<f64>,
}

impl HalfCar {
    fn validate(&self) -> Result<()> {
        let checks = [
            ("body_mass_kg", self.body_mass_kg, true),
            ("pitch_inertia_kgm2", self.pitch_inertia_kgm2, true),
            ("front_arm_m", self.front_arm_m, false),
            ("rear_arm_m", self.rear_arm_m, false),
        ];
        for (what, v, positive) in checks {
            if !v.is_finite() || v < 0.0 || (positive && v == 0.0) {
                return Err(DspError::InvalidParameter {
                    what,
                    value: v,
                    reason: "must be finite and non-negative (masses positive)",
                });
            }
        }
        if self.front_arm_m + self.rear_arm_m <= 0.0 {
            return Err(DspError::InvalidParameter {
                what: "front_arm_m + rear_arm_m",
                value: self.front_arm_m + self.rear_arm_m,
                reason: "the axles must be apart",
            });
        }
        for a in [&self.front, &self.rear] {
            let vals = [
                ("unsprung_mass_kg", a.unsprung_mass_kg),
                ("suspension_stiffness_npm", a.suspension_stiffness_npm),
                ("tyre_stiffness_npm", a.tyre_stiffness_npm),
                ("suspension_damping_nspm", a.suspension_damping_nspm),
                ("tyre_damping_nspm", a.tyre_damping_nspm),
            ];
            for (what, v) in vals {
                let positive = !what.ends_with("damping_nspm");
                if !v.is_finite() || v < 0.0 || (positive && v == 0.0) {
                    return Err(DspError::InvalidParameter {
                        what,
                        value: v,
                        reason: "must be finite; masses and stiffnesses positive",
                    });
                }
            }
        }
        Ok(())
    }

    /// `T(w)` with `[A_c,f, A_c,r] = T [A_u,f, A_u,r]` at `freq_hz` (> 0).
    pub fn contact_transfer(&self, freq_hz: f64) -> [[Complex64; 2]; 2] {
        let w = 2.0 * std::f64::consts::PI * freq_hz;
        let i = Complex64::new(0.0, 1.0);
        let axles = [&self.front, &self.rear];
        let zs: [Complex64; 2] = std::array::from_fn(|k| {
            axles[k].suspension_stiffness_npm + i * w * axles[k].suspension_damping_nspm
        });
        let zt: [Complex64; 2] = std::array::from_fn(|k| {
            axles[k].tyre_stiffness_npm + i * w * axles[k].tyre_damping_nspm
        });
        let arm = [self.front_arm_m, -self.rear_arm_m];
        // S = -w^2 M_b + P^T Z P, Q = P^T Z (maps Y_u to body forces).
        let w2 = w * w;
        let s00 = -w2 * self.body_mass_kg + zs[0] + zs[1];
        let s01 = zs[0] * arm[0] + zs[1] * arm[1];
        let s11 = -w2 * self.pitch_inertia_kgm2 + zs[0] * arm[0] * arm[0] + zs[1] * arm[1] * arm[1];
        let det = s00 * s11 - s01 * s01;
        let inv = [[s11 / det, -s01 / det], [-s01 / det, s00 / det]];
        let q = [[zs[0], zs[1]], [zs[0] * arm[0], zs[1] * arm[1]]];
        // Body displacement per unit axle displacement j: B = S^-1 Q (2 x 2).
        let b: [[Complex64; 2]; 2] = std::array::from_fn(|r| {
            std::array::from_fn(|c| inv[r][0] * q[0][c] + inv[r][1] * q[1][c])
        });
        std::array::from_fn(|r| {
            std::array::from_fn(|c| {
                // Attachment point r per unit Y_u,c.
                let ya = b[0][c] + arm[r] * b[1][c];
                let own = if r == c { 1.0 } else { 0.0 };
                let mass = if r == c {
                    w2 * axles[r].unsprung_mass_kg
                } else {
                    0.0
                };
                own - (mass + zs[r] * (ya - own)) / zt[r]
            })
        })
    }
}

fn band_weight(f: f64, o: &ContactOptions) -> f64 {
    let ramp = |u: f64| 0.5 - 0.5 * (std::f64::consts::PI * u.clamp(0.0, 1.0)).cos();
    let lo = if o.highpass_hz > 0.0 {
        ramp((f - 0.5 * o.highpass_hz) / (0.5 * o.highpass_hz))
    } else {
        1.0
    };
    let hi = if f <= o.lowpass_hz {
        1.0
    } else if o.taper_hz > 0.0 {
        1.0 - ramp((f - o.lowpass_hz) / o.taper_hz)
    } else {
        0.0
    };
    lo * hi
}

/// Converts both axle accelerations (same sampling) to contact-point accelerations.
///
/// The records are mean-removed and zero-padded to twice their length before the FFT, so the
/// filter's response does not wrap around; samples within about one body period of the ends
/// are less accurate than the rest.
pub fn contact_accelerations(
    front_mps2: &[f64],
    rear_mps2: &[f64],
    fs_hz: f64,
    car: &HalfCar,
    options: &ContactOptions,
) -> Result<ContactResponse> {
    check_signal("front_mps2", front_mps2)?;
    check_signal("rear_mps2", rear_mps2)?;
    check_fs(fs_hz)?;
    car.validate()?;
    if rear_mps2.len() != front_mps2.len() {
        return Err(DspError::LengthMismatch {
            what: "rear_mps2",
            expected: front_mps2.len(),
            found: rear_mps2.len(),
        });
    }
    let valid = options.highpass_hz >= 0.0
        && options.lowpass_hz > options.highpass_hz
        && options.taper_hz >= 0.0
        && options.lowpass_hz.is_finite();
    if !valid {
        return Err(DspError::InvalidParameter {
            what: "contact options",
            value: options.lowpass_hz,
            reason: "need 0 <= highpass_hz < lowpass_hz and taper_hz >= 0",
        });
    }
    let n = front_mps2.len();
    let nfft = (2 * n).next_power_of_two();
    let mut planner = RealFftPlanner::<f64>::new();
    let fwd = planner.plan_fft_forward(nfft);
    let inv = planner.plan_fft_inverse(nfft);
    let spectrum_of = |x: &[f64]| -> Result<Vec<Complex64>> {
        let mean = x.iter().sum::<f64>() / n as f64;
        let mut buf = vec![0.0; nfft];
        for (b, v) in buf.iter_mut().zip(x) {
            *b = v - mean;
        }
        let mut out = fwd.make_output_vec();
        fwd.process(&mut buf, &mut out)
            .map_err(|_| DspError::TooShort {
                what: "fft buffer",
                needed: nfft,
                found: buf.len(),
            })?;
        Ok(out)
    };
    let (sf, sr) = (spectrum_of(front_mps2)?, spectrum_of(rear_mps2)?);
    let mut cf = vec![Complex64::new(0.0, 0.0); sf.len()];
    let mut cr = cf.clone();
    for k in 1..sf.len() {
        let f = k as f64 * fs_hz / nfft as f64;
        let w = band_weight(f, options);
        if w == 0.0 {
            continue;
        }
        let t = car.contact_transfer(f);
        cf[k] = (t[0][0] * sf[k] + t[0][1] * sr[k]) * w;
        cr[k] = (t[1][0] * sf[k] + t[1][1] * sr[k]) * w;
    }
    let last = cf.len() - 1;
    // A real signal's Nyquist bin must be real.
    cf[last].im = 0.0;
    cr[last].im = 0.0;
    let back = |mut spec: Vec<Complex64>| -> Result<Vec<f64>> {
        let mut out = inv.make_output_vec();
        inv.process(&mut spec, &mut out)
            .map_err(|_| DspError::TooShort {
                what: "inverse fft buffer",
                needed: nfft,
                found: out.len(),
            })?;
        out.truncate(n);
        let scale = 1.0 / nfft as f64;
        out.iter_mut().for_each(|v| *v *= scale);
        Ok(out)
    };
    Ok(ContactResponse {
        front_mps2: back(cf)?,
        rear_mps2: back(cr)?,
    })
}
