//! Tasks: each gives its variable `x`, Jacobian `J` (m×n), drift `J̇ q̇` (m), error `e` and
//! command acceleration `ẍ_c` (PD law of Eq. 21). Null-space tasks (Eq. 23, 32–41) get
//! their `J`, drift and command in [`super::nullspace`], since they depend on the tasks above.

use nalgebra::{DMatrix, DVector, Quaternion, Rotation3, UnitQuaternion, Vector3, Vector6};

use super::config::{gain_diagonal, DesiredInertia, Gain, ImpedanceVariant, TaskConfig, TaskKind};
use super::ControlError;
use crate::dynamics::{
    point_bias_acceleration, point_jacobian, point_position, point_velocity, Data,
};
use crate::gain::GainSign;
use crate::model::{FrameId, LinkPoint, RobotModel};

/// The desired values of a task, set by the caller before each step.
///
/// | task | `x` | `v` | `a` |
/// |---|---|---|---|
/// | position | `p_d` (3) | `ṗ_d` (3) | `p̈_d` (3) |
/// | orientation | `(w, x, y, z)` of `Q_d` (4) | `ω_d` (3) | `ω̇_d` (3) |
/// | pose | `(p_d, w, x, y, z)` (7) | `(ṗ_d, ω_d)` (6) | `(p̈_d, ω̇_d)` (6) |
/// | joints | `q_d` of those joints | `q̇_d` | `q̈_d` |
/// | configuration, null-space impedance | `q_d` (n) | `q̇_d` (n) | `q̈_d` (n) |
/// | null-space velocity (Eq. 23) | `ξ` (n) | `ξ̇` (n) | unused (n) |
#[derive(Clone, Debug)]
pub struct Reference {
    /// Desired value `x_d`.
    pub x: DVector<f64>,
    /// Desired velocity `ẋ_d`.
    pub v: DVector<f64>,
    /// Desired acceleration `ẍ_d`.
    pub a: DVector<f64>,
}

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
        joints: Vec<usize>,
    },
    Configuration,
    NullSpaceVelocity,
    Impedance {
        variant: ImpedanceVariant,
        /// `M_d` diagonal (n), or `None` for `M_d = M`.
        md: Option<DVector<f64>>,
        /// `B_d` (n, or n − r for Eq. 41).
        bd: DVector<f64>,
        /// `K_d` (n).
        kd: DVector<f64>,
        /// Eq. (41): pivot joints (0-based), if given.
        pivot: Option<Vec<usize>>,
    },
}

/// The state of one task in the stack, recomputed every step (buffers allocated once).
#[derive(Clone, Debug)]
pub struct TaskState {
    /// Name from the configuration.
    pub name: String,
    pub(crate) spec: Spec,
    /// Rows `m` of the task.
    pub m: usize,
    /// `K_P` or `K` (m), zero for impedance tasks.
    pub(crate) kp: DVector<f64>,
    /// `K_D` (m).
    pub(crate) kd: DVector<f64>,
    /// Desired values, set by the caller.
    pub reference: Reference,
    /// Task Jacobian `J_k` (m×n).
    pub j: DMatrix<f64>,
    /// `J̇_k` (m×n), filled only when a null-space task below needs it.
    pub jdot: DMatrix<f64>,
    pub(crate) need_jdot: bool,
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
}

