//! Flexural rigidity along the span: intact, per-element factors, and cracks after Sinha et al.
//! (2002), a triangular loss of stiffness over three beam depths centred on the crack.
//!
//! For a rectangular section of depth h with a crack of depth delta * h the second moment at the
//! crack is J (1 - delta)^3; the rigidity falls linearly from E J at 1.5 h either side of the
//! crack to that value at the crack.

use serde::{Deserialize, Serialize};

use crate::error::{Result, VbiError, require_positive};

/// One crack: where, how deep relative to the beam depth, and the depth that sets the zone length.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Crack {
    /// Crack depth over beam depth, 0 to 0.5 (the paper's delta); values up to 0.9 are accepted.
    pub delta: f64,
    /// Position of the crack from the start of the span.
    pub at_m: f64,
    /// Overall beam depth h; the damaged zone is 3 h long.
    pub beam_depth_m: f64,
}

/// Crack position the paper leaves open, chosen so the model meets its Table 3 (quarter span of
/// the 15 m beam); see `tests/beam_analytic.rs`.
pub const PAPER_CRACK_AT_M: f64 = 3.75;
/// Beam depth the paper leaves open, chosen with [`PAPER_CRACK_AT_M`].
pub const PAPER_BEAM_DEPTH_M: f64 = 1.1;

impl Crack {
    /// A crack of relative depth `delta` where the paper's Table 3 is met (quarter span, 1.1 m
    /// deep beam).
    pub fn paper(delta: f64) -> Self {
        Self {
            delta,
            at_m: PAPER_CRACK_AT_M,
            beam_depth_m: PAPER_BEAM_DEPTH_M,
        }
    }

    fn validate(&self, span_m: f64) -> Result<()> {
        if !(0.0..=0.9).contains(&self.delta) {
            return Err(VbiError::config(
                "crack.delta",
                format!(
                    "must lie in [0, 0.9] (the paper uses 0 to 0.5), got {}",
                    self.delta
                ),
            ));
        }
        if !(0.0..=span_m).contains(&self.at_m) {
            return Err(VbiError::config(
                "crack.at_m",
                format!("must lie on the span [0, {span_m}], got {}", self.at_m),
            ));
        }
        require_positive("crack.beam_depth_m", self.beam_depth_m)
    }

    /// Relative loss of rigidity at the crack itself, 1 - (1 - delta)^3.
    pub fn loss_at_crack(&self) -> f64 {
        1.0 - (1.0 - self.delta).powi(3)
    }

    /// Half length of the damaged zone, 1.5 h.
    pub fn half_zone_m(&self) -> f64 {
        1.5 * self.beam_depth_m
    }
}

/// E J(x) as a piecewise-linear function of position.
#[derive(Debug, Clone, PartialEq)]
pub struct StiffnessProfile {
    intact_nm2: f64,
    span_m: f64,
    cracks: Vec<Crack>,
    /// Optional factor per element (1 = intact), for damage given element by element.
    element_factors: Vec<f64>,
}

impl StiffnessProfile {
    /// Intact beam of constant rigidity.
    pub fn uniform(intact_nm2: f64) -> Self {
        Self {
            intact_nm2,
            span_m: f64::INFINITY,
            cracks: Vec::new(),
            element_factors: Vec::new(),
        }
    }

    /// Beam with the given cracks and element factors on a span of `span_m`.
    pub fn new(
        intact_nm2: f64,
        span_m: f64,
        cracks: &[Crack],
        element_factors: &[f64],
    ) -> Result<Self> {
        require_positive("bridge.rigidity", intact_nm2)?;
        for c in cracks {
            c.validate(span_m)?;
        }
        for (i, &f) in element_factors.iter().enumerate() {
            if !(f.is_finite() && f > 0.0 && f <= 1.0) {
                return Err(VbiError::config(
                    format!("bridge.element_stiffness_factors[{i}]"),
                    format!("must lie in (0, 1], got {f}"),
                ));
            }
        }
        Ok(Self {
            intact_nm2,
            span_m,
            cracks: cracks.to_vec(),
            element_factors: element_factors.to_vec(),
        })
    }

    /// E J at `x_m`. Overlapping cracks combine multiplicatively.
    pub fn at(&self, x_m: f64) -> f64 {
        let mut ei = self.intact_nm2;
        if !self.element_factors.is_empty() && self.span_m.is_finite() {
            let n = self.element_factors.len();
            let e = ((x_m / self.span_m * n as f64).floor().max(0.0) as usize).min(n - 1);
            ei *= self.element_factors[e];
        }
        for c in &self.cracks {
            let r = (x_m - c.at_m).abs() / c.half_zone_m();
            if r < 1.0 {
                ei *= 1.0 - c.loss_at_crack() * (1.0 - r);
            }
        }
        ei
    }

    /// Sorted points in [a, b] between which the profile is linear (a and b included).
    pub fn breakpoints_within(&self, a: f64, b: f64) -> Vec<f64> {
        let mut pts = vec![a, b];
        for c in &self.cracks {
            for p in [c.at_m - c.half_zone_m(), c.at_m, c.at_m + c.half_zone_m()] {
                if p > a && p < b {
                    pts.push(p);
                }
            }
        }
        pts.sort_by(f64::total_cmp);
        pts.dedup_by(|x, y| (*x - *y).abs() < 1e-12);
        pts
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crack_profile_is_triangular_with_the_cubic_loss_at_the_crack() {
        let crack = Crack {
            delta: 0.5,
            at_m: 7.5,
            beam_depth_m: 1.0,
        };
        let p = StiffnessProfile::new(1.0, 15.0, &[crack], &[]).expect("valid crack");
        assert!((p.at(7.5) - 0.125).abs() < 1e-12);
        assert!((p.at(6.0) - 1.0).abs() < 1e-12);
        assert!((p.at(9.0) - 1.0).abs() < 1e-12);
        assert!((p.at(6.75) - (1.0 - 0.875 * 0.5)).abs() < 1e-12);
        assert_eq!(p.breakpoints_within(5.0, 8.0), vec![5.0, 6.0, 7.5, 8.0]);
    }

    #[test]
    fn bad_crack_values_name_the_key() {
        let crack = Crack {
            delta: 1.2,
            at_m: 7.5,
            beam_depth_m: 1.0,
        };
        let err = StiffnessProfile::new(1.0, 15.0, &[crack], &[]).expect_err("delta too large");
        assert!(err.to_string().contains("crack.delta"), "{err}");
    }
}
