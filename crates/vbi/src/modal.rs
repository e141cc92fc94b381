//! Modal analysis: the generalised symmetric eigenproblem K phi = w^2 M phi.
//!
//! Solved by reducing with the Cholesky factor of M (M = L L^T, A = L^-1 K L^-T), so the
//! frequencies come from a standard symmetric eigenproblem and the mode shapes are M-orthonormal.

use nalgebra::DMatrix;

use crate::error::{Result, VbiError};

/// Natural frequencies (ascending) and mass-normalised mode shapes (one per column).
#[derive(Debug, Clone)]
pub struct Modes {
    pub circular_frequencies_rad_s: Vec<f64>,
    pub shapes: DMatrix<f64>,
}

impl Modes {
    /// Frequencies in Hz, ascending.
    pub fn frequencies_hz(&self) -> Vec<f64> {
        self.circular_frequencies_rad_s
            .iter()
            .map(|w| w / (2.0 * std::f64::consts::PI))
            .collect()
    }
}

/// Solves K phi = w^2 M phi for symmetric K and symmetric positive-definite M.
pub fn modal_analysis(stiffness: &DMatrix<f64>, mass: &DMatrix<f64>) -> Result<Modes> {
    let n = mass.nrows();
    if n == 0 || mass.ncols() != n || stiffness.shape() != (n, n) {
        return Err(VbiError::numerical(
            "modal analysis",
            format!(
                "mass {:?} and stiffness {:?} must be square and of one size",
                mass.shape(),
                stiffness.shape()
            ),
        ));
    }
    let chol = mass.clone().cholesky().ok_or_else(|| {
        VbiError::numerical("modal analysis", "mass matrix is not positive definite")
    })?;
    let l = chol.l();
    let l_inv = l
        .clone()
        .try_inverse()
        .ok_or_else(|| VbiError::numerical("modal analysis", "Cholesky factor is singular"))?;
    let mut a = &l_inv * stiffness * l_inv.transpose();
    // Symmetrise away round-off so the symmetric solver sees exactly what it expects.
    a = (&a + a.transpose()) * 0.5;
    let eig = a.symmetric_eigen();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&i, &j| eig.eigenvalues[i].total_cmp(&eig.eigenvalues[j]));
    let back = l_inv.transpose();
    let mut shapes = DMatrix::zeros(n, n);
    let mut omegas = Vec::with_capacity(n);
    for (col, &i) in order.iter().enumerate() {
        let lambda = eig.eigenvalues[i];
        if lambda < -1e-9 * eig.eigenvalues.amax() {
            return Err(VbiError::numerical(
                "modal analysis",
                format!("negative eigenvalue {lambda}: stiffness is not positive semi-definite"),
            ));
        }
        omegas.push(lambda.max(0.0).sqrt());
        let phi = &back * eig.eigenvectors.column(i);
        shapes.set_column(col, &phi);
    }
    Ok(Modes {
        circular_frequencies_rad_s: omegas,
        shapes,
    })
}
