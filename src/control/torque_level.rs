//! The torque-level hierarchy of Sentis–Khatib, Eq. (47):
//! `τ = Σ_k τ_k + C q̇ + g`, `τ_k = J̄_kᵀ Λ_k (ẍ_kc − J̇_k q̇ − J_k M⁻¹ Σ_{i<k} τ_i)`,
//! `Λ_k = (J̄_k M⁻¹ J̄_kᵀ)⁻¹`, `J̄_k = J_k N_#{k−1}`, `N_#k = N_#{k−1} − J̄_k# J̄_k` with
//! `J̄_k# = M⁻¹ J̄_kᵀ Λ_k`. Computed through `Λ_k` explicitly (an SVD pseudo-inverse of the
//! m×m `Φ_k`), independently of the acceleration-level path, so that Eq. (48)–(50) can be
//! checked numerically.

use nalgebra::DMatrix;

use super::controller_data::{ControllerData, TaskWork};
use super::controller_model::ControllerModel;
use super::linalg::gemm;
use super::ControlError;
use crate::dynamics::{solve_mass_matrix, solve_mass_matrix_columns, Data};

/// Fills `cd.tau_sum = Σ τ_k` and `cd.qdd = M⁻¹ Σ τ_k`; `task.qdd = M⁻¹ τ_k`, over the
/// active tasks in `order` (`stack.rs`).
pub(crate) fn resolve(
    cm: &ControllerModel,
    cd: &mut ControllerData,
    order: &[usize],
) -> Result<(), ControlError> {
    cd.nproj.fill_with_identity();
    cd.tau_sum.fill(0.0);
    for &k in order {
        let (task, work) = (&mut cd.tasks[k], &mut cd.work[k]);
        let data = &cd.dynamics;
        task_inertia(data, work, &task.j, &cd.nproj, cm.tol)?;
        // rhs = ẍ_c − J̇ q̇ − J M⁻¹ Σ_{i<k} τ_i.
        cd.tmp_n.copy_from(&cd.tau_sum);
        solve_mass_matrix(data, &mut cd.tmp_n);
        work.rhs.copy_from(&task.command);
        work.rhs -= &task.bias;
        work.rhs.gemv(-1.0, &task.j, &cd.tmp_n, 1.0);
        // τ_k = J̄ᵀ Λ rhs.
        let lambda = &work.phi_inv.inv_proj;
        work.lrhs.gemv(1.0, lambda, &work.rhs, 0.0);
        work.tau.gemv_tr(1.0, &work.jbar, &work.lrhs, 0.0);
        cd.tau_sum += &work.tau;
        task.qdd.copy_from(&work.tau);
        solve_mass_matrix(data, &mut task.qdd);
        // N_#k = N_#{k−1} − (M⁻¹ J̄ᵀ Λ) J̄: reuse inv.inv as the n×m J̄#.
        gemm(1.0, &work.mj, lambda, 0.0, &mut work.inv.inv);
        gemm(-1.0, &work.inv.inv, &work.jbar, 1.0, &mut cd.nproj);
        task.projector.copy_from(&cd.nproj);
        task.sigma = if task.j.nrows() >= cm.n {
            work.inv.svd.sigma_min_above(cm.tol)
        } else {
            work.inv.svd.sigma_min()
        };
        task.lambda = 0.0;
    }
    cd.qdd.copy_from(&cd.tau_sum);
    solve_mass_matrix(&cd.dynamics, &mut cd.qdd);
    Ok(())
}

/// `J̄ = J N_#{k−1}`, its SVD (σ for the report), `M⁻¹ J̄ᵀ`, `Φ = J̄ M⁻¹ J̄ᵀ` and
/// `Λ = Φ†` into `work.phi_inv.inv_proj`, keeping the rank of `J̄`.
fn task_inertia(
    data: &Data,
    work: &mut TaskWork,
    j: &DMatrix<f64>,
    nproj: &DMatrix<f64>,
    tol: f64,
) -> Result<(), ControlError> {
    gemm(1.0, j, nproj, 0.0, &mut work.jbar);
    work.inv.svd.compute(&work.jbar)?;
    work.mj.tr_copy_from(&work.jbar);
    solve_mass_matrix_columns(data, &mut work.mj);
    gemm(1.0, &work.jbar, &work.mj, 0.0, &mut work.phi);
    // Φ has the rank r of J̄ (M⁻¹ is positive definite): keep its r largest values.
    let rank = work.inv.svd.rank(tol);
    work.phi_inv.svd.compute(&work.phi)?;
    let keep = work.phi_inv.svd.threshold_for_rank(rank);
    let pinv = |s: f64| if s >= keep { 1.0 / s } else { 0.0 };
    work.phi_inv
        .svd
        .filtered_inverse(&mut work.phi_inv.inv_proj, pinv);
    Ok(())
}
