//! Euler-Bernoulli finite-element beam: Hermite elements, consistent mass, supports, and a
//! flexural rigidity that may vary along the span (damage).
//!
//! Degrees of freedom are the deflection `w` (positive upward) and rotation `theta` at each node,
//! numbered node by node; constrained ones are removed, so the reduced matrices stay banded.

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use crate::damage::StiffnessProfile;
use crate::error::{Result, VbiError, require_positive};

/// Boundary condition at one end of the beam.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Support {
    /// Deflection fixed, rotation free.
    Pinned,
    /// Deflection and rotation fixed.
    Fixed,
    /// Nothing fixed.
    Free,
}

/// Geometry, material and supports of the bridge beam.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BeamProperties {
    pub span_m: f64,
    pub elements: usize,
    pub youngs_modulus_pa: f64,
    pub mass_per_length_kgpm: f64,
    pub second_moment_m4: f64,
    /// Supports at the start and the end of the span.
    pub supports: [Support; 2],
}

impl BeamProperties {
    /// Checks every field, naming the first one that is out of range.
    pub fn validate(&self) -> Result<()> {
        require_positive("bridge.span_m", self.span_m)?;
        require_positive("bridge.youngs_modulus_pa", self.youngs_modulus_pa)?;
        require_positive("bridge.mass_per_length_kgpm", self.mass_per_length_kgpm)?;
        require_positive("bridge.second_moment_m4", self.second_moment_m4)?;
        if self.elements < 2 || self.elements > 2000 {
            return Err(VbiError::config(
                "bridge.elements",
                format!("must be between 2 and 2000, got {}", self.elements),
            ));
        }
        let constrained = self
            .supports
            .iter()
            .map(|s| match s {
                Support::Pinned => 1,
                Support::Fixed => 2,
                Support::Free => 0,
            })
            .sum::<usize>();
        if constrained < 2 {
            return Err(VbiError::config(
                "bridge.supports",
                format!(
                    "{:?} leaves the beam free to move as a rigid body",
                    self.supports
                ),
            ));
        }
        Ok(())
    }

    /// Flexural rigidity of the intact section, E J.
    pub fn flexural_rigidity_nm2(&self) -> f64 {
        self.youngs_modulus_pa * self.second_moment_m4
    }
}

/// Interpolation weights that give the beam deflection at one point from the reduced DOFs.
///
/// Constrained DOFs keep weight zero, so a contact never needs a branch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShapeVector {
    pub dofs: [usize; 4],
    pub weights: [f64; 4],
}

impl ShapeVector {
    /// The empty vector: a point off the beam.
    pub const ZERO: Self = Self {
        dofs: [0; 4],
        weights: [0.0; 4],
    };

    /// N^T y: the deflection (or velocity, acceleration) at the point.
    pub fn dot(&self, y: &[f64]) -> f64 {
        self.dofs
            .iter()
            .zip(self.weights)
            .map(|(&d, w)| w * y[d])
            .sum()
    }

    /// y += scale N: distributes a point force to the nodes.
    pub fn add_scaled_to(&self, y: &mut [f64], scale: f64) {
        for (&d, w) in self.dofs.iter().zip(self.weights) {
            y[d] += scale * w;
        }
    }

    /// True when the point carries no weight (off the deck).
    pub fn is_zero(&self) -> bool {
        self.weights.iter().all(|&w| w == 0.0)
    }
}

/// Hermite cubic shape functions on an element of length `l` at local coordinate `xi` in [0, 1].
pub fn hermite(xi: f64, l: f64) -> [f64; 4] {
    let xi2 = xi * xi;
    let xi3 = xi2 * xi;
    [
        1.0 - 3.0 * xi2 + 2.0 * xi3,
        l * (xi - 2.0 * xi2 + xi3),
        3.0 * xi2 - 2.0 * xi3,
        l * (xi3 - xi2),
    ]
}

/// Second derivatives (curvatures) of the Hermite shape functions with respect to position.
fn hermite_curvature(xi: f64, l: f64) -> [f64; 4] {
    [
        (12.0 * xi - 6.0) / (l * l),
        (6.0 * xi - 4.0) / l,
        (6.0 - 12.0 * xi) / (l * l),
        (6.0 * xi - 2.0) / l,
    ]
}

