//! Error type of the simulator: every failure names the configuration key or quantity at fault.

use thiserror::Error;

/// What went wrong while building or running a simulation.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum VbiError {
    /// A configuration value is out of its allowed range or inconsistent with another one.
    #[error("invalid value for `{key}`: {reason}")]
    InvalidConfig { key: String, reason: String },
    /// A configuration text (TOML or CSV) could not be parsed.
    #[error("cannot parse {what}: {reason}")]
    Parse { what: String, reason: String },
    /// A linear-algebra step failed (for example a singular or non-positive-definite matrix).
    #[error("numerical failure in {what}: {reason}")]
    Numerical { what: String, reason: String },
}

impl VbiError {
    pub(crate) fn config(key: impl Into<String>, reason: impl Into<String>) -> Self {
        Self::InvalidConfig {
            key: key.into(),
            reason: reason.into(),
        }
    }

    pub(crate) fn numerical(what: impl Into<String>, reason: impl Into<String>) -> Self {
        Self::Numerical {
            what: what.into(),
            reason: reason.into(),
        }
    }
}

/// Result alias used throughout the crate.
pub type Result<T> = std::result::Result<T, VbiError>;

/// Checks that `value` is finite and strictly positive, naming `key` otherwise.
pub(crate) fn require_positive(key: &str, value: f64) -> Result<()> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(VbiError::config(
            key,
            format!("must be a finite number > 0, got {value}"),
        ))
    }
}

/// Checks that `value` is finite and not negative, naming `key` otherwise.
pub(crate) fn require_non_negative(key: &str, value: f64) -> Result<()> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(VbiError::config(
            key,
            format!("must be a finite number >= 0, got {value}"),
        ))
    }
}
