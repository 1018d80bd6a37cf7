//! The bounded resolution: the joint bounds of [`LimitsConfig`](super::LimitsConfig) kept
//! above every task, each task scaled lexicographically — the largest scale the bounds and
//! the levels above allow, found exactly (an LP per level), and only when its full command
//! does not fit.
//!
//! The paper's hierarchy (`priority`, `torque_level`) runs first and gives `q̈_h` and each
//! level's task acceleration `ẍ_k^h = J_k q̈_h + J̇_k q̇` (the task's command `ẍ_kc` when the
//! task is regular and undamped; the damped, posture-shaped or least-squares value the paper
//! gives otherwise). If `q̈_h` meets every row it is the output, bit for bit. Otherwise, in
//! the coordinates `ξ = Lᵀ q̈` of the inverse's metric (`M = L Lᵀ` for `#` and the torque
//! level; `ξ = q̈` for `†`), stage by stage:
//!
//! 1. *bounds*: the viable acceleration box and the torque rows ([`Bounds`]); if no
//!    acceleration meets them all, the box rows are widened by the least uniform amount `t`
//!    that the torque rows allow (an LP: torque rows hard, then the least violation of the
//!    box), and the step is reported infeasible ([`LimitReport::relaxation`](super::LimitReport)).
//!    This check is a QP of its own, so it runs only when a level's QP at its full command
//!    finds no point (any point found proves the rows feasible);
//! 2. *levels*: from the highest, level `k` narrows the set of accelerations that keep the
//!    levels above (`ξ = p + Z y`, [`Subspace`]) by its rows
//!    `J_k q̈ + J̇_k q̇ = s_k ẍ_k^h` with the largest `s_k ∈ [0, 1]` for which some point of
//!    the narrowed set meets every row: first `s_k = 1` is tried (a nearest-point QP,
//!    [`NearestFeasible`]), and only if it fails is `max s` solved ([`Simplex`], from the
//!    QP's point of the set with `s` free). A scaled task keeps its direction; a task whose
//!    full command fits is never scaled. A level that no `s ∈ [0, 1]` fits (the bounds force
//!    its coordinates to move) is left free, reported with scale 0;
//! 3. *projection*: the output is the point of the final set nearest to `q̈_h` in the
//!    metric (`‖q̈ − q̈_h‖_M` for `#`): what the null-space tasks below the last level
//!    (impedances, Eq. 23's damping, the avoidance rows) asked for, as close as the bounds
//!    and the levels allow.
//!
//! Nothing here repeats the hierarchy: the levels are read from the tasks' `J`, drift and
//! the hierarchy's own output, so every formulation (Eq. 14–17, 23, 30–31, 32–41, 47,
//! implicit damping) is bounded the same way.

use nalgebra::{DMatrix, DVector};

use super::bounded_data::{LimitsData, BOUND_TOL, SCALE_STEP};
use super::controller_data::ControllerData;
use super::controller_model::ControllerModel;
use super::feasible::FEASIBILITY_TOL;
use super::limits::LimitsModel;
use super::linalg::{solve_lower, solve_lower_transpose};
use super::priority::StepInput;
use super::ControlError;

/// Keeps `cd.qdd` (the hierarchy's `q̈_h`) within the bounds, as the module doc says.
/// Returns whether it changed `cd.qdd`.
pub(crate) fn enforce(
    cm: &ControllerModel,
    lm: &LimitsModel,
    cd: &mut ControllerData,
    ld: &mut LimitsData,
    order: &[usize],
    x: &StepInput,
) -> Result<bool, ControlError> {
    update_bounds(cm, lm, cd, ld, x);
    reset_report(ld);
    if holds(
        &ld.bounds.lo,
        &ld.bounds.hi,
        &cd.dynamics.m,
        &cd.qdd,
        &mut ld.pts.mx,
    ) {
        ld.scaled_before.fill(false);
        return Ok(false);
    }
    to_metric(cd, ld);
    ld.sub.reset();
    ld.bounds_checked = false;
    ld.projected = false;
    for &k in order {
        if cm.tasks[k].shape().is_held_under_bounds() {
            level(cm, cd, ld, k);
        }
    }
    if ld.projected {
        // The last QP that found a point was the projection onto the final set.
        ld.pts.xi.copy_from(&ld.pts.xi_ok);
    } else if !project(ld) {
        if ld.bounds_checked {
            ld.pts.xi.copy_from(&ld.pts.xi_ok);
        } else {
            // No level narrowed the set: this was the rows' own check, and it failed.
            check_bounds(ld, &cd.dynamics.m_chol);
        }
    }
    from_metric(cd, ld);
    mark_saturated(ld, &cd.dynamics.m, &cd.qdd);
    Ok(true)
}

/// Whether `x` meets every row within [`BOUND_TOL`] (`mx ← M x`).
fn holds(
    lo: &DVector<f64>,
    hi: &DVector<f64>,
    m: &DMatrix<f64>,
    x: &DVector<f64>,
    mx: &mut DVector<f64>,
) -> bool {
    let n = x.len();
    mx.gemv(1.0, m, x, 0.0);
    let within = |b: f64| BOUND_TOL * (1.0 + b.abs());
    (0..2 * n).all(|r| {
        let v = if r < n { x[r] } else { mx[r - n] };
        v >= lo[r] - within(lo[r]) && v <= hi[r] + within(hi[r])
    })
}

