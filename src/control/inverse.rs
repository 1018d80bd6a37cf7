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
    /// - `damping`: `Some((ε, λ_M))` damps the command inverse with `λ` of Eq. (31), `σ` the
    ///   smallest singular value of `a`; `inv_proj` stays undamped.
    pub fn compute(
        &mut self,
        kind: InverseKind,
        a: &DMatrix<f64>,
        chol: &DMatrix<f64>,
        tol: f64,
        damping: Option<(f64, f64)>,
    ) -> Result<InverseReport, ControlError> {
        self.svd.compute(a)?;
        let sigma_min = self.svd.sigma_min();
        let lambda = damping.map_or(0.0, |(eps, lm)| variable_damping(sigma_min, eps, lm));
        let report = InverseReport {
            sigma_min,
            sigma_min_nonzero: self.svd.sigma_min_above(tol),
            lambda,
            rank: self.svd.rank(tol),
        };
        let pinv = |s: f64| if s > tol { 1.0 / s } else { 0.0 };
        let l2 = lambda * lambda;
        let dls = move |s: f64| s / (s * s + l2);
        match kind {
            InverseKind::Pseudo => {
                self.svd.filtered_inverse(&mut self.inv_proj, pinv);
                if lambda > 0.0 {
                    self.svd.filtered_inverse(&mut self.inv, dls);
                } else {
                    self.inv.copy_from(&self.inv_proj);
                }
            }
            InverseKind::DynamicallyConsistent => {
                // Ā = A L⁻ᵀ = (L⁻¹ Aᵀ)ᵀ.
                self.tmp.tr_copy_from(a);
                solve_lower(chol, &mut self.tmp);
                self.abar.tr_copy_from(&self.tmp);
                self.weighted_svd.compute(&self.abar)?;
                // Ā has the rank of A (L is invertible): keep its `rank` largest values.
                let wtol = self.weighted_svd.threshold_for_rank(report.rank);
                let wpinv = |s: f64| if s >= wtol { 1.0 / s } else { 0.0 };
                self.weighted_svd
                    .filtered_inverse(&mut self.inv_proj, wpinv);
                solve_lower_transpose(chol, &mut self.inv_proj);
                if lambda > 0.0 {
                    // Weighted DLS: L⁻ᵀ Āᵀ(ĀĀᵀ + λ²I)⁻¹ = M⁻¹Aᵀ(AM⁻¹Aᵀ + λ²I)⁻¹.
                    self.weighted_svd.filtered_inverse(&mut self.inv, dls);
                    solve_lower_transpose(chol, &mut self.inv);
                } else {
                    self.inv.copy_from(&self.inv_proj);
                }
            }
        }
        Ok(report)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spd(n: usize) -> DMatrix<f64> {
        let b = DMatrix::from_fn(n, n, |i, j| ((i * 7 + j * 3) % 5) as f64 * 0.3 - 0.5);
        &b * b.transpose() + DMatrix::identity(n, n) * 0.5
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
            .compute(InverseKind::Pseudo, &a, &l, 1e-12, Some((0.01, 0.2)))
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
                Some((0.01, 0.2)),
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
