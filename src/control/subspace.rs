//! The accelerations that keep every level above: the affine set `ξ = p + Z y` (`Z`
//! orthonormal, n×r), narrowed one level at a time by the level's rows `A ξ = c(s)`,
//! `c(s) = c₀ + s c₁` affine in the level's scale `s`.
//!
//! A level is enforced where it can be, in the range of `A Z`: with `(A Z)ᵀ Π = Q R` (QR
//! with column pivoting, Householder; rank `ρ` = the pivots above the rank tolerance),
//! `y = Q₁ w + Q₂ v`, `w(s)` the least-squares solution of `R₁ᵀ w = Πᵀ c(s)` and `v` free:
//! `ξ = ξ₀ + s ξ₁ + Z₂ v` with `Z₂ = Z Q₂` (n × (r − ρ), orthonormal). A level in conflict
//! with the levels above (`ρ < m`) gets the least-squares part of its rows, as the paper's
//! `J̄†` gives it. Allocation-free after [`Subspace::new`].

use nalgebra::{DMatrix, DVector};

use super::linalg::{cholesky_block, cholesky_block_solve};

/// The current affine set and the buffers of one narrowing.
#[derive(Clone, Debug)]
pub(crate) struct Subspace {
    /// Joints `n`.
    n: usize,
    /// Particular point `p` (n).
    pub p: DVector<f64>,
    /// Orthonormal directions `Z` (n×n; the first `r` columns are used).
    pub z: DMatrix<f64>,
    /// Dimension `r` of the set.
    pub r: usize,
    /// `ξ₀`, `ξ₁` of the last [`Subspace::split`] (n each).
    pub xi0: DVector<f64>,
    pub xi1: DVector<f64>,
    /// `Z₂` of the last split (n×n; first `r − ρ` columns).
    pub z2: DMatrix<f64>,
    /// Rank `ρ` of the last split.
    pub rank: usize,
    /// `(A Z)ᵀ` being factored (n×m_max), its Householder vectors below the diagonal.
    qr: DMatrix<f64>,
    /// Householder scalars and the column permutation (m_max each).
    tau: DVector<f64>,
    perm: Vec<usize>,
    /// `Q` formed explicitly (n×n; r×r used).
    q: DMatrix<f64>,
    /// Right-hand sides `c₀`, `c₁` permuted, and `w₀`, `w₁` (m_max each), the normal
    /// equations `R₁ R₁ᵀ` (m_max × m_max).
    c: [DVector<f64>; 2],
    w: [DVector<f64>; 2],
    gram: DMatrix<f64>,
    /// Scratch: a column of `Z Q` (n).
    zq: DVector<f64>,
    /// Whether `Z` is the identity (from [`Subspace::reset`] to the first [`Subspace::fix`]):
    /// its products are then the other factor's entries ([`Subspace::split`]).
    identity: bool,
}

impl Subspace {
    /// Buffers for `n` joints and levels of at most `m_max` rows.
    pub fn new(n: usize, m_max: usize) -> Self {
        let m = m_max.max(1);
        Self {
            n,
            p: DVector::zeros(n),
            z: DMatrix::identity(n, n),
            r: n,
            xi0: DVector::zeros(n),
            xi1: DVector::zeros(n),
            z2: DMatrix::zeros(n, n),
            rank: 0,
            qr: DMatrix::zeros(n, m),
            tau: DVector::zeros(m),
            perm: Vec::with_capacity(m),
            q: DMatrix::zeros(n, n),
            c: [DVector::zeros(m), DVector::zeros(m)],
            w: [DVector::zeros(m), DVector::zeros(m)],
            gram: DMatrix::zeros(m, m),
            zq: DVector::zeros(n),
            identity: true,
        }
    }

    /// Back to the whole space: `p = 0`, `Z = I`.
    pub fn reset(&mut self) {
        self.p.fill(0.0);
        self.z.fill_with_identity();
        self.r = self.n;
        self.identity = true;
    }

