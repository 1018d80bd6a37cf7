//! Allocation-free singular value decomposition by one-sided (Hestenes) Jacobi rotations.
//!
//! nalgebra's SVD allocates for dynamic matrices; this one works on buffers sized once for
//! an `m×n` matrix. One-sided Jacobi orthogonalises columns directly (it never forms `AᵀA`),
//! so small singular values keep an absolute accuracy of about `ε‖A‖` and the condition
//! number is not squared: `σ_min` stays meaningful near rank loss.

use nalgebra::{DMatrix, DVector};

use super::ControlError;

/// Sweeps before giving up; Jacobi converges quadratically, a 7×7 needs 6–10.
const MAX_SWEEPS: usize = 60;

/// Thin SVD `A = U Σ Vᵀ` of an `m×n` matrix, `k = min(m, n)` singular values, unsorted.
///
/// Internally `B = Aᵀ` (when `m ≤ n`) or `B = A` is rotated, `B W = Ũ`, until the `k`
/// columns of `Ũ` are orthogonal; then `σ_j = ‖ũ_j‖`.
#[derive(Clone, Debug)]
pub struct Svd {
    m: usize,
    n: usize,
    /// `B W` (max(m,n) × k): orthogonal columns `σ_j u_j` after [`Svd::compute`].
    b: DMatrix<f64>,
    /// Accumulated rotations `W` (k×k).
    w: DMatrix<f64>,
    /// Singular values (k), in column order of `b`.
    pub sigma: DVector<f64>,
    /// Scratch: the singular values sorted, largest first (k).
    sorted: DVector<f64>,
    /// Jacobi sweeps used by the last [`Svd::compute`].
    pub sweeps: usize,
}

impl Svd {
    /// Buffers for `m×n` matrices.
    pub fn new(m: usize, n: usize) -> Self {
        let (r, k) = (m.max(n), m.min(n));
        Self {
            m,
            n,
            b: DMatrix::zeros(r, k),
            w: DMatrix::zeros(k, k),
            sigma: DVector::zeros(k),
            sorted: DVector::zeros(k),
            sweeps: 0,
        }
    }

    /// Rows `m` of the matrices this workspace takes.
    pub fn rows(&self) -> usize {
        self.m
    }

    /// Decomposes `a` (m×n). Errors if `a` is not finite or Jacobi does not converge.
    pub fn compute(&mut self, a: &DMatrix<f64>) -> Result<(), ControlError> {
        debug_assert_eq!(a.shape(), (self.m, self.n));
        if a.iter().any(|x| !x.is_finite()) {
            return Err(ControlError::NonFinite("matrix given to the SVD"));
        }
        if self.m <= self.n {
            self.b.tr_copy_from(a);
        } else {
            self.b.copy_from(a);
        }
        self.w.fill_with_identity();
        let (r, k) = self.b.shape();
        // Columns below r ε ‖A‖_F are numerically zero: the rounding of the r-long sums and
        // rotations that made them is of that size, so rotating them only stirs noise (and
        // may never settle); they are left alone, and the result keeps an absolute accuracy
        // of about r ε ‖A‖. (At ε ‖A‖_F the noise columns of a projected Jacobian below a
        // 6-row task, `N = I − J⁺J` of rank 1, were rotated for 5.8 sweeps on average; at
        // r ε ‖A‖_F, 2.4: the test `a_structurally_rank_deficient_matrix_converges_fast`.)
        let frob2 = self.b.norm_squared();
        let negligible = (r as f64 * f64::EPSILON).powi(2) * frob2;
        let orth_tol = (r as f64).sqrt() * f64::EPSILON;
        let mut converged = false;
        let bs = self.b.as_mut_slice();
        let ws = self.w.as_mut_slice();
        for sweep in 0..MAX_SWEEPS {
            self.sweeps = sweep + 1;
            if !jacobi_sweep((bs, ws), (r, k), (negligible, orth_tol)) {
                converged = true;
                break;
            }
        }
        if !converged {
            return Err(ControlError::SvdNoConvergence);
        }
        for j in 0..k {
            self.sigma[j] = self.b.column(j).norm();
        }
        Ok(())
    }

    /// Smallest singular value (0 for an empty matrix).
    pub fn sigma_min(&self) -> f64 {
        if self.sigma.is_empty() {
            0.0
        } else {
            self.sigma.min()
        }
    }

    /// Largest singular value (0 for an empty matrix).
    pub fn sigma_max(&self) -> f64 {
        if self.sigma.is_empty() {
            0.0
        } else {
            self.sigma.max()
        }
    }

    /// Smallest singular value above `tol` (0 when there is none).
    pub fn sigma_min_above(&self, tol: f64) -> f64 {
        let s = self
            .sigma
            .iter()
            .copied()
            .filter(|&s| s > tol)
            .fold(f64::INFINITY, f64::min);
        if s.is_finite() {
            s
        } else {
            0.0
        }
    }

