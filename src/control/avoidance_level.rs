//! The level of a collision-avoidance task (`task/avoidance.rs`): the activation-weighted
//! damped least squares
//!
//! `min ‖H (J̄ q̈ − s)‖² + λ² ‖q̈‖²`, `J̄ = J N_{k−1}`, `H = diag(h_i)`:
//!
//! `q̈_k = (J̄ᵀH²J̄ + λ²I)⁻¹ J̄ᵀH² s`, `N_k = N_{k−1} − (J̄ᵀH²J̄ + λ²I)⁻¹ J̄ᵀH²J̄`,
//!
//! with `s_i = max(0, a_i − J̇_i q̇ − J_i Σ_{j<k} q̈_jc)`: continuous in the activations, so a
//! row entering changes neither the torque nor the projector below it by a jump.

use nalgebra::{DMatrix, DVector};

use super::controller_data::ControllerData;
use super::linalg::{cholesky_solve, gemm};
use super::stack::Level;
use super::task::{Avoidance, AvoidanceData};
use super::ControlError;

/// The activation-weighted damped resolution of avoidance task `k` (module doc): `q̈_k`
/// into `cd.tasks[k].qdd` and `cd.qdd`, `N_k` into `cd.nproj` (unless `k` is last).
pub(crate) fn resolve(
    cd: &mut ControllerData,
    lv: Level,
    av: &Avoidance,
) -> Result<(), ControlError> {
    let (td, work) = (&mut cd.tasks[lv.task], &mut cd.work[lv.task]);
    let Some(ad) = td.kind.avoidance_mut() else {
        return Err(missing());
    };
    td.qdd.fill(0.0);
    td.sigma = f64::NAN;
    td.lambda = 0.0;
    if !ad.any_active() {
        ad.s.fill(0.0);
        td.projector.copy_from(&cd.nproj);
        return Ok(());
    }
    // J̄ = J N_{k−1}; s = max(0, a − J̇q̇ − J Σ q̈_above).
    gemm(1.0, &td.j, &cd.nproj, 0.0, &mut work.jbar);
    work.rhs.copy_from(&td.command);
    work.rhs -= &td.bias;
    work.rhs.gemv(-1.0, &td.j, &cd.qdd, 1.0);
    weighted_gram(ad, &work.jbar);
    factor_damped(ad, av.damping)?;
    weighted_step(ad, &work.jbar, &work.rhs, &mut cd.tmp_n);
    td.qdd.copy_from(&cd.tmp_n);
    cd.qdd += &td.qdd;
    td.lambda = av.damping;
    if !lv.last {
        weighted_projection(ad);
        cd.nproj -= &ad.p;
        td.projector.copy_from(&cd.nproj);
    }
    Ok(())
}

fn missing() -> ControlError {
    ControlError::Unsupported("avoidance workspace missing".into())
}

/// The Cholesky factor of `J̄ᵀH²J̄ + λ²I` (`ad.b` set) into `ad.chol`.
fn factor_damped(ad: &mut AvoidanceData, damping: f64) -> Result<(), ControlError> {
    let lambda2 = damping * damping;
    ad.chol.copy_from(&ad.b);
    for i in 0..ad.chol.nrows() {
        ad.chol[(i, i)] += lambda2;
    }
    crate::dynamics::cholesky_in_place(&mut ad.chol)
        .map_err(|_| ControlError::NotPositiveDefinite("avoidance J̄ᵀH²J̄ + λ²I"))
}

/// `ad.p = (J̄ᵀH²J̄ + λ²I)⁻¹ J̄ᵀH²J̄` from `ad.b` and `ad.chol`.
fn weighted_projection(ad: &mut AvoidanceData) {
    let n = ad.b.nrows();
    ad.p.copy_from(&ad.b);
    for col in ad.p.as_mut_slice().chunks_exact_mut(n) {
        crate::dynamics::cholesky_solve_in_place(&ad.chol, col);
    }
}

/// `B = J̄ᵀH²J̄` into `ad.b`.
fn weighted_gram(ad: &mut AvoidanceData, jbar: &DMatrix<f64>) {
    ad.b.fill(0.0);
    for i in 0..jbar.nrows() {
        let w = ad.h[i] * ad.h[i];
        if w == 0.0 {
            continue;
        }
        let row = jbar.row(i);
        for c in 0..jbar.ncols() {
            for r in 0..jbar.ncols() {
                ad.b[(r, c)] += w * row[r] * row[c];
            }
        }
    }
}

/// `s_i = max(0, rhs_i)` into `ad.s`, then `out = (J̄ᵀH²J̄ + λ²I)⁻¹ J̄ᵀH² s` with the factor
/// in `ad.chol`.
fn weighted_step(
    ad: &mut AvoidanceData,
    jbar: &DMatrix<f64>,
    rhs: &DVector<f64>,
    out: &mut DVector<f64>,
) {
    out.fill(0.0);
    for i in 0..jbar.nrows() {
        ad.s[i] = rhs[i].max(0.0);
        let w = ad.h[i] * ad.h[i];
        if w == 0.0 {
            continue;
        }
        let row = jbar.row(i);
        for c in 0..jbar.ncols() {
            out[c] += w * row[c] * ad.s[i];
        }
    }
    cholesky_solve(&ad.chol, out);
}
