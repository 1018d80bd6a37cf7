//! The controller's model side: the configuration checked against the robot and resolved
//! (tasks in priority order, inverse kind, singular treatment, options). Built once by
//! [`ControllerModel::new`] as a list of named checks; a step only reads it.

use nalgebra::DVector;

use super::config::{ControllerConfig, ControllerKind, ImpedanceVariant, SingularTreatment};
use super::inverse::InverseKind;
use super::task::{Placement, Shape, TaskModel};
use super::{ControlError, Gain};
use crate::gain::GainSign;
use crate::model::RobotModel;

/// Parameters of the singular treatment (Eq. 30–31), resolved.
#[derive(Clone, Debug)]
pub(crate) struct Singular {
    /// The treated task (0-based).
    pub task: usize,
    /// `ε`, the size of the singular region in `σ`.
    pub epsilon: f64,
    /// `λ_M`, the largest damping.
    pub lambda_max: f64,
    /// The last term of Eq. (30), when present.
    pub posture: Option<Posture>,
}

/// `k λ N_{k−1} [−B q̇ + K (q_ds − q)]`, the last term of Eq. (30).
#[derive(Clone, Debug)]
pub(crate) struct Posture {
    /// `k`, the gain of `k·λ`.
    pub k: f64,
    /// `B` (n).
    pub b: DVector<f64>,
    /// `K` (n).
    pub stiffness: DVector<f64>,
    /// `q_ds` (n).
    pub q_ds: DVector<f64>,
}

/// Everything the step reads and never writes.
#[derive(Clone, Debug)]
pub(crate) struct ControllerModel {
    /// Joints `n`.
    pub n: usize,
    /// The inverse of the acceleration-level resolution; `None` = torque level (Eq. 47).
    pub kind: Option<InverseKind>,
    /// The singular treatment, if any.
    pub singular: Option<Singular>,
    /// Rank tolerance of every inverse.
    pub tol: f64,
    /// Eq. (18) (add `τ_msr`) or Eq. (35).
    pub compensate_tau_msr: bool,
    /// Control period of the implicit null-space damping, if on.
    pub implicit_dt: Option<f64>,
    /// The tasks, in priority order.
    pub tasks: Vec<TaskModel>,
    /// The joint bounds kept inside the solve (`[controller.limits]`), if any.
    pub limits: Option<super::limits::LimitsModel>,
    /// Whether each task is active at the start (L).
    pub active: Vec<bool>,
    /// The control period, when known (transitions over time and the bounds need it).
    pub period: Option<super::limits::ControlPeriod>,
    /// The joints' damping and friction `τ` compensates, if any and on.
    pub losses: Option<super::joint_losses::LossesModel>,
}

impl ControllerModel {
    /// Checks `config` against `model`, stage by stage.
    pub fn new(model: &RobotModel, config: &ControllerConfig) -> Result<Self, ControlError> {
        check_tolerance(config.rank_tolerance)?;
        let mut tasks = build_tasks(model, config)?;
        let (kind, singular) = match &config.controller {
            ControllerKind::TorqueLevel => (None, &SingularTreatment::None),
            ControllerKind::Priority { inverse, singular } => (Some(*inverse), singular),
        };
        let active: Vec<bool> = config.tasks.iter().map(|t| t.active).collect();
        check_placements(&tasks, &active, kind)?;
        let singular = resolve_singular(singular, model.nv(), &tasks)?;
        check_impedance_below_posture(&tasks, singular.as_ref())?;
        check_implicit_damping(&tasks, config.implicit_damping_dt)?;
        mark_jdot(&mut tasks);
        Ok(Self {
            n: model.nv(),
            kind,
            singular,
            tol: config.rank_tolerance,
            compensate_tau_msr: config.compensate_tau_msr,
            implicit_dt: config.implicit_damping_dt,
            tasks,
            limits: None,
            active,
            period: None,
            losses: config
                .compensate_joint_losses
                .then(|| super::joint_losses::LossesModel::new(model))
                .flatten(),
        })
    }

