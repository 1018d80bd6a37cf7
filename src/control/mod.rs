//! The multi-priority controller (Sections 3–6 of Sadeghian et al. 2013; equations as in
//! `equations.md`).
//!
//! Build a [`Controller`] once from the model and a [`ControllerConfig`] (tasks in priority
//! order, the controller kind); each control step set the task references and call
//! [`Controller::step`] with `q, q̇, τ_msr`: it updates the dynamics, evaluates the tasks,
//! resolves the priorities (Eq. 14–17, 23, 30–31, 32–41, or the torque-level Eq. 47) and
//! returns `τ` (Eq. 18/35) with a report per task. Nothing allocates after `new`.

mod config;
mod controller;
mod error;
mod inverse;
mod linalg;
mod nullspace;
mod priority;
mod svd;
mod task;
mod torque_level;

pub use config::{
    ControllerConfig, ControllerKind, DesiredInertia, Gain, ImpedanceVariant, SingularTreatment,
    TaskConfig, TaskKind,
};
pub use controller::{ControlOutput, Controller, TaskReport};
pub use error::ControlError;
pub use inverse::{variable_damping, GeneralizedInverse, InverseKind, InverseReport};
pub use nullspace::{MinimalBasis, StackAbove};
pub use svd::Svd;
pub use task::{orientation_error, point_jacobian_derivative, Reference, TaskState};
