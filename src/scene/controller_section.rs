//! The scene file's `[controller]` and `[[tasks]]`, read by serde into the controller's own
//! configuration types ([`InverseKind`], [`SingularTreatment`], [`LimitsConfig`],
//! [`TaskKind`]) as the file writes them: tasks and joints numbered from 1, as in the paper.
//! [`ControllerSection::kind`] and [`TaskSection::config`] convert them once, after loading,
//! into the library's 0-based [`ControllerKind`] and [`TaskConfig`].

use serde::Deserialize;

use super::SceneError;
use crate::control::{
    ControllerKind, InverseKind, LimitsConfig, SingularTreatment, TaskConfig, TaskKind,
};

/// `controller.kind`: which of the library's [`ControllerKind`]s.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ControllerChoice {
    /// [`ControllerKind::Priority`]: Eq. (14)–(17), with `inverse` and `singular`.
    Priority,
    /// [`ControllerKind::TorqueLevel`]: Eq. (47), which takes neither.
    TorqueLevel,
}

/// `[controller]`: the kind with its inverse and singular treatment, the options, and the
/// bounds (`[controller.limits]`).
///
/// ```
/// use nullspace::scene::ControllerSection;
/// let c: ControllerSection = toml::from_str(
///     "kind = \"priority\"\ninverse = \"pseudo\"\n\
///      singular = { kind = \"dls\", task = 3, epsilon = 0.01, lambda_max = 0.2 }",
/// )
/// .unwrap();
/// // The file's task 3 is the controller's task 2.
/// let nullspace::control::ControllerKind::Priority { singular, .. } = c.kind(3, "f").unwrap()
/// else {
///     panic!()
/// };
/// assert!(matches!(singular, nullspace::control::SingularTreatment::Dls { task: 2, .. }));
/// ```
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, expecting = "a table")]
pub struct ControllerSection {
    /// `"priority"` or `"torque_level"`.
    pub kind: ControllerChoice,
    /// The priority controller's inverse (required there).
    #[serde(default)]
    pub inverse: Option<InverseKind>,
    /// The priority controller's singular treatment, its `task` numbered from 1; absent:
    /// none.
    #[serde(default)]
    pub singular: Option<SingularTreatment>,
    /// Singular values at or below this count as zero in every inverse (default 1e-9).
    #[serde(default = "default_rank_tolerance")]
    pub rank_tolerance: f64,
    /// Implicit null-space damping at the engine's `dt` (default false).
    #[serde(default)]
    pub implicit_damping: bool,
    /// Whether `τ` adds `τ_msr` (Eq. 18) or not (Eq. 35); absent: see
    /// [`ControllerConfig::compensate_tau_msr`](crate::control::ControllerConfig).
    #[serde(default)]
    pub compensate_tau_msr: Option<bool>,
    /// Whether `τ` compensates the joints' URDF damping and friction (default true; no
    /// effect on a robot without `<dynamics>`; see
    /// [`ControllerConfig::compensate_joint_losses`](crate::control::ControllerConfig)).
    #[serde(default = "yes")]
    pub compensate_joint_losses: bool,
    /// `[controller.limits]`: the joint bounds kept inside the solve; absent: the paper's
    /// controller.
    #[serde(default)]
    pub limits: Option<LimitsConfig>,
}

fn yes() -> bool {
    true
}

fn default_rank_tolerance() -> f64 {
    1e-9
}

impl ControllerSection {
    /// The library's controller kind for `tasks` tasks, the singular task converted from
    /// the file's 1-based number; errors name `file` and the field.
    pub fn kind(&self, tasks: usize, file: &str) -> Result<ControllerKind, SceneError> {
        match self.kind {
            ControllerChoice::TorqueLevel => {
                let extra = match (&self.inverse, &self.singular) {
                    (Some(_), _) => Some(("controller.inverse", "inverse")),
                    (None, Some(_)) => Some(("controller.singular", "singular treatment")),
                    (None, None) => None,
                };
                match extra {
                    Some((field, what)) => Err(SceneError::field(
                        file,
                        field,
                        format!("the torque-level controller (Eq. 47) takes no {what}"),
                    )),
                    None => Ok(ControllerKind::TorqueLevel),
                }
            }
            ControllerChoice::Priority => Ok(ControllerKind::Priority {
                inverse: self.inverse.ok_or_else(|| {
                    SceneError::field(
                        file,
                        "controller.inverse",
                        "the priority controller needs one: \"pseudo\" or \"dynamically_consistent\"",
                    )
                })?,
                singular: zero_based_singular(self.singular.clone(), tasks, file)?,
            }),
        }
    }
}

/// The singular treatment with its task converted from the file's 1-based number, checked
/// in `1..=tasks`.
fn zero_based_singular(
    singular: Option<SingularTreatment>,
    tasks: usize,
    file: &str,
) -> Result<SingularTreatment, SceneError> {
    let mut singular = singular.unwrap_or(SingularTreatment::None);
    if let SingularTreatment::Dls { task, .. } | SingularTreatment::Damped { task, .. } =
        &mut singular
    {
        if *task == 0 || *task > tasks {
            return Err(SceneError::field(
                file,
                "controller.singular.task",
                format!("must be a task number 1..={tasks}"),
            ));
        }
        *task -= 1;
    }
    Ok(singular)
}

/// One `[[tasks]]` entry: the task's name and kind (the library's [`TaskKind`], joints and
/// the Eq. (41) pivot numbered from 1) and its `reference`, whose type depends on the kind
/// (read by [`Scene::load`](super::Scene::load) once the kind is known).
#[derive(Clone, Debug, Deserialize)]
#[serde(expecting = "a table")]
pub struct TaskSection {
    /// Name for reports (optional).
    #[serde(default)]
    pub name: String,
    /// Kind, point and gains.
    #[serde(flatten)]
    pub kind: TaskKind,
    /// The reference of the task's kind; absent: hold where the robot starts.
    #[serde(default)]
    pub reference: Option<toml::Value>,
    /// Whether the task is in the stack at the start (default true); an inactive task waits
    /// for an `insert` event (`[[events]]`).
    #[serde(default = "active_by_default")]
    pub active: bool,
}

fn active_by_default() -> bool {
    true
}

impl TaskSection {
    /// The library's task for `n` joints, its joints (or pivot) converted from the file's
    /// 1-based numbers and checked in `1..=n`; errors name `file` and `field` (the task's
    /// path, `tasks[k]`).
    pub fn config(&self, n: usize, file: &str, field: &str) -> Result<TaskConfig, SceneError> {
        let mut task = TaskConfig {
            name: self.name.clone(),
            kind: self.kind.clone(),
            active: self.active,
        };
        let (joints, key) = match &mut task.kind {
            TaskKind::Joints { joints, .. } => (joints, "joints"),
            TaskKind::NullSpaceImpedance {
                pivot: Some(pivot), ..
            } => (pivot, "pivot"),
            _ => return Ok(task),
        };
        for j in joints.iter_mut() {
            if *j == 0 || *j > n {
                return Err(SceneError::field(
                    file,
                    format!("{field}.{key}"),
                    format!("joint {j} does not exist (joints are numbered 1..={n})"),
                ));
            }
            *j -= 1;
        }
        Ok(task)
    }
}
