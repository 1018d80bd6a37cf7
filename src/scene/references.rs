//! The references of a run: each task's desired value built from its configuration where
//! the robot starts, and evaluated into the controller every step.

use nalgebra::{Rotation3, UnitQuaternion, Vector3, Vector6};

use super::loaded::{ReferenceConfig, Scene};
use super::run_error::{setup_cause, Cause, RunError};
use crate::control::{Controller, Reference as TaskReference, TaskKind};
use crate::dynamics::Data;
use crate::trajectory::{
    JointTrajectory, OrientationTrajectory, PointTrajectory, Progress, ProgressSegment,
};

/// The built references of a run's tasks, and what the record compares the tool with.
pub(super) struct References {
    /// One per task, in priority order.
    refs: Vec<Reference>,
    /// The tool's desired orientation for the (η, ε) columns.
    pub(super) orientation: OrientationTrajectory,
    /// The frame of the tool point of the `ee_*` columns.
    pub(super) tool_frame: usize,
}

impl References {
    /// The references of `scene`'s tasks, starting from the pose at `q0`.
    pub(super) fn new(scene: &Scene) -> Result<Self, RunError> {
        let mut data0 = Data::new(&scene.model);
        crate::dynamics::forward_kinematics(&scene.model, &mut data0, &scene.q0);
        let refs = build_references(scene, &data0)?;
        let tool_frame = tool_frame(scene);
        let orientation = orientation_reference(&refs, &data0, tool_frame);
        Ok(Self {
            refs,
            orientation,
            tool_frame,
        })
    }

    /// Sets every task's reference at `t`; returns the desired tool position of the first
    /// point reference. With `progress` (speed and separation monitoring: the period that
    /// led to `t` and the progress at `t`) every time-parameterized reference is evaluated
    /// at its progress ([`Progress`]); without, at `t`.
    pub(super) fn set(
        &mut self,
        t: f64,
        progress: Option<(ProgressSegment, Progress)>,
        model: &crate::model::RobotModel,
        controller: &mut Controller,
    ) -> Result<Option<Vector3<f64>>, Cause> {
        let mut ee_d = None;
        for (i, r) in self.refs.iter_mut().enumerate() {
            r.apply(i, (t, progress), model, controller, &mut ee_d)?;
        }
        Ok(ee_d)
    }
}

/// The frame of the tool point of the trace's `ee_*` columns: the first position or pose
/// task's frame, else the model's tip.
fn tool_frame(scene: &Scene) -> usize {
    let model = &scene.model;
    scene
        .controller
        .tasks
        .iter()
        .find_map(|t| match &t.kind {
            TaskKind::Position { frame, .. } | TaskKind::Pose { frame, .. } => {
                model.frame_id(frame)
            }
            _ => None,
        })
        .unwrap_or(model.tip)
}

/// The built reference of every task, from where the robot starts (`data0`: the kinematics
/// at `q0`).
fn build_references(scene: &Scene, data0: &Data) -> Result<Vec<Reference>, RunError> {
    let mut refs = Vec::with_capacity(scene.references.len());
    for (k, (r, t)) in scene
        .references
        .iter()
        .zip(&scene.controller.tasks)
        .enumerate()
    {
        refs.push(build_reference(scene, data0, k, r, &t.kind)?);
    }
    Ok(refs)
}

/// The tool's desired orientation for the (η, ε) columns: the first orientation or pose
/// task's, else the orientation a CLIK joint trajectory follows, else the start orientation.
fn orientation_reference(
    refs: &[Reference],
    data0: &Data,
    tool_frame: usize,
) -> OrientationTrajectory {
    refs.iter()
        .find_map(|r| match r {
            Reference::Orientation(o) | Reference::Pose(_, o) => Some(*o),
            _ => None,
        })
        .or_else(|| {
            refs.iter().find_map(|r| match r {
                Reference::Joint(j) => j.clik_orientation(),
                _ => None,
            })
        })
        .unwrap_or(OrientationTrajectory::Constant(
            Rotation3::from_matrix_unchecked(data0.of_r[tool_frame]),
        ))
}

/// Where a task of `kind` starts (`data0`: the kinematics at `q0`): its point and its
/// frame's orientation (the tip's for tasks without a frame).
fn task_start(
    model: &crate::model::RobotModel,
    data0: &Data,
    kind: &TaskKind,
) -> (Vector3<f64>, Rotation3<f64>) {
    let frame = match kind {
        TaskKind::Position { frame, .. }
        | TaskKind::Pose { frame, .. }
        | TaskKind::Orientation { frame, .. } => model.frame_id(frame).unwrap_or(model.tip),
        _ => model.tip,
    };
    let offset = match kind {
        TaskKind::Position { offset, .. } | TaskKind::Pose { offset, .. } => Vector3::from(*offset),
        _ => Vector3::zeros(),
    };
    let start_p = crate::dynamics::point_position(data0, &model.frame_point(frame, offset));
    (start_p, Rotation3::from_matrix_unchecked(data0.of_r[frame]))
}

