//! The controller's data side: every buffer a step writes, sized once from the
//! [`ControllerModel`] (MuJoCo's `mjData`: each array documented with its size).

use nalgebra::{DMatrix, DVector};

use super::config::ImpedanceVariant;
use super::controller_model::ControllerModel;
use super::inverse::GeneralizedInverse;
use super::nullspace::{ImplicitDamping, MinimalBasis, StackAbove};
use super::task::{Shape, TaskData};
use super::ControlError;
use crate::dynamics::Data;
use crate::model::RobotModel;

/// What the controller reports for one task after a step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TaskReport {
    /// `‖e‖` of the task error (for null-space velocity `‖N(ξ − q̇)‖`, impedance `‖q̃‖`).
    pub error_norm: f64,
    /// Smallest singular value of the projected Jacobian `J̄_k` (for n-row tasks: the
    /// smallest one above the rank tolerance; NaN for null-space impedance tasks).
    pub sigma: f64,
    /// Damping `λ` of Eq. (31) used (0 when undamped).
    pub lambda: f64,
}

/// The result of one step.
#[derive(Clone, Debug)]
pub struct ControlOutput {
    /// Joint torque `τ` (n), Eq. (18) (with `τ_msr`) or (35).
    pub tau: DVector<f64>,
    /// Command acceleration `q̈_c` (n), Eq. (14) (torque level: `M⁻¹ Σ τ_k`).
    pub qdd: DVector<f64>,
    /// One report per task, in priority order.
    pub reports: Vec<TaskReport>,
}

/// Per-task buffers of the resolution (m = the task's rows, n = joints).
#[derive(Clone, Debug)]
pub(crate) struct TaskWork {
    /// Projected Jacobian `J̄_k = J_k N_{k−1}` (m×n).
    pub jbar: DMatrix<f64>,
    /// Inverse of `J̄_k` (n×m, with its SVDs).
    pub inv: GeneralizedInverse,
    /// Right-hand side `ẍ_kc − J̇_k q̇ − J_k Σ_{i<k} q̈_ic` (m).
    pub rhs: DVector<f64>,
    /// Torque level: `M⁻¹ J̄ᵀ` (n×m), then `J̄#`.
    pub mj: DMatrix<f64>,
    /// Torque level: `Φ = J̄ M⁻¹ J̄ᵀ` (m×m).
    pub phi: DMatrix<f64>,
    /// Torque level: `Λ = Φ†` via SVD (m×m).
    pub phi_inv: GeneralizedInverse,
    /// Torque level: `Λ rhs` (m).
    pub lrhs: DVector<f64>,
    /// Torque level: `τ_k` (n).
    pub tau: DVector<f64>,
}

impl TaskWork {
    fn new(m: usize, n: usize) -> Self {
        Self {
            jbar: DMatrix::zeros(m, n),
            inv: GeneralizedInverse::new(m, n),
            rhs: DVector::zeros(m),
            mj: DMatrix::zeros(n, m),
            phi: DMatrix::zeros(m, m),
            phi_inv: GeneralizedInverse::new(m, m),
            lrhs: DVector::zeros(m),
            tau: DVector::zeros(n),
        }
    }
}

/// Everything the step writes, allocated in [`ControllerData::new`].
#[derive(Clone, Debug)]
pub(crate) struct ControllerData {
    /// The dynamics workspace (FK, `M`, its factor, `h = C q̇ + g`, `C`).
    pub dynamics: Data,
    /// Scratch 6×n point Jacobian.
    pub j6: DMatrix<f64>,
    /// Per task: reference, `J`, drift, error, command, projector (L).
    pub tasks: Vec<TaskData>,
    /// Per task: buffers of the resolution (L).
    pub work: Vec<TaskWork>,
    /// Current projector `N_{k−1}` (n×n).
    pub nproj: DMatrix<f64>,
    /// `Σ_{i<k} q̈_ic` while resolving, then `q̈_c` (n).
    pub qdd: DVector<f64>,
    /// Scratch (n).
    pub tmp_n: DVector<f64>,
    /// Torque level: `Σ τ_k` (n).
    pub tau_sum: DVector<f64>,
    /// Dimension of the null space left by the tasks above the current one (`n − Σ rank`).
    pub free: usize,
    /// `J_A`, `N_A`, `Ṅ_A` of the tasks above a null-space task of Eq. (23) or (41).
    pub stack: Option<StackAbove>,
    /// `Z`, `Ż`, `Λ` of Eq. (41).
    pub minimal: Option<MinimalBasis>,
    /// Implicit null-space damping buffers.
    pub implicit: Option<ImplicitDamping>,
    /// The result of the last step.
    pub out: ControlOutput,
    /// Buffers of the bounded resolution, when the model has limits.
    pub limits: Option<super::bounded_data::LimitsData>,
    /// `τ_loss` and its buffer, when the model compensates joint losses.
    pub losses: Option<super::joint_losses::LossesData>,
}

impl ControllerData {
    /// Allocates every buffer for `cm` on `model`.
    pub fn new(model: &RobotModel, cm: &ControllerModel) -> Result<Self, ControlError> {
        let (n, l) = (cm.n, cm.tasks.len());
        let (stack, minimal) = null_space_stack(cm)?;
        Ok(Self {
            dynamics: Data::new(model),
            j6: DMatrix::zeros(6, n),
            tasks: cm.tasks.iter().map(|t| TaskData::new(t, n)).collect(),
            work: cm.tasks.iter().map(|t| TaskWork::new(t.m, n)).collect(),
            nproj: DMatrix::identity(n, n),
            qdd: DVector::zeros(n),
            tmp_n: DVector::zeros(n),
            tau_sum: DVector::zeros(n),
            free: n,
            stack,
            minimal,
            implicit: cm.implicit_dt.map(|_| ImplicitDamping::new(n)),
            out: ControlOutput {
                tau: DVector::zeros(n),
                qdd: DVector::zeros(n),
                reports: vec![TaskReport::default(); l],
            },
            limits: cm
                .limits
                .as_ref()
                .map(|_| super::bounded_data::LimitsData::new(cm)),
            losses: cm
                .losses
                .as_ref()
                .map(|_| super::joint_losses::LossesData::new(n)),
        })
    }
}

/// The stack above a last task of Eq. (23) or (41), and the minimal basis of Eq. (41).
fn null_space_stack(
    cm: &ControllerModel,
) -> Result<(Option<StackAbove>, Option<MinimalBasis>), ControlError> {
    let Some((last, above)) = cm.tasks.split_last() else {
        return Ok((None, None));
    };
    let (r, n) = (above.iter().map(|t| t.m).sum(), cm.n);
    Ok(match (last.shape(), last.spec.impedance()) {
        (Shape::NullSpaceVelocity, _) => (Some(StackAbove::new(r, n)), None),
        (Shape::Impedance(ImpedanceVariant::Eq41), Some(imp)) => {
            let minimal = MinimalBasis::new(r, n, imp.pivot.as_deref(), &imp.bd)?;
            (Some(StackAbove::new(r, n)), Some(minimal))
        }
        _ => (None, None),
    })
}
