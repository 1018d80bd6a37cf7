//! Tasks: each gives its variable `x`, Jacobian `J` (m×n), drift `J̇ q̇` (m), error `e` and
//! command acceleration `ẍ_c` (PD law of Eq. 21). Null-space tasks (Eq. 23, 32–41) get
//! their `J`, drift and command in [`super::nullspace`], since they depend on the tasks above.

use nalgebra::{DMatrix, DVector, Quaternion, Rotation3, UnitQuaternion, Vector3, Vector6};

use super::config::{gain_diagonal, DesiredInertia, Gain, ImpedanceVariant, TaskConfig, TaskKind};
use super::reference::ReferenceBuffers;
use super::ControlError;
use crate::dynamics::{
    point_bias_acceleration, point_jacobian, point_position, point_velocity, Data,
};
use crate::gain::GainSign;
use crate::model::{FrameId, LinkPoint, RobotModel};

/// A task resolved against the model.
#[derive(Clone, Debug)]
pub(crate) enum Spec {
    Position {
        point: LinkPoint,
    },
    Orientation {
        frame: FrameId,
    },
    Pose {
        point: LinkPoint,
        frame: FrameId,
    },
    Joints {
        /// The task's joints (0-based).
        joints: Vec<usize>,
    },
    Configuration,
    NullSpaceVelocity,
    Impedance(Impedance),
    Avoidance(Box<super::avoidance::Avoidance>),
}

/// The gains of a null-space impedance (Eq. 32, 36, 39, 41), resolved.
#[derive(Clone, Debug)]
pub(crate) struct Impedance {
    pub variant: ImpedanceVariant,
    /// `M_d` diagonal (n), or `None` for `M_d = M`.
    pub md: Option<DVector<f64>>,
    /// `B_d` (n, or 1 / n − r for Eq. 41, sized at construction of the minimal basis).
    pub bd: DVector<f64>,
    /// `K_d` (n).
    pub kd: DVector<f64>,
    /// Eq. (41): pivot joints (0-based), if given.
    pub pivot: Option<Vec<usize>>,
}

/// The description of one task of the stack: kind, point or joints, gains. Built once by
/// [`Controller::new`](super::Controller::new) and never written by a step (the model side
/// of a task, as Pinocchio's `JointModel`).
#[derive(Clone, Debug)]
pub struct TaskModel {
    /// Name from the configuration.
    pub name: String,
    /// Its priority level `k` (0 = highest).
    pub priority: usize,
    pub(crate) spec: Spec,
    /// Rows `m` of the task.
    pub m: usize,
    /// `K_P` or `K` (m), zero for impedance tasks.
    pub(crate) kp: DVector<f64>,
    /// `K_D` (m).
    pub(crate) kd: DVector<f64>,
    /// Whether the step fills `J̇` (a null-space task below reads it).
    pub(crate) need_jdot: bool,
}

/// The per-step workspace of one task (the data side, as Pinocchio's `JointData`): its
/// reference, `J`, drift, error, command, projector, all sized at construction.
#[derive(Clone, Debug)]
pub struct TaskData {
    /// Desired values, set by [`Controller::set_reference`](super::Controller::set_reference).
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
    /// An avoidance task's pair geometry, activations and buffers.
    pub(crate) avoidance: Option<super::avoidance::AvoidanceData>,
}

impl TaskModel {
    /// Resolves task `index` of a configuration against `model`: frame, joints, gains.
    pub(crate) fn new(
        model: &RobotModel,
        index: usize,
        cfg: &TaskConfig,
    ) -> Result<Self, ControlError> {
        let n = model.nv();
        let field = |name: &str| format!("tasks[{index}].{name}");
        let zero = Gain::Scalar(0.0);
        let (spec, kp, kd, kp_name) = match &cfg.kind {
            TaskKind::NullSpaceImpedance {
                variant,
                md,
                bd,
                kd,
                pivot,
            } => {
                let imp = impedance(model, index, *variant, md, bd, kd, pivot.as_deref())?;
                return Ok(Self::with(cfg, index, Spec::Impedance(imp), n, n));
            }
            TaskKind::NullSpaceVelocity { k } => (Spec::NullSpaceVelocity, k, &zero, "k"),
            TaskKind::Avoidance {
                links,
                obstacles,
                activation,
                safety,
                kp,
                kd,
                damping,
            } => {
                let damping = damping.unwrap_or(super::avoidance::DEFAULT_AVOIDANCE_DAMPING);
                let gains = [*activation, *safety, *kp, *kd, damping];
                let av = super::avoidance::Avoidance::new(model, index, links, obstacles, gains)?;
                let m = av.rows();
                return Ok(Self::with(cfg, index, Spec::Avoidance(Box::new(av)), m, n));
            }
            TaskKind::Position { kp, kd, .. }
            | TaskKind::Orientation { kp, kd, .. }
            | TaskKind::Pose { kp, kd, .. }
            | TaskKind::Joints { kp, kd, .. }
            | TaskKind::Configuration { kp, kd } => {
                (pd_spec(model, index, &cfg.kind)?, kp, kd, "kp")
            }
        };
        let mut task = Self::with(cfg, index, spec, 0, n);
        task.kp = gain_diagonal(kp, task.m, &field(kp_name), GainSign::NonNegative)?;
        task.kd = gain_diagonal(kd, task.m, &field("kd"), GainSign::NonNegative)?;
        Ok(task)
    }

