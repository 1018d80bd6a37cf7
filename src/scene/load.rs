//! Loading a scene: [`Scene::load`] reads the file, applies the overrides and checks every
//! section, stage by stage, into a [`Scene`].

use std::path::Path;

use nalgebra::DVector;
use toml::Value;

use super::file::{apply_override, deserialize, read_toml};
use super::loaded::{build_controller, positive, ReferenceConfig, Scene};
use super::models::scene_models;
use super::schema::{ContactModel, SceneFile};
use super::sensing_check::check_sensing;
use super::{KeyframePath, SceneError};
use crate::control::{ControlError, Controller, ControllerConfig, TaskConfig, TaskKind};
use crate::model::RobotModel;
use crate::trajectory::{
    JointTrajectoryConfig, OrientationTrajectoryConfig, PointTrajectoryConfig,
};

/// Keys of gain fields: finite and ≥ 0.
const GAINS: [&str; 9] = [
    "kp",
    "kd",
    "k",
    "b",
    "bd",
    "md",
    "stiffness",
    "lambda_max",
    "epsilon",
];

/// Rejects NaN and infinite numbers anywhere, and negative gains, naming the field.
pub(super) fn check_numbers(
    v: &Value,
    path: &str,
    key: &str,
    file: &str,
) -> Result<(), SceneError> {
    match v {
        Value::Float(x) if !x.is_finite() => Err(SceneError::field(
            file,
            path,
            format!("must be finite, got {x}"),
        )),
        Value::Float(x) if *x < 0.0 && GAINS.contains(&key) => Err(SceneError::field(
            file,
            path,
            format!("must not be negative, got {x}"),
        )),
        Value::Integer(x) if *x < 0 && GAINS.contains(&key) => Err(SceneError::field(
            file,
            path,
            format!("must not be negative, got {x}"),
        )),
        Value::Array(a) => a
            .iter()
            .enumerate()
            .try_for_each(|(i, x)| check_numbers(x, &format!("{path}[{i}]"), key, file)),
        Value::Table(t) => t.iter().try_for_each(|(k, x)| {
            let p = if path.is_empty() {
                k.clone()
            } else {
                format!("{path}.{k}")
            };
            check_numbers(x, &p, k, file)
        }),
        _ => Ok(()),
    }
}

fn vector(file: &str, field: &str, v: &[f64], n: usize) -> Result<DVector<f64>, SceneError> {
    if v.len() != n {
        return Err(SceneError::field(
            file,
            field,
            format!("expected {n} values (one per joint), got {}", v.len()),
        ));
    }
    Ok(DVector::from_column_slice(v))
}

/// Whether `τ` adds `τ_msr` (Eq. 18) or not (Eq. 35): `controller.compensate_tau_msr`,
/// default true. Eq. (36), (39), (41) are the laws without torque information (paired with
/// Eq. 35 in the paper), so with a `τ_msr` source they need the field: adding `τ_msr` to
/// them silently mixes two laws.
fn compensate_tau_msr(
    tasks: &[TaskConfig],
    scene: &SceneFile,
    given: Option<bool>,
    file: &str,
) -> Result<bool, SceneError> {
    use crate::control::ImpedanceVariant;
    let without_msr = tasks.iter().any(|t| {
        matches!(
            t.kind,
            TaskKind::NullSpaceImpedance {
                variant: ImpedanceVariant::Eq36 | ImpedanceVariant::Eq39 | ImpedanceVariant::Eq41,
                ..
            }
        )
    });
    let source = scene.tau_msr.source != super::schema::MsrSource::None;
    match given {
        Some(on) => Ok(on),
        None if without_msr && source => Err(SceneError::field(
            file,
            "controller.compensate_tau_msr",
            "a null-space impedance without torque information (eq36, eq39, eq41) with a \
             tau_msr source: say whether τ adds τ_msr (true, Eq. 18) or not (false, Eq. 35)",
        )),
        None => Ok(true),
    }
}