/// Stage *bounds*: `b = h (+ D q̇ + F_c sign q̇) (+ τ_msr)` and the rows of the step.
fn update_bounds(
    cm: &ControllerModel,
    lm: &LimitsModel,
    cd: &ControllerData,
    ld: &mut LimitsData,
    x: &StepInput,
) {
    ld.bounds.b.copy_from(&cd.dynamics.nle);
    if let Some(lm) = cm.losses.as_ref() {
        super::joint_losses::add_rest_losses(lm, x.qd, &mut ld.bounds.b);
    }
    if cm.compensate_tau_msr {
        ld.bounds.b += x.tau_msr;
    }
    ld.bounds.update(lm, &cd.dynamics.m, x.q, x.qd);
    ld.report.lo.copy_from(&ld.bounds.lo);
    ld.report.hi.copy_from(&ld.bounds.hi);
}

fn reset_report(ld: &mut LimitsData) {
    ld.report.joints.iter_mut().for_each(|j| *j = false);
    ld.report.active = 0;
    ld.report.scales.iter_mut().for_each(|s| *s = 1.0);
    ld.report.feasible = true;
    ld.report.relaxation = 0.0;
}

/// The rows, their bounds and `q̈_h` in the metric's coordinates `ξ`.
fn to_metric(cd: &ControllerData, ld: &mut LimitsData) {
    let (data, n) = (&cd.dynamics, cd.dynamics.m.nrows());
    ld.rows.fill(0.0);
    for i in 0..n {
        ld.rows[(i, i)] = 1.0;
    }
    if ld.weighted {
        // Box rows e_iᵀ L⁻ᵀ ξ: columns L⁻¹ e_i; torque rows M_i L⁻ᵀ = L_i.
        ld.linv.fill_with_identity();
        solve_lower(&data.m_chol, &mut ld.linv);
        ld.rows.columns_mut(0, n).copy_from(&ld.linv);
        for i in 0..n {
            for j in 0..n {
                ld.rows[(j, n + i)] = if j <= i { data.m_chol[(i, j)] } else { 0.0 };
            }
        }
        ld.pts.xi_h.gemv_tr(1.0, &data.m_chol, &cd.qdd, 0.0);
        let l2: f64 = (0..n)
            .flat_map(|i| (0..=i).map(move |j| (i, j)))
            .map(|(i, j)| data.m_chol[(i, j)].powi(2))
            .sum();
        ld.l_size = l2.sqrt();
    } else {
        ld.l_size = 1.0;
        for i in 0..n {
            for j in 0..n {
                ld.rows[(j, n + i)] = data.m[(i, j)];
            }
        }
        ld.pts.xi_h.copy_from(&cd.qdd);
    }
    ld.lo.copy_from(&ld.bounds.lo);
    ld.hi.copy_from(&ld.bounds.hi);
    for r in 0..2 * n {
        // The smaller side's size: the tolerance never exceeds either side's own.
        let finite = |b: f64| {
            if b.is_finite() {
                b.abs()
            } else {
                f64::INFINITY
            }
        };
        ld.qp.scale[r] = finite(ld.lo[r]).min(finite(ld.hi[r])).min(1e300);
    }
    ld.qp.scale[2 * n] = 1.0;
}

/// The answer back in `q̈`: `cd.qdd = L⁻ᵀ ξ` (or `ξ`).
fn from_metric(cd: &mut ControllerData, ld: &LimitsData) {
    cd.qdd.copy_from(&ld.pts.xi);
    if ld.weighted {
        solve_lower_transpose(&cd.dynamics.m_chol, &mut cd.qdd);
    }
}

/// Stage *projection*: `ld.pts.xi` = the point of the current set nearest to `ξ_h` meeting
/// every row; false if the QP finds none.
fn project(ld: &mut LimitsData) -> bool {
    let (n, r) = (ld.sub.p.len(), ld.sub.r);
    // y_ref = Zᵀ (ξ_h − p); rows of y: c_jᵀ Z, bounds − c_jᵀ (p + Z y_ref).
    ld.pts.xi.copy_from(&ld.pts.xi_h);
    ld.pts.xi -= &ld.sub.p;
    for j in 0..r {
        ld.pts.yref[j] = dot(column(&ld.sub.z, j), ld.pts.xi.as_slice());
    }
    point_on_set(ld, r);
    let lda = ld.prob.at.nrows();
    let unit = !ld.weighted && all_finite(&ld.sub.z, r) && all_finite_vec(&ld.pts.xi);
    for rr in 0..2 * n {
        let (c, unit) = (column(&ld.rows, rr), unit && rr < n);
        let at = &mut ld.prob.at.as_mut_slice()[rr * lda..rr * lda + r];
        for (j, a) in at.iter_mut().enumerate() {
            *a = row_dot(c, column(&ld.sub.z, j), unit, rr);
        }
        let v = row_dot(c, ld.pts.xi.as_slice(), unit, rr);
        ld.prob.plo[rr] = ld.lo[rr] - v;
        ld.prob.phi[rr] = ld.hi[rr] - v;
        ld.prob.skip[rr] = false;
    }
    ld.prob.skip[2 * n..].iter_mut().for_each(|s| *s = true);
    if ld
        .qp
        .solve(r, &ld.prob.at, &ld.prob.plo, &ld.prob.phi, &ld.prob.skip)
        .is_err()
    {
        return false;
    }
    for j in 0..r {
        ld.pts.yref[j] += ld.qp.y[j];
    }
    point_on_set(ld, r);
    true
}

/// `ld.pts.xi = p + Z y_ref` (first `r` entries of `y_ref`).
fn point_on_set(ld: &mut LimitsData, r: usize) {
    ld.pts.xi.copy_from(&ld.sub.p);
    for j in 0..r {
        ld.pts.xi.axpy(ld.pts.yref[j], &ld.sub.z.column(j), 1.0);
    }
}

