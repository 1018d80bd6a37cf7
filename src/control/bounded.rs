//! The bounded resolution: the paper's hierarchy with the joint bounds of
//! [`LimitsConfig`](super::LimitsConfig) kept at the top, the saturation in the null space
//! of Flacco, De Luca and Khatib (IEEE T-RO 31(3), 2015) generalised from boxes on `q̈` to
//! any constraint row (the torque rows `M_i q̈ ∈ [τ_min − b, τ_max − b]`).
//!
//! Stages of one step (only when the hierarchy's `q̈_c` violates a bound; otherwise `q̈_c`
//! is left bit for bit as it is):
//! 1. *bounds*: the viable acceleration box and the torque rows ([`Bounds`]);
//! 2. *base*: the nearest feasible acceleration (min `‖q̈‖` or, with `#`, min `‖q̈‖_M`)
//!    by a dual active-set QP ([`NearestFeasible`]); its active rows start the working set `W`;
//! 3. *levels*: the constraint layer `C_W q̈ = d_W` is a top-priority equality task (same
//!    inverse kind as the hierarchy, so `#` keeps its dynamic consistency), and the paper's
//!    tasks are resolved below it. Level by level (task 0 first), the partial acceleration
//!    `q̈^(k) = q̈^(k−1) + s_k q̈_k` is checked; the most violated row is added to `W` if that
//!    costs no task at or above `k` any rank (then all levels are re-resolved), else task
//!    `k`'s contribution is scaled by the largest `s_k ∈ [0, 1]` that keeps every bound.
//!    Since `q̈^(k−1)` is feasible, `s_k = 0` always is: the output meets every bound
//!    whenever the bounds alone can be met.
//!
//! An avoidance task (`control::avoidance`) is a level like any other, resolved by its own
//! activation-weighted damped inverse under `N_{k−1}` (which includes the constraint layer's
//! projector): its `q̈_k = (J̄ᵀH²J̄ + λ²I)⁻¹ J̄ᵀH² max(0, a − J̇q̇ − J q̈^(k−1))` is scaled by
//! `s_k` like any task's, and since its inverse has no rank to lose, adding a row to `W`
//! never counts as costing it rank.
//!
//! Scaling multiplies what task `k` adds, `q̈_k = J̄_k^*(ẍ_kc − J̇_k q̇ − J_k q̈^(k−1))`
//! (+ its posture term), by `s_k`: the correction it asks of its own coordinates is
//! shortened, never turned. Tasks above `k` keep their accelerations (`J̄_k^*` maps into the
//! null space of every row above), tasks below resolve in what is left.

use nalgebra::{DMatrix, DVector};

use super::avoidance;
use super::controller_data::ControllerData;
use super::controller_model::ControllerModel;
use super::feasible::NearestFeasible;
use super::inverse::{Damping, GeneralizedInverse, InverseKind};
use super::limits::{Bounds, LimitsModel};
use super::linalg::{gemm, solve_lower, solve_lower_transpose};
use super::priority::StepInput;
use super::task::Spec;
use super::ControlError;

/// A bound counts as met within `BOUND_TOL · (1 + |bound|)`.
pub const BOUND_TOL: f64 = 1e-10;

/// A row joins the working set only if the constraint layer stays this well conditioned
/// (smallest over largest singular value of `C_W`): rows nearly dependent on `W` would be
/// met only roughly by the rank-thresholded inverse.
pub const LAYER_CONDITION: f64 = 1e-6;

/// A row joins the working set only if every PD task at or above the level being resolved
/// keeps at least this fraction of its unconstrained conditioning: the smallest singular
/// value of `J̄_k` below the constraint layer over that of the hierarchy's own `J̄_k`
/// (`W = ∅`). Otherwise the level is scaled instead. Holding a joint can leave a task of full
/// rank but nearly singular (`case2_engine_msr_limits` at margin 0.05: σ_min 6e-4 of 0.256
/// with joints 4 and 6 held), and its undamped inverse then asks for accelerations that kick
/// the task off; a rank test alone (tolerance 1e-9) accepts such rows.
pub const TASK_CONDITION: f64 = 0.01;