    /// Splits the set by the level `A ξ = c₀ + s c₁` (`at = Aᵀ`, n×m_max: the level's rows as
    /// columns, only columns `0..m` used): fills `ξ₀`, `ξ₁`, `Z₂` and the rank, leaves the
    /// set as it is.
    pub fn split(
        &mut self,
        at: &DMatrix<f64>,
        m: usize,
        c0: &DVector<f64>,
        c1: &DVector<f64>,
        tol: f64,
    ) {
        let (r, n) = (self.r, self.n);
        // (A Z)ᵀ (r×m) and the right-hand sides relative to p: c − A p. On column slices
        // (each column of `at`, `Z`, `qr` contiguous): the same sums in the same order.
        let (lda, ldq) = (at.nrows(), self.qr.nrows());
        let (zs, qr) = (self.z.as_slice(), self.qr.as_mut_slice());
        for i in 0..m {
            let a = &at.as_slice()[i * lda..i * lda + n];
            // With Z = I and `a` finite, the terms besides `a_j · 1` are zeros: the sum (from
            // +0) is `a_j` exactly when that is not 0 (else the sign of the zero depends on
            // the others: summed).
            let unit = self.identity && a.iter().all(|x| x.is_finite());
            for j in 0..r {
                qr[j + i * ldq] = if unit && a[j] != 0.0 {
                    a[j]
                } else {
                    let mut s = 0.0;
                    for (x, y) in a.iter().zip(&zs[j * n..j * n + n]) {
                        s += x * y;
                    }
                    s
                };
            }
            let ap: f64 = a.iter().zip(self.p.iter()).map(|(x, y)| x * y).sum();
            self.c[0][i] = c0[i] - ap;
            self.c[1][i] = c1[i];
        }
        self.rank = self.factor(r, m, tol);
        self.form_q(r);
        self.solve_range(m);
        self.compose(r);
    }

    /// Makes the split the set, at scale `s`: `p = ξ₀ + s ξ₁`, `Z = Z₂`.
    pub fn fix(&mut self, s: f64) {
        self.p.copy_from(&self.xi0);
        self.p.axpy(s, &self.xi1, 1.0);
        let r2 = self.r - self.rank;
        self.z.columns_mut(0, r2).copy_from(&self.z2.columns(0, r2));
        self.r = r2;
        self.identity = false;
    }

    /// Householder QR with column pivoting of `qr` (r×m) in place; returns the rank.
    fn factor(&mut self, r: usize, m: usize, tol: f64) -> usize {
        self.perm.clear();
        self.perm.extend(0..m);
        let steps = r.min(m);
        let ld = self.qr.nrows();
        for k in 0..steps {
            let qr = self.qr.as_slice();
            let (piv, best) = (k..m).fold((k, -1.0), |(pi, pb), j| {
                let v = qr[k + j * ld..r + j * ld]
                    .iter()
                    .map(|x| x.powi(2))
                    .sum::<f64>();
                if v > pb {
                    (j, v)
                } else {
                    (pi, pb)
                }
            });
            if best.sqrt() <= tol {
                return k;
            }
            self.qr.swap_columns(k, piv);
            self.perm.swap(k, piv);
            self.householder(k, r, m);
        }
        steps
    }

    /// Reflects column `k` below the diagonal onto `−sign · ‖x‖ e_k` and applies the
    /// reflection to the columns right of it; the vector (`v_k = 1`) is kept below the
    /// diagonal, its scalar in `tau`.
    fn householder(&mut self, k: usize, r: usize, m: usize) {
        let ld = self.qr.nrows();
        let (head, rest) = self.qr.as_mut_slice().split_at_mut((k + 1) * ld);
        let col = &mut head[k * ld..k * ld + r];
        let alpha = col[k];
        let norm = col[k..r].iter().map(|x| x.powi(2)).sum::<f64>().sqrt();
        let beta = if alpha >= 0.0 { -norm } else { norm };
        let v0 = alpha - beta;
        for x in &mut col[k + 1..r] {
            *x /= v0;
        }
        let tau = (beta - alpha) / beta;
        self.tau[k] = tau;
        col[k] = beta;
        let v = &col[k + 1..r];
        for j in k + 1..m {
            let cj = &mut rest[(j - k - 1) * ld..(j - k - 1) * ld + r];
            let mut s = cj[k];
            for (vi, x) in v.iter().zip(&cj[k + 1..r]) {
                s += vi * x;
            }
            s *= tau;
            cj[k] -= s;
            for (vi, x) in v.iter().zip(&mut cj[k + 1..r]) {
                *x -= s * vi;
            }
        }
    }