/// A controller configuration error as a field of the scene file (tasks counted from 0, as
/// in every other field path).
pub(super) fn controller_error(file: &str, e: ControlError) -> SceneError {
    match e {
        ControlError::Field { field, message } if field.starts_with("tasks[") => {
            SceneError::field(file, field, message)
        }
        ControlError::Field { field, message } => {
            SceneError::field(file, format!("controller.{field}"), message)
        }
        ControlError::UnknownFrame { task, frame } => SceneError::field(
            file,
            format!("tasks[{task}].frame"),
            format!("no frame (link) named '{frame}'"),
        ),
        ControlError::Gain { field, source } => {
            let field = match field.starts_with("tasks[") {
                true => field,
                false => format!("controller.{field}"),
            };
            SceneError::field(file, field, source.to_string())
        }
        // The scene numbers joints and the singular task from 1 (converted on load): show
        // the numbers the file has.
        ControlError::BadJoint { task, joint, n } => SceneError::field(
            file,
            format!("tasks[{task}].joints"),
            format!("joint {} is not in 1..={n}", joint + 1),
        ),
        ControlError::SingularTask { task, .. } => SceneError::field(
            file,
            "controller.singular.task",
            format!(
                "task {} is a null-space task; the treatment needs a PD task",
                task + 1
            ),
        ),
        ControlError::BadTaskOrder { task, reason } => {
            SceneError::field(file, format!("tasks[{task}]"), reason)
        }
        e => SceneError::field(file, "controller", e.to_string()),
    }
}

fn sub<T: serde::de::DeserializeOwned>(
    table: Value,
    file: &str,
    field: &str,
) -> Result<T, SceneError> {
    deserialize::<T>(table, file).map_err(|e| match e {
        SceneError::Field {
            file,
            field: f,
            message,
        } => SceneError::Field {
            file,
            field: if f == "(top level)" {
                field.to_string()
            } else {
                format!("{field}.{f}")
            },
            message,
        },
        other => other,
    })
}

impl Scene {
    /// Reads `path`, applies `overrides` (`key=value`), and checks everything, stage by
    /// stage: the numbers, the engine and recording settings, the robot and its start
    /// state, the tasks and their references, the controller (built once), the obstacles'
    /// paths and the contact model.
    ///
    /// An error in a field an override set says so: `tasks[0].kp: expected a number or one
    /// per axis or joint, got "abc" (from --set tasks.0.kp=abc)`.
    pub fn load(path: &Path, overrides: &[String]) -> Result<Self, SceneError> {
        Self::load_checked(path, overrides).map_err(|e| e.from_overrides(overrides))
    }

    fn load_checked(path: &Path, overrides: &[String]) -> Result<Self, SceneError> {
        let file = path.display().to_string();
        let (text, scene) = read_scene(path, overrides, &file)?;
        let name = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "scene".into());
        check_settings(&scene, &file)?;
        let dir = path.parent().unwrap_or(Path::new("."));
        let urdf = dir.join(&scene.robot.urdf);
        let (model, controller_model) = scene_models(&scene, path, &urdf, &file)?;
        let (q0, qd0) = start_state(&scene, &model, &file)?;
        check_sensing(&scene, model.nv(), &file)?;
        let (tasks, references) = task_configs(&scene, &model, &urdf, &file)?;
        let controller = controller_config(&scene, tasks, &file)?;
        let limits = scene.controller.limits.clone();
        // Build the controller once, so that every gain and task is checked here and an error
        // names its field in the file.
        let control_model = controller_model.as_ref().unwrap_or(&model);
        let mut built =
            build_controller(control_model, &controller, limits.as_ref(), &scene.engine)
                .map_err(|e| controller_error(&file, e))?;
        let built_first = built.clone();
        let stack_events =
            super::stack_events::stack_events(&scene, &controller, &mut built, &file)?;
        let paths = obstacle_paths(&scene, &file)?;
        check_contact(&scene, &model, &file)?;
        let names: Vec<String> = scene.obstacles.iter().map(|o| o.name.clone()).collect();
        super::speed_separation::check(scene.speed_separation.as_ref(), &names, &file)?;
        super::obstacle_specs::check_soft_contact(&scene, &file)?;
        let obstacles = super::obstacle_parts::obstacle_bodies(&scene, dir, &file)?;
        Ok(Scene {
            name,
            path: path.to_path_buf(),
            text,
            file: scene,
            urdf,
            model,
            controller_model,
            q0,
            qd0,
            controller,
            limits,
            references,
            paths,
            obstacles,
            extra_columns: Vec::new(),
            stack_events,
        }
        .with_extra_columns(&built_first))
    }

    /// The scene with its [`Scene::extra_columns`] filled, from its controller as built.
    fn with_extra_columns(mut self, controller: &Controller) -> Self {
        self.extra_columns = super::proximity::proximity_columns(&self, controller);
        if !self.stack_events.is_empty() {
            let columns = super::stack_stage::stack_columns(self.controller.tasks.len());
            self.extra_columns.extend(columns);
        }
        if self.file.speed_separation.is_some() {
            let ssm = super::speed_separation::SSM_COLUMNS.iter();
            self.extra_columns.extend(ssm.map(|c| c.to_string()));
        }
        self
    }
}