impl TaskState {
    pub(crate) fn new(
        model: &RobotModel,
        index: usize,
        cfg: &TaskConfig,
    ) -> Result<Self, ControlError> {
        let n = model.nv();
        let frame = |name: &str| {
            model
                .frame_id(name)
                .ok_or_else(|| ControlError::UnknownFrame {
                    task: index,
                    frame: name.to_string(),
                })
        };
        let label = |what: &str| format!("task {index} {what}");
        let field = |name: &str| format!("tasks[{index}].{name}");
        let (spec, m, rdim, kp, kd): (Spec, usize, usize, &Gain, &Gain);
        let zero = Gain::Scalar(0.0);
        match &cfg.kind {
            TaskKind::Position {
                frame: f,
                offset,
                kp: p,
                kd: d,
            } => {
                let point = model.frame_point(frame(f)?, Vector3::from(*offset));
                (spec, m, rdim, kp, kd) = (Spec::Position { point }, 3, 3, p, d);
            }
            TaskKind::Orientation {
                frame: f,
                kp: p,
                kd: d,
            } => {
                (spec, m, rdim, kp, kd) = (Spec::Orientation { frame: frame(f)? }, 3, 4, p, d);
            }
            TaskKind::Pose {
                frame: f,
                offset,
                kp: p,
                kd: d,
            } => {
                let fid = frame(f)?;
                let point = model.frame_point(fid, Vector3::from(*offset));
                (spec, m, rdim, kp, kd) = (Spec::Pose { point, frame: fid }, 6, 7, p, d);
            }
            TaskKind::Joints {
                joints,
                kp: p,
                kd: d,
            } => {
                if joints.is_empty() {
                    return Err(ControlError::BadParameter(label("lists no joint")));
                }
                let mut idx = Vec::with_capacity(joints.len());
                for &jn in joints {
                    if jn == 0 || jn > n {
                        return Err(ControlError::BadJoint {
                            task: index,
                            joint: jn,
                            n,
                        });
                    }
                    idx.push(jn - 1);
                }
                let len = idx.len();
                (spec, m, rdim, kp, kd) = (Spec::Joints { joints: idx }, len, len, p, d);
            }
            TaskKind::Configuration { kp: p, kd: d } => {
                (spec, m, rdim, kp, kd) = (Spec::Configuration, n, n, p, d);
            }
            TaskKind::NullSpaceVelocity { k } => {
                (spec, m, rdim, kp, kd) = (Spec::NullSpaceVelocity, n, n, k, &zero);
            }
            TaskKind::NullSpaceImpedance {
                variant,
                md,
                bd,
                kd: stiff,
                pivot,
            } => {
                let md = match (variant, md) {
                    (ImpedanceVariant::Eq39 | ImpedanceVariant::Eq41, _)
                    | (_, DesiredInertia::Model) => None,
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
                let kdv = gain_diagonal(stiff, n, &field("kd"), GainSign::NonNegative)?;
                let pivot = match pivot {
                    None => None,
                    Some(p) => {
                        let mut v = Vec::with_capacity(p.len());
                        for &jn in p {
                            if jn == 0 || jn > n {
                                return Err(ControlError::BadJoint {
                                    task: index,
                                    joint: jn,
                                    n,
                                });
                            }
                            v.push(jn - 1);
                        }
                        Some(v)
                    }
                };
                (spec, m, rdim) = (
                    Spec::Impedance {
                        variant: *variant,
                        md,
                        bd,
                        kd: kdv,
                        pivot,
                    },
                    n,
                    n,
                );
                return Ok(Self::with(
                    cfg,
                    spec,
                    m,
                    rdim,
                    n,
                    &DVector::zeros(m),
                    &DVector::zeros(m),
                ));
            }
        }
        let kp_name = match cfg.kind {
            TaskKind::NullSpaceVelocity { .. } => "k",
            _ => "kp",
        };
        let kp = gain_diagonal(kp, m, &field(kp_name), GainSign::NonNegative)?;
        let kd = gain_diagonal(kd, m, &field("kd"), GainSign::NonNegative)?;
        Ok(Self::with(cfg, spec, m, rdim, n, &kp, &kd))
    }

    fn with(
        cfg: &TaskConfig,
        spec: Spec,
        m: usize,
        rdim: usize,
        n: usize,
        kp: &DVector<f64>,
        kd: &DVector<f64>,
    ) -> Self {
        let mut x = DVector::zeros(rdim);
        match spec {
            Spec::Orientation { .. } => x[0] = 1.0,
            Spec::Pose { .. } => x[3] = 1.0,
            _ => {}
        }
        Self {
            name: cfg.name.clone(),
            spec,
            m,
            kp: kp.clone(),
            kd: kd.clone(),
            reference: Reference {
                x,
                v: DVector::zeros(m),
                a: DVector::zeros(m),
            },
            j: DMatrix::zeros(m, n),
            jdot: DMatrix::zeros(m, n),
            need_jdot: false,
            bias: DVector::zeros(m),
            error: DVector::zeros(m),
            command: DVector::zeros(m),
            quaternion_error: [1.0, 0.0, 0.0, 0.0],
            projector: DMatrix::identity(n, n),
            sigma: 0.0,
            lambda: 0.0,
            qdd: DVector::zeros(n),
        }
    }

    /// Whether this is a null-space task (Eq. 23, 32–41) evaluated by the priority stage.
    pub(crate) fn is_null_space(&self) -> bool {
        matches!(self.spec, Spec::NullSpaceVelocity | Spec::Impedance { .. })
    }

    /// Fills `j`, `bias`, `error`, `command` (and `jdot` if needed) of a PD task at the
    /// state in `data` (FK and its derivatives done). `j6` is a 6×n scratch.
    pub(crate) fn evaluate(
        &mut self,
        model: &RobotModel,
        data: &Data,
        q: &DVector<f64>,
        qd: &DVector<f64>,
        j6: &mut DMatrix<f64>,
    ) -> Result<(), ControlError> {
        match &self.spec {
            Spec::Position { point } => {
                let point = *point;
                point_jacobian(model, data, &point, j6);
                self.j.copy_from(&j6.rows(0, 3));
                let b = point_bias_acceleration(data, &point);
                self.bias.copy_from(&b.fixed_rows::<3>(0));
                let e = Vector3::from_column_slice(self.reference.x.as_slice())
                    - point_position(data, &point);
                self.error.copy_from(&e);
                let v = point_velocity(data, &point);
                self.pd_command(v.fixed_rows::<3>(0).as_slice(), 0);
                if self.need_jdot {
                    point_jacobian_derivative(model, data, &point, j6);
                    self.jdot.copy_from(&j6.rows(0, 3));
                }
            }
            Spec::Orientation { frame } => {
                let point = model.frame_point(*frame, Vector3::zeros());
                point_jacobian(model, data, &point, j6);
                self.j.copy_from(&j6.rows(3, 3));
                let b = point_bias_acceleration(data, &point);
                self.bias.copy_from(&b.fixed_rows::<3>(3));
                let qe = orientation_error(data, *frame, self.reference.x.as_slice())?;
                self.quaternion_error = [qe.w, qe.i, qe.j, qe.k];
                self.error.copy_from(&qe.imag());
                let v = point_velocity(data, &point);
                self.pd_command(v.fixed_rows::<3>(3).as_slice(), 0);
                if self.need_jdot {
                    point_jacobian_derivative(model, data, &point, j6);
                    self.jdot.copy_from(&j6.rows(3, 3));
                }
            }
            Spec::Pose { point, frame } => {
                let (point, frame) = (*point, *frame);
                point_jacobian(model, data, &point, j6);
                self.j.copy_from(j6);
                let b = point_bias_acceleration(data, &point);
                self.bias.copy_from(&b);
                let r = self.reference.x.as_slice();
                let e = Vector3::new(r[0], r[1], r[2]) - point_position(data, &point);
                let qe = orientation_error(data, frame, &r[3..7])?;
                self.quaternion_error = [qe.w, qe.i, qe.j, qe.k];
                let ev = qe.imag();
                self.error
                    .copy_from(&Vector6::new(e.x, e.y, e.z, ev.x, ev.y, ev.z));
                let v = point_velocity(data, &point);
                self.pd_command(v.as_slice(), 0);
                if self.need_jdot {
                    point_jacobian_derivative(model, data, &point, j6);
                    self.jdot.copy_from(j6);
                }
            }
            Spec::Joints { joints } => {
                self.j.fill(0.0);
                self.bias.fill(0.0);
                for (r, &i) in joints.iter().enumerate() {
                    self.j[(r, i)] = 1.0;
                    self.error[r] = self.reference.x[r] - q[i];
                    self.command[r] = self.reference.a[r]
                        + self.kd[r] * (self.reference.v[r] - qd[i])
                        + self.kp[r] * self.error[r];
                }
            }
            Spec::Configuration => {
                self.j.fill_with_identity();
                self.bias.fill(0.0);
                for i in 0..self.m {
                    self.error[i] = self.reference.x[i] - q[i];
                    self.command[i] = self.reference.a[i]
                        + self.kd[i] * (self.reference.v[i] - qd[i])
                        + self.kp[i] * self.error[i];
                }
            }
            Spec::NullSpaceVelocity | Spec::Impedance { .. } => {}
        }
        Ok(())
    }

    /// `ẍ_c = ẍ_d + K_D (ẋ_d − ẋ) + K_P e`, Eq. (21), rows from `first`.
    fn pd_command(&mut self, xdot: &[f64], first: usize) {
        for (r, &v) in xdot.iter().enumerate() {
            let i = first + r;
            self.command[i] = self.reference.a[i]
                + self.kd[i] * (self.reference.v[i] - v)
                + self.kp[i] * self.error[i];
        }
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
