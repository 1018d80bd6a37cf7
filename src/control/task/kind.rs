//! What a task kind provides (the trait [`Kind`]), what a step hands it ([`Evaluation`],
//! [`Rows`]) and how the hierarchy resolves it ([`Shape`]).
//!
//! A kind is one file of `task/` implementing [`Kind`], registered by one line of
//! `task/mod.rs`: it reads its own configuration, owns its parameters (point, joints,
//! gains), sizes its rows and its workspace, names its reference, checks where it may sit in
//! the stack and evaluates `J`, drift `J̇ q̇`, error `e` and command `ẍ_c` each step.

use nalgebra::{DMatrix, DVector};

use super::gains::PdGains;
use crate::control::config::{ImpedanceVariant, TaskKind};
use crate::control::inverse::InverseKind;
use crate::control::reference::{ReferenceBuffers, ReferenceShape};
use crate::control::ControlError;
use crate::dynamics::Data;
use crate::model::{LinkPoint, RobotModel};

/// How the hierarchy resolves a task: the level shapes of `priority.rs`, not task kinds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Shape {
    /// A PD level, Eq. (14)–(16): `q̈_k = J̄_k^* (ẍ_kc − J̇_k q̇ − J_k Σ_{i<k} q̈_ic)`.
    Pd,
    /// Eq. (23): `J = N_A` of the tasks above, then resolved as a PD level.
    NullSpaceVelocity,
    /// A null-space impedance, Eq. (32), (36), (39) (projected) or (41) (minimal basis).
    Impedance(ImpedanceVariant),
    /// The activation-weighted damped level of collision avoidance (`avoidance_level.rs`).
    Avoidance,
}

impl Shape {
    /// A null-space task (Eq. 23, 32–41): the last of the stack, below at least one task.
    pub fn is_null_space(self) -> bool {
        matches!(self, Shape::NullSpaceVelocity | Shape::Impedance(_))
    }

    /// Whether the tasks above must fill `J̇` (Eq. 23 and 41 read `J̇_A`).
    pub fn reads_jdot_above(self) -> bool {
        matches!(
            self,
            Shape::NullSpaceVelocity | Shape::Impedance(ImpedanceVariant::Eq41)
        )
    }

    /// Whether the bounded resolution holds the task's rows as a level (`bounded.rs`): every
    /// task with its own Jacobian but avoidance, whose rows blend in with their activation.
    pub fn is_held_under_bounds(self) -> bool {
        matches!(self, Shape::Pd | Shape::NullSpaceVelocity)
    }
}

/// Where a task sits, for [`Kind::check`]: its index, the shapes of the whole stack, and
/// the inverse (`None` = the torque level of Eq. 47).
pub(crate) struct Placement<'a> {
    /// The task's index (0 = highest priority).
    pub index: usize,
    /// The shape of every task of the stack, in priority order.
    pub shapes: &'a [Shape],
    /// The inverse of the acceleration-level resolution, or `None` for the torque level.
    pub inverse: Option<InverseKind>,
}

impl Placement<'_> {
    /// A null-space task is the last of the stack, below at least one task, at the
    /// acceleration level.
    pub fn null_space_last(&self) -> Result<(), ControlError> {
        let k = self.index;
        if k + 1 != self.shapes.len() || k == 0 {
            return Err(ControlError::BadTaskOrder {
                task: k,
                reason: "a null-space task must be the last, below at least one task".into(),
            });
        }
        if self.inverse.is_none() {
            return Err(ControlError::Unsupported(
                "the torque-level controller (Eq. 47) takes PD tasks only".into(),
            ));
        }
        Ok(())
    }
}

/// The buffers of one task a step writes, borrowed from its `TaskData`.
pub(crate) struct Rows<'a> {
    /// The reference last set (read).
    pub reference: &'a ReferenceBuffers,
    /// `J` (m×n).
    pub j: &'a mut DMatrix<f64>,
    /// `J̇` (m×n), filled only when `need_jdot`.
    pub jdot: &'a mut DMatrix<f64>,
    /// Drift `J̇ q̇` (m).
    pub bias: &'a mut DVector<f64>,
    /// Error `e` (m).
    pub error: &'a mut DVector<f64>,
    /// Command `ẍ_c` (m).
    pub command: &'a mut DVector<f64>,
    /// Unit-quaternion error `(η, ε)` of an orientation or pose task.
    pub quaternion_error: &'a mut [f64; 4],
    /// The task's gains `K_P`, `K_D` of Eq. (21) now (PD kinds; they change in a transition).
    pub gains: &'a PdGains,
}

/// The state a task is evaluated at: the model, the dynamics workspace with FK and its
/// derivatives done, `q`, `q̇` (n), a 6×n scratch, and whether `J̇` is needed.
pub(crate) struct Evaluation<'a> {
    /// The robot model.
    pub model: &'a RobotModel,
    /// The dynamics workspace of the step.
    pub data: &'a Data,
    /// `q` (n).
    pub q: &'a DVector<f64>,
    /// `q̇` (n).
    pub qd: &'a DVector<f64>,
    /// A 6×n scratch (point Jacobians).
    pub j6: &'a mut DMatrix<f64>,
    /// Whether a null-space task below reads this task's `J̇`.
    pub need_jdot: bool,
}

/// A task kind: its configuration, parameters, rows, reference, workspace and evaluation.
pub(crate) trait Kind: Sized + Clone + std::fmt::Debug {
    /// What a step writes for this kind besides the rows (avoidance: its pairs); `()` for most.
    type Data: Clone + std::fmt::Debug;

    /// This kind resolved against `model` if `cfg` configures it (`None`: another kind);
    /// `index` numbers the task in errors.
    fn build(
        model: &RobotModel,
        index: usize,
        cfg: &TaskKind,
    ) -> Option<Result<Self, ControlError>>;

    /// Rows `m` on `n` joints.
    fn rows(&self, n: usize) -> usize;

    /// The reference variant it takes.
    fn reference(&self) -> ReferenceShape;

    /// Its workspace for `m` rows on `n` joints.
    fn data(&self, m: usize, n: usize) -> Self::Data;

    /// How the hierarchy resolves it.
    fn shape(&self) -> Shape {
        Shape::Pd
    }

    /// Its configured gains `K_P`, `K_D` of Eq. (21), for a PD kind (a step reads the
    /// task's current gains from [`Rows::gains`], which a transition may change).
    fn gains(&self) -> Option<&PdGains> {
        None
    }

    /// The point it controls, if any (the tool for a position or pose task).
    fn point(&self) -> Option<LinkPoint> {
        None
    }

    /// Checks where it sits in the stack.
    fn check(&self, _at: &Placement) -> Result<(), ControlError> {
        Ok(())
    }

    /// Fills `J`, drift, error, command (and `J̇` if needed) at the state of `ev`. Null-space
    /// kinds leave this to the resolution, which builds their rows from the stack above.
    fn evaluate(
        &self,
        data: &mut Self::Data,
        rows: Rows,
        ev: &mut Evaluation,
    ) -> Result<(), ControlError>;
}