/// The scene file's text (with the overrides appended as comments) and its parsed content
/// (overrides applied, every number finite, every gain ≥ 0).
fn read_scene(
    path: &Path,
    overrides: &[String],
    file: &str,
) -> Result<(String, SceneFile), SceneError> {
    let (mut text, mut value) = read_toml(path)?;
    for o in overrides {
        apply_override(&mut value, o).map_err(|e| match e {
            // Name the file: `compare` and `sweep` apply the overrides to several.
            SceneError::Override { arg, message } => {
                SceneError::field(file, format!("--set {arg}"), message)
            }
            e => e,
        })?;
        text.push_str(&format!("\n# --set {o}"));
    }
    check_numbers(&value, "", "", file)?;
    Ok((text, deserialize(value, file)?))
}

/// `duration`, `engine.dt` and `recording.rate_3d` > 0, `engine.substeps` ≥ 1.
fn check_settings(scene: &SceneFile, file: &str) -> Result<(), SceneError> {
    if !positive(scene.duration) {
        return Err(SceneError::field(
            file,
            "duration",
            format!("must be > 0, got {}", scene.duration),
        ));
    }
    if !positive(scene.engine.dt) {
        return Err(SceneError::field(
            file,
            "engine.dt",
            format!("must be > 0, got {}", scene.engine.dt),
        ));
    }
    if scene.engine.substeps == 0 {
        return Err(SceneError::field(file, "engine.substeps", "must be ≥ 1"));
    }
    if !positive(scene.recording.rate_3d) {
        return Err(SceneError::field(file, "recording.rate_3d", "must be > 0"));
    }
    Ok(())
}

/// `robot.q0` (n, inside the joint limits) and `robot.qd0` (n, default zero).
fn start_state(
    scene: &SceneFile,
    model: &RobotModel,
    file: &str,
) -> Result<(DVector<f64>, DVector<f64>), SceneError> {
    let n = model.nv();
    let q0 = vector(file, "robot.q0", &scene.robot.q0, n)?;
    for (i, j) in model.joints.iter().enumerate() {
        let l = &j.limits;
        if q0[i] < l.lower || q0[i] > l.upper {
            return Err(SceneError::field(
                file,
                format!("robot.q0[{i}]"),
                format!(
                    "{} rad is outside the limits [{}, {}] of {}",
                    q0[i], l.lower, l.upper, j.name
                ),
            ));
        }
    }
    let qd0 = match &scene.robot.qd0 {
        Some(v) => vector(file, "robot.qd0", v, n)?,
        None => DVector::zeros(n),
    };
    Ok((q0, qd0))
}

/// Every `[[tasks]]` entry: the task's configuration and its reference (its `reference`
/// key, checked against the task's kind).
pub(super) fn task_configs(
    scene: &SceneFile,
    model: &RobotModel,
    urdf: &Path,
    file: &str,
) -> Result<(Vec<TaskConfig>, Vec<ReferenceConfig>), SceneError> {
    if scene.tasks.is_empty() {
        return Err(SceneError::field(file, "tasks", "needs at least one task"));
    }
    let mut tasks = Vec::with_capacity(scene.tasks.len());
    let mut references = Vec::with_capacity(scene.tasks.len());
    for (k, section) in scene.tasks.iter().enumerate() {
        let field = format!("tasks[{k}]");
        let mut task = section.config(model.nv(), file, &field)?;
        avoidance_obstacles(&mut task.kind, scene, file, &field)?;
        self_pairs_without_stops(&mut task.kind, scene, model);
        check_task_frame(&task.kind, model, urdf, file, &field)?;
        let reference = section.reference.clone();
        references.push(task_reference(&task.kind, reference, file, &field)?);
        tasks.push(task);
    }
    Ok((tasks, references))
}

