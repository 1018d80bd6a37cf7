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

/// `X ← L⁻ᵀ X` for lower-triangular `L` (n×n), every column of `x` (n×k, or a vector).
pub fn solve_lower_transpose<C: Dim, S: StorageMut<f64, Dyn, C>>(
    l: &DMatrix<f64>,
    x: &mut Matrix<f64, Dyn, C, S>,
) {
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

/// Cholesky `A = L Lᵀ` in place (lower triangle of `a` becomes `L`, upper zeroed): the
/// dynamics' [`crate::dynamics::cholesky_in_place`], with this module's error.
pub fn cholesky_in_place(a: &mut DMatrix<f64>) -> Result<(), ControlError> {
    crate::dynamics::cholesky_in_place(a)
        .map_err(|_| ControlError::NotPositiveDefinite("reduced null-space inertia Zᵀ M Z"))
}

/// Solves `L Lᵀ x = b` in place with the factor of [`cholesky_in_place`].
pub fn cholesky_solve(l: &DMatrix<f64>, x: &mut DVector<f64>) {
    crate::dynamics::cholesky_solve_in_place(l, x.as_mut_slice());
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

/// `C ← α A B + β C` (A: r×k, B: k×c, C: r×c) by plain loops. nalgebra's `gemm` hands
/// dynamic matrices larger than 5×5 to `matrixmultiply`, which allocates packing buffers.
pub fn gemm(alpha: f64, a: &DMatrix<f64>, b: &DMatrix<f64>, beta: f64, c: &mut DMatrix<f64>) {
    debug_assert_eq!(a.ncols(), b.nrows());
    debug_assert_eq!(c.shape(), (a.nrows(), b.ncols()));
    let (r, k) = a.shape();
    if r == 0 || k == 0 {
        if beta != 1.0 {
            c.scale_mut(beta);
        }
        return;
    }
    let (asl, bsl) = (a.as_slice(), b.as_slice());
    for (cj, bj) in c
        .as_mut_slice()
        .chunks_exact_mut(r)
        .zip(bsl.chunks_exact(k))
    {
        if beta == 0.0 {
            cj.fill(0.0);
        } else if beta != 1.0 {
            cj.iter_mut().for_each(|x| *x *= beta);
        }
        for (ap, &bp) in asl.chunks_exact(r).zip(bj) {
            let s = alpha * bp;
            if s == 0.0 {
                continue;
            }
            for (x, y) in cj.iter_mut().zip(ap) {
                *x += y * s;
            }
        }
    }
}

/// `C ← α Aᵀ B + β C` (A: k×r, B: k×c, C: r×c) by plain loops (see [`gemm`]).
pub fn gemm_tr(alpha: f64, a: &DMatrix<f64>, b: &DMatrix<f64>, beta: f64, c: &mut DMatrix<f64>) {
    debug_assert_eq!(a.nrows(), b.nrows());
    debug_assert_eq!(c.shape(), (a.ncols(), b.ncols()));
    for j in 0..b.ncols() {
        for i in 0..a.ncols() {
            let d = a.column(i).dot(&b.column(j));
            c[(i, j)] = if beta == 0.0 {
                alpha * d
            } else {
                alpha * d + beta * c[(i, j)]
            };
        }
    }
}

/// Cholesky of the SPD `q×q` top-left block (lower triangle read and written; pivots floored).
pub fn cholesky_block(g: &mut DMatrix<f64>, q: usize) {
    for j in 0..q {
        let mut d = g[(j, j)];
        for k in 0..j {
            d -= g[(j, k)] * g[(j, k)];
        }
        let d = d.max(1e-300).sqrt();
        g[(j, j)] = d;
        for i in j + 1..q {
            let mut s = g[(i, j)];
            for k in 0..j {
                s -= g[(i, k)] * g[(j, k)];
            }
            g[(i, j)] = s / d;
        }
    }
}

/// `x ← (L Lᵀ)⁻¹ x` (its first `q` entries) with the factor of [`cholesky_block`].
pub fn cholesky_block_solve(l: &DMatrix<f64>, q: usize, x: &mut DVector<f64>) {
    for i in 0..q {
        let mut s = x[i];
        for k in 0..i {
            s -= l[(i, k)] * x[k];
        }
        x[i] = s / l[(i, i)];
    }
    for i in (0..q).rev() {
        let mut s = x[i];
        for k in i + 1..q {
            s -= l[(k, i)] * x[k];
        }
        x[i] = s / l[(i, i)];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plain_gemm_matches_nalgebra() {
        let a = DMatrix::from_fn(7, 6, |i, j| (i as f64 * 0.3 - j as f64 * 0.7).sin());
        let b = DMatrix::from_fn(6, 8, |i, j| (i as f64 * 1.1 + j as f64 * 0.2).cos());
        let mut c = DMatrix::from_element(7, 8, 0.5);
        let expected = &a * &b * 2.0 + &c * 0.25;
        gemm(2.0, &a, &b, 0.25, &mut c);
        assert!((c - expected).amax() < 1e-14);
        let at = a.transpose();
        let mut d = DMatrix::from_element(7, 8, 1.0);
        let expected = &a * &b * -1.0 + &d;
        gemm_tr(-1.0, &at, &b, 1.0, &mut d);
        assert!((d - expected).amax() < 1e-14);
    }
}