/// Stage *bounds*' feasibility check, run only when needed: before the first QP that finds
/// no point (a point found by any QP proves the rows feasible, so a step whose first level
/// fits at its full command never solves it). `ld.sub` is still the whole space then (no
/// level is fixed before a QP succeeds), so this is the nearest point to `ξ_h` meeting every
/// row; if there is none, the rows are relaxed ([`relax`]) and `ld.pts.xi` is the nearest
/// point of the widened rows (the LP's point if none is found). `ld.pts.xi_ok` becomes
/// `ld.pts.xi`. Returns whether the rows were relaxed.
fn check_bounds(ld: &mut LimitsData, l: &DMatrix<f64>) -> bool {
    ld.bounds_checked = true;
    let relaxed = !project(ld);
    ld.projected = !relaxed;
    if relaxed {
        relax(ld, l);
        ld.pts.xi_ok.copy_from(&ld.pts.xi);
        ld.projected = project(ld);
        if !ld.projected {
            ld.pts.xi.copy_from(&ld.pts.xi_ok);
        }
    }
    ld.pts.xi_ok.copy_from(&ld.pts.xi);
    relaxed
}

/// Stage *bounds*, when they cannot all be met: the least uniform widening `t` of the box
/// rows that the torque rows allow, `max −t` s.t. `lo_i − t ≤ (box row i) ≤ hi_i + t`,
/// torque rows hard (variables `(ξ, −t)`); the box is widened by it and `ld.pts.xi` is a point
/// meeting the widened rows.
fn relax(ld: &mut LimitsData, l: &DMatrix<f64>) {
    let n = ld.sub.p.len();
    let d = n + 1;
    // Rows: 0..n box upper (ξ-part, +u_t), n..2n box lower (ξ-part, −u_t), 2n..3n torque,
    // 3n: u_t ≤ 0. With u_t = −t: c ξ + u_t ≤ hi  ⇔  c ξ ≤ hi + t.
    ld.prob.at.fill(0.0);
    for i in 0..n {
        for j in 0..n {
            ld.prob.at[(j, i)] = ld.rows[(j, i)];
            ld.prob.at[(j, n + i)] = ld.rows[(j, i)];
            ld.prob.at[(j, 2 * n + i)] = ld.rows[(j, n + i)];
        }
        ld.prob.at[(n, i)] = 1.0;
        ld.prob.at[(n, n + i)] = -1.0;
        ld.prob.plo[i] = f64::NEG_INFINITY;
        ld.prob.phi[i] = ld.hi[i];
        ld.prob.plo[n + i] = ld.lo[i];
        ld.prob.phi[n + i] = f64::INFINITY;
        ld.prob.plo[2 * n + i] = ld.lo[n + i];
        ld.prob.phi[2 * n + i] = ld.hi[n + i];
    }
    ld.prob.at[(n, 3 * n)] = 1.0;
    ld.prob.plo[3 * n] = f64::NEG_INFINITY;
    ld.prob.phi[3 * n] = 0.0;
    // Start: the torque rows at the middle of their intervals, t the box's violation there.
    relax_start(ld, l, n);
    ld.lp.maximize_last(
        d,
        3 * n + 1,
        &ld.prob.at,
        &ld.prob.plo,
        &ld.prob.phi,
        &ld.pts.start,
    );
    let t = (-ld.lp.u[n]).max(0.0);
    // Widened a hair more than the least amount, so that the set is not a single point that
    // rounding empties.
    for i in 0..n {
        let pad = 1e-9 * (1.0 + t + ld.lo[i].abs().max(ld.hi[i].abs()));
        ld.lo[i] -= t + pad;
        ld.hi[i] += t + pad;
        ld.qp.scale[i] = ld.lo[i].abs().min(ld.hi[i].abs());
    }
    ld.pts.xi.copy_from(&ld.lp.u.rows(0, n));
    ld.report.feasible = false;
    ld.report.relaxation = t;
}

/// A feasible start of [`relax`]: every torque row at the middle of its interval (its
/// finite bound, or 0, when one-sided), `u_t` = minus the largest box violation there.
fn relax_start(ld: &mut LimitsData, l: &DMatrix<f64>, n: usize) {
    for i in 0..n {
        let (lo, hi) = (ld.lo[n + i], ld.hi[n + i]);
        ld.pts.start[i] = match (lo.is_finite(), hi.is_finite()) {
            (true, true) => 0.5 * (lo + hi),
            (true, false) => lo,
            (false, true) => hi,
            (false, false) => 0.0,
        };
    }
    // The torque block in ξ is L (forward substitution) or M (two triangular solves).
    for i in 0..n {
        let mut s = ld.pts.start[i];
        for k in 0..i {
            s -= l[(i, k)] * ld.pts.start[k];
        }
        ld.pts.start[i] = s / l[(i, i)];
    }
    if !ld.weighted {
        for i in (0..n).rev() {
            let mut s = ld.pts.start[i];
            for k in i + 1..n {
                s -= l[(k, i)] * ld.pts.start[k];
            }
            ld.pts.start[i] = s / l[(i, i)];
        }
    }
    let mut worst: f64 = 0.0;
    for i in 0..n {
        let v: f64 = (0..n).map(|j| ld.rows[(j, i)] * ld.pts.start[j]).sum();
        worst = worst.max(ld.lo[i] - v).max(v - ld.hi[i]);
    }
    ld.pts.start[n] = -worst;
}