/// The assembled beam: reduced mass and stiffness matrices and the DOF map.
#[derive(Debug, Clone)]
pub struct Beam {
    pub properties: BeamProperties,
    pub element_length_m: f64,
    /// Full DOF index (2 per node) to reduced index; `None` where a support constrains it.
    dof_map: Vec<Option<usize>>,
    pub mass: DMatrix<f64>,
    pub stiffness: DMatrix<f64>,
}

impl Beam {
    /// Assembles the beam with the given flexural-rigidity profile along the span.
    pub fn assemble(properties: &BeamProperties, rigidity: &StiffnessProfile) -> Result<Self> {
        properties.validate()?;
        let n_el = properties.elements;
        let l = properties.span_m / n_el as f64;
        let n_nodes = n_el + 1;
        let mut constrained = vec![false; 2 * n_nodes];
        for (end, node) in [(0, 0), (1, n_el)] {
            match properties.supports[end] {
                Support::Pinned => constrained[2 * node] = true,
                Support::Fixed => {
                    constrained[2 * node] = true;
                    constrained[2 * node + 1] = true;
                }
                Support::Free => {}
            }
        }
        let mut dof_map = Vec::with_capacity(2 * n_nodes);
        let mut next = 0;
        for &c in &constrained {
            if c {
                dof_map.push(None);
            } else {
                dof_map.push(Some(next));
                next += 1;
            }
        }
        let n = next;
        let mut mass = DMatrix::zeros(n, n);
        let mut stiffness = DMatrix::zeros(n, n);
        let me = element_mass(properties.mass_per_length_kgpm, l);
        for e in 0..n_el {
            let x0 = e as f64 * l;
            let ke = element_stiffness(rigidity, x0, l);
            let map: [Option<usize>; 4] = [
                dof_map[2 * e],
                dof_map[2 * e + 1],
                dof_map[2 * e + 2],
                dof_map[2 * e + 3],
            ];
            for a in 0..4 {
                let Some(ra) = map[a] else { continue };
                for b in 0..4 {
                    let Some(rb) = map[b] else { continue };
                    mass[(ra, rb)] += me[a][b];
                    stiffness[(ra, rb)] += ke[a][b];
                }
            }
        }
        Ok(Self {
            properties: properties.clone(),
            element_length_m: l,
            dof_map,
            mass,
            stiffness,
        })
    }

    /// Number of reduced DOFs.
    pub fn dofs(&self) -> usize {
        self.mass.nrows()
    }

    /// Interpolation vector for the deflection at `x_m` from the start of the span; zero off the deck.
    pub fn shape_at(&self, x_m: f64) -> ShapeVector {
        let span = self.properties.span_m;
        if !(0.0..=span).contains(&x_m) {
            return ShapeVector::ZERO;
        }
        let l = self.element_length_m;
        let e = ((x_m / l).floor() as usize).min(self.properties.elements - 1);
        let xi = ((x_m - e as f64 * l) / l).clamp(0.0, 1.0);
        let n = hermite(xi, l);
        let mut out = ShapeVector::ZERO;
        for (k, nk) in n.iter().enumerate() {
            if let Some(r) = self.dof_map[2 * e + k] {
                out.dofs[k] = r;
                out.weights[k] = *nk;
            }
        }
        out
    }

    /// Deflection at `x_m` for a reduced displacement vector.
    pub fn deflection_at(&self, y: &DVector<f64>, x_m: f64) -> f64 {
        self.shape_at(x_m).dot(y.as_slice())
    }

    /// Expands a reduced vector to nodal deflections (constrained ones are zero).
    pub fn nodal_deflections(&self, y: &[f64]) -> Vec<f64> {
        (0..=self.properties.elements)
            .map(|node| self.dof_map[2 * node].map_or(0.0, |r| y[r]))
            .collect()
    }
}

/// Consistent mass matrix of a Hermite element.
fn element_mass(mu: f64, l: f64) -> [[f64; 4]; 4] {
    let c = mu * l / 420.0;
    let l2 = l * l;
    [
        [156.0 * c, 22.0 * l * c, 54.0 * c, -13.0 * l * c],
        [22.0 * l * c, 4.0 * l2 * c, 13.0 * l * c, -3.0 * l2 * c],
        [54.0 * c, 13.0 * l * c, 156.0 * c, -22.0 * l * c],
        [-13.0 * l * c, -3.0 * l2 * c, -22.0 * l * c, 4.0 * l2 * c],
    ]
}