    /// `Q = H₀ H₁ ⋯ H_{ρ−1}` (r×r) from the stored reflections.
    fn form_q(&mut self, r: usize) {
        let (ld, ldr) = (self.q.nrows(), self.qr.nrows());
        let (q, qr) = (self.q.as_mut_slice(), self.qr.as_slice());
        for j in 0..r {
            for i in 0..r {
                q[i + j * ld] = if i == j { 1.0 } else { 0.0 };
            }
        }
        for k in (0..self.rank).rev() {
            let (v, tau) = (&qr[k + 1 + k * ldr..r + k * ldr], self.tau[k]);
            for j in 0..r {
                let qj = &mut q[j * ld..j * ld + r];
                let mut s = qj[k];
                for (vi, x) in v.iter().zip(&qj[k + 1..r]) {
                    s += vi * x;
                }
                s *= tau;
                qj[k] -= s;
                for (vi, x) in v.iter().zip(&mut qj[k + 1..r]) {
                    *x -= s * vi;
                }
            }
        }
    }

    /// `w₀`, `w₁`: least squares of `R₁ᵀ w = Πᵀ c` (normal equations `R₁ R₁ᵀ w = R₁ Πᵀ c`,
    /// ρ×ρ, by Cholesky; exact when `ρ = m`).
    fn solve_range(&mut self, m: usize) {
        let rho = self.rank;
        // R₁ (ρ×m, upper trapezoidal in the permuted columns): R₁[i][j] = qr[(i, j)], j ≥ i.
        let (qr, ld) = (self.qr.as_slice(), self.qr.nrows());
        let r1 = |i: usize, j: usize| if j >= i { qr[i + j * ld] } else { 0.0 };
        for a in 0..rho {
            for b in 0..=a {
                self.gram[(a, b)] = (0..m).map(|j| r1(a, j) * r1(b, j)).sum();
            }
        }
        for (c, w) in self.c.iter().zip(self.w.iter_mut()) {
            for a in 0..rho {
                w[a] = (0..m).map(|j| r1(a, j) * c[self.perm[j]]).sum();
            }
        }
        cholesky_block(&mut self.gram, rho);
        for w in &mut self.w {
            cholesky_block_solve(&self.gram, rho, w);
        }
    }

