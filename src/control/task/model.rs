//! What every task has, whatever its kind: the model side [`TaskModel`] (name, priority,
//! rows, its kind's parameters; never written by a step) and the data side [`TaskData`]
//! (reference, `J`, drift, error, command, projector, report; every buffer a step writes).

use nalgebra::{DMatrix, DVector};

use super::kind::{Evaluation, Rows, Shape};
use super::{KindData, PdGains, Spec};
use crate::control::config::TaskConfig;
use crate::control::reference::{Reference, ReferenceBuffers};
use crate::control::ControlError;
use crate::model::RobotModel;

/// The description of one task of the stack: kind, point or joints, gains. Built once by
/// [`Controller::new`](crate::control::Controller::new) and never written by a step (the
/// model side of a task, as Pinocchio's `JointModel`).
#[derive(Clone, Debug)]
pub struct TaskModel {
    /// Name from the configuration.
    pub name: String,
    /// Its priority level `k` (0 = highest).
    pub priority: usize,
    /// Its kind's parameters (`task/<kind>.rs`).
    pub(crate) spec: Spec,
    /// Rows `m` of the task.
    pub m: usize,
    /// Whether the step fills `J̇` (a null-space task below reads it).
    pub(crate) need_jdot: bool,
}

/// The per-step workspace of one task (the data side, as Pinocchio's `JointData`): its
/// reference, `J`, drift, error, command, projector, all sized at construction.
#[derive(Clone, Debug)]
pub struct TaskData {
    /// Desired values, set by [`Controller::set_reference`](crate::control::Controller::set_reference).
    pub(crate) reference: ReferenceBuffers,
    /// Task Jacobian `J_k` (m×n).
    pub j: DMatrix<f64>,
    /// `J̇_k` (m×n), filled only when a null-space task below needs it.
    pub jdot: DMatrix<f64>,
    /// Drift `J̇_k q̇` (m).
    pub bias: DVector<f64>,
    /// Task error `e` (m): `x_d − x`, or the quaternion error vector for orientation rows.
    pub error: DVector<f64>,
    /// Command acceleration `ẍ_kc` (m).
    pub command: DVector<f64>,
    /// Unit-quaternion error `(η, ε)` of an orientation or pose task (`Q_d Q⁻¹`, η ≥ 0).
    pub quaternion_error: [f64; 4],
    /// Null-space projector `N_k` after this task (n×n): `N_k` or `N_#k` (Eq. 16, 52).
    /// Not computed for the last task of an acceleration-level stack (nothing reads it).
    pub projector: DMatrix<f64>,
    /// Smallest singular value of the projected Jacobian `J̄_k` of the last step.
    pub sigma: f64,
    /// Damping `λ` used in the last step.
    pub lambda: f64,
    /// `q̈_kc` (n), the contribution of this task to `q̈_c` (Eq. 14).
    pub qdd: DVector<f64>,
    /// The workspace of the task's kind (an avoidance task's pairs).
    pub(crate) kind: KindData,
    /// Its gains `K_P`, `K_D` of Eq. (21) now (m each; none for a kind without Eq. 21):
    /// the configured ones until a transition changes them.
    pub(crate) gains: PdGains,
}

impl TaskModel {
    /// Resolves task `index` of a configuration against `model`: its kind, then its rows.
    pub(crate) fn new(
        model: &RobotModel,
        index: usize,
        cfg: &TaskConfig,
    ) -> Result<Self, ControlError> {
        let spec = Spec::build(model, index, &cfg.kind)?;
        Ok(Self {
            name: cfg.name.clone(),
            priority: index,
            m: spec.rows(model.nv()),
            spec,
            need_jdot: false,
        })
    }

    /// Length of the reference value `x_d`: 4 for a quaternion, 7 for a pose, else m.
    pub fn reference_len(&self) -> usize {
        self.spec.reference().len(self.m)
    }

    /// The [`Reference`] variant this task takes, by its [`kind`](Reference::kind) name
    /// (`"position"`, `"joints"`, ...).
    pub fn reference_kind(&self) -> &'static str {
        self.spec.reference().kind()
    }

    /// This task's typed reference from the flat layout (`x`: 3 values for a position, 4 =
    /// `(w, x, y, z)` for an orientation, 7 = `(p, w, x, y, z)` for a pose, else m; `v`, `a`:
    /// m), for generic code that fills every task alike (random tests, benches). The
    /// quaternion is taken as given (the step normalises it).
    pub fn reference_from_slices<'a>(
        &self,
        x: &'a [f64],
        v: &'a [f64],
        a: &'a [f64],
    ) -> Result<Reference<'a>, ControlError> {
        self.spec
            .reference()
            .from_slices(self.priority, self.m, (x, v, a))
    }

    /// How the hierarchy resolves this task.
    pub(crate) fn shape(&self) -> Shape {
        self.spec.shape()
    }

    /// Whether this is a null-space task (Eq. 23, 32–41) evaluated by the priority stage.
    pub(crate) fn is_null_space(&self) -> bool {
        self.shape().is_null_space()
    }
}

impl TaskData {
    /// Zeroed buffers for `task` on `n` joints.
    pub(crate) fn new(task: &TaskModel, n: usize) -> Self {
        let m = task.m;
        Self {
            reference: ReferenceBuffers::new(task.spec.reference(), m),
            j: DMatrix::zeros(m, n),
            jdot: DMatrix::zeros(m, n),
            bias: DVector::zeros(m),
            error: DVector::zeros(m),
            command: DVector::zeros(m),
            quaternion_error: [1.0, 0.0, 0.0, 0.0],
            projector: DMatrix::identity(n, n),
            sigma: 0.0,
            lambda: 0.0,
            qdd: DVector::zeros(n),
            kind: task.spec.data(m, n),
            gains: task.spec.gains().cloned().unwrap_or_else(PdGains::none),
        }
    }

    /// An avoidance task's workspace: the pairs' geometry, activations `h` and `ḋ`.
    pub fn avoidance(&self) -> Option<&super::AvoidanceData> {
        self.kind.avoidance()
    }

    /// The reference as the step reads it (the last one set).
    pub fn reference(&self) -> &ReferenceBuffers {
        &self.reference
    }

    /// Stores `r` for `task` (number `k`): checks its variant, lengths and values.
    pub(crate) fn set_reference(
        &mut self,
        task: &TaskModel,
        k: usize,
        r: &Reference,
    ) -> Result<(), ControlError> {
        self.reference.set(task.spec.reference(), k, r)
    }

    /// The rows a step writes, borrowed for a kind's evaluation.
    pub(crate) fn rows(&mut self) -> Rows<'_> {
        self.rows_and_kind().0
    }

    /// The rows and the kind's workspace, borrowed apart.
    fn rows_and_kind(&mut self) -> (Rows<'_>, &mut KindData) {
        let rows = Rows {
            reference: &self.reference,
            j: &mut self.j,
            jdot: &mut self.jdot,
            bias: &mut self.bias,
            error: &mut self.error,
            command: &mut self.command,
            quaternion_error: &mut self.quaternion_error,
            gains: &self.gains,
        };
        (rows, &mut self.kind)
    }
}

/// Fills `J`, drift, error, command (and `J̇` if needed) of `task` at the state of `ev`
/// (FK and its derivatives done). Null-space tasks are left to the priority stage.
pub(crate) fn evaluate(
    task: &TaskModel,
    td: &mut TaskData,
    ev: &mut Evaluation,
) -> Result<(), ControlError> {
    ev.need_jdot = task.need_jdot;
    let (rows, kind) = td.rows_and_kind();
    task.spec.evaluate(kind, rows, ev)
}
