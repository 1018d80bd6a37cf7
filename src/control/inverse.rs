//! Generalized inverses of a (projected) task Jacobian, allocation-free:
//! Moore–Penrose `A†`, dynamically consistent `A# = M⁻¹Aᵀ(AM⁻¹Aᵀ)⁻¹`, damped least squares
//! `A^{†λ} = Aᵀ(AAᵀ + λ²I)⁻¹` with the variable damping of Eq. (31).

use nalgebra::DMatrix;

use super::linalg::{solve_lower, solve_lower_transpose};
use super::svd::Svd;
use super::ControlError;

/// Which generalized inverse the priority resolution uses (Eq. 14–17, or `#` in Eq. 52).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InverseKind {
    /// Moore–Penrose pseudo-inverse `A†` (SVD, rank threshold).
    Pseudo,
    /// Dynamically consistent (inertia-weighted) inverse `A# = M⁻¹Aᵀ(AM⁻¹Aᵀ)⁻¹`.
    DynamicallyConsistent,
}

/// Variable damping of Eq. (31): `λ = λ_M √(1 − (σ/ε)²)` for `σ < ε`, else 0.
///
/// Continuous in `σ` (it reaches 0 at `σ = ε`), `λ_M` at `σ = 0`. Non-positive `ε` gives 0.
pub fn variable_damping(sigma: f64, epsilon: f64, lambda_max: f64) -> f64 {
    if epsilon <= 0.0 || sigma >= epsilon || !sigma.is_finite() {
        return 0.0;
    }
    let r = (sigma / epsilon).max(0.0);
    lambda_max * (1.0 - r * r).sqrt()
}

/// What one inverse computation found.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct InverseReport {
    /// Smallest singular value of the matrix `A` itself (Eq. 31's `σ`).
    pub sigma_min: f64,
    /// Smallest singular value of `A` above the rank tolerance (0 if none).
    pub sigma_min_nonzero: f64,
    /// Damping factor `λ` used (0 = undamped).
    pub lambda: f64,
    /// Numerical rank of `A` (singular values above the tolerance).
    pub rank: usize,
}

/// Workspace for the generalized inverses of `m×n` matrices.
#[derive(Clone, Debug)]
pub struct GeneralizedInverse {
    /// SVD of `A` (m×n).
    pub svd: Svd,
    /// SVD of `Ā = A L⁻ᵀ` (m×n), `M = L Lᵀ`, for the weighted inverses.
    weighted_svd: Svd,
    /// `Ā` (m×n), then scratch.
    abar: DMatrix<f64>,
    /// Scratch (n×m).
    tmp: DMatrix<f64>,
    /// The inverse used for the task command (n×m): `A†`, `A#`, or its damped version.
    pub inv: DMatrix<f64>,
    /// The undamped inverse (n×m) used in the projector `N_k = N_{k−1} − inv_proj·A` (Eq. 16).
    pub inv_proj: DMatrix<f64>,
}

impl GeneralizedInverse {
    /// Buffers for `m×n` matrices.
    pub fn new(m: usize, n: usize) -> Self {
        Self {
            svd: Svd::new(m, n),
            weighted_svd: Svd::new(m, n),
            abar: DMatrix::zeros(m, n),
            tmp: DMatrix::zeros(n, m),
            inv: DMatrix::zeros(n, m),
            inv_proj: DMatrix::zeros(n, m),
        }
    }

