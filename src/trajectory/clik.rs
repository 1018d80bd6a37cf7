//! Second-order closed-loop inverse kinematics (CLIK): a joint trajectory `q_d(t)` that
//! tracks a tool task and, in the task's null space, a constant configuration `q_c`
//! (the null-space reference of the paper's Case II, Section 7).
//!
//! With the task Jacobian `J` (`m×n`, `m` = 3 for orientation, 6 for the pose; rows linear
//! then angular, base frame) and `J̇ q̇_d` evaluated at `(q_d, q̇_d)`:
//!
//! ```text
//! q̈_d = J† (ẍ_d − J̇ q̇_d + K_D (ẋ_d − J q̇_d) + K_P e) + N (K_N (q_c − q_d) − D_N q̇_d)
//! N   = I − J† J
//! ```
//!
//! `e = (x_d − p; ε)`: the position error and the vector part `ε` of the unit quaternion of
//! `R_d R(q_d)ᵀ` ([`quaternion_error`], `η ≥ 0`); for orientation `ẋ_d − J q̇_d = ω_d − ω`.
//! `J† = Jᵀ (J Jᵀ + μ² I)⁻¹` with a tiny `μ` (default 1e-6, so `J†` differs from the exact
//! pseudo-inverse by a relative `μ²/σ_min²`), solved with a fixed-size 6×6 Cholesky: the
//! rows a task does not use are zero in `J` and get 1 on the diagonal, so one code path serves
//! both tasks. With `z = K_N (q_c − q_d) − D_N q̇_d` the law is evaluated as
//! `q̈_d = z + Jᵀ (J Jᵀ + μ² I)⁻¹ (ẍ_d − J̇ q̇_d + K_D ė + K_P e − J z)`: one solve, no `J†`.
//!
//! The state `(q_d, q̇_d)` is integrated once per control step ([`Integrator`]: Adams–
//! Bashforth–Moulton 4 by default, RK4, semi-implicit Euler); `q̈_d` is the law at the new
//! state.

use nalgebra::{Cholesky, DMatrix, DVector, Matrix6, Rotation3, Vector3, Vector6};
use serde::Deserialize;

use super::error::{finite_list, non_negative, ClikError, ConfigError};
use super::integrator::{AccelerationLaw, Integration, Integrator, Step};
use super::orientation::{quaternion_error, OrientationTrajectory, OrientationTrajectoryConfig};
use super::point::{PointTrajectory, PointTrajectoryConfig};
use super::progress::{Progress, ProgressSegment};
use crate::dynamics::{forward_kinematics, frame_kinematics, Data, FrameMotion};
use crate::gain::{Gain, GainSign};
use crate::model::{FrameId, RobotModel};

/// The task the CLIK tracks with the tool frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ClikTask {
    /// Orientation only (`m = 3`, the angular rows).
    Orientation(OrientationTrajectory),
    /// Position and orientation (`m = 6`).
    Pose {
        position: PointTrajectory,
        orientation: OrientationTrajectory,
    },
}

/// Gains of the CLIK law, all diagonal.
#[derive(Clone, Debug, PartialEq)]
pub struct ClikGains {
    /// `K_P` on the 6 task rows (linear then angular; unused rows ignored), 1/s².
    pub kp: Vector6<f64>,
    /// `K_D` on the 6 task rows, 1/s.
    pub kd: Vector6<f64>,
    /// `K_N` (n), 1/s².
    pub kn: DVector<f64>,
    /// `D_N` (n), 1/s.
    pub dn: DVector<f64>,
}

