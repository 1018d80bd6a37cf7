//! The torque-level hierarchy of Sentis–Khatib, Eq. (47):
//! `τ = Σ_k τ_k + C q̇ + g`, `τ_k = J̄_kᵀ Λ_k (ẍ_kc − J̇_k q̇ − J_k M⁻¹ Σ_{i<k} τ_i)`,
//! `Λ_k = (J̄_k M⁻¹ J̄_kᵀ)⁻¹`, `J̄_k = J_k N_#{k−1}`, `N_#k = N_#{k−1} − J̄_k# J̄_k` with
//! `J̄_k# = M⁻¹ J̄_kᵀ Λ_k`. Computed through `Λ_k` explicitly (an SVD pseudo-inverse of the
//! m×m `Φ_k`), independently of the acceleration-level path, so that Eq. (48)–(50) can be
//! checked numerically.

use super::controller::Controller;
use super::linalg::gemm;
use super::ControlError;
use crate::dynamics::{solve_mass_matrix, solve_mass_matrix_columns};

/// Fills `ctrl.ws.tau_sum = Σ τ_k` and `ctrl.ws.qdd = M⁻¹ Σ τ_k`; `task.qdd = M⁻¹ τ_k`.
pub(crate) fn resolve(ctrl: &mut Controller) -> Result<(), ControlError> {
    let tol = ctrl.tol;
    let ws = &mut ctrl.ws;
    ws.nproj.fill_with_identity();
    ws.tau_sum.fill(0.0);
    for (task, work) in ctrl.tasks.iter_mut().zip(ws.work.iter_mut()) {
        gemm(1.0, &task.j, &ws.nproj, 0.0, &mut work.jbar);
        // σ of J̄_k for the report.
        work.inv.svd.compute(&work.jbar)?;
        // M⁻¹ J̄ᵀ (n×m) and Φ = J̄ M⁻¹ J̄ᵀ (m×m); Λ = Φ⁻¹ (pseudo-inverse if rank-deficient).
        work.mj.tr_copy_from(&work.jbar);
        solve_mass_matrix_columns(&ws.data, &mut work.mj);
        gemm(1.0, &work.jbar, &work.mj, 0.0, &mut work.phi);
        // Φ has the rank r of J̄ (M⁻¹ is positive definite): keep its r largest values.
        let rank = work.inv.svd.rank(tol);
        work.phi_inv.svd.compute(&work.phi)?;
        let keep = work.phi_inv.svd.threshold_for_rank(rank);
        work.phi_inv
            .svd
            .filtered_inverse(&mut work.phi_inv.inv_proj, |s| {
                if s >= keep {
                    1.0 / s
                } else {
                    0.0
                }
            });
        // rhs = ẍ_c − J̇ q̇ − J M⁻¹ Σ_{i<k} τ_i.
        ws.tmp_n.copy_from(&ws.tau_sum);
        solve_mass_matrix(&ws.data, &mut ws.tmp_n);
        work.rhs.copy_from(&task.command);
        work.rhs -= &task.bias;
        work.rhs.gemv(-1.0, &task.j, &ws.tmp_n, 1.0);
        // τ_k = J̄ᵀ Λ rhs.
        let lambda = &work.phi_inv.inv_proj;
        work.lrhs.gemv(1.0, lambda, &work.rhs, 0.0);
        work.tau.gemv_tr(1.0, &work.jbar, &work.lrhs, 0.0);
        ws.tau_sum += &work.tau;
        task.qdd.copy_from(&work.tau);
        solve_mass_matrix(&ws.data, &mut task.qdd);
        // N_#k = N_#{k−1} − (M⁻¹ J̄ᵀ Λ) J̄: reuse inv.inv as the n×m J̄#.
        gemm(1.0, &work.mj, lambda, 0.0, &mut work.inv.inv);
        gemm(-1.0, &work.inv.inv, &work.jbar, 1.0, &mut ws.nproj);
        task.projector.copy_from(&ws.nproj);
        task.sigma = if task.m >= ctrl.n {
            work.inv.svd.sigma_min_above(tol)
        } else {
            work.inv.svd.sigma_min()
        };
        task.lambda = 0.0;
    }
    ws.qdd.copy_from(&ws.tau_sum);
    solve_mass_matrix(&ws.data, &mut ws.qdd);
    Ok(())
}
