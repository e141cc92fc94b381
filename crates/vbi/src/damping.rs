//! Bridge damping models, both expressed as a viscous matrix C so the integrator stays linear.
//!
//! * Rayleigh: C = a M + b K with the same ratio xi on modes 1 and 2.
//! * Hysteresis (structural) damping as an equivalent viscous model: a loss factor eta = 2 xi
//!   gives C = (eta / w_ref) K, with w_ref the first circular frequency, so mode 1 has exactly the
//!   ratio xi and mode j has xi w_j / w_1 (the equivalent viscous damping matches the energy lost
//!   per cycle at w_ref).

use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

use crate::error::{Result, VbiError};

/// Which damping mechanism the viscous matrix represents.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum DampingModel {
    #[default]
    Rayleigh,
    Hysteresis,
}

impl DampingModel {
    /// The name used in configuration files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::Rayleigh => "rayleigh",
            Self::Hysteresis => "hysteresis",
        }
    }
}

impl std::str::FromStr for DampingModel {
    type Err = VbiError;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "rayleigh" => Ok(Self::Rayleigh),
            "hysteresis" => Ok(Self::Hysteresis),
            other => Err(VbiError::config(
                "damping_model",
                format!("unknown model `{other}`; allowed: rayleigh, hysteresis"),
            )),
        }
    }
}

/// Damping of the bridge: model and ratio.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Damping {
    #[serde(default)]
    pub model: DampingModel,
    /// Damping ratio xi in percent (0 to 20).
    pub ratio_percent: f64,
}

impl Damping {
    /// Checks the ratio range.
    pub fn validate(&self) -> Result<()> {
        if !(self.ratio_percent.is_finite() && (0.0..=20.0).contains(&self.ratio_percent)) {
            return Err(VbiError::config(
                "damping.ratio_percent",
                format!("must lie in [0, 20] %, got {}", self.ratio_percent),
            ));
        }
        Ok(())
    }

    /// Viscous matrix for the given mass, stiffness and first two circular frequencies.
    pub fn matrix(
        &self,
        mass: &DMatrix<f64>,
        stiffness: &DMatrix<f64>,
        w1: f64,
        w2: f64,
    ) -> Result<DMatrix<f64>> {
        self.validate()?;
        let xi = self.ratio_percent / 100.0;
        match self.model {
            DampingModel::Rayleigh => {
                let (a, b) = rayleigh_coefficients(xi, w1, w2);
                Ok(mass * a + stiffness * b)
            }
            DampingModel::Hysteresis => {
                let eta = 2.0 * xi;
                Ok(stiffness * (eta / w1))
            }
        }
    }
}

/// Rayleigh coefficients (a, b) giving ratio xi at circular frequencies w1 and w2.
pub fn rayleigh_coefficients(xi: f64, w1: f64, w2: f64) -> (f64, f64) {
    (2.0 * xi * w1 * w2 / (w1 + w2), 2.0 * xi / (w1 + w2))
}
