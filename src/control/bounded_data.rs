//! The buffers of the bounded resolution (`bounded.rs`) and what it reports, sized once
//! from the controller's model.

use nalgebra::{DMatrix, DVector};

use super::controller_model::ControllerModel;
use super::feasible::NearestFeasible;
use super::limits::Bounds;
use super::simplex::Simplex;
use super::subspace::Subspace;

/// A bound counts as met within `BOUND_TOL · (1 + |bound|)`.
pub const BOUND_TOL: f64 = 1e-10;

/// A scaled task's scale is the largest to this: nothing fits `SCALE_STEP` above it.
pub const SCALE_STEP: f64 = 1e-7;

/// What the bounds did at the last step.
#[derive(Clone, Debug, PartialEq)]
pub struct LimitReport {
    /// Joints with an acceleration or torque row at its bound (n).
    pub joints: Vec<bool>,
    /// Their number.
    pub active: usize,
    /// Scale `s_k` of each task's acceleration (L; 1 = its full command, 0 also for a level
    /// no scale fits).
    pub scales: Vec<f64>,
    /// Whether the bounds could all be met (false: the box rows were widened by
    /// [`LimitReport::relaxation`]).
    pub feasible: bool,
    /// How far the box rows were widened (rad/s², 0 when feasible).
    pub relaxation: f64,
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
    /// The 2n constraint rows in `ξ` as columns (n×2n): `L⁻¹ e_i`, then `L_iᵀ` (metric `M`),
    /// or `e_i`, `M_iᵀ`.
    pub rows: DMatrix<f64>,
    /// Their bounds (2n), the box widened when relaxed.
    pub lo: DVector<f64>,
    /// Upper bounds (2n).
    pub hi: DVector<f64>,
    /// The current QP or LP problem in its own variables.
    pub prob: Problem,
    /// The nearest-point QP ((n+1) variables).
    pub qp: NearestFeasible,
    /// The scale LP ((n+1) variables).
    pub lp: Simplex,
    /// The set that keeps the levels fixed so far.
    pub sub: Subspace,
    /// A level's rows in `ξ` as columns (n × m_max).
    pub level: DMatrix<f64>,
    /// `c₀ = −J̇q̇` of a level (m_max).
    pub c0: DVector<f64>,
    /// `c₁ = ẍ^h` of a level (m_max).
    pub c1: DVector<f64>,
    /// The points of the resolution.
    pub pts: Points,
    /// `L⁻¹` (n×n), for the box rows in `ξ`.
    pub linv: DMatrix<f64>,
    /// Whether the metric is `M` (`#`, torque level) rather than the identity (`†`).
    pub weighted: bool,
    /// `‖L‖_F` of the metric's factor (1 for `†`): `‖ξ‖ ≤ ‖L‖_F ‖q̈‖`.
    pub l_size: f64,
    /// Whether this step's rows are known to have a common point (a QP found one, or
    /// `bounded::check_bounds` ran).
    pub bounds_checked: bool,
    /// Whether `pts.xi_ok` is the point of the current set nearest to `ξ_h` meeting every row
    /// (the last QP that found one was at the scale the last level was fixed at).
    pub projected: bool,
    /// Per task: whether its level was scaled or given up at the last step that resolved
    /// the levels (`bounded::largest_scale` then tries `s` free first).
    pub scaled_before: Vec<bool>,
}

/// One QP or LP problem of the bounded resolution (n joints, k = 3n + 1 rows).
#[derive(Clone, Debug)]
pub(crate) struct Problem {
    /// Its rows in its own variables, as columns ((n+1) × k).
    pub at: DMatrix<f64>,
    /// Lower bounds of the rows (k).
    pub plo: DVector<f64>,
    /// Upper bounds of the rows (k).
    pub phi: DVector<f64>,
    /// Rows left out of a QP (k).
    pub skip: Vec<bool>,
    /// The rows' values at the problem's origin (k).
    pub shift: DVector<f64>,
    /// The rows' values at the QPs' origin of a given scale, `bounded::nearest_origin` (2n).
    pub shift_h: DVector<f64>,
    /// The rows' values along `ξ₁` (2n).
    pub along: DVector<f64>,
}

/// The points of the bounded resolution, in `ξ` (n) unless said.
#[derive(Clone, Debug)]
pub(crate) struct Points {
    /// `q̈_h` in `ξ`.
    pub xi_h: DVector<f64>,
    /// A point known to meet every row.
    pub xi_ok: DVector<f64>,
    /// The answer.
    pub xi: DVector<f64>,
    /// Scratch: `M x` (n).
    pub mx: DVector<f64>,
    /// Scratch: a start point (n+1).
    pub start: DVector<f64>,
    /// Scratch: a reference (n).
    pub yref: DVector<f64>,
    /// `v_h` of a level's problem (n, first `r2` used: `bounded::nearest_origin`).
    pub vref: DVector<f64>,
}

impl LimitsData {
    /// Buffers for `cm` (n joints, its tasks).
    pub fn new(cm: &ControllerModel) -> Self {
        let m_max = cm.tasks.iter().map(|t| t.m).max().unwrap_or(1);
        let weighted = cm.kind != Some(super::inverse::InverseKind::Pseudo);
        Self::sized(cm.n, cm.tasks.len(), m_max, weighted)
    }

    /// Buffers for `n` joints, `l` tasks of at most `m_max` rows, metric `M` or `I`.
    pub(crate) fn sized(n: usize, l: usize, m_max: usize, weighted: bool) -> Self {
        let m_max = m_max.max(1);
        let k = 3 * n + 1;
        Self {
            bounds: Bounds::new(n),
            report: LimitReport {
                joints: vec![false; n],
                active: 0,
                scales: vec![1.0; l],
                feasible: true,
                relaxation: 0.0,
                lo: DVector::zeros(2 * n),
                hi: DVector::zeros(2 * n),
            },
            rows: DMatrix::zeros(n, 2 * n),
            lo: DVector::zeros(2 * n),
            hi: DVector::zeros(2 * n),
            prob: Problem {
                at: DMatrix::zeros(n + 1, k),
                plo: DVector::zeros(k),
                phi: DVector::zeros(k),
                skip: vec![false; k],
                shift: DVector::zeros(k),
                shift_h: DVector::zeros(2 * n),
                along: DVector::zeros(2 * n),
            },
            qp: {
                let mut qp = NearestFeasible::new(n + 1);
                // Tolerances relative to the rows' own bounds, not to the shifted ones.
                qp.scale = DVector::zeros(k);
                qp.scaled = true;
                qp
            },
            lp: Simplex::new(n + 1),
            sub: Subspace::new(n, m_max),
            level: DMatrix::zeros(n, m_max),
            c0: DVector::zeros(m_max),
            c1: DVector::zeros(m_max),
            pts: Points {
                xi_h: DVector::zeros(n),
                xi_ok: DVector::zeros(n),
                xi: DVector::zeros(n),
                mx: DVector::zeros(n),
                start: DVector::zeros(n + 1),
                yref: DVector::zeros(n),
                vref: DVector::zeros(n),
            },
            linv: DMatrix::zeros(n, n),
            weighted,
            l_size: 1.0,
            bounds_checked: false,
            projected: false,
            scaled_before: vec![false; l],
        }
    }
}