/// What the bounds did at the last step.
#[derive(Clone, Debug, PartialEq)]
pub struct LimitReport {
    /// Joints with an acceleration or torque row held at its bound (n).
    pub joints: Vec<bool>,
    /// Their number.
    pub active: usize,
    /// Scale of each task's contribution (L; 1 = unscaled).
    pub scales: Vec<f64>,
    /// Whether the bounds could all be met (false: the torque rows alone were kept, or the
    /// hierarchy's output was left as it is).
    pub feasible: bool,
    /// The constraint rows of the step: acceleration box (n), then torque rows (n).
    pub lo: DVector<f64>,
    /// Upper bounds of the rows (2n).
    pub hi: DVector<f64>,
}

/// Every buffer of the bounded resolution (n joints, L tasks), allocated once.
#[derive(Clone, Debug)]
pub(crate) struct LimitsData {
    /// The rows of the step.
    pub bounds: Bounds,
    /// The report of the last step.
    pub report: LimitReport,
    /// Working set: row and side (`true` = upper), at most n.
    w: Vec<(usize, bool)>,
    /// Whether row `r` is in the working set (2n).
    in_w: Vec<bool>,
    /// Rows left out of the base QP (2n; none: unbounded rows are ±∞).
    skip: Vec<bool>,
    /// `C_W` padded with zero rows (n×n) and `d_W` (n).
    cmat: DMatrix<f64>,
    dvec: DVector<f64>,
    /// Inverse of the constraint layer (n×n).
    layer: GeneralizedInverse,
    /// Rank of the constraint layer.
    layer_rank: usize,
    /// `C_W^* d_W` (n): the base acceleration.
    base: DVector<f64>,
    /// The rows of the base QP in its coordinates, as columns (`Aᵀ`, n×2n).
    a_qp_t: DMatrix<f64>,
    /// The base QP.
    qp: NearestFeasible,
    /// `N_{k−1}` of every task below the constraint layer (L, n×n).
    n_before: Vec<DMatrix<f64>>,
    /// The posture term of Eq. (30) of every task (L, n; 0 when none).
    post: Vec<DVector<f64>>,
    /// Rank of every PD task's `J̄_k` under the current `W` (L), and before the last try.
    rank: Vec<usize>,
    rank_prev: Vec<usize>,
    /// Smallest singular value of every PD task's `J̄_k` under the current `W`, measured as
    /// the hierarchy's `TaskData::sigma` (L; NaN for the other levels).
    sigma: Vec<f64>,
    /// `q̈^(k)`, `q̈^(k−1)`, `q̈_k` of the level last replayed, `M x` scratch (n each).
    qdd: DVector<f64>,
    prev: DVector<f64>,
    contrib: DVector<f64>,
    mx: DVector<f64>,
    mdx: DVector<f64>,
    tmp: DVector<f64>,
    /// The step's `q`, `q̇` (n), for the posture term of Eq. (30).
    q: DVector<f64>,
    qd: DVector<f64>,
}

impl LimitsData {
    /// Buffers for `cm` (n joints, its tasks).
    pub fn new(cm: &ControllerModel) -> Self {
        let (n, l) = (cm.n, cm.tasks.len());
        Self {
            bounds: Bounds::new(n),
            report: LimitReport {
                joints: vec![false; n],
                active: 0,
                scales: vec![1.0; l],
                feasible: true,
                lo: DVector::zeros(2 * n),
                hi: DVector::zeros(2 * n),
            },
            w: Vec::with_capacity(n),
            in_w: vec![false; 2 * n],
            skip: vec![false; 2 * n],
            cmat: DMatrix::zeros(n, n),
            dvec: DVector::zeros(n),
            layer: GeneralizedInverse::new(n, n),
            layer_rank: 0,
            base: DVector::zeros(n),
            a_qp_t: DMatrix::zeros(n, 2 * n),
            qp: NearestFeasible::new(n),
            n_before: (0..l).map(|_| DMatrix::zeros(n, n)).collect(),
            post: (0..l).map(|_| DVector::zeros(n)).collect(),
            rank: vec![0; l],
            rank_prev: vec![0; l],
            sigma: vec![f64::NAN; l],
            qdd: DVector::zeros(n),
            prev: DVector::zeros(n),
            contrib: DVector::zeros(n),
            mx: DVector::zeros(n),
            mdx: DVector::zeros(n),
            tmp: DVector::zeros(n),
            q: DVector::zeros(n),
            qd: DVector::zeros(n),
        }
    }
}

