//! Errors of the trailer's position and speed inputs, seeded: a consumer GNSS receiver's
//! position error (a slowly wandering first-order Gauss-Markov part of 1-3 m plus white
//! fix-to-fix jitter, independently per horizontal axis), its course error, stretches of the
//! route without a fix (under a truss, a tunnel) and a wheel-based speed that reads a fixed
//! fraction fast or slow (tyre wear, pressure, load). The default is exact input.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use crate::error::{Result, VbiError, require_non_negative, require_positive};

/// What is wrong with the position and speed inputs (scenario section `[gnss]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GnssErrorConfig {
    /// Standard deviation of the wandering position error per horizontal axis, m.
    pub sigma_m: f64,
    /// Correlation time of the wandering error, s.
    pub correlation_s: f64,
    /// Standard deviation of the white fix-to-fix jitter per horizontal axis, m.
    pub jitter_m: f64,
    /// Standard deviation of the reported course, degrees.
    pub heading_sigma_deg: f64,
    /// Stretches without a fix, `[from, to]` front trailer axle position from the deck start, m.
    pub dropouts_m: Vec<[f64; 2]>,
    /// Relative error of the wheel-based speed: 0.03 reads 3 % fast.
    pub wheel_speed_bias: f64,
    /// Seed of the errors; derived from the scenario seed when absent.
    pub seed: Option<u64>,
}

impl Default for GnssErrorConfig {
    fn default() -> Self {
        Self {
            sigma_m: 0.0,
            correlation_s: 30.0,
            jitter_m: 0.0,
            heading_sigma_deg: 0.0,
            dropouts_m: Vec::new(),
            wheel_speed_bias: 0.0,
            seed: None,
        }
    }
}

impl GnssErrorConfig {
    /// A consumer receiver: 2 m per axis (a circular error probable of 2.4 m) wandering over
    /// 30 s, 0.3 m jitter, 1.5 degrees of course.
    pub fn consumer() -> Self {
        Self {
            sigma_m: 2.0,
            correlation_s: 30.0,
            jitter_m: 0.3,
            heading_sigma_deg: 1.5,
            ..Self::default()
        }
    }

    /// Checks every value, naming the first key at fault.
    pub fn validate(&self) -> Result<()> {
        require_non_negative("gnss.sigma_m", self.sigma_m)?;
        require_positive("gnss.correlation_s", self.correlation_s)?;
        require_non_negative("gnss.jitter_m", self.jitter_m)?;
        require_non_negative("gnss.heading_sigma_deg", self.heading_sigma_deg)?;
        if !(self.wheel_speed_bias.is_finite() && self.wheel_speed_bias.abs() < 0.5) {
            return Err(VbiError::config(
                "gnss.wheel_speed_bias",
                format!("must lie in (-0.5, 0.5), got {}", self.wheel_speed_bias),
            ));
        }
        for (i, [from, to]) in self.dropouts_m.iter().enumerate() {
            if !(from.is_finite() && to.is_finite() && from < to) {
                return Err(VbiError::config(
                    format!("gnss.dropouts_m[{i}]"),
                    format!("must be [from, to] with from < to, got [{from}, {to}]"),
                ));
            }
        }
        Ok(())
    }
}

/// One fix's errors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FixError {
    /// Added to the true position, east and north, m.
    pub east_m: f64,
    pub north_m: f64,
    /// Added to the true course, degrees.
    pub heading_deg: f64,
    /// False inside a dropout: the receiver reports no fix.
    pub has_fix: bool,
}

/// The error sequence of one run, fix by fix, in time order.
#[derive(Debug, Clone)]
pub struct GnssErrors {
    cfg: GnssErrorConfig,
    rng: ChaCha8Rng,
    /// Wandering error east and north and the time it was last stepped to, s.
    wander: Option<(f64, f64, f64)>,
}

impl GnssErrors {
    /// The errors of `cfg`, seeded by its seed or else `seed`.
    pub fn new(cfg: &GnssErrorConfig, seed: u64) -> Result<Self> {
        cfg.validate()?;
        Ok(Self {
            rng: ChaCha8Rng::seed_from_u64(cfg.seed.unwrap_or(seed ^ 0x676e_7373)),
            cfg: cfg.clone(),
            wander: None,
        })
    }

    fn normal(&mut self) -> f64 {
        StandardNormal.sample(&mut self.rng)
    }

    /// The errors of the fix at `t_s` with the front trailer axle at `x_front_m` from the deck
    /// start. Times must not decrease.
    pub fn fix(&mut self, t_s: f64, x_front_m: f64) -> FixError {
        let sigma = self.cfg.sigma_m;
        let (e, n) = match self.wander {
            None => (sigma * self.normal(), sigma * self.normal()),
            Some((e, n, t0)) => {
                // Exact discretisation of the Gauss-Markov process over the step.
                let a = (-(t_s - t0).max(0.0) / self.cfg.correlation_s).exp();
                let b = sigma * (1.0 - a * a).sqrt();
                (a * e + b * self.normal(), a * n + b * self.normal())
            }
        };
        self.wander = Some((e, n, t_s));
        let jitter = self.cfg.jitter_m;
        let (je, jn) = (jitter * self.normal(), jitter * self.normal());
        let heading_deg = self.cfg.heading_sigma_deg * self.normal();
        let has_fix = !self
            .cfg
            .dropouts_m
            .iter()
            .any(|[from, to]| (*from..*to).contains(&x_front_m));
        FixError {
            east_m: e + je,
            north_m: n + jn,
            heading_deg,
            has_fix,
        }
    }

    /// The wheel-based speed reported for a true speed.
    pub fn wheel_speed(&self, true_mps: f64) -> f64 {
        true_mps * (1.0 + self.cfg.wheel_speed_bias)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_is_exact() {
        let mut g = GnssErrors::new(&GnssErrorConfig::default(), 1).expect("valid");
        for k in 0..100 {
            let f = g.fix(k as f64 * 0.1, k as f64);
            assert_eq!(
                (f.east_m, f.north_m, f.heading_deg, f.has_fix),
                (0.0, 0.0, 0.0, true)
            );
        }
        assert_eq!(g.wheel_speed(12.5), 12.5);
    }
}