/// Stage *levels*, level `k`: narrows the set by `J_k q̈ + J̇_k q̇ = s ẍ_k^h` with the
/// largest feasible `s ∈ [0, 1]`.
fn level(cm: &ControllerModel, cd: &ControllerData, ld: &mut LimitsData, k: usize) {
    let (td, n, m) = (&cd.tasks[k], cm.n, cm.tasks[k].m);
    // Level rows in ξ: (J L⁻ᵀ)ᵀ = L⁻¹ Jᵀ, or Jᵀ.
    for i in 0..m {
        for j in 0..n {
            ld.level[(j, i)] = td.j[(i, j)];
        }
        ld.c0[i] = -td.bias[i];
        let jq: f64 = (0..n).map(|j| td.j[(i, j)] * cd.qdd[j]).sum();
        ld.c1[i] = jq + td.bias[i];
    }
    ld.level.columns_mut(m, ld.level.ncols() - m).fill(0.0);
    if ld.weighted {
        solve_lower(&cd.dynamics.m_chol, &mut ld.level);
    }
    let scaled_before = ld.scaled_before[k];
    ld.report.scales[k] = match narrow(ld, m, cm.tol, &cd.dynamics.m_chol, scaled_before) {
        Level::Free => 1.0,
        Level::Held(s) => s,
        Level::GivenUp => 0.0,
    };
    ld.scaled_before[k] = ld.report.scales[k] < 1.0;
}

/// What a level became.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Level {
    /// Nothing of it is left to hold (its rows depend on the levels above): `s` is moot.
    Free,
    /// Held at scale `s`.
    Held(f64),
    /// No `s ∈ [0, 1]` fits: left free.
    GivenUp,
}

/// Narrows the set by the level in `ld.level`, `ld.c0`, `ld.c1` (`m` rows, in `ξ`) at its
/// largest feasible scale (`l`: the metric's factor, for [`check_bounds`]; `scaled_before`:
/// [`largest_scale`]).
fn narrow(ld: &mut LimitsData, m: usize, tol: f64, l: &DMatrix<f64>, scaled_before: bool) -> Level {
    ld.sub.split(&ld.level, m, &ld.c0, &ld.c1, tol);
    if ld.sub.rank == 0 {
        return Level::Free;
    }
    match largest_scale(ld, l, scaled_before) {
        Some(s) => {
            ld.sub.fix(s);
            Level::Held(s)
        }
        None => Level::GivenUp,
    }
}

/// The largest `s ∈ [0, 1]` with a point `o + s ξ₁ + Z₂ v` meeting every row (`None`:
/// none); `ld.pts.xi_ok` becomes that point. `scaled_before` (the level was scaled or given
/// up at the last step) orders the work: `s` free first (a QP, then the LP), which decides
/// both `s = 1` and a smaller scale, instead of a QP at `s = 1` that would fail first. Either
/// order gives the same verdicts: `s = 1` is returned only for a point found at `s = 1`, and
/// a smaller scale only when certified ([`certified_scale`], whose bisection ends at 1 when
/// `s = 1` fits).
fn largest_scale(ld: &mut LimitsData, l: &DMatrix<f64>, scaled_before: bool) -> Option<f64> {
    let r2 = ld.sub.r - ld.sub.rank;
    scale_problem(ld, r2);
    if scaled_before {
        if free_point(ld, r2) {
            ld.bounds_checked = true;
            return Some(scale_from_point(ld, r2, true));
        }
        // No s fits, if the rows themselves can be met; else they are relaxed and the
        // usual order runs on the widened rows.
        if ld.bounds_checked || !check_bounds(ld, l) {
            return None;
        }
        scale_problem(ld, r2);
        if point_at_scale(ld, r2, 1.0) {
            return Some(1.0);
        }
    } else {
        // s = 1: the QP in v alone, the s-row left out.
        if point_at_scale(ld, r2, 1.0) {
            ld.bounds_checked = true;
            return Some(1.0);
        }
        if !ld.bounds_checked {
            // The rows themselves may be infeasible: checked (and relaxed) now, and s = 1
            // tried again on the widened rows.
            let relaxed = check_bounds(ld, l);
            scale_problem(ld, r2);
            if relaxed && point_at_scale(ld, r2, 1.0) {
                return Some(1.0);
            }
        }
    }
    if !free_point(ld, r2) {
        return None;
    }
    Some(scale_from_point(ld, r2, false))
}

/// The QP in `(v, s)` with `s` free in `[0, 1]`: whether the level's set has a point at some
/// scale; `ld.pts.start` becomes it (`s` clamped to `[0, 1]`).
fn free_point(ld: &mut LimitsData, r2: usize) -> bool {
    let n = ld.sub.p.len();
    ld.prob.skip[2 * n] = false;
    for rr in 0..2 * n {
        ld.prob.plo[rr] = ld.lo[rr] - ld.prob.shift[rr];
        ld.prob.phi[rr] = ld.hi[rr] - ld.prob.shift[rr];
    }
    ld.prob.plo[2 * n] = 0.0;
    ld.prob.phi[2 * n] = 1.0;
    let d = r2 + 1;
    let (at, lo, hi, skip) = (&ld.prob.at, &ld.prob.plo, &ld.prob.phi, &ld.prob.skip);
    if ld.qp.solve(d, at, lo, hi, skip).is_err() {
        return false;
    }
    ld.pts.start.rows_mut(0, d).copy_from(&ld.qp.y.rows(0, d));
    ld.pts.start[r2] = ld.pts.start[r2].clamp(0.0, 1.0);
    true
}