/// Keeps `cd.qdd` (the hierarchy's `q̈_c`) within the bounds, as the module doc says.
pub(crate) fn enforce(
    cm: &ControllerModel,
    lm: &LimitsModel,
    cd: &mut ControllerData,
    ld: &mut LimitsData,
    kind: InverseKind,
    x: &StepInput,
) -> Result<(), ControlError> {
    update_bounds(cm, lm, cd, ld, x);
    reset_report(ld);
    ld.q.copy_from(x.q);
    ld.qd.copy_from(x.qd);
    let m = &cd.dynamics.m;
    if most_violated(&ld.bounds, &ld.in_w, m, &cd.qdd, &mut ld.mx).is_none() {
        return Ok(());
    }
    // An interval certificate spares the base QP a search that would fail.
    let hopeless = ld.bounds.certainly_infeasible(&cd.dynamics.m, 1e-9);
    if hopeless || !base(cd, ld, kind) {
        // Not even the bounds alone can be met: keep the actuator's (torque) rows only.
        ld.report.feasible = false;
        ld.bounds.lo.rows_mut(0, cm.n).fill(f64::NEG_INFINITY);
        ld.bounds.hi.rows_mut(0, cm.n).fill(f64::INFINITY);
        if !base(cd, ld, kind) {
            return Ok(());
        }
    }
    levels(cm, cd, ld, kind)?;
    replay(cm, cd, ld, cm.tasks.len() - 1)?;
    if !holds_all(ld, &cd.dynamics.m) {
        // The working set was met only roughly: fall back on the base QP's own point.
        base_point(cd, ld, kind);
        ld.report.scales.iter_mut().for_each(|s| *s = 0.0);
    }
    cd.qdd.copy_from(&ld.qdd);
    mark_saturated(ld, &cd.dynamics.m, cm.n);
    ld.report.active = ld.report.joints.iter().filter(|j| **j).count();
    Ok(())
}

/// Whether `ld.qdd` meets every row, the working set's included.
fn holds_all(ld: &mut LimitsData, m: &DMatrix<f64>) -> bool {
    let within = |b: f64| BOUND_TOL * (1.0 + b.abs());
    rows(&ld.bounds, m, &ld.qdd, &mut ld.mx)
        .all(|(_, v, lo, hi)| v >= lo - within(lo) && v <= hi + within(hi))
}

/// `ld.qdd` = the base QP's point: `y`, or `L⁻ᵀ y` in `M`'s metric.
fn base_point(cd: &ControllerData, ld: &mut LimitsData, kind: InverseKind) {
    ld.qdd.copy_from(&ld.qp.y);
    if kind == InverseKind::DynamicallyConsistent {
        solve_lower_transpose(&cd.dynamics.m_chol, &mut ld.qdd);
    }
}

/// Joints with a row of `W`, or a row a scaled task brought to its bound, are saturated.
fn mark_saturated(ld: &mut LimitsData, m: &DMatrix<f64>, n: usize) {
    let near = |v: f64, b: f64| (v - b).abs() <= 1e3 * BOUND_TOL * (1.0 + b.abs());
    for (r, v, lo, hi) in rows(&ld.bounds, m, &ld.qdd, &mut ld.mx) {
        if ld.in_w[r] || near(v, lo) || near(v, hi) {
            ld.report.joints[r % n] = true;
        }
    }
}

/// Stage *bounds*: `b = h (+ τ_msr)` and the rows of the step.
fn update_bounds(
    cm: &ControllerModel,
    lm: &LimitsModel,
    cd: &ControllerData,
    ld: &mut LimitsData,
    x: &StepInput,
) {
    ld.bounds.b.copy_from(&cd.dynamics.nle);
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
    ld.w.clear();
    ld.in_w.iter_mut().for_each(|s| *s = false);
}