/// An avoidance task's obstacles: every obstacle of the scene when it lists none (none in a
/// scene without obstacles, for self-collision avoidance alone), else names of the scene's
/// obstacles.
fn avoidance_obstacles(
    kind: &mut TaskKind,
    scene: &SceneFile,
    file: &str,
    field: &str,
) -> Result<(), SceneError> {
    let TaskKind::Avoidance {
        obstacles,
        self_collision,
        pairs,
        ..
    } = kind
    else {
        return Ok(());
    };
    let self_pairs = *self_collision || !pairs.is_empty();
    if scene.obstacles.is_empty() && !self_pairs {
        return Err(SceneError::field(
            file,
            format!("{field}.kind"),
            "an avoidance task needs [[obstacles]] in the scene, or self_collision = true or pairs",
        ));
    }
    if obstacles.is_empty() {
        *obstacles = scene.obstacles.iter().map(|o| o.name.clone()).collect();
    }
    for (i, name) in obstacles.iter().enumerate() {
        if !scene.obstacles.iter().any(|o| &o.name == name) {
            return Err(SceneError::field(
                file,
                format!("{field}.obstacles[{i}]"),
                format!("no obstacle named '{name}' in the scene"),
            ));
        }
    }
    Ok(())
}

/// `self_collision = true` drops the pairs that cannot come within the activation distance
/// over the URDF's joint ranges (`control/task/self_pairs.rs`): ranges the engine's stops
/// enforce. With `[engine] joint_limits = false` nothing does, so the scene takes every
/// non-adjacent pair of links with collision shapes instead (adjacency alone, conservative).
fn self_pairs_without_stops(kind: &mut TaskKind, scene: &SceneFile, model: &RobotModel) {
    let TaskKind::Avoidance {
        self_collision,
        pairs,
        ..
    } = kind
    else {
        return;
    };
    if !*self_collision || scene.engine.joint_limits || !pairs.is_empty() {
        return;
    }
    *self_collision = false;
    let name = |b: usize| model.bodies[b].name.clone();
    *pairs = crate::control::self_collision_candidates(model)
        .into_iter()
        .map(|(a, b)| [name(a), name(b)])
        .collect();
}

/// A position, pose or orientation task's frame must be a link of the URDF.
fn check_task_frame(
    kind: &TaskKind,
    model: &RobotModel,
    urdf: &Path,
    file: &str,
    field: &str,
) -> Result<(), SceneError> {
    match kind {
        TaskKind::Position { frame, .. }
        | TaskKind::Pose { frame, .. }
        | TaskKind::Orientation { frame, .. }
            if model.frame_id(frame).is_none() =>
        {
            Err(SceneError::field(
                file,
                format!("{field}.frame"),
                format!("no frame (link) named '{frame}' in {}", urdf.display()),
            ))
        }
        _ => Ok(()),
    }
}

/// The reference of a task of `kind` from its `reference` value, or the kind's default
/// (hold where the robot starts) without one.
fn task_reference(
    kind: &TaskKind,
    reference: Option<Value>,
    file: &str,
    field: &str,
) -> Result<ReferenceConfig, SceneError> {
    let rf = format!("{field}.reference");
    Ok(match (kind, reference) {
        (TaskKind::Position { .. }, r) => ReferenceConfig::Point(match r {
            Some(v) => sub(v, file, &rf)?,
            None => PointTrajectoryConfig::Constant { position: None },
        }),
        (TaskKind::Orientation { .. }, r) => ReferenceConfig::Orientation(match r {
            Some(v) => sub(v, file, &rf)?,
            None => OrientationTrajectoryConfig::Constant { rotation: None },
        }),
        (TaskKind::Pose { .. }, r) => pose_reference(r, file, &rf)?,
        (TaskKind::Joints { joints, .. }, r) => joints_reference(joints, r, file, field)?,
        (TaskKind::Configuration { .. }, r) | (TaskKind::NullSpaceImpedance { .. }, r) => {
            ReferenceConfig::Joint(match r {
                Some(v) => sub(v, file, &rf)?,
                None => JointTrajectoryConfig::Constant { q: None },
            })
        }
        (TaskKind::NullSpaceVelocity { .. }, None) => ReferenceConfig::Zero,
        (TaskKind::Avoidance { .. }, None) => ReferenceConfig::None,
        (TaskKind::Avoidance { .. }, Some(_)) => {
            return Err(SceneError::field(
                file,
                rf,
                "an avoidance task takes no reference",
            ));
        }
        (TaskKind::NullSpaceVelocity { .. }, Some(_)) => {
            return Err(SceneError::field(
                file,
                rf,
                "a null-space velocity task takes no reference (ξ = 0)",
            ));
        }
    })
}