/// Configuration of the CLIK generator.
///
/// ```toml
/// posture = [0.0, 0.5, 0.0, -1.2, 0.0, 0.8, 0.0]   # q_c
/// kp = 100.0          # K_P, scalar or one per task row (3 or 6)
/// kd = 20.0           # K_D
/// kn = 16.0           # K_N, scalar or one per joint
/// dn = 8.0            # D_N
/// mu = 1e-6           # damping of J† (tiny)
/// integrator = "abm4" # or "rk4", "semi_implicit_euler"
/// frame = "tool"      # default: the model's tip
/// [task]
/// kind = "orientation"
/// orientation = { kind = "constant" }   # constant R_d = the start orientation
/// ```
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClikConfig {
    /// The task of the tool frame.
    pub task: ClikTaskConfig,
    /// `q_c`, the constant desired configuration of the null-space term (n values, rad).
    pub posture: Vec<f64>,
    /// `K_P` (default 100).
    #[serde(default = "default_kp")]
    pub kp: Gain,
    /// `K_D` (default 20).
    #[serde(default = "default_kd")]
    pub kd: Gain,
    /// `K_N` (default 16).
    #[serde(default = "default_kn")]
    pub kn: Gain,
    /// `D_N` (default 8).
    #[serde(default = "default_dn")]
    pub dn: Gain,
    /// `μ` of `J† = Jᵀ(JJᵀ + μ²I)⁻¹` (default 1e-6), ≥ 0.
    #[serde(default = "default_mu")]
    pub mu: f64,
    /// Integrator (default `abm4`).
    #[serde(default)]
    pub integrator: Integrator,
    /// Name of the tool frame (a URDF link); default the model's tip.
    #[serde(default)]
    pub frame: Option<String>,
}

fn default_kp() -> Gain {
    Gain::Scalar(100.0)
}
fn default_kd() -> Gain {
    Gain::Scalar(20.0)
}
fn default_kn() -> Gain {
    Gain::Scalar(16.0)
}
fn default_dn() -> Gain {
    Gain::Scalar(8.0)
}
fn default_mu() -> f64 {
    1e-6
}

/// The CLIK task in a config file, `kind = "orientation" | "pose"`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, tag = "kind", rename_all = "snake_case")]
pub enum ClikTaskConfig {
    /// `{ kind = "orientation", orientation = { kind = "constant", rotation = [..] } }`.
    Orientation {
        orientation: OrientationTrajectoryConfig,
    },
    /// `{ kind = "pose", position = { kind = "line", .. }, orientation = {..} }`.
    Pose {
        position: PointTrajectoryConfig,
        orientation: OrientationTrajectoryConfig,
    },
}

impl ClikTask {
    /// Number of task rows `m`.
    pub fn dim(&self) -> usize {
        match self {
            ClikTask::Orientation(_) => 3,
            ClikTask::Pose { .. } => 6,
        }
    }

    /// The orientation trajectory of the task.
    pub fn orientation(&self) -> OrientationTrajectory {
        match self {
            ClikTask::Orientation(o) | ClikTask::Pose { orientation: o, .. } => *o,
        }
    }

    /// Whether the task's desired values lose smoothness in `(a, b]`
    /// ([`super::TimeLaw::breaks_in`]).
    pub fn breaks_in(&self, a: f64, b: f64) -> bool {
        match self {
            ClikTask::Orientation(o) => o.breaks_in(a, b),
            ClikTask::Pose {
                position,
                orientation,
            } => position.breaks_in(a, b) || orientation.breaks_in(a, b),
        }
    }

    /// Whether task row `i` (0..6: linear x y z, angular x y z) is used.
    fn row_used(&self, i: usize) -> bool {
        match self {
            ClikTask::Orientation(_) => i >= 3,
            ClikTask::Pose { .. } => true,
        }
    }
}

/// Preallocated buffers of one evaluation of the law.
#[derive(Clone, Debug)]
struct LawWorkspace {
    data: Data,
    /// Tool Jacobian (6×n), unused rows zeroed.
    j: DMatrix<f64>,
    /// `z = K_N (q_c − q) − D_N q̇` (n).
    z: DVector<f64>,
}

/// Constant parameters of the law.
#[derive(Clone, Debug)]
struct Law {
    task: ClikTask,
    frame: FrameId,
    posture: DVector<f64>,
    gains: ClikGains,
    mu2: f64,
    /// The task's progress over the period being integrated (speed and separation
    /// monitoring); `None`: the task is evaluated at `t`.
    progress: Option<ProgressSegment>,
}