/// Stage *base*: the nearest feasible `q̈` (in `M`'s metric with `#`: `y = Lᵀ q̈`, rows
/// `L⁻¹ c_r`); its active rows become `W`. False when the rows (not skipped) are infeasible.
fn base(cd: &ControllerData, ld: &mut LimitsData, kind: InverseKind) -> bool {
    let (data, n) = (&cd.dynamics, cd.dynamics.m.nrows());
    // Cᵀ = [I, M] (n×2n).
    ld.a_qp_t.fill(0.0);
    for i in 0..n {
        ld.a_qp_t[(i, i)] = 1.0;
        for j in 0..n {
            ld.a_qp_t[(i, n + j)] = data.m[(i, j)];
        }
    }
    if kind == InverseKind::DynamicallyConsistent {
        solve_lower(&data.m_chol, &mut ld.a_qp_t);
    }
    let (lo, hi) = (&ld.bounds.lo, &ld.bounds.hi);
    if ld.qp.solve(&ld.a_qp_t, lo, hi, &ld.skip).is_err() {
        return false;
    }
    ld.w.clear();
    ld.in_w.iter_mut().for_each(|s| *s = false);
    for &(r, upper) in &ld.qp.active {
        ld.w.push((r, upper));
        ld.in_w[r] = true;
    }
    true
}

/// Stage *levels*: grow `W` or scale, level by level, as the module doc says.
fn levels(
    cm: &ControllerModel,
    cd: &mut ControllerData,
    ld: &mut LimitsData,
    kind: InverseKind,
) -> Result<(), ControlError> {
    let l = cm.tasks.len();
    'outer: for _ in 0..=2 * cm.n + 1 {
        factor(cm, cd, ld, kind)?;
        for k in 0..l {
            replay(cm, cd, ld, k)?;
            let m = &cd.dynamics.m;
            let Some((r, upper)) = most_violated(&ld.bounds, &ld.in_w, m, &ld.qdd, &mut ld.mx)
            else {
                continue;
            };
            if ld.w.len() < cm.n && try_add(cm, cd, ld, kind, k, (r, upper))? {
                continue 'outer;
            }
            replay(cm, cd, ld, k)?;
            scale_level(cd, ld, k);
        }
        return Ok(());
    }
    Ok(())
}

/// Every row of `[I; M] x` with its bounds, `(r, value, lo, hi)`, after `mx ← M x`.
fn rows<'a>(
    bounds: &'a Bounds,
    m: &DMatrix<f64>,
    x: &'a DVector<f64>,
    mx: &'a mut DVector<f64>,
) -> impl Iterator<Item = (usize, f64, f64, f64)> + 'a {
    mx.gemv(1.0, m, x, 0.0);
    let (mx, n) = (&*mx, x.len());
    (0..2 * n).map(move |r| {
        let v = if r < n { x[r] } else { mx[r - n] };
        (r, v, bounds.lo[r], bounds.hi[r])
    })
}

/// The most violated row of `x` outside the working set (beyond [`BOUND_TOL`]), violations
/// of torque rows measured in acceleration (÷ `M_ii`): row and side (`true` = upper).
fn most_violated(
    bounds: &Bounds,
    in_w: &[bool],
    m: &DMatrix<f64>,
    x: &DVector<f64>,
    mx: &mut DVector<f64>,
) -> Option<(usize, bool)> {
    let n = x.len();
    let mut worst = None;
    let mut worst_v = 0.0;
    for (r, v, lo, hi) in rows(bounds, m, x, mx) {
        if in_w[r] {
            continue;
        }
        let scale = if r < n { 1.0 } else { m[(r - n, r - n)] };
        for (viol, upper, b) in [(lo - v, false, lo), (v - hi, true, hi)] {
            if viol > BOUND_TOL * (1.0 + b.abs()) && viol / scale > worst_v {
                worst_v = viol / scale;
                worst = Some((r, upper));
            }
        }
    }
    worst
}