/// The built reference of task `k` (of `kind`) from its configuration `r`.
fn build_reference(
    scene: &Scene,
    data0: &Data,
    k: usize,
    r: &ReferenceConfig,
    kind: &TaskKind,
) -> Result<Reference, RunError> {
    let (model, n) = (&scene.model, scene.model.nv());
    let field = format!("tasks[{k}].reference");
    let (start_p, start_r) = task_start(model, data0, kind);
    let built = match r {
        ReferenceConfig::Point(c) => Reference::Point(
            c.build(&field, start_p)
                .map_err(|e| setup_cause(scene, "", e))?,
        ),
        ReferenceConfig::Orientation(c) => Reference::Orientation(
            c.build(&field, start_r)
                .map_err(|e| setup_cause(scene, "", e))?,
        ),
        ReferenceConfig::Pose(p, o) => Reference::Pose(
            p.build(&format!("{field}.position"), start_p)
                .map_err(|e| setup_cause(scene, "", e))?,
            o.build(&format!("{field}.orientation"), start_r)
                .map_err(|e| setup_cause(scene, "", e))?,
        ),
        ReferenceConfig::Joints(v) => {
            let joints = match kind {
                TaskKind::Joints { joints, .. } => joints.clone(),
                _ => Vec::new(),
            };
            let q = match v {
                Some(v) => v.clone(),
                None => joints.iter().map(|&j| scene.q0[j]).collect(),
            };
            Reference::Joints(q)
        }
        ReferenceConfig::Joint(c) => Reference::Joint(Box::new(
            c.build(&field, model, &scene.q0, 0.0)
                .map_err(|e| setup_cause(scene, "", e))?,
        )),
        ReferenceConfig::Zero => Reference::Zero(vec![0.0; n]),
        ReferenceConfig::None => Reference::None,
    };
    Ok(built)
}

/// A built reference, evaluated each step.
enum Reference {
    Point(PointTrajectory),
    Orientation(OrientationTrajectory),
    Pose(PointTrajectory, OrientationTrajectory),
    Joints(Vec<f64>),
    Joint(Box<JointTrajectory>),
    Zero(Vec<f64>),
    /// A task without reference (avoidance).
    None,
}

impl Reference {
    /// Sets task `k`'s reference at `t`; the first point reference gives the desired tool
    /// position `ee_d`.
    fn apply(
        &mut self,
        k: usize,
        (t, progress): (f64, Option<(ProgressSegment, Progress)>),
        model: &crate::model::RobotModel,
        controller: &mut Controller,
        ee_d: &mut Option<Vector3<f64>>,
    ) -> Result<(), Cause> {
        let now = progress.map(|(_, now)| now);
        let point = |p: &PointTrajectory| now.map_or_else(|| p.eval(t), |n| n.point(p));
        let orientation =
            |o: &OrientationTrajectory| now.map_or_else(|| o.eval(t), |n| n.orientation(o));
        let reference = match self {
            Reference::Point(p) => {
                let s = point(p);
                ee_d.get_or_insert(s.x);
                TaskReference::Position {
                    p: s.x,
                    v: s.dx,
                    a: s.ddx,
                }
            }
            Reference::Orientation(o) => {
                let s = orientation(o);
                TaskReference::Orientation {
                    q: UnitQuaternion::from_rotation_matrix(&s.r),
                    w: s.w,
                    dw: s.dw,
                }
            }
            Reference::Pose(p, o) => {
                let (a, b) = (point(p), orientation(o));
                ee_d.get_or_insert(a.x);
                TaskReference::Pose {
                    p: a.x,
                    q: UnitQuaternion::from_rotation_matrix(&b.r),
                    v: Vector6::new(a.dx[0], a.dx[1], a.dx[2], b.w[0], b.w[1], b.w[2]),
                    a: Vector6::new(a.ddx[0], a.ddx[1], a.ddx[2], b.dw[0], b.dw[1], b.dw[2]),
                }
            }
            Reference::Joints(q) => TaskReference::joints(q),
            Reference::Joint(j) => {
                j.set_progress(progress.map(|(segment, _)| segment));
                j.advance_to(model, t)?;
                TaskReference::Joints {
                    q: j.q().as_slice(),
                    v: Some(j.qd().as_slice()),
                    a: Some(j.qdd().as_slice()),
                }
            }
            Reference::Zero(zero) => TaskReference::NullSpaceVelocity {
                xi: zero,
                xi_dot: None,
            },
            Reference::None => return Ok(()),
        };
        controller.set_reference(k, reference)?;
        Ok(())
    }
}