    /// The threshold that keeps the `r` largest singular values: values `≥` it are kept
    /// (`+∞` for `r = 0`). Needs [`Svd::compute`].
    pub fn threshold_for_rank(&mut self, r: usize) -> f64 {
        if r == 0 || self.sigma.is_empty() {
            return f64::INFINITY;
        }
        self.sorted.copy_from(&self.sigma);
        self.sorted
            .as_mut_slice()
            .sort_unstable_by(|a, b| b.total_cmp(a));
        self.sorted[r.min(self.sorted.len()) - 1]
    }

    /// Number of singular values above `tol`.
    pub fn rank(&self, tol: f64) -> usize {
        self.sigma.iter().filter(|&&s| s > tol).count()
    }

    /// `X = V diag(f(σ)) Uᵀ` (n×m) into `out`: with `f(σ) = 1/σ` the pseudo-inverse, with
    /// `f(σ) = σ/(σ² + λ²)` the damped least-squares inverse. Needs [`Svd::compute`].
    pub fn filtered_inverse(&self, out: &mut DMatrix<f64>, f: impl Fn(f64) -> f64) {
        debug_assert_eq!(out.shape(), (self.n, self.m));
        out.fill(0.0);
        let k = self.sigma.len();
        let (n, m) = (self.n, self.m);
        if n == 0 || m == 0 {
            return;
        }
        let rows_b = self.b.nrows();
        let (bs, ws) = (self.b.as_slice(), self.w.as_slice());
        let os = out.as_mut_slice();
        for j in 0..k {
            let s = self.sigma[j];
            if s <= 0.0 {
                continue;
            }
            // b_j = σ_j u_j (unit column of the rotated side): scale f(σ)/σ.
            let g = f(s) / s;
            if g == 0.0 {
                continue;
            }
            let bj = &bs[j * rows_b..(j + 1) * rows_b];
            let wj = &ws[j * k..(j + 1) * k];
            for (c, oc) in os.chunks_exact_mut(n).enumerate() {
                // m ≤ n: A = W Σ U_Bᵀ, X = U_B f(Σ) Wᵀ (U_B columns = b_j / σ_j);
                // m > n: A = U_B Σ Wᵀ, X = W f(Σ) U_Bᵀ.
                let (col, coef) = if m <= n {
                    (bj, wj[c] * g)
                } else {
                    (wj, bj[c] * g)
                };
                if coef == 0.0 {
                    continue;
                }
                for (o, x) in oc.iter_mut().zip(col) {
                    *o += x * coef;
                }
            }
        }
    }
}

/// Columns `p < q` (length `r`) of a column-major buffer, both mutable.
#[inline]
fn two_columns(data: &mut [f64], r: usize, p: usize, q: usize) -> (&mut [f64], &mut [f64]) {
    let (left, right) = data.split_at_mut(q * r);
    (&mut left[p * r..(p + 1) * r], &mut right[..r])
}

/// `(x, y) ← (c x − s y, s x + c y)`.
#[inline]
fn rotate(x: &mut [f64], y: &mut [f64], c: f64, s: f64) {
    for (a, b) in x.iter_mut().zip(y.iter_mut()) {
        let (u, v) = (*a, *b);
        *a = c * u - s * v;
        *b = s * u + c * v;
    }
}