/// Adds `row` to `W` if the constraint layer keeps full rank, no PD task at or above `k`
/// loses rank or more than [`TASK_CONDITION`] of its conditioning, and the base and every level above `k` stay feasible; otherwise leaves `W` (and the factors) as they
/// were. Returns whether it was added.
fn try_add(
    cm: &ControllerModel,
    cd: &mut ControllerData,
    ld: &mut LimitsData,
    kind: InverseKind,
    k: usize,
    row: (usize, bool),
) -> Result<bool, ControlError> {
    ld.rank_prev.copy_from_slice(&ld.rank);
    ld.w.push(row);
    ld.in_w[row.0] = true;
    factor(cm, cd, ld, kind)?;
    let svd = &ld.layer.svd;
    let conditioned = svd.sigma_min_above(cm.tol) >= LAYER_CONDITION * svd.sigma_max();
    let mut keeps = conditioned
        && ld.layer_rank == ld.w.len()
        && (0..=k).all(|i| ld.rank[i] >= ld.rank_prev[i])
        && (0..=k).all(|i| well_conditioned(cd, ld, i))
        && most_violated(&ld.bounds, &ld.in_w, &cd.dynamics.m, &ld.base, &mut ld.mx).is_none();
    // The levels above k must stay feasible as they are, or the row would cost them.
    for i in 0..k {
        if !keeps {
            break;
        }
        replay(cm, cd, ld, i)?;
        keeps = most_violated(&ld.bounds, &ld.in_w, &cd.dynamics.m, &ld.qdd, &mut ld.mx).is_none();
    }
    if keeps {
        return Ok(true);
    }
    ld.w.pop();
    ld.in_w[row.0] = false;
    factor(cm, cd, ld, kind)?;
    Ok(false)
}

/// Whether level `i` keeps [`TASK_CONDITION`] of its unconstrained conditioning (always
/// true for levels without a rank: impedances and avoidance, NaN).
fn well_conditioned(cd: &ControllerData, ld: &LimitsData, i: usize) -> bool {
    let (now, free) = (ld.sigma[i], cd.tasks[i].sigma);
    now.is_nan() || free.is_nan() || now >= TASK_CONDITION * free
}

/// Task `k`'s scale: the largest `s ≤ s_k` with `q̈^(k−1) + s q̈_k` within every row outside
/// `W` (`ld.prev`, `ld.contrib` from the replay of level `k`).
fn scale_level(cd: &ControllerData, ld: &mut LimitsData, k: usize) {
    let m = &cd.dynamics.m;
    let mut s = ld.report.scales[k];
    let at = rows(&ld.bounds, m, &ld.prev, &mut ld.mx);
    let step = rows(&ld.bounds, m, &ld.contrib, &mut ld.mdx);
    for ((r, v0, lo, hi), (_, dv, _, _)) in at.zip(step) {
        if ld.in_w[r] {
            continue;
        }
        let allowed = if dv > 0.0 {
            (hi - v0) / dv
        } else if dv < 0.0 {
            (lo - v0) / dv
        } else {
            f64::INFINITY
        };
        s = s.min(allowed.max(0.0));
    }
    ld.report.scales[k] = s;
}

/// The constraint layer `C_W q̈ = d_W` and every task's inverse and projector below it
/// (the factors `replay` uses): `C_W^*`, `N_W = I − C_W^* C_W`, then per PD task
/// `J̄_k = J_k N_{k−1}`, `J̄_k^*` (damped as in Eq. 31 for the treated task), Eq. (30)'s
/// posture term, `N_k = N_{k−1} − J̄_k^* J̄_k`.
fn factor(
    cm: &ControllerModel,
    cd: &mut ControllerData,
    ld: &mut LimitsData,
    kind: InverseKind,
) -> Result<(), ControlError> {
    let n = cm.n;
    ld.cmat.fill(0.0);
    ld.dvec.fill(0.0);
    for (i, &(r, upper)) in ld.w.iter().enumerate() {
        if r < n {
            ld.cmat[(i, r)] = 1.0;
        } else {
            ld.cmat.row_mut(i).copy_from(&cd.dynamics.m.row(r - n));
        }
        ld.dvec[i] = if upper {
            ld.bounds.hi[r]
        } else {
            ld.bounds.lo[r]
        };
    }
    let chol = &cd.dynamics.m_chol;
    let rep = ld.layer.compute(kind, &ld.cmat, chol, cm.tol, None)?;
    ld.layer_rank = rep.rank;
    ld.base.gemv(1.0, &ld.layer.inv, &ld.dvec, 0.0);
    cd.nproj.fill_with_identity();
    gemm(-1.0, &ld.layer.inv_proj, &ld.cmat, 1.0, &mut cd.nproj);
    let mut free = n - rep.rank.min(n);
    let l = cm.tasks.len();
    for k in 0..l {
        ld.n_before[k].copy_from(&cd.nproj);
        ld.post[k].fill(0.0);
        match &cm.tasks[k].spec {
            Spec::Impedance(_) => {}
            // The damped inverse has no rank to lose: no rank condition in `try_add`.
            Spec::Avoidance(av) => avoidance::factor_level(cd, k, av, k + 1 < l)?,
            _ => free = factor_task(cm, cd, ld, kind, k, free)?,
        }
    }
    Ok(())
}