/// `max s` by the LP from [`free_point`]'s point, then certified ([`certified_scale`]).
/// `may_fit` (`s = 1` not tried yet): an LP answer within [`SCALE_STEP`] of 1 tries the QP
/// at `s = 1` first.
fn scale_from_point(ld: &mut LimitsData, r2: usize, may_fit: bool) -> f64 {
    let n = ld.sub.p.len();
    let (at, lo, hi) = (&ld.prob.at, &ld.prob.plo, &ld.prob.phi);
    ld.lp
        .maximize_last(r2 + 1, 2 * n + 1, at, lo, hi, &ld.pts.start);
    if may_fit && ld.lp.u[r2] >= 1.0 - SCALE_STEP && point_at_scale(ld, r2, 1.0) {
        return 1.0;
    }
    certified_scale(ld, r2)
}

/// The problem in `(v, s)` of a level: rows `c_jᵀ Z₂ | c_jᵀ ξ₁`, shifts `c_jᵀ ξ₀`; row 2n is
/// `s` itself (left out until `s` is free).
fn scale_problem(ld: &mut LimitsData, r2: usize) {
    let n = ld.sub.p.len();
    let lda = ld.prob.at.nrows();
    let unit = !ld.weighted
        && all_finite(&ld.sub.z2, r2)
        && all_finite_vec(&ld.sub.xi0)
        && all_finite_vec(&ld.sub.xi1);
    for rr in 0..2 * n {
        let (c, unit) = (column(&ld.rows, rr), unit && rr < n);
        let at = &mut ld.prob.at.as_mut_slice()[rr * lda..rr * lda + r2 + 1];
        for (j, a) in at[..r2].iter_mut().enumerate() {
            *a = row_dot(c, column(&ld.sub.z2, j), unit, rr);
        }
        ld.prob.along[rr] = row_dot(c, ld.sub.xi1.as_slice(), unit, rr);
        at[r2] = ld.prob.along[rr];
        ld.prob.shift[rr] = row_dot(c, ld.sub.xi0.as_slice(), unit, rr);
        ld.prob.skip[rr] = false;
    }
    for j in 0..r2 {
        ld.prob.at[(j, 2 * n)] = 0.0;
    }
    ld.prob.at[(r2, 2 * n)] = 1.0;
    ld.prob.skip[2 * n + 1..].iter_mut().for_each(|s| *s = true);
    nearest_origin(ld, r2);
}

/// The origin of the QPs at a given scale ([`point_at_scale`]): `o = ξ₀ + Z₂ v_h` with
/// `v_h = Z₂ᵀ (ξ_h − ξ₀)` (`ld.pts.vref`), the point of the level's set nearest to `ξ_h` at
/// every scale (`ξ₁` is orthogonal to `Z₂`); the rows' values there are
/// `shift_h = shift + (c_jᵀ Z₂) v_h`. A QP nearest to `o` in `v` is then the projection of
/// `ξ_h` onto the set at its scale: [`project`]'s problem once the level is fixed there.
/// (The QP with `s` free and the LP keep the origin `ξ₀`: they only look for a point.)
fn nearest_origin(ld: &mut LimitsData, r2: usize) {
    let n = ld.sub.p.len();
    let (xi0, z2) = (&ld.sub.xi0, &ld.sub.z2);
    ld.pts.xi.copy_from(&ld.pts.xi_h);
    ld.pts.xi -= xi0;
    for j in 0..r2 {
        ld.pts.vref[j] = dot(column(z2, j), ld.pts.xi.as_slice());
    }
    let lda = ld.prob.at.nrows();
    for rr in 0..2 * n {
        let at = &ld.prob.at.as_slice()[rr * lda..rr * lda + r2];
        ld.prob.shift_h[rr] = ld.prob.shift[rr] + dot(at, &ld.pts.vref.as_slice()[..r2]);
    }
}

/// The first `nrows` entries of column `j` of `m` (contiguous: column-major storage).
fn column(m: &DMatrix<f64>, j: usize) -> &[f64] {
    let rows = m.nrows();
    &m.as_slice()[j * rows..(j + 1) * rows]
}

/// `Σ aᵢ bᵢ` in index order, as `Iterator::sum` (from −0): the sums the resolution has
/// always formed, on slices.
fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// [`dot`]`(c, z)` bit for bit; with `unit` (`c` is `e_i`, the `†` metric's box row `i`,
/// and every entry of `z` finite) `z_i` when it is not 0: each other term `0 · z_k` is a
/// zero, so the sum before `i` is ±0, which adding the nonzero `z_i` leaves `z_i` exactly,
/// and the zeros after it leave it unchanged. (A zero `z_i` takes [`dot`]: the sign of the
/// sum then depends on the others.)
#[inline]
fn row_dot(c: &[f64], z: &[f64], unit: bool, i: usize) -> f64 {
    if unit && z[i] != 0.0 {
        return z[i];
    }
    dot(c, z)
}

/// Whether the first `cols` columns of `m` are finite.
fn all_finite(m: &DMatrix<f64>, cols: usize) -> bool {
    m.as_slice()[..cols * m.nrows()]
        .iter()
        .all(|x| x.is_finite())
}

