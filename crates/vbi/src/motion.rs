//! Longitudinal motion of the vehicle: constant speed or constant acceleration (braking or
//! speeding up over the bridge).

use serde::{Deserialize, Serialize};

use crate::error::{Result, VbiError, require_positive};

/// Front-axle position x(t) = x0 + v0 t + a t^2 / 2.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpeedProfile {
    /// Speed when the front axle is at the start of the approach.
    pub speed_mps: f64,
    /// Constant longitudinal acceleration (negative: braking).
    #[serde(default)]
    pub accel_mps2: f64,
}

impl SpeedProfile {
    /// Constant speed.
    pub fn constant(speed_mps: f64) -> Self {
        Self {
            speed_mps,
            accel_mps2: 0.0,
        }
    }

    /// Checks the values.
    pub fn validate(&self) -> Result<()> {
        require_positive("motion.speed_mps", self.speed_mps)?;
        if !self.accel_mps2.is_finite() || self.accel_mps2.abs() > 10.0 {
            return Err(VbiError::config(
                "motion.accel_mps2",
                format!(
                    "must be finite with |a| <= 10 m/s^2, got {}",
                    self.accel_mps2
                ),
            ));
        }
        Ok(())
    }

    /// Distance travelled after `t_s`.
    pub fn distance_m(&self, t_s: f64) -> f64 {
        self.speed_mps * t_s + 0.5 * self.accel_mps2 * t_s * t_s
    }

    /// Speed after `t_s`.
    pub fn speed_at(&self, t_s: f64) -> f64 {
        self.speed_mps + self.accel_mps2 * t_s
    }

    /// Time to travel `distance_m`, or an error if the vehicle stops first.
    pub fn time_to_travel(&self, distance_m: f64) -> Result<f64> {
        let (v, a) = (self.speed_mps, self.accel_mps2);
        if a.abs() < 1e-12 {
            return Ok(distance_m / v);
        }
        let disc = v * v + 2.0 * a * distance_m;
        if disc <= 1e-9 {
            let stop = -v * v / (2.0 * a);
            return Err(VbiError::config(
                "motion.accel_mps2",
                format!(
                    "the vehicle stops after {stop:.1} m, before it has travelled the {distance_m:.1} m \
                     needed to clear the bridge"
                ),
            ));
        }
        Ok((disc.sqrt() - v) / a)
    }
}

/// Integration scheme of the coupled system.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", tag = "name")]
pub enum Scheme {
    /// Wilson-theta (the paper's; theta = 1.420815 by default).
    WilsonTheta { theta: f64 },
    /// Newmark average acceleration (trapezoidal rule), for cross-checks.
    NewmarkAverage,
}

impl Default for Scheme {
    fn default() -> Self {
        Self::WilsonTheta { theta: 1.420815 }
    }
}

/// Solver settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SolverSettings {
    #[serde(default = "default_dt")]
    pub dt_s: f64,
    #[serde(default)]
    pub scheme: Scheme,
    /// Free vibration simulated after the last axle has left the bridge.
    #[serde(default)]
    pub tail_s: f64,
    /// How long the vehicle drives alone before the start to settle into steady state on the
    /// road; absent: long enough for its slowest mode to decay to 1e-3; 0: start quasi-static.
    #[serde(default)]
    pub settle_s: Option<f64>,
}

fn default_dt() -> f64 {
    1e-3
}

impl Default for SolverSettings {
    fn default() -> Self {
        Self {
            dt_s: default_dt(),
            scheme: Scheme::default(),
            tail_s: 0.0,
            settle_s: None,
        }
    }
}

impl SolverSettings {
    /// Checks the values.
    pub fn validate(&self) -> Result<()> {
        require_positive("solver.dt_s", self.dt_s)?;
        if self.dt_s > 0.05 {
            return Err(VbiError::config("solver.dt_s", "must be at most 0.05 s"));
        }
        if !(self.tail_s.is_finite() && (0.0..=600.0).contains(&self.tail_s)) {
            return Err(VbiError::config("solver.tail_s", "must lie in [0, 600] s"));
        }
        if let Some(t) = self.settle_s
            && !(t.is_finite() && (0.0..=600.0).contains(&t))
        {
            return Err(VbiError::config(
                "solver.settle_s",
                "must lie in [0, 600] s",
            ));
        }
        if let Scheme::WilsonTheta { theta } = self.scheme
            && !(1.37..=2.0).contains(&theta)
        {
            return Err(VbiError::config(
                "solver.scheme.theta",
                format!("must lie in [1.37, 2.0] for unconditional stability, got {theta}"),
            ));
        }
        Ok(())
    }
}