/// The task error of the CLIK state: position error `x_d − p` (m, zero for an orientation
/// task) and the quaternion error `(η, ε)` of `R_d R(q_d)ᵀ`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoseError {
    pub position: Vector3<f64>,
    pub eta: f64,
    pub epsilon: Vector3<f64>,
}

impl PoseError {
    /// `max(‖x_d − p‖, ‖ε‖)` over the rows the task uses.
    pub fn norm(&self) -> f64 {
        self.position.norm().max(self.epsilon.norm())
    }
}

/// The second-order CLIK generator: state `(t, q_d, q̇_d)` and `q̈_d` at that state.
#[derive(Clone, Debug)]
pub struct Clik {
    law: Law,
    integration: Integration,
    t: f64,
    q: DVector<f64>,
    qd: DVector<f64>,
    qdd: DVector<f64>,
    error: PoseError,
    ws: LawWorkspace,
}

impl ClikConfig {
    /// Validates and builds a generator starting at `(t0, q0, q̇_d = 0)`. A trajectory field
    /// left out (`from`, `position`, `rotation`) takes the tool pose at `q0`.
    pub fn build(
        &self,
        field: &str,
        model: &RobotModel,
        q0: &DVector<f64>,
        t0: f64,
    ) -> Result<Clik, ConfigError> {
        let n = model.nv();
        finite_list(&format!("{field}.q0"), q0.as_slice(), n)?;
        finite_list(&format!("{field}.posture"), &self.posture, n)?;
        let (frame, task) = self.frame_and_task(field, model, q0)?;
        let gains = self.gains(field, task.dim(), n)?;
        let mu = non_negative(&format!("{field}.mu"), self.mu)?;
        let posture = DVector::from_column_slice(&self.posture);
        Clik::new(
            model,
            task,
            frame,
            posture,
            gains,
            mu,
            self.integrator,
            q0,
            t0,
        )
        .map_err(|source| ConfigError::Clik {
            field: field.to_string(),
            source,
        })
    }

    /// The task's frame and the task built from the tool pose at `q0` (for the fields left
    /// out).
    fn frame_and_task(
        &self,
        field: &str,
        model: &RobotModel,
        q0: &DVector<f64>,
    ) -> Result<(FrameId, ClikTask), ConfigError> {
        let frame = match &self.frame {
            None => model.tip,
            Some(name) => model.frame_id(name).ok_or_else(|| ConfigError::Invalid {
                field: format!("{field}.frame"),
                reason: format!("no link named '{name}' in the model"),
            })?,
        };
        // Tool pose at q0, for the fields left out.
        let mut data = Data::new(model);
        forward_kinematics(model, &mut data, q0);
        let p0 = data.of_p[frame];
        let r0 = Rotation3::from_matrix_unchecked(data.of_r[frame]);
        let task = match &self.task {
            ClikTaskConfig::Orientation { orientation } => {
                ClikTask::Orientation(orientation.build(&format!("{field}.task.orientation"), r0)?)
            }
            ClikTaskConfig::Pose {
                position,
                orientation,
            } => ClikTask::Pose {
                position: position.build(&format!("{field}.task.position"), p0)?,
                orientation: orientation.build(&format!("{field}.task.orientation"), r0)?,
            },
        };
        Ok((frame, task))
    }

    /// The gains, validated: `kp`, `kd` on the task's `m` rows (of the 6), `kn`, `dn` on the
    /// `n` joints.
    fn gains(&self, field: &str, m: usize, n: usize) -> Result<ClikGains, ConfigError> {
        let task_gain = |name: &str, g: &Gain| -> Result<Vector6<f64>, ConfigError> {
            let d = g.diagonal_at(&format!("{field}.{name}"), m, GainSign::NonNegative)?;
            let mut v = Vector6::zeros();
            v.rows_mut(6 - m, m).copy_from(&d);
            Ok(v)
        };
        Ok(ClikGains {
            kp: task_gain("kp", &self.kp)?,
            kd: task_gain("kd", &self.kd)?,
            kn: self
                .kn
                .diagonal_at(&format!("{field}.kn"), n, GainSign::NonNegative)?,
            dn: self
                .dn
                .diagonal_at(&format!("{field}.dn"), n, GainSign::NonNegative)?,
        })
    }
}