/// One PD task of [`factor`]; returns the null-space dimension left below it.
fn factor_task(
    cm: &ControllerModel,
    cd: &mut ControllerData,
    ld: &mut LimitsData,
    kind: InverseKind,
    k: usize,
    free: usize,
) -> Result<usize, ControlError> {
    let (td, work) = (&cd.tasks[k], &mut cd.work[k]);
    gemm(1.0, &td.j, &cd.nproj, 0.0, &mut work.jbar);
    let treat = cm.singular_of(k);
    let damping = treat.map(|s| Damping {
        epsilon: s.epsilon,
        lambda_max: s.lambda_max,
        rows: cm.tasks[k].m.min(free),
    });
    let rep = work
        .inv
        .compute(kind, &work.jbar, &cd.dynamics.m_chol, cm.tol, damping)?;
    ld.rank[k] = rep.rank;
    ld.sigma[k] = if cm.tasks[k].m >= cm.n {
        rep.sigma_min_nonzero
    } else {
        rep.sigma_min
    };
    if let Some(post) = treat.and_then(|s| s.posture.as_ref()) {
        let kl = post.k * rep.lambda;
        if kl != 0.0 {
            for i in 0..cm.n {
                ld.tmp[i] = -post.b[i] * ld.qd[i] + post.stiffness[i] * (post.q_ds[i] - ld.q[i]);
            }
            ld.post[k].gemv(kl, &cd.nproj, &ld.tmp, 0.0);
        }
    }
    if k + 1 < cm.tasks.len() {
        gemm(-1.0, &work.inv.inv_proj, &work.jbar, 1.0, &mut cd.nproj);
    }
    Ok(free.saturating_sub(rep.rank))
}

/// `q̈^(k)` from the factors: the base, then every level `i ≤ k` adds `s_i q̈_i`; keeps
/// `q̈^(k−1)` in `ld.prev` and `q̈_k` in `ld.contrib`.
fn replay(
    cm: &ControllerModel,
    cd: &mut ControllerData,
    ld: &mut LimitsData,
    k: usize,
) -> Result<(), ControlError> {
    ld.qdd.copy_from(&ld.base);
    for i in 0..=k {
        level_contribution(cm, cd, ld, i)?;
        if i == k {
            ld.prev.copy_from(&ld.qdd);
        }
        ld.qdd.axpy(ld.report.scales[i], &ld.contrib, 1.0);
    }
    Ok(())
}