    /// A task of `spec` with zero gains; `m = 0` takes the rows from the spec.
    fn with(cfg: &TaskConfig, priority: usize, spec: Spec, m: usize, n: usize) -> Self {
        let m = match &spec {
            Spec::Position { .. } | Spec::Orientation { .. } => 3,
            Spec::Pose { .. } => 6,
            Spec::Joints { joints } => joints.len(),
            Spec::Configuration | Spec::NullSpaceVelocity => n,
            Spec::Impedance(_) | Spec::Avoidance(_) => m,
        };
        Self {
            name: cfg.name.clone(),
            priority,
            spec,
            m,
            kp: DVector::zeros(m),
            kd: DVector::zeros(m),
            need_jdot: false,
        }
    }

    /// Length of the reference value `x_d`: 4 for a quaternion, 7 for a pose, else m.
    pub fn reference_len(&self) -> usize {
        match self.spec {
            Spec::Orientation { .. } => 4,
            Spec::Pose { .. } => 7,
            _ => self.m,
        }
    }

    /// The [`Reference`](super::Reference) variant this task takes, by its
    /// [`kind`](super::Reference::kind) name (`"position"`, `"joints"`, ...).
    pub fn reference_kind(&self) -> &'static str {
        super::reference::expected_kind(&self.spec)
    }

    /// Whether this is a null-space task (Eq. 23, 32–41) evaluated by the priority stage.
    pub(crate) fn is_null_space(&self) -> bool {
        matches!(self.spec, Spec::NullSpaceVelocity | Spec::Impedance(_))
    }

    /// The null-space impedance of this task, if it is one.
    pub(crate) fn impedance(&self) -> Option<&Impedance> {
        match &self.spec {
            Spec::Impedance(imp) => Some(imp),
            _ => None,
        }
    }
}

/// The spec of a PD task (position, orientation, pose, joints, configuration).
fn pd_spec(model: &RobotModel, index: usize, kind: &TaskKind) -> Result<Spec, ControlError> {
    let frame = |name: &str| {
        model
            .frame_id(name)
            .ok_or_else(|| ControlError::UnknownFrame {
                task: index,
                frame: name.to_string(),
            })
    };
    Ok(match kind {
        TaskKind::Position {
            frame: f, offset, ..
        } => Spec::Position {
            point: model.frame_point(frame(f)?, Vector3::from(*offset)),
        },
        TaskKind::Orientation { frame: f, .. } => Spec::Orientation { frame: frame(f)? },
        TaskKind::Pose {
            frame: f, offset, ..
        } => {
            let fid = frame(f)?;
            let point = model.frame_point(fid, Vector3::from(*offset));
            Spec::Pose { point, frame: fid }
        }
        TaskKind::Joints { joints, .. } => {
            if joints.is_empty() {
                return Err(ControlError::NoJoints { task: index });
            }
            Spec::Joints {
                joints: joint_indices(model.nv(), index, joints)?,
            }
        }
        _ => Spec::Configuration,
    })
}

/// Checks 0-based joint numbers against `n`.
fn joint_indices(n: usize, task: usize, joints: &[usize]) -> Result<Vec<usize>, ControlError> {
    match joints.iter().find(|&&j| j >= n) {
        Some(&joint) => Err(ControlError::BadJoint { task, joint, n }),
        None => Ok(joints.to_vec()),
    }
}