/// `q0`, `posture`, `kn` and `dn` have `n` entries each.
fn check_lengths(
    n: usize,
    q0: &DVector<f64>,
    posture: &DVector<f64>,
    gains: &ClikGains,
) -> Result<(), ClikError> {
    for (what, got) in [
        ("q0", q0.len()),
        ("posture", posture.len()),
        ("kn", gains.kn.len()),
        ("dn", gains.dn.len()),
    ] {
        if got != n {
            return Err(ClikError::Length {
                what,
                expected: n,
                got,
            });
        }
    }
    Ok(())
}

impl Clik {
    /// A generator for `task` of frame `frame`, null-space target `posture` (`q_c`, n),
    /// starting at `(t0, q0, q̇_d = 0)`. `gains.kp/kd` are on the 6 rows (linear, angular).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        model: &RobotModel,
        task: ClikTask,
        frame: FrameId,
        posture: DVector<f64>,
        gains: ClikGains,
        mu: f64,
        integrator: Integrator,
        q0: &DVector<f64>,
        t0: f64,
    ) -> Result<Self, ClikError> {
        let n = model.nv();
        check_lengths(n, q0, &posture, &gains)?;
        let z = DVector::zeros(n);
        let mut clik = Self {
            law: Law {
                task,
                frame,
                posture,
                gains,
                mu2: mu * mu,
                progress: None,
            },
            integration: Integration::new(integrator, n),
            t: t0,
            q: q0.clone(),
            qd: z.clone(),
            qdd: z.clone(),
            error: PoseError {
                position: Vector3::zeros(),
                eta: 1.0,
                epsilon: Vector3::zeros(),
            },
            ws: LawWorkspace {
                data: Data::new(model),
                j: DMatrix::zeros(6, n),
                z,
            },
        };
        clik.error = acceleration(
            &clik.law,
            &mut clik.ws,
            model,
            t0,
            &clik.q,
            &clik.qd,
            &mut clik.qdd,
        )?;
        Ok(clik)
    }

    /// Time of the state (s).
    pub fn time(&self) -> f64 {
        self.t
    }
    /// `q_d` (n, rad).
    pub fn q(&self) -> &DVector<f64> {
        &self.q
    }
    /// `q̇_d` (n, rad/s).
    pub fn qd(&self) -> &DVector<f64> {
        &self.qd
    }
    /// `q̈_d` (n, rad/s²), the law at the current state.
    pub fn qdd(&self) -> &DVector<f64> {
        &self.qdd
    }
    /// The task error of `q_d` at the current time.
    pub fn error(&self) -> PoseError {
        self.error
    }
    /// The task.
    pub fn task(&self) -> &ClikTask {
        &self.law.task
    }
    /// `q_c`.
    pub fn posture(&self) -> &DVector<f64> {
        &self.law.posture
    }
    /// The integrator of the state.
    pub fn integrator(&self) -> Integrator {
        self.integration.kind()
    }

    /// Evaluates the task at its progress `τ(t)` of `segment` from the next step on
    /// (`None`: at `t`): [`Progress`] scales its velocity and acceleration, the state
    /// integrates in `t`. The segment covers the period being integrated (from its start).
    pub fn set_progress(&mut self, segment: Option<ProgressSegment>) {
        self.law.progress = segment;
    }

    /// Integrates to `t` in one step (`t > time()`; `t == time()` does nothing).
    pub fn advance_to(&mut self, model: &RobotModel, t: f64) -> Result<(), ClikError> {
        if t == self.t {
            return Ok(());
        }
        if t < self.t || t.is_nan() {
            return Err(ClikError::Backwards {
                now: self.t,
                asked: t,
            });
        }
        self.step(model, t - self.t)
    }

    /// Integrates the state over one step `dt > 0`, then evaluates `q̈_d` at the new state.
    /// Allocation-free.
    pub fn step(&mut self, model: &RobotModel, dt: f64) -> Result<(), ClikError> {
        if !(dt > 0.0 && dt.is_finite()) {
            return Err(ClikError::BadStep { dt });
        }
        if model.nv() != self.q.len() || self.ws.data.nv() != self.q.len() {
            return Err(ClikError::Length {
                what: "the generator's state (built for another model)",
                expected: model.nv(),
                got: self.q.len(),
            });
        }
        let t = self.t;
        let mut law = Evaluation {
            law: &self.law,
            ws: &mut self.ws,
            model,
        };
        let step = Step {
            t,
            dt,
            q: &mut self.q,
            v: &mut self.qd,
            a: &self.qdd,
        };
        let smooth = || match &self.law.progress {
            None => !self.law.task.breaks_in(t, t + dt),
            Some(p) => !self.law.task.breaks_in(p.at(t).tau, p.at(t + dt).tau),
        };
        self.integration.step(&mut law, smooth, step)?;
        self.t = t + dt;
        if !(self.q.iter().all(|x| x.is_finite()) && self.qd.iter().all(|x| x.is_finite())) {
            return Err(ClikError::NotFinite { t: self.t });
        }
        self.error = acceleration(
            &self.law,
            &mut self.ws,
            model,
            self.t,
            &self.q,
            &self.qd,
            &mut self.qdd,
        )?;
        Ok(())
    }
}