/// `q̈_i` of level `i` on top of `ld.qdd` (`q̈^(i−1)`) into `ld.contrib`: a null-space
/// impedance by its projector, an avoidance task by its weighted damped resolution
/// (`control::avoidance`, as in the unbounded hierarchy), every other task by Eq. (15).
fn level_contribution(
    cm: &ControllerModel,
    cd: &mut ControllerData,
    ld: &mut LimitsData,
    i: usize,
) -> Result<(), ControlError> {
    let (td, work) = (&cd.tasks[i], &mut cd.work[i]);
    match &cm.tasks[i].spec {
        Spec::Impedance(_) if cm.posture_above(i) => {
            ld.tmp.copy_from(&td.command);
            ld.tmp -= &ld.qdd;
            ld.contrib.gemv(1.0, &ld.n_before[i], &ld.tmp, 0.0);
        }
        Spec::Impedance(_) => ld.contrib.gemv(1.0, &ld.n_before[i], &td.command, 0.0),
        Spec::Avoidance(_) => avoidance::level_acceleration(cd, i, &ld.qdd, &mut ld.contrib)?,
        _ => {
            work.rhs.copy_from(&td.command);
            work.rhs -= &td.bias;
            work.rhs.gemv(-1.0, &td.j, &ld.qdd, 1.0);
            ld.contrib.copy_from(&ld.post[i]);
            ld.contrib.gemv(1.0, &work.inv.inv, &work.rhs, 1.0);
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use nalgebra::{DVector, Vector3};

    use super::*;
    use crate::control::{
        Controller, ControllerConfig, ImpedanceVariant, LimitsConfig, PairGeometry, Reference,
        TaskConfig,
    };
    use crate::dynamics::forward_kinematics;
    use crate::model::RobotModel;

    /// With an empty working set the bounded resolution's factors and replay give the
    /// unbounded hierarchy's `q̈_c` (1e-12), an active avoidance level included: it is
    /// resolved by the weighted damped inverse, not as a PD task.
    #[test]
    fn avoidance_level_replays_the_hierarchy() {
        let urdf = concat!(env!("CARGO_MANIFEST_DIR"), "/robots/lwr4.urdf");
        let model = RobotModel::from_urdf_file(urdf, "tool").unwrap();
        let config = ControllerConfig::pseudo_inverse(vec![
            TaskConfig::position("tool").kp(100.0).kd(20.0),
            TaskConfig::avoidance(&["forearm"], 0.15, 0.05, 100.0, 20.0),
            TaskConfig::null_space_impedance(ImpedanceVariant::Eq36, 8.0, 4.0).md(3.0),
        ]);
        let mut c = Controller::with_limits(&model, config, &LimitsConfig::all(1e-3)).unwrap();
        let q = DVector::from_vec(vec![1.37, -0.82, 0.30, -2.06, 0.22, 1.87, 2.17]);
        let qd = DVector::from_vec(vec![0.1, -0.2, 0.3, 0.1, -0.1, 0.2, 0.0]);
        let tool = c.tool_position(&model, &q) + Vector3::new(0.01, -0.02, 0.005);
        c.set_reference(0, Reference::position(tool)).unwrap();
        c.set_reference(2, Reference::joints(&[0.0; 7])).unwrap();
        let mut data = crate::dynamics::Data::new(&model);
        forward_kinematics(&model, &mut data, &q);
        let row = c.avoidance_pairs(1).unwrap().position(|(b, _)| b == 4);
        let g = PairGeometry {
            distance: 0.08,
            link_point: data.o_p[4] + data.o_r[4] * Vector3::new(0.0, 0.0, 0.1),
            normal: Vector3::new(0.3, -0.2, 1.0).normalize(),
            couple: Vector3::zeros(),
            obstacle_velocity: 0.3 * Vector3::new(0.3, -0.2, 1.0).normalize(),
        };
        c.set_pair_geometry(1, row.unwrap(), g).unwrap();
        let zero = DVector::zeros(7);
        let mut plain = c.clone();
        plain.model.limits = None;
        plain.data.limits = None;
        let expected = plain.step(&model, &q, &qd, &zero).unwrap().qdd.clone();
        let ad = plain.data.tasks[1].avoidance.as_ref().unwrap();
        assert!(ad.h.iter().any(|h| *h > 0.0 && *h < 1.0), "{}", ad.h);
        assert!(
            plain.data.tasks[1].qdd.amax() > 1e-3,
            "the avoidance level acts"
        );
        // The bounded controller's step evaluates the same tasks; then W = ∅ by hand.
        c.step(&model, &q, &qd, &zero).unwrap();
        let (cm, cd) = (&c.model, &mut c.data);
        let mut ld = cd.limits.take().unwrap();
        reset_report(&mut ld);
        ld.q.copy_from(&q);
        ld.qd.copy_from(&qd);
        factor(cm, cd, &mut ld, InverseKind::Pseudo).unwrap();
        replay(cm, cd, &mut ld, 2).unwrap();
        let d = (&ld.qdd - &expected).amax();
        assert!(d <= 1e-12, "{} vs {expected}: {d}", ld.qdd);
    }
}