/// Whether every entry of `v` is finite.
fn all_finite_vec(v: &DVector<f64>) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// From the LP's scale: the point at it by the QP in `v` (its rows met to the QP's
/// tolerance; at the largest scale the set can be a single point that rounding empties: then
/// a hair lower, and, if the LP overshot, lower by tenfold steps down to the QP's own start),
/// certified — nothing fits [`SCALE_STEP`] above: by the LP's multipliers
/// ([`lp_bound`]), by a QP that fails there, or (an LP stopped early, or misled by
/// rounding) by a search above it ([`search_up`]). The scales that fit are an interval
/// holding the start's, so a scale above it that fails bounds every scale that fits.
fn certified_scale(ld: &mut LimitsData, r2: usize) -> f64 {
    let s_qp = ld.pts.start[r2].clamp(0.0, 1.0);
    let s_lp = ld.lp.u[r2].clamp(s_qp, 1.0);
    // `point_at_scale` leaves `xi_ok` at the last scale it found a point for, so once one is
    // found `low` is certified and `xi_ok` its point (no second QP at `low`).
    let (mut low, mut found, mut top) = (s_qp, false, 1.0);
    for back in [0.0, 1e-12, 1e-10, 1e-8, 1e-7, 1e-6, 1e-5, 1e-4, 1e-3, 1e-2] {
        let s = (s_lp - back * (1.0 + s_lp)).max(s_qp);
        if s == s_qp {
            break;
        }
        if point_at_scale(ld, r2, s) {
            (low, found) = (s, true);
            break;
        }
        top = s;
    }
    let high = (low + SCALE_STEP).min(1.0);
    if high > low && high < top {
        // Computed once: the QPs below do not change what it reads.
        let bound = lp_bound(ld, r2);
        let certified = bound < high;
        if !certified && point_at_scale(ld, r2, high) {
            (low, found) = (search_up(ld, r2, high, top, bound), true);
        }
    }
    if found {
        return low;
    }
    if !point_at_scale(ld, r2, low) {
        ld.qp.y.rows_mut(0, r2).copy_from(&ld.pts.start.rows(0, r2));
        feasible_point(ld, r2, s_qp, false);
        ld.projected = false;
        return s_qp;
    }
    low
}

/// The largest scale in `[low, top]` (`low` fits; `top` does not, or is 1) to
/// [`SCALE_STEP`]: the LP's bound (`bound`, [`lp_bound`]) caps `top`, steps of tenfold
/// length above `low` bracket the answer, and bisection finishes it.
fn search_up(ld: &mut LimitsData, r2: usize, mut low: f64, mut top: f64, bound: f64) -> f64 {
    // Whether `top` may fit (1, not tried yet).
    let mut open = top == 1.0;
    if bound < top {
        // Nothing fits above the bound: the first probe is the bound itself.
        if point_at_scale(ld, r2, bound) {
            low = bound;
        }
        (top, open) = (bound, false);
    }
    let mut step = 10.0 * SCALE_STEP;
    while low + step * (1.0 + low) < top {
        let s = low + step * (1.0 + low);
        if !point_at_scale(ld, r2, s) {
            (top, open) = (s, false);
            break;
        }
        low = s;
        step *= 10.0;
    }
    if open && point_at_scale(ld, r2, top) {
        return top;
    }
    bisect(ld, r2, low, top)
}

/// A scale no point of the level's set fits above (`∞` when the LP was not optimal): the
/// [`Simplex::dual_bound`](super::simplex::Simplex::dual_bound) of the scale LP's
/// multipliers over the level's rows in `(v, s)`, each widened by the QP's tolerance
/// ([`FEASIBILITY_TOL`]). Every point of the set has `‖(v, s)‖∞ ≤ ‖ξ‖ + ‖ξ₀‖ + ‖ξ₁‖ + 1`
/// (`ξ = ξ₀ + s ξ₁ + Z₂ v`, `Z₂` orthonormal, `s ≤ 1`), and `‖ξ‖` is bounded by the box
/// ([`box_radius`]). Below `SCALE_STEP` above the LP's scale it certifies that scale in
/// place of a QP there; when it does not, that QP runs as before.
fn lp_bound(ld: &mut LimitsData, r2: usize) -> f64 {
    let n = ld.sub.p.len();
    let u_max = box_radius(ld) + ld.sub.xi0.norm() + ld.sub.xi1.norm() + 1.0;
    let (lo, hi, shift, scale) = (&ld.lo, &ld.hi, &ld.prob.shift, &ld.qp.scale);
    let side = |r: usize, upper: bool| {
        if r == 2 * n {
            return if upper { 1.0 } else { 0.0 };
        }
        let eps = FEASIBILITY_TOL * (1.0 + scale[r]);
        if upper {
            hi[r] - shift[r] + eps
        } else {
            lo[r] - shift[r] - eps
        }
    };
    ld.lp.dual_bound(r2 + 1, &ld.prob.at, side, u_max)
}

/// A bound on `‖ξ‖₂` over the box rows (widened by a hair for their tolerance): every
/// `|q̈_i| ≤ B`, so `‖q̈‖₂ ≤ √n B`, and `ξ = Lᵀ q̈` has `‖ξ‖₂ ≤ ‖L‖_F √n B` (`ξ = q̈` for `†`).
fn box_radius(ld: &LimitsData) -> f64 {
    let n = ld.sub.p.len();
    let b = (0..n).fold(0.0_f64, |b, i| b.max(ld.lo[i].abs()).max(ld.hi[i].abs()));
    let b = b * (1.0 + 1e-9) + 1e-9;
    ld.l_size * (n as f64).sqrt() * b
}

/// The largest scale in `[low, high]` (`low` fits, `high` does not) to [`SCALE_STEP`], by
/// bisection with the QP in `v`.
fn bisect(ld: &mut LimitsData, r2: usize, mut low: f64, mut high: f64) -> f64 {
    while high - low > 0.1 * SCALE_STEP {
        let mid = 0.5 * (low + high);
        if point_at_scale(ld, r2, mid) {
            low = mid;
        } else {
            high = mid;
        }
    }
    low
}

