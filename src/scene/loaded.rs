//! A scene loaded and checked ([`Scene::load`](super::Scene::load), in `load.rs`): the
//! model, the controller's configuration, the references, the obstacles' paths. Everything
//! a run needs, validated before the first step.

use std::path::PathBuf;

use nalgebra::DVector;

use super::schema::SceneFile;
use super::KeyframePath;
use crate::control::{ControlError, ControlPeriod, Controller, ControllerConfig, LimitsConfig};
use crate::model::RobotModel;
use crate::sim::EngineConfig;
use crate::trajectory::{
    JointTrajectoryConfig, OrientationTrajectoryConfig, PointTrajectoryConfig,
};

/// The reference of one task, by task kind.
#[derive(Clone, Debug)]
pub enum ReferenceConfig {
    /// Position task: a point trajectory (default: hold the start position).
    Point(PointTrajectoryConfig),
    /// Orientation task (default: hold the start orientation).
    Orientation(OrientationTrajectoryConfig),
    /// Pose task: position and orientation.
    Pose(PointTrajectoryConfig, OrientationTrajectoryConfig),
    /// Joint-subset task: constant values, one per joint of the task (default: start values).
    Joints(Option<Vec<f64>>),
    /// Configuration or null-space impedance task: a joint trajectory (constant or CLIK).
    Joint(JointTrajectoryConfig),
    /// Null-space velocity task: `ξ = 0`.
    Zero,
    /// Avoidance task: no reference (its pairs' geometry comes from the engine each step).
    None,
}

/// A scene ready to run.
#[derive(Clone, Debug)]
pub struct Scene {
    /// Name (the file stem).
    pub name: String,
    /// The scene file.
    pub path: PathBuf,
    /// The file's text, with the `--set` overrides appended as comments.
    pub text: String,
    /// The parsed file (overrides applied).
    pub file: SceneFile,
    /// The URDF, resolved against the scene file's folder.
    pub urdf: PathBuf,
    /// The robot model: the plant the engine simulates.
    pub model: RobotModel,
    /// The controller's model when it is not [`Scene::model`] (`robot.model_error`,
    /// `robot.plant_urdf`); see [`Scene::control_model`].
    pub controller_model: Option<RobotModel>,
    /// Initial state (n).
    pub q0: DVector<f64>,
    /// Initial velocity (n).
    pub qd0: DVector<f64>,
    /// The controller's configuration.
    pub controller: ControllerConfig,
    /// `[controller.limits]`: the joint bounds kept inside the solve, if any.
    pub limits: Option<LimitsConfig>,
    /// One reference per task.
    pub references: Vec<ReferenceConfig>,
    /// One driver path per obstacle.
    pub paths: Vec<KeyframePath>,
    /// The body of each obstacle (preset or parts, mass, soft contact), its frame at the
    /// world origin; [`obstacle_specs`](super::obstacle_specs::obstacle_specs) places them.
    pub obstacles: Vec<crate::sim::ObstacleSpec>,
    /// The extra trace columns of the run (the avoidance task's distances and activations,
    /// or `[recording] clearance`'s distances; with `[[events]]`, each task's level and
    /// activation; empty for none), after the standard ones.
    pub extra_columns: Vec<String>,
    /// The changes of the stack (`[[events]]`), resolved and checked, in time order.
    pub stack_events: Vec<super::stack_events::StackEvent>,
}

/// `x > 0` and finite (false for NaN).
pub(crate) fn positive(x: f64) -> bool {
    x > 0.0 && x.is_finite()
}

impl Scene {
    /// The model the controller and the observer compute with: [`Scene::controller_model`]
    /// when the scene has a model error or a plant URDF, else [`Scene::model`].
    pub fn control_model(&self) -> &RobotModel {
        self.controller_model.as_ref().unwrap_or(&self.model)
    }

    /// The columns of this scene's trace and CSV, with room for `steps` rows: the bounds'
    /// `limits_active`, `task{k}_scale` with `[controller.limits]`, the measured `q_meas`,
    /// `qd_meas` and the commanded `tau_cmd` when [`Scene::has_measured`], then the
    /// [`Scene::extra_columns`] (an avoidance task's distances).
    pub fn trace_layout(&self, steps: usize) -> crate::record::Trace {
        let (n, l) = (self.model.nv(), self.controller.tasks.len());
        let t = crate::record::Trace::with_limits(n, l, steps, self.limits.is_some())
            .with_extra(&self.extra_columns);
        match self.has_measured() {
            true => t.with_measured(),
            false => t,
        }
    }

    /// Whether the trace records what the controller measured and commanded (`q_meas`,
    /// `qd_meas`, `tau_cmd`): a scene with `[sensing]`, or whose `τ_msr` comes from the
    /// observer (which is given the commanded torque, not the applied one).
    pub fn has_measured(&self) -> bool {
        self.file.sensing.is_some()
            || self.file.tau_msr.source == super::schema::MsrSource::Observer
    }

    /// Each task's label: its name, or `task k` (1-based) for an unnamed one.
    pub fn task_labels(&self) -> Vec<String> {
        let tasks = &self.controller.tasks;
        let label = |(k, t): (usize, &crate::control::TaskConfig)| match t.name.as_str() {
            "" => format!("task {}", k + 1),
            name => name.to_string(),
        };
        tasks.iter().enumerate().map(label).collect()
    }

    /// The controller of this scene: its configuration, with its `[controller.limits]`, on
    /// [`Scene::control_model`].
    pub fn build_controller(&self) -> Result<Controller, ControlError> {
        let (model, limits) = (self.control_model(), self.limits.as_ref());
        build_controller(model, &self.controller, limits, &self.file.engine)
    }
}

/// [`Controller::new`], or [`Controller::with_limits`] with the period and substeps of
/// `[engine]` when the scene has limits.
pub(super) fn build_controller(
    model: &RobotModel,
    config: &ControllerConfig,
    limits: Option<&LimitsConfig>,
    engine: &EngineConfig,
) -> Result<Controller, ControlError> {
    match limits {
        Some(l) => {
            let period = ControlPeriod::new(engine.dt, engine.substeps)?;
            Controller::with_limits(model, config.clone(), l, period)
        }
        None => {
            let period = ControlPeriod::new(engine.dt, engine.substeps)?;
            Controller::with_period(model, config.clone(), period)
        }
    }
}