    /// Computes the inverse of `a` (m×n) of `kind` into `inv` and `inv_proj`.
    ///
    /// - `chol`: the lower Cholesky factor `L` of `M` (n×n), used by the dynamically
    ///   consistent kind: `A# = L⁻ᵀ (A L⁻ᵀ)†`, which equals `M⁻¹Aᵀ(AM⁻¹Aᵀ)⁻¹` for full row
    ///   rank and stays defined (rank-thresholded) when `A` loses rank.
    /// - `tol`: singular values of `A` at or below it count as zero (rank threshold); the
    ///   weighted inverse keeps as many singular values of `A L⁻ᵀ` as `A` has above `tol`.
    /// - `damping`: damps the command inverse with `λ` of Eq. (31) (see [`Damping`]);
    ///   `inv_proj` stays undamped.
    pub fn compute(
        &mut self,
        kind: InverseKind,
        a: &DMatrix<f64>,
        chol: &DMatrix<f64>,
        tol: f64,
        damping: Option<Damping>,
    ) -> Result<InverseReport, ControlError> {
        self.svd.compute(a)?;
        let mut report = InverseReport {
            sigma_min: self.svd.sigma_min(),
            sigma_min_nonzero: self.svd.sigma_min_above(tol),
            lambda: 0.0,
            rank: self.svd.rank(tol),
        };
        let pinv = |s: f64| if s > tol { 1.0 / s } else { 0.0 };
        match kind {
            InverseKind::Pseudo => {
                self.svd.filtered_inverse(&mut self.inv_proj, pinv);
                report.lambda = damping.map_or(0.0, |d| d.lambda(&mut self.svd));
                self.damped_inverse(report.lambda, false);
            }
            InverseKind::DynamicallyConsistent => {
                self.weighted(a, chol, report.rank)?;
                // Eq. (31) measured on Ā, the matrix whose ĀĀᵀ the damping regularises.
                report.lambda = damping.map_or(0.0, |d| d.lambda(&mut self.weighted_svd));
                self.damped_inverse(report.lambda, true);
                if report.lambda > 0.0 {
                    solve_lower_transpose(chol, &mut self.inv);
                }
            }
        }
        Ok(report)
    }

    /// `inv_proj = A# = L⁻ᵀ Ā†`, `Ā = A L⁻ᵀ`, keeping the `rank` largest singular values of Ā
    /// (Ā has the rank of A, L being invertible).
    fn weighted(
        &mut self,
        a: &DMatrix<f64>,
        chol: &DMatrix<f64>,
        rank: usize,
    ) -> Result<(), ControlError> {
        // Ā = A L⁻ᵀ = (L⁻¹ Aᵀ)ᵀ.
        self.tmp.tr_copy_from(a);
        solve_lower(chol, &mut self.tmp);
        self.abar.tr_copy_from(&self.tmp);
        self.weighted_svd.compute(&self.abar)?;
        let wtol = self.weighted_svd.threshold_for_rank(rank);
        let wpinv = |s: f64| if s >= wtol { 1.0 / s } else { 0.0 };
        self.weighted_svd
            .filtered_inverse(&mut self.inv_proj, wpinv);
        solve_lower_transpose(chol, &mut self.inv_proj);
        Ok(())
    }

    /// `inv`: the damped inverse `Xᵀ(XXᵀ + λ²I)⁻¹` of `X = A` or (`weighted`) `X = Ā` (the
    /// caller applies `L⁻ᵀ`: `M⁻¹Aᵀ(AM⁻¹Aᵀ + λ²I)⁻¹`); for `λ = 0` a copy of `inv_proj`.
    fn damped_inverse(&mut self, lambda: f64, weighted: bool) {
        if lambda > 0.0 {
            let l2 = lambda * lambda;
            let dls = move |s: f64| s / (s * s + l2);
            let svd = if weighted {
                &self.weighted_svd
            } else {
                &self.svd
            };
            svd.filtered_inverse(&mut self.inv, dls);
        } else {
            self.inv.copy_from(&self.inv_proj);
        }
    }
}

/// The damping of Eq. (31) for one inverse.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Damping {
    /// `ε`, the size of the singular region in `σ`.
    pub epsilon: f64,
    /// `λ_M`, the largest damping.
    pub lambda_max: f64,
    /// How many singular values the matrix can have that are not structurally zero:
    /// `min(m, dim N_{k−1})` for a projected Jacobian. `σ` of Eq. (31) is the `rows`-th
    /// largest; the zeros a projection forces on the others say nothing about a singularity.
    pub rows: usize,
}

