//! A minimal compressed-row matrix for the banded FE mat-vecs of every time step.

use nalgebra::DMatrix;

/// Row-compressed copy of the non-zero entries of a dense matrix.
#[derive(Debug, Clone, PartialEq)]
pub struct CsrMatrix {
    row_start: Vec<usize>,
    cols: Vec<usize>,
    values: Vec<f64>,
}

impl CsrMatrix {
    /// Keeps the exactly non-zero entries of `m`.
    pub fn from_dense(m: &DMatrix<f64>) -> Self {
        let mut row_start = Vec::with_capacity(m.nrows() + 1);
        let (mut cols, mut values) = (Vec::new(), Vec::new());
        row_start.push(0);
        for i in 0..m.nrows() {
            for j in 0..m.ncols() {
                let v = m[(i, j)];
                if v != 0.0 {
                    cols.push(j);
                    values.push(v);
                }
            }
            row_start.push(cols.len());
        }
        Self {
            row_start,
            cols,
            values,
        }
    }

    /// y += A x.
    pub fn mul_add(&self, x: &[f64], y: &mut [f64]) {
        for (i, yi) in y.iter_mut().enumerate() {
            let (a, b) = (self.row_start[i], self.row_start[i + 1]);
            let mut acc = 0.0;
            for k in a..b {
                acc += self.values[k] * x[self.cols[k]];
            }
            *yi += acc;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_dense_product() {
        let m = DMatrix::from_row_slice(3, 3, &[1.0, 0.0, 2.0, 0.0, 3.0, 0.0, 4.0, 0.0, 5.0]);
        let x = [1.0, -2.0, 0.5];
        let mut y = [10.0, 0.0, 0.0];
        CsrMatrix::from_dense(&m).mul_add(&x, &mut y);
        assert_eq!(y, [12.0, -6.0, 6.5]);
    }
}