/// The law with its workspace, as the integrators evaluate it.
struct Evaluation<'a> {
    law: &'a Law,
    ws: &'a mut LawWorkspace,
    model: &'a RobotModel,
}

impl AccelerationLaw for Evaluation<'_> {
    fn eval(
        &mut self,
        t: f64,
        q: &DVector<f64>,
        v: &DVector<f64>,
        out: &mut DVector<f64>,
    ) -> Result<(), ClikError> {
        acceleration(self.law, self.ws, self.model, t, q, v, out).map(|_| ())
    }
}

/// The CLIK law at `(t, q, v)` into `out` (n); returns the task error at `(t, q)`. Stages:
/// the tool's kinematics, the task's targets, the null-space drive `z`, the task system
/// `(J Jᵀ + μ² I) y = ẍ_d − J̇ q̇ + K_D ė + K_P e − J z`, then `q̈ = z + Jᵀ y`.
fn acceleration(
    law: &Law,
    ws: &mut LawWorkspace,
    model: &RobotModel,
    t: f64,
    q: &DVector<f64>,
    v: &DVector<f64>,
    out: &mut DVector<f64>,
) -> Result<PoseError, ClikError> {
    // J (into ws.j), J̇ q̇ and J q̇ (lin; ang) and the pose of the tool, in one sweep.
    let tool = frame_kinematics(model, &mut ws.data, law.frame, q, v, &mut ws.j);
    let targets = task_targets(&law.task, law.progress.map(|p| p.at(t)), t, &tool);
    let g = &law.gains;
    null_space_drive(law, q, v, &mut ws.z);
    for i in 0..6 {
        if !law.task.row_used(i) {
            ws.j.row_mut(i).fill(0.0);
        }
    }
    let (mut a, jz) = task_system(&ws.j, &ws.z);
    let mut rhs = Vector6::zeros();
    for i in 0..6 {
        if law.task.row_used(i) {
            a[(i, i)] += law.mu2;
            rhs[i] = targets.acc_d[i] - tool.bias[i]
                + g.kd[i] * targets.vel_err[i]
                + g.kp[i] * targets.err[i]
                - jz[i];
        } else {
            a[(i, i)] += 1.0;
        }
    }
    let chol = Cholesky::new(a).ok_or(ClikError::Singular { t })?;
    let y = chol.solve(&rhs);
    // q̈ = z + Jᵀ y
    for k in 0..q.len() {
        out[k] = ws.z[k] + ws.j.fixed_view::<6, 1>(0, k).dot(&y);
    }
    Ok(targets.error)
}

