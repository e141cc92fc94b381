//! The crate's error type: every rejected input maps to one typed variant.

use thiserror::Error;

/// Everything that can go wrong in the signal chain.
///
/// The chain never panics on user input; it reports which argument was bad
/// (`what`) so that a caller processing many crossings can log and skip one.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum DspError {
    /// An input slice had no samples.
    #[error("{what}: input is empty")]
    Empty {
        /// Which argument was empty.
        what: &'static str,
    },
    /// An input contained NaN or an infinity.
    #[error("{what}: non-finite value at index {index}")]
    NonFinite {
        /// Which argument held the value.
        what: &'static str,
        /// Position of the first offending value.
        index: usize,
    },
    /// A scalar parameter was out of its domain (non-finite, not positive, ...).
    #[error("{what} = {value} is invalid: {reason}")]
    InvalidParameter {
        /// Which parameter.
        what: &'static str,
        /// The value that was passed.
        value: f64,
        /// Why it is rejected.
        reason: &'static str,
    },
    /// Two inputs that must have the same length did not.
    #[error("length mismatch: {what} has {found} samples, expected {expected}")]
    LengthMismatch {
        /// Which argument had the wrong length.
        what: &'static str,
        /// Length it should have had.
        expected: usize,
        /// Length it had.
        found: usize,
    },
    /// An input was shorter than the operation needs.
    #[error("{what}: need at least {needed} samples, got {found}")]
    TooShort {
        /// Which argument was too short.
        what: &'static str,
        /// Minimum usable length.
        needed: usize,
        /// Actual length.
        found: usize,
    },
    /// The travelled-distance track went backwards.
    #[error("distance track decreases at sample {index}")]
    DistanceDecreasing {
        /// First sample whose distance is below its predecessor's.
        index: usize,
    },
    /// Sample times that must strictly increase did not.
    #[error("{what}: not strictly increasing at index {index}")]
    NotIncreasing {
        /// Which argument.
        what: &'static str,
        /// First index whose value is not above its predecessor's.
        index: usize,
    },
    /// No sample satisfies the alignment constraints (the record covers less
    /// than one axle spacing plus the interpolator's support).
    #[error("alignment leaves no valid sample")]
    NoValidSamples,
    /// A requested FFT length is shorter than the segment it must hold.
    #[error("nfft = {nfft} is shorter than the segment length {segment}")]
    NfftTooSmall {
        /// Requested FFT length.
        nfft: usize,
        /// Segment length.
        segment: usize,
    },
    /// A Welch overlap that is not shorter than the segment.
    #[error("noverlap = {noverlap} must be less than nperseg = {nperseg}")]
    OverlapTooLarge {
        /// Requested overlap.
        noverlap: usize,
        /// Segment length.
        nperseg: usize,
    },
    /// A frequency band that holds no spectral bin.
    #[error("band [{lo_hz}, {hi_hz}] Hz contains no frequency bin")]
    EmptyBand {
        /// Lower band edge.
        lo_hz: f64,
        /// Upper band edge.
        hi_hz: f64,
    },
    /// A ratio whose reference is zero.
    #[error("{what}: reference value is zero")]
    ZeroReference {
        /// Which quantity was zero.
        what: &'static str,
    },
    /// A test statistic is undefined because both samples have zero spread.
    #[error("{what}: samples have zero variance")]
    ZeroVariance {
        /// Which test.
        what: &'static str,
    },
}

/// Result alias used across the crate.
pub type Result<T> = std::result::Result<T, DspError>;

/// Rejects NaN/inf early so that later arithmetic can assume finite data.
pub(crate) fn check_finite(what: &'static str, x: &[f64]) -> Result<()> {
    match x.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(DspError::NonFinite { what, index }),
        None => Ok(()),
    }
}

/// Rejects empty and non-finite slices in one call.
pub(crate) fn check_signal(what: &'static str, x: &[f64]) -> Result<()> {
    if x.is_empty() {
        return Err(DspError::Empty { what });
    }
    check_finite(what, x)
}

/// A sampling rate must be a finite positive number.
pub(crate) fn check_fs(fs_hz: f64) -> Result<()> {
    check_positive("fs_hz", fs_hz)
}

/// Shared validation for strictly positive, finite scalars.
pub(crate) fn check_positive(what: &'static str, value: f64) -> Result<()> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(DspError::InvalidParameter {
            what,
            value,
            reason: "must be finite and > 0",
        })
    }
}