/// The gains of a null-space impedance: `M_d` (`None` for `M`), `B_d`, `K_d`, the pivot.
fn impedance(
    model: &RobotModel,
    index: usize,
    variant: ImpedanceVariant,
    md: &DesiredInertia,
    bd: &Gain,
    kd: &Gain,
    pivot: Option<&[usize]>,
) -> Result<Impedance, ControlError> {
    let n = model.nv();
    let field = |name: &str| format!("tasks[{index}].{name}");
    let md = match (variant, md) {
        (ImpedanceVariant::Eq39 | ImpedanceVariant::Eq41, _) | (_, DesiredInertia::Model) => None,
        (_, DesiredInertia::Diagonal(g)) => {
            Some(gain_diagonal(g, n, &field("md"), GainSign::Positive)?)
        }
    };
    // B_d of Eq. (41) is sized at the first step (n − r); keep the raw gain here.
    let bd = match (variant, bd) {
        (ImpedanceVariant::Eq41, Gain::Diagonal(v)) => DVector::from_vec(v.clone()),
        (ImpedanceVariant::Eq41, Gain::Scalar(s)) => DVector::from_element(1, *s),
        (_, g) => gain_diagonal(g, n, &field("bd"), GainSign::NonNegative)?,
    };
    if bd.iter().any(|b| !b.is_finite() || *b < 0.0) {
        return Err(ControlError::Field {
            field: field("bd"),
            message: "must be finite and non-negative".into(),
        });
    }
    Ok(Impedance {
        variant,
        md,
        bd,
        kd: gain_diagonal(kd, n, &field("kd"), GainSign::NonNegative)?,
        pivot: pivot.map(|p| joint_indices(n, index, p)).transpose()?,
    })
}

impl TaskData {
    /// Zeroed buffers for `task` on `n` joints.
    pub(crate) fn new(task: &TaskModel, n: usize) -> Self {
        let m = task.m;
        Self {
            reference: ReferenceBuffers::new(task),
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
            avoidance: matches!(task.spec, Spec::Avoidance(_))
                .then(|| super::avoidance::AvoidanceData::new(m, n)),
        }
    }

    /// An avoidance task's workspace: the pairs' geometry, activations `h` and `ḋ`.
    pub fn avoidance(&self) -> Option<&super::avoidance::AvoidanceData> {
        self.avoidance.as_ref()
    }

    /// The reference as the step reads it (the last one set).
    pub fn reference(&self) -> &ReferenceBuffers {
        &self.reference
    }

    /// `ẍ_c = ẍ_d + K_D (ẋ_d − ẋ) + K_P e`, Eq. (21), for the rows of `xdot`.
    fn pd_command(&mut self, task: &TaskModel, xdot: &[f64]) {
        for (i, &v) in xdot.iter().enumerate() {
            self.command[i] = self.reference.a[i]
                + task.kd[i] * (self.reference.v[i] - v)
                + task.kp[i] * self.error[i];
        }
    }
}

/// Fills `J`, drift, error, command (and `J̇` if needed) of a PD task at the state in `data`
/// (FK and its derivatives done). `j6` is a 6×n scratch. Null-space tasks are left to the
/// priority stage.
pub(crate) fn evaluate(
    task: &TaskModel,
    td: &mut TaskData,
    model: &RobotModel,
    data: &Data,
    q: &DVector<f64>,
    qd: &DVector<f64>,
    j6: &mut DMatrix<f64>,
) -> Result<(), ControlError> {
    match &task.spec {
        Spec::Position { point } => {
            let x_d = Vector3::from_column_slice(td.reference.x.as_slice());
            td.error.copy_from(&(x_d - point_position(data, point)));
            evaluate_point(task, td, model, data, point, 0..3, j6);
        }
        Spec::Orientation { frame } => {
            let point = model.frame_point(*frame, Vector3::zeros());
            let qe = orientation_error(data, *frame, td.reference.x.as_slice())?;
            td.set_quaternion_error(qe, 0);
            evaluate_point(task, td, model, data, &point, 3..6, j6);
        }
        Spec::Pose { point, frame } => {
            let r = td.reference.x.as_slice();
            let e = Vector3::new(r[0], r[1], r[2]) - point_position(data, point);
            let qe = orientation_error(data, *frame, &r[3..7])?;
            td.error.fixed_rows_mut::<3>(0).copy_from(&e);
            td.set_quaternion_error(qe, 3);
            evaluate_point(task, td, model, data, point, 0..6, j6);
        }
        Spec::Joints { joints } => evaluate_joints(task, td, joints.iter().copied(), q, qd),
        Spec::Configuration => evaluate_joints(task, td, 0..task.m, q, qd),
        Spec::Avoidance(av) => super::avoidance::evaluate(av, td, model, data, j6)?,
        Spec::NullSpaceVelocity | Spec::Impedance(_) => {}
    }
    Ok(())
}

