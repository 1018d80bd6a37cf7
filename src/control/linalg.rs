//! Small in-place dense solves on preallocated buffers (no allocation).

use nalgebra::{DMatrix, DVector, Dim, Dyn, Matrix, StorageMut};

use super::ControlError;

/// `X ← L⁻¹ X` for lower-triangular `L` (n×n), every column of `x` (n×k).
pub fn solve_lower(l: &DMatrix<f64>, x: &mut DMatrix<f64>) {
    let n = l.nrows();
    for c in 0..x.ncols() {
        for i in 0..n {
            let mut s = x[(i, c)];
            for k in 0..i {
                s -= l[(i, k)] * x[(k, c)];
            }
            x[(i, c)] = s / l[(i, i)];
        }
    }
}

/// `X ← L⁻ᵀ X` for lower-triangular `L` (n×n), every column of `x` (n×k).
pub fn solve_lower_transpose(l: &DMatrix<f64>, x: &mut DMatrix<f64>) {
    let n = l.nrows();
    for c in 0..x.ncols() {
        for i in (0..n).rev() {
            let mut s = x[(i, c)];
            for k in (i + 1)..n {
                s -= l[(k, i)] * x[(k, c)];
            }
            x[(i, c)] = s / l[(i, i)];
        }
    }
}

/// Cholesky `A = L Lᵀ` in place (lower triangle of `a` becomes `L`, upper zeroed).
pub fn cholesky_in_place(a: &mut DMatrix<f64>) -> Result<(), ControlError> {
    let n = a.nrows();
    for j in 0..n {
        let mut d = a[(j, j)];
        for k in 0..j {
            d -= a[(j, k)] * a[(j, k)];
        }
        if d <= 0.0 || !d.is_finite() {
            return Err(ControlError::NotPositiveDefinite(
                "reduced null-space inertia Zᵀ M Z",
            ));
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

/// Solves `L Lᵀ x = b` in place with the factor of [`cholesky_in_place`].
pub fn cholesky_solve(l: &DMatrix<f64>, x: &mut DVector<f64>) {
    let n = l.nrows();
    for i in 0..n {
        let mut s = x[i];
        for k in 0..i {
            s -= l[(i, k)] * x[k];
        }
        x[i] = s / l[(i, i)];
    }
    for i in (0..n).rev() {
        let mut s = x[i];
        for k in (i + 1)..n {
            s -= l[(k, i)] * x[k];
        }
        x[i] = s / l[(i, i)];
    }
}

/// Solves `A X = B` in place by Gaussian elimination with partial pivoting; `x` holds `B`
/// (n×k) on entry, `a` (n×n) is overwritten. Errors on a zero pivot (singular `A`).
pub fn gauss_solve<C: Dim, S: StorageMut<f64, Dyn, C>>(
    a: &mut DMatrix<f64>,
    x: &mut Matrix<f64, Dyn, C, S>,
    what: &'static str,
) -> Result<(), ControlError> {
    let n = a.nrows();
    let k = x.ncols();
    let scale = a.amax();
    for col in 0..n {
        let mut p = col;
        for r in (col + 1)..n {
            if a[(r, col)].abs() > a[(p, col)].abs() {
                p = r;
            }
        }
        let piv = a[(p, col)];
        if !piv.is_finite() || piv.abs() <= 1e-14 * scale {
            return Err(ControlError::Singular(what));
        }
        if p != col {
            a.swap_rows(p, col);
            x.swap_rows(p, col);
        }
        for r in (col + 1)..n {
            let f = a[(r, col)] / piv;
            if f == 0.0 {
                continue;
            }
            for c in col..n {
                a[(r, c)] -= f * a[(col, c)];
            }
            for c in 0..k {
                x[(r, c)] -= f * x[(col, c)];
            }
        }
    }
    for c in 0..k {
        for i in (0..n).rev() {
            let mut s = x[(i, c)];
            for j in (i + 1)..n {
                s -= a[(i, j)] * x[(j, c)];
            }
            x[(i, c)] = s / a[(i, i)];
        }
    }
    Ok(())
}