/// Element stiffness for a rigidity that is piecewise linear along the element.
///
/// The integrand EI(x) B^T B is then a piecewise cubic, so three-point Gauss-Legendre on each
/// linear piece integrates it exactly.
fn element_stiffness(rigidity: &StiffnessProfile, x0: f64, l: f64) -> [[f64; 4]; 4] {
    const GAUSS: [(f64, f64); 3] = [
        (-0.774_596_669_241_483_4, 5.0 / 9.0),
        (0.0, 8.0 / 9.0),
        (0.774_596_669_241_483_4, 5.0 / 9.0),
    ];
    let mut k = [[0.0; 4]; 4];
    let breaks = rigidity.breakpoints_within(x0, x0 + l);
    for piece in breaks.windows(2) {
        let (a, b) = (piece[0], piece[1]);
        let half = 0.5 * (b - a);
        let mid = 0.5 * (a + b);
        for (g, w) in GAUSS {
            let x = mid + half * g;
            let ei = rigidity.at(x);
            let bvec = hermite_curvature((x - x0) / l, l);
            for i in 0..4 {
                for j in 0..4 {
                    k[i][j] += w * half * ei * bvec[i] * bvec[j];
                }
            }
        }
    }
    k
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper_beam() -> BeamProperties {
        BeamProperties {
            span_m: 15.0,
            elements: 20,
            youngs_modulus_pa: 3.5e10,
            mass_per_length_kgpm: 28_125.0,
            second_moment_m4: 0.5273,
            supports: [Support::Pinned, Support::Pinned],
        }
    }

    #[test]
    fn uniform_element_stiffness_matches_closed_form() {
        let p = paper_beam();
        let profile = StiffnessProfile::uniform(p.flexural_rigidity_nm2());
        let l = 0.75;
        let k = element_stiffness(&profile, 0.0, l);
        let ei = p.flexural_rigidity_nm2();
        let c = ei / (l * l * l);
        let expected = [
            [12.0 * c, 6.0 * l * c, -12.0 * c, 6.0 * l * c],
            [6.0 * l * c, 4.0 * l * l * c, -6.0 * l * c, 2.0 * l * l * c],
        ];
        for i in 0..2 {
            for j in 0..4 {
                assert!(
                    (k[i][j] - expected[i][j]).abs() < 1e-9 * c.abs(),
                    "k[{i}][{j}]"
                );
            }
        }
    }

    #[test]
    fn simply_supported_beam_has_two_dofs_per_node_less_two() {
        let p = paper_beam();
        let beam = Beam::assemble(&p, &StiffnessProfile::uniform(p.flexural_rigidity_nm2()))
            .expect("valid beam");
        assert_eq!(beam.dofs(), 40);
        // Total mass seen by a rigid vertical unit motion of the free DOFs is not meaningful with
        // pinned ends, but the mass matrix must be symmetric positive definite.
        assert!(beam.mass.clone().cholesky().is_some());
        let asym = (&beam.stiffness - beam.stiffness.transpose()).amax();
        assert!(asym < 1e-12 * beam.stiffness.amax(), "asymmetry {asym}");
    }

    #[test]
    fn shape_vector_is_zero_off_the_deck_and_interpolates_on_it() {
        let p = paper_beam();
        let beam = Beam::assemble(&p, &StiffnessProfile::uniform(p.flexural_rigidity_nm2()))
            .expect("valid beam");
        assert!(beam.shape_at(-0.1).is_zero());
        assert!(beam.shape_at(15.1).is_zero());
        let s = beam.shape_at(0.0);
        assert!(
            s.weights.iter().all(|w| w.abs() < 1e-15),
            "support node carries no deflection"
        );
        let h = hermite(0.3, 2.0);
        assert!(
            (h[0] + h[2] - 1.0).abs() < 1e-15,
            "partition of unity for translation"
        );
    }

    #[test]
    fn rigid_body_supports_are_rejected() {
        let mut p = paper_beam();
        p.supports = [Support::Pinned, Support::Free];
        assert!(matches!(p.validate(), Err(VbiError::InvalidConfig { .. })));
        p.supports = [Support::Fixed, Support::Free];
        assert!(p.validate().is_ok());
    }
}