    /// Adds the joint bounds of `cfg` for a plant integrating each period as `period` says.
    /// Every formulation takes them: the bounded resolution reads the levels from the tasks
    /// and the hierarchy's output (`bounded.rs`).
    pub fn set_limits(
        &mut self,
        model: &RobotModel,
        cfg: &super::limits::LimitsConfig,
        period: super::limits::ControlPeriod,
    ) -> Result<(), ControlError> {
        self.limits = Some(super::limits::LimitsModel::new(model, cfg, period)?);
        self.period = Some(period);
        Ok(())
    }

    /// The singular treatment of task `k`, if it is the treated one.
    pub fn singular_of(&self, k: usize) -> Option<&Singular> {
        self.singular.as_ref().filter(|s| s.task == k)
    }
}

fn check_tolerance(tol: f64) -> Result<(), ControlError> {
    if tol.is_finite() && tol > 0.0 {
        Ok(())
    } else {
        Err(ControlError::BadParameter(
            "rank_tolerance must be positive".into(),
        ))
    }
}

/// One [`TaskModel`] per configured task.
fn build_tasks(
    model: &RobotModel,
    config: &ControllerConfig,
) -> Result<Vec<TaskModel>, ControlError> {
    if config.tasks.is_empty() {
        return Err(ControlError::NoTasks);
    }
    config
        .tasks
        .iter()
        .enumerate()
        .map(|(k, t)| TaskModel::new(model, k, t))
        .collect()
}

/// Every active task checks where it sits in the active order (`Kind::check`): null-space
/// tasks last, below at least one task, with the inverse they are defined with (Eq. 23: `†`;
/// Eq. 39, 41: `#`); the torque level takes PD tasks only; avoidance with `†`, only a
/// projected impedance below it. Inactive tasks are checked when they are inserted; a stack
/// with Eq. (23) or (41) has none (it cannot change while it runs).
fn check_placements(
    tasks: &[TaskModel],
    active: &[bool],
    inverse: Option<InverseKind>,
) -> Result<(), ControlError> {
    let order: Vec<usize> = (0..tasks.len()).filter(|&k| active[k]).collect();
    if order.is_empty() {
        return Err(ControlError::NoTasks);
    }
    let fixed = tasks.iter().position(|t| t.shape().reads_jdot_above());
    if let (Some(k), true) = (fixed, order.len() < tasks.len()) {
        return Err(ControlError::Unsupported(format!(
            "{}: a stack with Eq. (23) or (41) cannot have inactive tasks",
            super::error::task_label(k)
        )));
    }
    let shapes: Vec<Shape> = order.iter().map(|&k| tasks[k].shape()).collect();
    order.iter().enumerate().try_for_each(|(index, &k)| {
        tasks[k].spec.check(&Placement {
            index,
            shapes: &shapes,
            inverse,
        })
    })
}

/// The singular treatment of the configuration, checked: a PD task of the list, `ε > 0`,
/// `λ_M ≥ 0`, and for Eq. (30) in full its `B`, `K`, `k`, `q_ds`.
fn resolve_singular(
    cfg: &SingularTreatment,
    n: usize,
    tasks: &[TaskModel],
) -> Result<Option<Singular>, ControlError> {
    let (task, epsilon, lambda_max, posture) = match cfg {
        SingularTreatment::None => return Ok(None),
        SingularTreatment::Dls {
            task,
            epsilon,
            lambda_max,
        } => (*task, *epsilon, *lambda_max, None),
        SingularTreatment::Damped {
            task,
            epsilon,
            lambda_max,
            b,
            k,
            stiffness,
            q_ds,
        } => {
            let posture = posture(n, b, *k, stiffness, q_ds.as_deref())?;
            (*task, *epsilon, *lambda_max, Some(posture))
        }
    };
    if tasks.get(task).is_none_or(|t| t.is_null_space()) {
        return Err(ControlError::SingularTask {
            task,
            tasks: tasks.len(),
        });
    }
    if !(epsilon.is_finite() && epsilon > 0.0 && lambda_max.is_finite() && lambda_max >= 0.0) {
        return Err(ControlError::BadParameter("need ε > 0 and λ_M ≥ 0".into()));
    }
    Ok(Some(Singular {
        task,
        epsilon,
        lambda_max,
        posture,
    }))
}