/// What the task asks of the tool at `t`, on the 6 rows (linear, angular; zero on the rows
/// the task does not use).
struct TaskTargets {
    /// `ẍ_d`: `(p̈_d; ω̇_d)`.
    acc_d: Vector6<f64>,
    /// `ẋ_d − J q̇`: `(ṗ_d − ṗ; ω_d − ω)`.
    vel_err: Vector6<f64>,
    /// `e = (x_d − p; ε)`.
    err: Vector6<f64>,
    /// The same error as returned to the caller.
    error: PoseError,
}

/// Stage *task targets*: the desired values of the task at `t` (at its progress, when
/// scaled) against the tool's pose and velocity.
#[inline(always)]
fn task_targets(
    task: &ClikTask,
    progress: Option<Progress>,
    t: f64,
    tool: &FrameMotion,
) -> TaskTargets {
    let mut acc_d = Vector6::zeros();
    let mut vel_err = Vector6::zeros();
    let mut err = Vector6::zeros();
    let vel = &tool.velocity;
    let orientation = match task {
        ClikTask::Orientation(o) => o,
        ClikTask::Pose {
            position,
            orientation,
        } => {
            let s = match progress {
                None => position.eval(t),
                Some(p) => p.point(position),
            };
            acc_d.fixed_rows_mut::<3>(0).copy_from(&s.ddx);
            vel_err
                .fixed_rows_mut::<3>(0)
                .copy_from(&(s.dx - vel.fixed_rows::<3>(0)));
            err.fixed_rows_mut::<3>(0).copy_from(&(s.x - tool.position));
            orientation
        }
    };
    let o = match progress {
        None => orientation.eval(t),
        Some(p) => p.orientation(orientation),
    };
    let (eta, eps) = quaternion_error(&o.r, &Rotation3::from_matrix_unchecked(tool.rotation));
    acc_d.fixed_rows_mut::<3>(3).copy_from(&o.dw);
    vel_err
        .fixed_rows_mut::<3>(3)
        .copy_from(&(o.w - vel.fixed_rows::<3>(3)));
    err.fixed_rows_mut::<3>(3).copy_from(&eps);
    TaskTargets {
        acc_d,
        vel_err,
        err,
        error: PoseError {
            // Zero for an orientation task (the rows it does not use).
            position: err.fixed_rows::<3>(0).into_owned(),
            eta,
            epsilon: eps,
        },
    }
}

/// Stage *null-space drive*: `z = K_N (q_c − q) − D_N q̇` (n).
#[inline(always)]
fn null_space_drive(law: &Law, q: &DVector<f64>, v: &DVector<f64>, z: &mut DVector<f64>) {
    let g = &law.gains;
    for k in 0..q.len() {
        z[k] = g.kn[k] * (law.posture[k] - q[k]) - g.dn[k] * v[k];
    }
}

/// Stage *task system*: `J Jᵀ` and `J z` from `J`'s columns (6×n), summed over the columns
/// in order. (Its lower triangle alone, 21 products per column instead of 36, measured
/// slower: 13 458 → 13 906 instructions per ABM4 step, the full outer product being two
/// SIMD lanes wide.)
#[inline(always)]
fn task_system(j: &DMatrix<f64>, z: &DVector<f64>) -> (Matrix6<f64>, Vector6<f64>) {
    let mut a = Matrix6::zeros();
    let mut jz = Vector6::zeros();
    for (k, &zk) in z.iter().enumerate() {
        let col: Vector6<f64> = j.fixed_view::<6, 1>(0, k).into_owned();
        a += col * col.transpose();
        jz += col * zk;
    }
    (a, jz)
}