/// The QP in `v` alone at scale `s` (the s-row left out); on success `ld.pts.xi_ok` is its
/// point.
fn point_at_scale(ld: &mut LimitsData, r2: usize, s: f64) -> bool {
    let n = ld.sub.p.len();
    ld.prob.skip[2 * n] = true;
    for rr in 0..2 * n {
        ld.prob.plo[rr] = ld.lo[rr] - ld.prob.shift_h[rr] - s * ld.prob.along[rr];
        ld.prob.phi[rr] = ld.hi[rr] - ld.prob.shift_h[rr] - s * ld.prob.along[rr];
    }
    if ld
        .qp
        .solve(r2, &ld.prob.at, &ld.prob.plo, &ld.prob.phi, &ld.prob.skip)
        .is_err()
    {
        return false;
    }
    feasible_point(ld, r2, s, true);
    ld.projected = true;
    true
}

/// `ld.pts.xi_ok = ξ₀ + s ξ₁ + Z₂ v` with `v` the first `r2` entries of the QP's `y`, plus
/// `v_h` when `nearest` (the QP's origin was [`nearest_origin`]'s).
fn feasible_point(ld: &mut LimitsData, r2: usize, s: f64, nearest: bool) {
    if nearest {
        for j in 0..r2 {
            ld.qp.y[j] += ld.pts.vref[j];
        }
    }
    ld.pts.xi_ok.copy_from(&ld.sub.xi0);
    ld.pts.xi_ok.axpy(s, &ld.sub.xi1, 1.0);
    for j in 0..r2 {
        ld.pts.xi_ok.axpy(ld.qp.y[j], &ld.sub.z2.column(j), 1.0);
    }
}