/// The posture term of Eq. (30): `B`, `K` (n, ≥ 0), `k ≥ 0`, `q_ds` (n; needed if `K ≠ 0`).
fn posture(
    n: usize,
    b: &Gain,
    k: f64,
    stiffness: &Gain,
    q_ds: Option<&[f64]>,
) -> Result<Posture, ControlError> {
    let diag =
        |g: &Gain, what: &str| super::config::gain_diagonal(g, n, what, GainSign::NonNegative);
    let (b, stiffness) = (
        diag(b, "singular.b")?,
        diag(stiffness, "singular.stiffness")?,
    );
    let field = |field: &str, message: String| ControlError::Field {
        field: field.into(),
        message,
    };
    let q_ds = match q_ds {
        Some(v) if v.len() == n => DVector::from_column_slice(v),
        Some(v) => {
            let msg = format!("expected {n} values, got {}", v.len());
            return Err(field("singular.q_ds", msg));
        }
        None if stiffness.iter().all(|&x| x == 0.0) => DVector::zeros(n),
        None => {
            let msg = "needed when the stiffness K is not 0".into();
            return Err(field("singular.q_ds", msg));
        }
    };
    if !(k.is_finite() && k >= 0.0) {
        return Err(field(
            "singular.k",
            format!("must be finite and ≥ 0, got {k}"),
        ));
    }
    Ok(Posture {
        k,
        b,
        stiffness,
        q_ds,
    })
}

/// Eq. (41) assumes `J_A Z = 0` removes every higher acceleration; the posture term of
/// Eq. (30) above it is not removed, so that combination is rejected.
fn check_impedance_below_posture(
    tasks: &[TaskModel],
    singular: Option<&Singular>,
) -> Result<(), ControlError> {
    let posture = singular.is_some_and(|s| s.posture.is_some());
    let eq41 = tasks
        .last()
        .is_some_and(|t| t.shape() == Shape::Impedance(ImpedanceVariant::Eq41));
    if posture && eq41 {
        return Err(ControlError::Unsupported(
            "Eq. (41) below the posture term of Eq. (30) (`damped`): use `dls`, or Eq. (32), (36) or (39)"
                .into(),
        ));
    }
    Ok(())
}

/// Implicit damping needs a null-space impedance of Eq. (32), (36) or (39) and `dt > 0`.
fn check_implicit_damping(tasks: &[TaskModel], dt: Option<f64>) -> Result<(), ControlError> {
    let Some(dt) = dt else { return Ok(()) };
    let shape = tasks.last().map(TaskModel::shape);
    if !matches!(shape, Some(Shape::Impedance(v)) if v != ImpedanceVariant::Eq41) {
        return Err(ControlError::Unsupported(
            "implicit damping applies to a null-space impedance of Eq. (32), (36) or (39)".into(),
        ));
    }
    if !(dt.is_finite() && dt > 0.0) {
        return Err(ControlError::BadParameter(
            "implicit damping dt must be positive".into(),
        ));
    }
    Ok(())
}

/// Null-space tasks of Eq. (23) and (41) read `J̇` of the tasks above.
fn mark_jdot(tasks: &mut [TaskModel]) {
    let Some((last, above)) = tasks.split_last_mut() else {
        return;
    };
    if last.shape().reads_jdot_above() {
        above.iter_mut().for_each(|t| t.need_jdot = true);
    }
}