/// A pose task's reference `{ position, orientation }` (default: hold both).
fn pose_reference(r: Option<Value>, file: &str, rf: &str) -> Result<ReferenceConfig, SceneError> {
    #[derive(serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    struct PoseRef {
        position: PointTrajectoryConfig,
        orientation: OrientationTrajectoryConfig,
    }
    Ok(match r {
        Some(v) => {
            let p: PoseRef = sub(v, file, rf)?;
            ReferenceConfig::Pose(p.position, p.orientation)
        }
        None => ReferenceConfig::Pose(
            PointTrajectoryConfig::Constant { position: None },
            OrientationTrajectoryConfig::Constant { rotation: None },
        ),
    })
}

/// A joint-subset task's reference `{ q }`, one value per task joint (default: the start
/// values; the joints themselves are checked by [`zero_based`]).
fn joints_reference(
    joints: &[usize],
    r: Option<Value>,
    file: &str,
    field: &str,
) -> Result<ReferenceConfig, SceneError> {
    #[derive(serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    struct JointsRef {
        q: Vec<f64>,
    }
    let Some(v) = r else {
        return Ok(ReferenceConfig::Joints(None));
    };
    let rf = format!("{field}.reference");
    let j: JointsRef = sub(v, file, &rf)?;
    if j.q.len() != joints.len() {
        return Err(SceneError::field(
            file,
            format!("{rf}.q"),
            format!(
                "expected {} values (one per task joint), got {}",
                joints.len(),
                j.q.len()
            ),
        ));
    }
    Ok(ReferenceConfig::Joints(Some(j.q)))
}

/// The `[controller]` section as the controller's configuration: the kind (the singular
/// task converted from the file's 1-based number), the options, and the tasks.
pub(super) fn controller_config(
    scene: &SceneFile,
    tasks: Vec<TaskConfig>,
    file: &str,
) -> Result<ControllerConfig, SceneError> {
    let c = &scene.controller;
    let compensate_tau_msr = compensate_tau_msr(&tasks, scene, c.compensate_tau_msr, file)?;
    Ok(ControllerConfig {
        controller: c.kind(tasks.len(), file)?,
        tasks,
        rank_tolerance: c.rank_tolerance,
        compensate_tau_msr,
        implicit_damping_dt: c.implicit_damping.then_some(scene.engine.dt),
        compensate_joint_losses: c.compensate_joint_losses,
    })
}

/// The driver path of every obstacle (periodic when it has a `period`).
fn obstacle_paths(scene: &SceneFile, file: &str) -> Result<Vec<KeyframePath>, SceneError> {
    let mut paths = Vec::with_capacity(scene.obstacles.len());
    for (i, o) in scene.obstacles.iter().enumerate() {
        let path = KeyframePath::new(&o.path, file, &format!("obstacles[{i}].path"))?;
        paths.push(match o.period {
            Some(p) => path.with_period(p, &o.path, file, &format!("obstacles[{i}].period"))?,
            None => path,
        });
    }
    Ok(paths)
}

/// The ideal contact needs an obstacle (the named one must exist) and a robot point on a
/// link of the URDF.
fn check_contact(scene: &SceneFile, model: &RobotModel, file: &str) -> Result<(), SceneError> {
    if scene.contact.model != ContactModel::Ideal {
        return Ok(());
    }
    if scene.obstacles.is_empty() {
        return Err(SceneError::field(
            file,
            "contact.model",
            "the ideal contact needs an obstacle",
        ));
    }
    if model.frame_id(&scene.contact.point.frame).is_none() {
        return Err(SceneError::field(
            file,
            "contact.point.frame",
            format!("no frame (link) named '{}'", scene.contact.point.frame),
        ));
    }
    if let Some(o) = &scene.contact.obstacle {
        if !scene.obstacles.iter().any(|x| &x.name == o) {
            return Err(SceneError::field(
                file,
                "contact.obstacle",
                format!("no obstacle named '{o}'"),
            ));
        }
    }
    Ok(())
}