impl Damping {
    /// `λ` of Eq. (31) with `σ` the `rows`-th largest singular value of `svd` (computed);
    /// `rows = 0` leaves nothing to damp (λ = 0).
    fn lambda(&self, svd: &mut Svd) -> f64 {
        if self.rows == 0 {
            return 0.0;
        }
        let sigma = svd.threshold_for_rank(self.rows);
        variable_damping(sigma, self.epsilon, self.lambda_max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spd(n: usize) -> DMatrix<f64> {
        let b = DMatrix::from_fn(n, n, |i, j| ((i * 7 + j * 3) % 5) as f64 * 0.3 - 0.5);
        &b * b.transpose() + DMatrix::identity(n, n) * 0.5
    }

    fn damping(rows: usize) -> Damping {
        Damping {
            epsilon: 0.01,
            lambda_max: 0.2,
            rows,
        }
    }

    #[test]
    fn weighted_damping_measures_sigma_on_the_weighted_matrix() {
        // Eq. (31) regularises ĀĀᵀ = A M⁻¹ Aᵀ: its σ must be Ā's. With M = 100 I, Ā = A/10:
        // A's σ (0.05) is outside the region ε = 0.01, Ā's (0.005) inside.
        let (m, n) = (1, 3);
        let a = DMatrix::from_row_slice(m, n, &[0.03, 0.04, 0.0]);
        let l = DMatrix::identity(n, n) * 10.0;
        let mut gi = GeneralizedInverse::new(m, n);
        let r = gi.compute(
            InverseKind::DynamicallyConsistent,
            &a,
            &l,
            1e-12,
            Some(damping(1)),
        );
        let r = r.unwrap();
        assert!((r.sigma_min - 0.05).abs() < 1e-15);
        let expected = variable_damping(0.005, 0.01, 0.2);
        assert!((r.lambda - expected).abs() < 1e-12, "λ = {}", r.lambda);
    }

    #[test]
    fn damping_ignores_structural_zero_singular_values() {
        // Three rows, but only two independent directions left (rank 2 by construction):
        // σ₃ = 0 is structural; Eq. (31) reads σ₂, far outside the region, so λ = 0.
        let a = DMatrix::from_row_slice(3, 3, &[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0]);
        let l = DMatrix::identity(3, 3);
        let mut gi = GeneralizedInverse::new(3, 3);
        let r = gi
            .compute(InverseKind::Pseudo, &a, &l, 1e-12, Some(damping(2)))
            .unwrap();
        assert_eq!(r.sigma_min, 0.0);
        assert_eq!(r.lambda, 0.0);
        // All three rows relevant: σ₃ = 0 is a genuine singularity, λ = λ_M.
        let r = gi
            .compute(InverseKind::Pseudo, &a, &l, 1e-12, Some(damping(3)))
            .unwrap();
        assert_eq!(r.lambda, 0.2);
    }

    #[test]
    fn dynamically_consistent_inverse_matches_its_definition() {
        let (m, n) = (3, 7);
        let a = DMatrix::from_fn(m, n, |i, j| ((i + 1) as f64 * (j + 1) as f64 * 0.7).sin());
        let mm = spd(n);
        let l = mm.clone().cholesky().unwrap().l();
        let minv = mm.clone().try_inverse().unwrap();
        let expected = &minv * a.transpose() * (&a * &minv * a.transpose()).try_inverse().unwrap();
        let mut gi = GeneralizedInverse::new(m, n);
        let r = gi
            .compute(InverseKind::DynamicallyConsistent, &a, &l, 1e-10, None)
            .unwrap();
        assert_eq!(r.rank, 3);
        assert!((&gi.inv - &expected).amax() < 1e-10);
        // Dynamic consistency: M A# is the transpose of (A# A)ᵀ M... i.e. M (I − A#A) symmetric.
        let p = DMatrix::identity(n, n) - &gi.inv * &a;
        let s = &mm * &p;
        assert!((&s - s.transpose()).amax() < 1e-10);
    }

    #[test]
    fn damped_inverse_matches_its_definition_and_eq31() {
        let (m, n) = (2, 4);
        // Nearly singular: second row almost the first.
        let a = DMatrix::from_row_slice(m, n, &[1.0, 0.5, 0.2, 0.1, 1.0, 0.5, 0.2, 0.1 + 1e-4]);
        let mut gi = GeneralizedInverse::new(m, n);
        let l = DMatrix::identity(n, n);
        let r = gi
            .compute(InverseKind::Pseudo, &a, &l, 1e-12, Some(damping(m)))
            .unwrap();
        let s = r.sigma_min;
        assert!(s < 0.01);
        let lambda_expected = 0.2 * (1.0 - (s / 0.01).powi(2)).sqrt();
        assert!((r.lambda - lambda_expected).abs() < 1e-15);
        let expected = a.transpose()
            * (&a * a.transpose() + DMatrix::identity(m, m) * r.lambda.powi(2))
                .try_inverse()
                .unwrap();
        assert!((&gi.inv - &expected).amax() < 1e-9);
        // The projector part stays the undamped pseudo-inverse.
        let pinv = a.clone().pseudo_inverse(1e-12).unwrap();
        assert!((&gi.inv_proj - &pinv).amax() < 1e-6 * pinv.amax());
    }

    #[test]
    fn weighted_damped_inverse_matches_its_definition() {
        let (m, n) = (3, 6);
        let mut a = DMatrix::from_fn(m, n, |i, j| ((i + 1) as f64 * (j + 2) as f64 * 0.4).cos());
        // Make it nearly rank-deficient so that Eq. (31) damps.
        let mix = a.row(0) * 0.5 + a.row(1) * 0.25;
        a.row_mut(2).copy_from(&mix);
        a[(2, 0)] += 1e-4;
        let mm = spd(n);
        let l = mm.clone().cholesky().unwrap().l();
        let minv = mm.clone().try_inverse().unwrap();
        let mut gi = GeneralizedInverse::new(m, n);
        let r = gi
            .compute(
                InverseKind::DynamicallyConsistent,
                &a,
                &l,
                1e-12,
                Some(damping(m)),
            )
            .unwrap();
        assert!(r.lambda > 0.0);
        let expected = &minv
            * a.transpose()
            * (&a * &minv * a.transpose() + DMatrix::identity(m, m) * r.lambda.powi(2))
                .try_inverse()
                .unwrap();
        assert!((&gi.inv - &expected).amax() < 1e-9 * expected.amax());
    }

    #[test]
    fn variable_damping_is_continuous_and_bounded() {
        let (eps, lm) = (0.01, 0.2);
        assert_eq!(variable_damping(0.0, eps, lm), lm);
        assert_eq!(variable_damping(eps, eps, lm), 0.0);
        assert_eq!(variable_damping(1.0, eps, lm), 0.0);
        // λ² is linear in σ² inside the region (Eq. 31), so λ is continuous; its largest jump
        // over a grid of step h in σ near σ = ε is about λ_M √(2h/ε).
        let h = 1e-8;
        let mut worst: f64 = 0.0;
        let mut s: f64 = 0.0;
        while s < 2.0 * eps {
            let d = (variable_damping(s + h, eps, lm) - variable_damping(s, eps, lm)).abs();
            worst = worst.max(d);
            s += h;
        }
        assert!(worst <= lm * (2.0 * h / eps).sqrt() * 1.01, "jump {worst}");
        for k in 0..=100 {
            let l2 = variable_damping(k as f64 * 1e-4, eps, lm).powi(2);
            let expected = (1.0 - (k as f64 * 1e-4 / eps).powi(2)).max(0.0) * lm * lm;
            assert!((l2 - expected).abs() < 1e-15);
        }
    }
}