/// One sweep of one-sided Jacobi over the `k` columns (of `r` rows) of `bs`, the rotations
/// accumulated in the columns of `ws` (k×k); columns below `negligible` (squared norm) or
/// already orthogonal to `orth_tol` are left alone. Returns whether any pair was rotated.
#[inline(always)]
fn jacobi_sweep(
    (bs, ws): (&mut [f64], &mut [f64]),
    (r, k): (usize, usize),
    (negligible, orth_tol): (f64, f64),
) -> bool {
    let mut rotated = false;
    for p in 0..k {
        for q in (p + 1)..k {
            let (cp, cq) = two_columns(bs, r, p, q);
            let (mut alpha, mut beta, mut gamma) = (0.0, 0.0, 0.0);
            for (x, y) in cp.iter().zip(cq.iter()) {
                alpha += x * x;
                beta += y * y;
                gamma += x * y;
            }
            if gamma == 0.0
                || alpha <= negligible
                || beta <= negligible
                || gamma.abs() <= orth_tol * (alpha * beta).sqrt()
            {
                continue;
            }
            rotated = true;
            let zeta = (beta - alpha) / (2.0 * gamma);
            let t = zeta.signum() / (zeta.abs() + (1.0 + zeta * zeta).sqrt());
            let c = 1.0 / (1.0 + t * t).sqrt();
            let s = c * t;
            rotate(cp, cq, c, s);
            let (wp, wq) = two_columns(ws, k, p, q);
            rotate(wp, wq, c, s);
        }
    }
    rotated
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Uniform draws in [−1, 1) from a seeded LCG.
    fn uniform(mut seed: u64) -> impl FnMut() -> f64 {
        move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        }
    }

    fn sorted(v: &DVector<f64>) -> Vec<f64> {
        let mut s: Vec<f64> = v.iter().copied().collect();
        s.sort_by(|a, b| b.total_cmp(a));
        s
    }

    #[test]
    fn matches_nalgebra_and_builds_the_pseudo_inverse() {
        let mut next = uniform(1);
        for &(m, n) in &[(3, 7), (6, 7), (7, 7), (7, 3), (1, 5), (6, 6)] {
            let a = DMatrix::from_fn(m, n, |_, _| next());
            let mut svd = Svd::new(m, n);
            svd.compute(&a).unwrap();
            assert!(svd.sweeps <= 8, "{m}x{n}: {} sweeps", svd.sweeps);
            let ours = sorted(&svd.sigma);
            let theirs = sorted(&a.clone().svd(false, false).singular_values);
            for (x, y) in ours.iter().zip(&theirs) {
                assert!((x - y).abs() < 1e-13, "{m}x{n}: {x} vs {y}");
            }
            let mut x = DMatrix::zeros(n, m);
            svd.filtered_inverse(&mut x, |s| 1.0 / s);
            let reference = a.clone().pseudo_inverse(1e-12).unwrap();
            assert!((&x - &reference).amax() < 1e-11, "{m}x{n} pinv");
        }
    }

    #[test]
    fn small_singular_value_is_accurate_near_rank_loss() {
        // A = U diag(1, 1e-9, 1e-13) Vᵀ with known orthogonal factors (Householder).
        let u = DMatrix::<f64>::identity(3, 3)
            - DMatrix::from_row_slice(3, 3, &[1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0])
                * (2.0 / 3.0);
        let vv = nalgebra::DVector::from_column_slice(&[1.0, 2.0, 0.0, -1.0, 0.5]);
        let v: DMatrix<f64> =
            DMatrix::<f64>::identity(5, 5) - &vv * vv.transpose() * (2.0 / vv.norm_squared());
        for &small in &[1e-6, 1e-9, 1e-12] {
            let s = DMatrix::from_fn(3, 5, |i, j| if i == j { [1.0, 0.5, small][i] } else { 0.0 });
            let a = &u * s * v.transpose();
            let mut svd = Svd::new(3, 5);
            svd.compute(&a).unwrap();
            // Absolute error ~ ε‖A‖: a squared condition number would lose it entirely.
            assert!(
                (svd.sigma_min() - small).abs() < 1e-15,
                "{} vs {small}",
                svd.sigma_min()
            );
        }
    }

    #[test]
    fn converges_on_rounding_noise_columns() {
        // A projected Jacobian below a full stack: a projector of rank ≤ 1 plus noise at ε.
        let v = DVector::from_fn(7, |i, _| (i as f64 + 0.5).sin());
        let vn = &v / v.norm();
        for scale in [1.0, 0.0] {
            let a = DMatrix::from_fn(7, 7, |i, j| {
                scale * vn[i] * vn[j] + 1e-17 * ((i * 7 + j) as f64).sin()
            });
            let mut svd = Svd::new(7, 7);
            svd.compute(&a).unwrap();
            assert_eq!(svd.rank(1e-9), if scale == 1.0 { 1 } else { 0 });
            assert!((svd.sigma_max() - scale).abs() < 1e-14);
        }
        let tiny = DMatrix::from_fn(3, 7, |i, j| 1e-300 * ((i + j) as f64).cos());
        let mut svd = Svd::new(3, 7);
        svd.compute(&tiny).unwrap();
    }

    /// A random 6×7 Jacobian `J` and the projected identity below it, `N = I − J⁺J` (rank
    /// 1, its other six singular values rounding noise): `N`'s SVD keeps the one direction
    /// exactly and settles in few sweeps (5.8 on average when columns counted as zero only
    /// below ε ‖A‖_F; 2.4 at r ε ‖A‖_F).
    #[test]
    fn a_structurally_rank_deficient_matrix_converges_fast() {
        let mut next = uniform(7);
        let (mut sj, mut sn) = (Svd::new(6, 7), Svd::new(7, 7));
        let (mut pinv, mut npinv) = (DMatrix::zeros(7, 6), DMatrix::zeros(7, 7));
        let mut sweeps = 0;
        let count = 500;
        for _ in 0..count {
            let j = DMatrix::from_fn(6, 7, |_, _| next());
            sj.compute(&j).unwrap();
            sj.filtered_inverse(&mut pinv, |s| 1.0 / s);
            let n = DMatrix::<f64>::identity(7, 7) - &pinv * &j;
            sn.compute(&n).unwrap();
            sweeps += sn.sweeps;
            assert_eq!(sn.rank(1e-9), 1);
            assert!((sn.sigma_max() - 1.0).abs() < 1e-13, "{}", sn.sigma_max());
            // A projector's pseudo-inverse is itself.
            sn.filtered_inverse(&mut npinv, |s| if s > 1e-9 { 1.0 / s } else { 0.0 });
            assert!((&npinv - &n).amax() < 1e-13, "{}", (&npinv - &n).amax());
        }
        let mean = sweeps as f64 / count as f64;
        assert!(mean < 3.0, "{mean} sweeps on average");
    }

    #[test]
    fn rejects_non_finite_input() {
        let mut svd = Svd::new(2, 3);
        let a = DMatrix::from_element(2, 3, f64::NAN);
        assert!(svd.compute(&a).is_err());
    }
}