    /// `ξ₀ = p + Z Q₁ w₀`, `ξ₁ = Z Q₁ w₁`, `Z₂ = Z Q₂`.
    fn compose(&mut self, r: usize) {
        let (n, rho) = (self.n, self.rank);
        self.xi0.copy_from(&self.p);
        self.xi1.fill(0.0);
        let (ldz, ldq, ld2) = (self.z.nrows(), self.q.nrows(), self.z2.nrows());
        let (z, zq) = (self.z.as_slice(), &mut self.zq.as_mut_slice()[..n]);
        let (xi0, xi1) = (self.xi0.as_mut_slice(), self.xi1.as_mut_slice());
        for j in 0..r {
            // Column j of Z Q, each entry the sum over k in order from −0 (as `Iterator::sum`),
            // accumulated a column of Z at a time: in the range of (A Z)ᵀ for j < ρ, the rest
            // Z₂ beyond.
            let qj = &self.q.as_slice()[j * ldq..j * ldq + r];
            if self.identity && qj.iter().all(|x| x.is_finite()) && qj.iter().all(|x| *x != 0.0) {
                // Z = I (r = n): each sum's other terms are zeros, the nonzero `q_ij` is the
                // sum exactly (as in `split`'s `A Z`).
                zq.copy_from_slice(qj);
            } else {
                zq.fill(-0.0);
                for (k, &qkj) in qj.iter().enumerate() {
                    for (acc, &zik) in zq.iter_mut().zip(&z[k * ldz..k * ldz + n]) {
                        *acc += zik * qkj;
                    }
                }
            }
            if j < rho {
                let (w0, w1) = (self.w[0][j], self.w[1][j]);
                for ((x0, x1), &v) in xi0.iter_mut().zip(xi1.iter_mut()).zip(zq.iter()) {
                    *x0 += v * w0;
                    *x1 += v * w1;
                }
            } else {
                let c = j - rho;
                self.z2.as_mut_slice()[c * ld2..c * ld2 + n].copy_from_slice(zq);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The first level's shortcut (`Z = I`: `A Z` and `Z Q` read off) gives the bits of the
    /// full products, exact zeros and negative entries in the rows included.
    #[test]
    fn the_identity_shortcut_keeps_the_bits() {
        let a = DMatrix::from_row_slice(
            3,
            5,
            &[
                1.0, -2.0, 0.0, -0.5, 3.0, 0.0, 0.25, -1.0, 2.0, 0.0, -0.0, 1.5, 0.5, -3.0, 1.0,
            ],
        );
        let c0 = DVector::from_vec(vec![0.3, -1.0, 2.0]);
        let c1 = DVector::from_vec(vec![1.0, 0.5, -0.25]);
        let mut fast = Subspace::new(5, 3);
        fast.split(&a.transpose(), 3, &c0, &c1, 1e-12);
        let mut full = Subspace::new(5, 3);
        full.identity = false;
        full.split(&a.transpose(), 3, &c0, &c1, 1e-12);
        let bits = |m: &DMatrix<f64>| m.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        let vbits = |v: &DVector<f64>| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(fast.rank, full.rank);
        assert_eq!(bits(&fast.qr), bits(&full.qr));
        assert_eq!(bits(&fast.z2), bits(&full.z2));
        assert_eq!(vbits(&fast.xi0), vbits(&full.xi0));
        assert_eq!(vbits(&fast.xi1), vbits(&full.xi1));
    }

    /// Splitting `R⁴` by two independent rows: `A ξ = c₀ + s c₁` on the whole family, `Z₂`
    /// orthonormal and in the null space of `A`; then a level dependent on the first one
    /// (rank 0 left in its rows) leaves the set as it was.
    #[test]
    fn split_meets_the_rows_and_keeps_an_orthonormal_rest() {
        let a = DMatrix::from_row_slice(2, 4, &[1.0, 2.0, 0.0, -1.0, 0.5, 0.0, 3.0, 1.0]);
        let c0 = DVector::from_vec(vec![1.0, -2.0]);
        let c1 = DVector::from_vec(vec![0.5, 4.0]);
        let mut s = Subspace::new(4, 2);
        s.split(&a.transpose(), 2, &c0, &c1, 1e-12);
        assert_eq!(s.rank, 2);
        for t in [0.0, 0.3, 1.0] {
            let xi = &s.xi0 + t * &s.xi1;
            let res = &a * xi - (&c0 + t * &c1);
            assert!(res.amax() < 1e-13, "{res}");
        }
        let z2 = s.z2.columns(0, 2).into_owned();
        assert!((z2.transpose() * &z2 - DMatrix::identity(2, 2)).amax() < 1e-13);
        assert!((&a * &z2).amax() < 1e-13);
        s.fix(0.3);
        let dep = DMatrix::from_row_slice(1, 4, &[2.0, 4.0, 0.0, -2.0]);
        let (d0, d1) = (DVector::from_vec(vec![7.0]), DVector::from_vec(vec![1.0]));
        s.split(&dep.transpose(), 1, &d0, &d1, 1e-9);
        assert_eq!(s.rank, 0);
        assert!((&s.xi0 - &s.p).amax() < 1e-15 && s.xi1.amax() == 0.0);
    }
}
