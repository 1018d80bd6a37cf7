//! Cholesky factorisation `M = L Lᵀ` and solves with `M`, in place and allocation-free.

use nalgebra::{DMatrix, DVector};

use super::Data;

/// `M(q)` was not symmetric positive definite: pivot `index` was `pivot ≤ 0`.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[error("mass matrix is not positive definite (pivot {index} = {pivot:e})")]
pub struct NotPositiveDefinite {
    /// Row of the failed pivot.
    pub index: usize,
    /// Its value.
    pub pivot: f64,
}

/// Factors `data.m` (from [`crba`](fn@super::crba)) into `data.m_chol = L`, lower triangular.
pub fn factor_mass_matrix(data: &mut Data) -> Result<(), NotPositiveDefinite> {
    data.m_chol.copy_from(&data.m);
    cholesky_in_place(&mut data.m_chol)
}

/// Cholesky `A = L Lᵀ` of a symmetric positive definite `a` (n×n) in place: its lower
/// triangle becomes `L`, the upper triangle is zeroed.
pub fn cholesky_in_place(a: &mut DMatrix<f64>) -> Result<(), NotPositiveDefinite> {
    let n = a.nrows();
    for j in 0..n {
        let mut d = a[(j, j)];
        for k in 0..j {
            d -= a[(j, k)] * a[(j, k)];
        }
        if d <= 0.0 || !d.is_finite() {
            return Err(NotPositiveDefinite { index: j, pivot: d });
        }
        let d = d.sqrt();
        a[(j, j)] = d;
        for i in (j + 1)..n {
            let mut s = a[(i, j)];
            for k in 0..j {
                s -= a[(i, k)] * a[(j, k)];
            }
            a[(i, j)] = s / d;
        }
        for i in 0..j {
            a[(i, j)] = 0.0;
        }
    }
    Ok(())
}

/// Solves `M x = b` in place (`x` holds `b` on entry), with the factor of
/// [`factor_mass_matrix`].
pub fn solve_mass_matrix(data: &Data, x: &mut DVector<f64>) {
    cholesky_solve_in_place(&data.m_chol, x.as_mut_slice());
}

/// Solves `M X = B` in place for every column of `x` (n×k).
pub fn solve_mass_matrix_columns(data: &Data, x: &mut DMatrix<f64>) {
    for mut col in x.column_iter_mut() {
        cholesky_solve_in_place(&data.m_chol, col.as_mut_slice());
    }
}

/// Solves `L Lᵀ x = b` in place (`x` holds `b` on entry), `l` from [`cholesky_in_place`].
pub fn cholesky_solve_in_place(l: &DMatrix<f64>, x: &mut [f64]) {
    let n = x.len();
    // L y = b
    for i in 0..n {
        let mut s = x[i];
        for k in 0..i {
            s -= l[(i, k)] * x[k];
        }
        x[i] = s / l[(i, i)];
    }
    // Lᵀ x = y
    for i in (0..n).rev() {
        let mut s = x[i];
        for k in (i + 1)..n {
            s -= l[(k, i)] * x[k];
        }
        x[i] = s / l[(i, i)];
    }
}
