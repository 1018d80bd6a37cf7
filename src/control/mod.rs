//! The multi-priority controller of Sadeghian et al., Robotica 2013 (Sections 3–6).
//!
//! Build a [`Controller`] once from the model and a [`ControllerConfig`] (tasks in priority
//! order, the controller kind; builders: [`TaskConfig::position`], [`ControllerConfig::pseudo_inverse`]);
//! each control step set the task references ([`Reference`]) and call [`Controller::step`]
//! with `q, q̇, τ_msr`: it updates the dynamics, evaluates the tasks (Eq. 21), resolves the
//! priorities (Eq. 14–17, 23, 30–31, 32–41, or the torque-level Eq. 47) and returns `τ`
//! (Eq. 18/35) with a report per task. Nothing allocates after `new`. Tasks and joints are
//! numbered from 0.
//!
//! The controller is split as Pinocchio splits a joint: a model side (`controller_model`,
//! [`TaskModel`]: what the configuration says, checked once, never written by a step) and a
//! data side (`controller_data`, [`TaskData`]: every buffer a step writes). Each task kind is
//! one file of `task/` (its configuration, rows, reference, evaluation); the resolution
//! (`priority`, `avoidance_level`, `torque_level`, `nullspace`) is a set of functions over
//! `(&model, &mut data)` that resolves a task by its level shape, not its kind.
//! Module graph (no cycles): `config`, `reference`, `linalg`, `svd` → `inverse` → `task` →
//! `nullspace` → `controller_model` → `bounded_data`, `controller_data` → `priority`,
//! `avoidance_level`, `torque_level` → `bounded` → `controller`. Joint bounds
//! (`[controller.limits]`, `docs/limits.md`): `limits` (the configuration and the rows of a
//! step), `feasible` (the nearest feasible point, a QP), `simplex` (the largest scale, an LP),
//! `subspace` (the accelerations that keep the levels above) → `bounded` (the bounds above
//! every task, after `priority` or `torque_level`).

mod avoidance_level;
mod bounded;
mod bounded_data;
mod builder;
mod config;
mod controller;
mod controller_data;
mod controller_model;
mod error;
mod feasible;
mod inverse;
mod joint_losses;
mod limits;
mod linalg;
mod nullspace;
mod priority;
mod reference;
mod simplex;
mod stack;
mod subspace;
mod svd;
mod task;
mod torque_level;
mod transition_step;
mod transitions;

pub use bounded_data::{LimitReport, BOUND_TOL};
pub use config::{
    ControllerConfig, ControllerKind, DesiredInertia, Gain, ImpedanceVariant, SingularTreatment,
    TaskConfig, TaskKind,
};
pub use controller::Controller;
pub use controller_data::{ControlOutput, TaskReport};
pub use error::ControlError;
pub use inverse::{variable_damping, Damping, GeneralizedInverse, InverseKind, InverseReport};
pub use limits::{ControlPeriod, LimitsConfig, DECELERATION_MAX, DECELERATION_SHARE};
pub use nullspace::{MinimalBasis, StackAbove};
pub use reference::{Reference, ReferenceBuffers, ReferenceShape};
pub use stack::TransitionMethod;
pub use svd::Svd;
pub use task::{
    orientation_error, point_jacobian_derivative, self_collision_candidates, self_collision_pairs,
    AvoidanceData, PairGeometry, PairId, TaskData, TaskModel, DEFAULT_AVOIDANCE_DAMPING,
    PRUNE_BUDGET,
};