/// `J`, drift, command (Eq. 21) and `J̇` of a point task: `rows` of its 6×n Jacobian (0..3
/// linear, 3..6 angular, 0..6 both); the error `e` is already set.
fn evaluate_point(
    task: &TaskModel,
    td: &mut TaskData,
    model: &RobotModel,
    data: &Data,
    point: &LinkPoint,
    rows: std::ops::Range<usize>,
    j6: &mut DMatrix<f64>,
) {
    let (first, m) = (rows.start, rows.len());
    point_jacobian(model, data, point, j6);
    td.j.copy_from(&j6.rows(first, m));
    let b: Vector6<f64> = point_bias_acceleration(data, point);
    td.bias.copy_from(&b.rows(first, m));
    let v: Vector6<f64> = point_velocity(data, point);
    td.pd_command(task, &v.as_slice()[rows]);
    if task.need_jdot {
        point_jacobian_derivative(model, data, point, j6);
        td.jdot.copy_from(&j6.rows(first, m));
    }
}

/// Joint tasks: `J` selects `joints`, no drift, `e = q_d − q`, Eq. (21) per row.
fn evaluate_joints(
    task: &TaskModel,
    td: &mut TaskData,
    joints: impl Iterator<Item = usize>,
    q: &DVector<f64>,
    qd: &DVector<f64>,
) {
    td.j.fill(0.0);
    td.bias.fill(0.0);
    let r = &td.reference;
    for (row, i) in joints.enumerate() {
        td.j[(row, i)] = 1.0;
        td.error[row] = r.x[row] - q[i];
        td.command[row] =
            r.a[row] + task.kd[row] * (r.v[row] - qd[i]) + task.kp[row] * td.error[row];
    }
}

impl TaskData {
    /// Stores the quaternion error and its vector part in the error rows from `first`.
    fn set_quaternion_error(&mut self, qe: UnitQuaternion<f64>, first: usize) {
        self.quaternion_error = [qe.w, qe.i, qe.j, qe.k];
        self.error.fixed_rows_mut::<3>(first).copy_from(&qe.imag());
    }
}

/// Orientation error `Q_d Q⁻¹` (base frame) as a unit quaternion with `η ≥ 0`; its vector part
/// `ε = η ε_d − η_d ε − ε_d × ε` is the error `e_o` of the PD law.
pub fn orientation_error(
    data: &Data,
    frame: FrameId,
    qd: &[f64],
) -> Result<UnitQuaternion<f64>, ControlError> {
    let raw = Quaternion::new(qd[0], qd[1], qd[2], qd[3]);
    let norm = raw.norm();
    if !(norm.is_finite() && norm > 1e-12) {
        return Err(ControlError::NonFinite(
            "orientation reference (zero or non-finite quaternion)",
        ));
    }
    let desired = UnitQuaternion::new_unchecked(raw / norm);
    let actual =
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(data.of_r[frame]));
    let e = desired * actual.inverse();
    Ok(if e.w < 0.0 {
        UnitQuaternion::new_unchecked(-e.into_inner())
    } else {
        e
    })
}

/// `J̇` (6×n) of a point fixed on a body, rows linear then angular, root frame, at the
/// `q, q̇` of the last `forward_kinematics_derivatives`. For a revolute joint with world
/// axis `z` at `o`: column `[ż × (p − o) + z × (ṗ − ȯ); ż]`, `ż = ω × z`.
/// (An addition of the control module; `J̇ q̇` equals `point_bias_acceleration`.)
pub fn point_jacobian_derivative(
    model: &RobotModel,
    data: &Data,
    point: &LinkPoint,
    jdot: &mut DMatrix<f64>,
) {
    let p = point_position(data, point);
    let pv = point_velocity(data, point);
    let pdot = Vector3::new(pv[0], pv[1], pv[2]);
    jdot.fill(0.0);
    for (k, joint) in model.joints.iter().enumerate().take(point.body) {
        let i = k + 1;
        let z = data.o_r[i] * joint.axis.into_inner();
        let zdot = data.ow[i].cross(&z);
        let (lin, ang) =
            joint.point_motion_rate((&z, &zdot), (&data.o_p[i], &data.ov[i]), (&p, &pdot));
        jdot.fixed_view_mut::<3, 1>(0, k).copy_from(&lin);
        jdot.fixed_view_mut::<3, 1>(3, k).copy_from(&ang);
    }
}
