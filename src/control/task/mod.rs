//! Tasks: each kind in its own file, as a joint in Pinocchio, with its configuration, its
//! parameters, its rows, its reference and its evaluation (the trait [`Kind`] of
//! `kind.rs`); `model.rs` holds what every task has ([`TaskModel`], [`TaskData`]).
//!
//! A new task kind is one file implementing [`Kind`] plus one line in the `kinds!` list
//! below (and, for the scene files and the typed configuration, its variant of
//! [`TaskKind`](crate::control::TaskKind)). The hierarchy does not know the kinds: it
//! resolves a task by its [`Shape`] (a PD level, Eq. 23's level, an impedance, avoidance).
//!
//! Module graph (no cycles): `gains` ← `kind` ← `point` ← the kinds ← this file's registry ←
//! `model`.

mod gains;
mod kind;
mod model;
mod point;
mod self_pairs;

pub(crate) use gains::PdGains;
pub(crate) use kind::{Evaluation, Kind, Placement, Rows, Shape};
pub(crate) use model::evaluate;
pub use model::{TaskData, TaskModel};
pub use point::{orientation_error, point_jacobian_derivative};

use crate::control::config::TaskKind;
use crate::control::reference::ReferenceShape;
use crate::control::ControlError;
use crate::model::{LinkPoint, RobotModel};

/// Registers the task kinds: `Variant: module::Type` declares the module, a variant of
/// [`Spec`] (the kind's parameters) and of [`KindData`] (its workspace), and dispatches
/// every method of [`Kind`] to it.
macro_rules! kinds {
    ($($variant:ident: $module:ident::$ty:ident),* $(,)?) => {
        $(mod $module;)*

        /// A task kind resolved against the model (the model side of a task's kind).
        #[derive(Clone, Debug)]
        pub(crate) enum Spec {
            $(
                #[doc = concat!("`", stringify!($module), ".rs`")]
                $variant($module::$ty),
            )*
        }

        /// A task kind's own workspace (the data side of a task's kind).
        #[derive(Clone, Debug)]
        pub(crate) enum KindData {
            $(
                #[doc = concat!("`", stringify!($module), ".rs`")]
                $variant(<$module::$ty as Kind>::Data),
            )*
        }

        impl Spec {
            /// The kind `cfg` configures, resolved against `model` (task `index`).
            pub fn build(
                model: &RobotModel,
                index: usize,
                cfg: &TaskKind,
            ) -> Result<Self, ControlError> {
                $(
                    if let Some(kind) = <$module::$ty as Kind>::build(model, index, cfg) {
                        return kind.map(Spec::$variant);
                    }
                )*
                Err(ControlError::Unsupported(format!("tasks[{index}]: no kind registered")))
            }

            /// Rows `m` on `n` joints.
            pub fn rows(&self, n: usize) -> usize {
                match self { $(Spec::$variant(k) => k.rows(n),)* }
            }

            /// The reference variant the kind takes.
            pub fn reference(&self) -> ReferenceShape {
                match self { $(Spec::$variant(k) => k.reference(),)* }
            }

            /// How the hierarchy resolves it.
            pub fn shape(&self) -> Shape {
                match self { $(Spec::$variant(k) => k.shape(),)* }
            }

            /// Its configured gains of Eq. (21), for a PD kind.
            pub fn gains(&self) -> Option<&PdGains> {
                match self { $(Spec::$variant(k) => k.gains(),)* }
            }

            /// The point it controls, if any.
            pub fn point(&self) -> Option<LinkPoint> {
                match self { $(Spec::$variant(k) => k.point(),)* }
            }

            /// Checks where it sits in the stack.
            pub fn check(&self, at: &Placement) -> Result<(), ControlError> {
                match self { $(Spec::$variant(k) => k.check(at),)* }
            }

            /// Its workspace for `m` rows on `n` joints.
            pub fn data(&self, m: usize, n: usize) -> KindData {
                match self { $(Spec::$variant(k) => KindData::$variant(k.data(m, n)),)* }
            }

            /// Evaluates its rows at the state of `ev`.
            pub fn evaluate(
                &self,
                data: &mut KindData,
                rows: Rows,
                ev: &mut Evaluation,
            ) -> Result<(), ControlError> {
                match (self, data) {
                    $((Spec::$variant(k), KindData::$variant(d)) => k.evaluate(d, rows, ev),)*
                    _ => Err(ControlError::Unsupported("task workspace of another kind".into())),
                }
            }
        }
    };
}

kinds! {
    Position: position::Position,
    Orientation: orientation::Orientation,
    Pose: pose::Pose,
    Joints: joints::Joints,
    Configuration: configuration::Configuration,
    NullSpaceVelocity: null_space_velocity::NullSpaceVelocity,
    Impedance: impedance::Impedance,
    Avoidance: avoidance::Avoidance,
}

pub(crate) use avoidance::Avoidance;
pub use avoidance::{AvoidanceData, PairGeometry, PairId, DEFAULT_AVOIDANCE_DAMPING};
pub(crate) use impedance::Impedance;
pub(crate) use null_space_velocity::NullSpaceVelocity;
pub use self_pairs::{self_collision_candidates, self_collision_pairs, PRUNE_BUDGET};

/// The parameters the resolution reads of the kinds whose level has its own law.
impl Spec {
    /// The null-space impedance, if this is one.
    pub fn impedance(&self) -> Option<&Impedance> {
        match self {
            Spec::Impedance(imp) => Some(imp),
            _ => None,
        }
    }

    /// The avoidance task, if this is one.
    pub fn avoidance(&self) -> Option<&Avoidance> {
        match self {
            Spec::Avoidance(av) => Some(av),
            _ => None,
        }
    }
}

impl KindData {
    /// An avoidance task's workspace, if this is one.
    pub fn avoidance(&self) -> Option<&AvoidanceData> {
        match self {
            KindData::Avoidance(ad) => Some(ad.as_ref()),
            _ => None,
        }
    }

    /// An avoidance task's workspace, mutable, if this is one.
    pub fn avoidance_mut(&mut self) -> Option<&mut AvoidanceData> {
        match self {
            KindData::Avoidance(ad) => Some(ad.as_mut()),
            _ => None,
        }
    }
}