/// Joints with a row (box or torque) at its bound at the output `x` are saturated.
fn mark_saturated(ld: &mut LimitsData, m: &DMatrix<f64>, x: &DVector<f64>) {
    let n = x.len();
    let near = |v: f64, b: f64| (v - b).abs() <= 1e3 * BOUND_TOL * (1.0 + b.abs());
    ld.pts.mx.gemv(1.0, m, x, 0.0);
    for r in 0..2 * n {
        let v = if r < n { x[r] } else { ld.pts.mx[r - n] };
        if near(v, ld.lo[r]) || near(v, ld.hi[r]) {
            ld.report.joints[r % n] = true;
        }
    }
    ld.report.active = ld.report.joints.iter().filter(|j| **j).count();
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Buffers for the two-joint problems below: box rows `I`, torque rows off (zero rows,
    /// unbounded), `†` metric.
    fn two_joints(lo: [f64; 2], hi: [f64; 2], qdd_h: [f64; 2]) -> LimitsData {
        let mut ld = LimitsData::sized(2, 1, 1, false);
        ld.rows.fill(0.0);
        ld.rows[(0, 0)] = 1.0;
        ld.rows[(1, 1)] = 1.0;
        ld.lo
            .copy_from_slice(&[lo[0], lo[1], f64::NEG_INFINITY, f64::NEG_INFINITY]);
        ld.hi
            .copy_from_slice(&[hi[0], hi[1], f64::INFINITY, f64::INFINITY]);
        ld.pts.xi_h.copy_from_slice(&qdd_h);
        ld.sub.reset();
        ld
    }

    /// A random problem of [`the_order_and_the_projection_shortcut_keep_the_answers`]:
    /// `n = 4` joints, box rows `I` and four dense rows with intervals around a point of the
    /// box, `†` metric, one level of two rows whose command often does not fit.
    fn sampled(seed: &mut u64) -> LimitsData {
        let mut next = || {
            *seed ^= *seed << 13;
            *seed ^= *seed >> 7;
            *seed ^= *seed << 17;
            (*seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let n = 4;
        let mut ld = LimitsData::sized(n, 1, 2, false);
        ld.rows.fill(0.0);
        let mut inside = DVector::zeros(n);
        for i in 0..n {
            ld.rows[(i, i)] = 1.0;
            ld.lo[i] = -3.0 + 4.0 * next();
            ld.hi[i] = ld.lo[i] + 0.2 + 4.0 * next();
            inside[i] = ld.lo[i] + (ld.hi[i] - ld.lo[i]) * next();
        }
        for r in n..2 * n {
            let mut v = 0.0;
            for j in 0..n {
                ld.rows[(j, r)] = 2.0 * next() - 1.0;
                v += ld.rows[(j, r)] * inside[j];
            }
            ld.lo[r] = v - 0.1 - 2.0 * next();
            ld.hi[r] = v + 0.1 + 2.0 * next();
        }
        for r in 0..2 * n {
            ld.qp.scale[r] = ld.lo[r].abs().min(ld.hi[r].abs());
        }
        ld.qp.scale[2 * n] = 1.0;
        for i in 0..2 {
            for j in 0..n {
                ld.level[(j, i)] = 2.0 * next() - 1.0;
            }
            ld.c0[i] = next() - 0.5;
            ld.c1[i] = 8.0 * next() - 4.0;
        }
        for i in 0..n {
            ld.pts.xi_h[i] = 6.0 * next() - 3.0;
        }
        ld.sub.reset();
        ld
    }

    /// The shortcuts that change which QPs run keep the answers, on 4000 sampled problems:
    /// a level tried with `s` free first (`scaled_before`) gets the scale (to 1e-6, both
    /// certified to [`SCALE_STEP`]) and the verdict the order `s = 1` first gives; and where
    /// the last QP's point is taken as the projection (`projected`), it is [`project`]'s
    /// point to 1e-8. Both orders scale the level in a good share of the samples, so the LP,
    /// its certificate and the search run.
    #[test]
    fn the_order_and_the_projection_shortcut_keep_the_answers() {
        let (mut seed, mut scaled, mut fits, mut projected) = (0x9e37_79b9_7f4a_7c15_u64, 0, 0, 0);
        let l = DMatrix::identity(4, 4);
        for _ in 0..4000 {
            let start = seed;
            let mut a = sampled(&mut seed);
            let mut b = sampled(&mut start.clone());
            let (va, vb) = (
                narrow(&mut a, 2, 1e-9, &l, false),
                narrow(&mut b, 2, 1e-9, &l, true),
            );
            match (va, vb) {
                (Level::Held(x), Level::Held(y)) => {
                    assert!((x - y).abs() <= 1e-6, "{x} / {y}");
                    scaled += usize::from(x < 1.0);
                    fits += usize::from(x == 1.0);
                }
                _ => assert_eq!(va, vb),
            }
            for ld in [&mut a, &mut b] {
                if ld.projected && ld.bounds_checked {
                    let shortcut = ld.pts.xi_ok.clone();
                    assert!(project(ld), "the projection finds no point");
                    let gap = (&ld.pts.xi - &shortcut).amax();
                    assert!(gap <= 1e-8 * (1.0 + shortcut.amax()), "{gap}");
                    projected += 1;
                }
            }
        }
        assert!(
            scaled > 1000 && fits > 200 && projected > 4000,
            "{scaled} {fits} {projected}"
        );
    }

    /// A `†` box row's shortcut gives the full sum's bits: for `e_i` against columns with
    /// zeros of both signs, negative entries and an entry `i` of either sign or zero (the
    /// full sum's sign of zero then depends on the other terms, and the shortcut defers).
    #[test]
    fn a_unit_rows_product_is_the_full_sums_bits() {
        let values = [0.0, -0.0, 1.5, -2.25, 1e-300, -7.0e10];
        let n = 4;
        for code in 0..values.len().pow(n as u32) {
            let mut c = code;
            let z: Vec<f64> = (0..n)
                .map(|_| {
                    let v = values[c % values.len()];
                    c /= values.len();
                    v
                })
                .collect();
            for i in 0..n {
                let mut e = vec![0.0; n];
                e[i] = 1.0;
                assert_eq!(
                    row_dot(&e, &z, true, i).to_bits(),
                    dot(&e, &z).to_bits(),
                    "e_{i} · {z:?}"
                );
            }
        }
    }

    /// Issue 30's hand-worked case: `x = q₁ + q₂`, `J = [1 1]`, `J̇ = 0`, `ẍ_c = 1`,
    /// `q̈₁ ∈ [0.5, 10]`, `q̈₂ ∈ [−10, 0.2]`. The hierarchy's `J†ẍ = (0.5, 0.5)` breaks
    /// `q̈₂ ≤ 0.2`; `(0.8, 0.2)` meets every row with `ẍ = 1`, so the task is not scaled, and
    /// the projection returns that point. (The previous resolution froze the base QP's
    /// `q̈₁ = 0.5` into its working set and scaled the task to 0.4: `ẍ = 0.7`.)
    #[test]
    fn a_feasible_task_is_not_scaled_when_the_box_excludes_zero() {
        let mut ld = two_joints([0.5, -10.0], [10.0, 0.2], [0.5, 0.5]);
        ld.level.column_mut(0).copy_from_slice(&[1.0, 1.0]);
        ld.c0[0] = 0.0;
        ld.c1[0] = 1.0;
        assert_eq!(
            narrow(&mut ld, 1, 1e-9, &DMatrix::identity(2, 2), false),
            Level::Held(1.0)
        );
        assert!(project(&mut ld));
        assert!(
            (ld.pts.xi[0] - 0.8).abs() < 1e-12 && (ld.pts.xi[1] - 0.2).abs() < 1e-12,
            "{}",
            ld.pts.xi
        );
    }

    /// When the full command does not fit, the scale is the largest that does and the task
    /// keeps its direction: `q̈₁ ∈ [0.5, 0.6]`, `q̈₂ ∈ [−10, 0.2]` allow `ẍ ≤ 0.8`, so
    /// `s = 0.8` and `J q̈ = 0.8`; and a level no scale fits (`ẍ = s·1` with the box forcing
    /// `ẍ ≥ 2`) is given up.
    #[test]
    fn a_scaled_task_gets_the_largest_scale_and_keeps_its_direction() {
        let mut ld = two_joints([0.5, -10.0], [0.6, 0.2], [0.5, 0.5]);
        ld.level.column_mut(0).copy_from_slice(&[1.0, 1.0]);
        ld.c0[0] = 0.0;
        ld.c1[0] = 1.0;
        match narrow(&mut ld, 1, 1e-9, &DMatrix::identity(2, 2), false) {
            Level::Held(s) => assert!((s - 0.8).abs() < 1e-12, "{s}"),
            other => panic!("{other:?}"),
        }
        assert!(project(&mut ld));
        assert!(
            (ld.pts.xi[0] + ld.pts.xi[1] - 0.8).abs() < 1e-12,
            "{}",
            ld.pts.xi
        );
        let mut ld = two_joints([1.0, 1.0], [10.0, 10.0], [0.5, 0.5]);
        ld.level.column_mut(0).copy_from_slice(&[1.0, 1.0]);
        ld.c0[0] = 0.0;
        ld.c1[0] = 1.0;
        assert_eq!(
            narrow(&mut ld, 1, 1e-9, &DMatrix::identity(2, 2), false),
            Level::GivenUp
        );
    }
}
