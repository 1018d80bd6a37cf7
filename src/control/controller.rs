//! The controller: configuration checked once, workspace allocated once, one call per step.

use nalgebra::{DMatrix, DVector};

use super::config::{ControllerConfig, ControllerKind, ImpedanceVariant, SingularTreatment};
use super::inverse::{GeneralizedInverse, InverseKind};
use super::nullspace::{ImplicitDamping, MinimalBasis, StackAbove};
use super::task::{Spec, TaskState};
use super::{priority, torque_level, ControlError};
use crate::dynamics::{
    coriolis_matrix, crba, factor_mass_matrix, forward_kinematics, forward_kinematics_derivatives,
    nonlinear_effects, Data,
};
use crate::model::RobotModel;

/// What the controller reports for one task after a step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TaskReport {
    /// `‖e‖` of the task error (for null-space velocity `‖N(ξ − q̇)‖`, impedance `‖q̃‖`).
    pub error_norm: f64,
    /// Smallest singular value of the projected Jacobian `J̄_k` (for n-row tasks: the
    /// smallest one above the rank tolerance; NaN for null-space impedance tasks).
    pub sigma: f64,
    /// Damping `λ` of Eq. (31) used (0 when undamped).
    pub lambda: f64,
}

/// The result of one step.
#[derive(Clone, Debug)]
pub struct ControlOutput {
    /// Joint torque `τ` (n), Eq. (18) (with `τ_msr`) or (35).
    pub tau: DVector<f64>,
    /// Command acceleration `q̈_c` (n), Eq. (14) (torque level: `M⁻¹ Σ τ_k`).
    pub qdd: DVector<f64>,
    /// One report per task, in priority order.
    pub reports: Vec<TaskReport>,
}

/// Per-task buffers of the resolution.
#[derive(Clone, Debug)]
pub(crate) struct TaskWork {
    /// Projected Jacobian `J̄_k = J_k N_{k−1}` (m×n).
    pub jbar: DMatrix<f64>,
    /// Inverse of `J̄_k`.
    pub inv: GeneralizedInverse,
    /// Right-hand side `ẍ_kc − J̇_k q̇ − J_k Σ_{i<k} q̈_ic` (m).
    pub rhs: DVector<f64>,
    /// Torque level: `M⁻¹ J̄ᵀ` (n×m), then `J̄#`.
    pub mj: DMatrix<f64>,
    /// Torque level: `Φ = J̄ M⁻¹ J̄ᵀ` (m×m).
    pub phi: DMatrix<f64>,
    /// Torque level: `Λ = Φ†` via SVD (m×m).
    pub phi_inv: GeneralizedInverse,
    /// Torque level: `Λ rhs` (m).
    pub lrhs: DVector<f64>,
    /// Torque level: `τ_k` (n).
    pub tau: DVector<f64>,
}

/// Everything the step writes, allocated in [`Controller::new`].
#[derive(Clone, Debug)]
pub(crate) struct Workspace {
    pub data: Data,
    pub j6: DMatrix<f64>,
    pub work: Vec<TaskWork>,
    /// Current projector `N_{k−1}` (n×n).
    pub nproj: DMatrix<f64>,
    pub qdd: DVector<f64>,
    pub tmp_n: DVector<f64>,
    pub tau_sum: DVector<f64>,
    pub stack: Option<StackAbove>,
    pub minimal: Option<MinimalBasis>,
    pub implicit: Option<ImplicitDamping>,
}

/// Parameters of the singular treatment, resolved.
#[derive(Clone, Debug)]
pub(crate) struct Singular {
    pub task: usize,
    pub epsilon: f64,
    pub lambda_max: f64,
    /// The last term of Eq. (30), when present.
    pub posture: Option<Posture>,
}

/// `k λ N_{k−1} [−B q̇ + K (q_ds − q)]`, the last term of Eq. (30).
#[derive(Clone, Debug)]
pub(crate) struct Posture {
    pub k: f64,
    pub b: DVector<f64>,
    pub stiffness: DVector<f64>,
    pub q_ds: DVector<f64>,
}

/// The multi-priority controller of one robot.
#[derive(Clone, Debug)]
pub struct Controller {
    pub(crate) n: usize,
    pub(crate) kind: Option<InverseKind>,
    pub(crate) singular: Option<Singular>,
    pub(crate) tol: f64,
    pub(crate) compensate_tau_msr: bool,
    pub(crate) implicit_dt: Option<f64>,
    pub(crate) tasks: Vec<TaskState>,
    pub(crate) ws: Workspace,
    pub(crate) out: ControlOutput,
}

fn diag(g: &super::Gain, n: usize, what: &str) -> Result<DVector<f64>, ControlError> {
    super::config::gain_diagonal(g, n, what, crate::gain::GainSign::NonNegative)
}

impl Controller {
    /// Checks `config` against `model` and allocates every buffer.
    pub fn new(model: &RobotModel, config: ControllerConfig) -> Result<Self, ControlError> {
        let n = model.nv();
        let l = config.tasks.len();
        if l == 0 {
            return Err(ControlError::NoTasks);
        }
        if !(config.rank_tolerance.is_finite() && config.rank_tolerance > 0.0) {
            return Err(ControlError::BadParameter(
                "rank_tolerance must be positive".into(),
            ));
        }
        let mut tasks = Vec::with_capacity(l);
        for (k, t) in config.tasks.iter().enumerate() {
            tasks.push(TaskState::new(model, k, t)?);
        }
        let (kind, singular) = match &config.controller {
            ControllerKind::TorqueLevel => (None, &SingularTreatment::None),
            ControllerKind::Priority { inverse, singular } => (Some(*inverse), singular),
        };
        // Null-space tasks come last, below at least one task.
        for (k, t) in tasks.iter().enumerate() {
            if t.is_null_space() && (k + 1 != l || k == 0) {
                return Err(ControlError::BadTaskOrder {
                    task: k,
                    reason: "a null-space task must be the last, below at least one task".into(),
                });
            }
            if t.is_null_space() && kind.is_none() {
                return Err(ControlError::Unsupported(
                    "the torque-level controller (Eq. 47) takes PD tasks only".into(),
                ));
            }
            match &t.spec {
                Spec::NullSpaceVelocity if kind != Some(InverseKind::Pseudo) => {
                    return Err(ControlError::Unsupported(
                        "the null-space velocity task (Eq. 23) is defined with the pseudo-inverse"
                            .into(),
                    ))
                }
                Spec::Impedance {
                    variant: ImpedanceVariant::Eq39 | ImpedanceVariant::Eq41,
                    ..
                } if kind != Some(InverseKind::DynamicallyConsistent) => {
                    return Err(ControlError::Unsupported(
                        "Eq. (39) and (41) need the dynamically consistent inverse".into(),
                    ))
                }
                _ => {}
            }
        }
        let singular = match singular {
            SingularTreatment::None => None,
            SingularTreatment::Dls {
                task,
                epsilon,
                lambda_max,
            } => Some(Singular {
                task: *task,
                epsilon: *epsilon,
                lambda_max: *lambda_max,
                posture: None,
            }),
            SingularTreatment::Damped {
                task,
                epsilon,
                lambda_max,
                b,
                k,
                stiffness,
                q_ds,
            } => {
                let bv = diag(b, n, "singular.b")?;
                let kv = diag(stiffness, n, "singular.stiffness")?;
                let qds = match q_ds {
                    Some(v) if v.len() == n => DVector::from_column_slice(v),
                    Some(v) => {
                        return Err(ControlError::Field {
                            field: "singular.q_ds".into(),
                            message: format!("expected {n} values, got {}", v.len()),
                        })
                    }
                    None if kv.iter().all(|&x| x == 0.0) => DVector::zeros(n),
                    None => {
                        return Err(ControlError::Field {
                            field: "singular.q_ds".into(),
                            message: "needed when the stiffness K is not 0".into(),
                        })
                    }
                };
                if !(k.is_finite() && *k >= 0.0) {
                    return Err(ControlError::Field {
                        field: "singular.k".into(),
                        message: format!("must be finite and ≥ 0, got {k}"),
                    });
                }
                Some(Singular {
                    task: *task,
                    epsilon: *epsilon,
                    lambda_max: *lambda_max,
                    posture: Some(Posture {
                        k: *k,
                        b: bv,
                        stiffness: kv,
                        q_ds: qds,
                    }),
                })
            }
        };
        if let Some(s) = &singular {
            if s.task >= l || tasks[s.task].is_null_space() {
                return Err(ControlError::BadParameter(format!(
                    "singular treatment task {} must be a PD task of the list",
                    s.task
                )));
            }
            if !(s.epsilon.is_finite()
                && s.epsilon > 0.0
                && s.lambda_max.is_finite()
                && s.lambda_max >= 0.0)
            {
                return Err(ControlError::BadParameter("need ε > 0 and λ_M ≥ 0".into()));
            }
        }
        // Null-space tasks read J and J̇ of the tasks above.
        let mut stack = None;
        let mut minimal = None;
        if let Some(last) = tasks.last() {
            let r: usize = tasks[..l - 1].iter().map(|t| t.m).sum();
            match &last.spec {
                Spec::NullSpaceVelocity => stack = Some(StackAbove::new(r, n)),
                Spec::Impedance {
                    variant: ImpedanceVariant::Eq41,
                    bd,
                    pivot,
                    ..
                } => {
                    stack = Some(StackAbove::new(r, n));
                    minimal = Some(MinimalBasis::new(r, n, pivot.as_deref(), bd)?);
                }
                _ => {}
            }
        }
        if stack.is_some() {
            for t in &mut tasks[..l - 1] {
                t.need_jdot = true;
            }
        }
        let implicit = match config.implicit_damping_dt {
            None => None,
            Some(dt) => {
                let ok = matches!(
                    tasks.last().map(|t| &t.spec),
                    Some(Spec::Impedance {
                        variant: ImpedanceVariant::Eq32
                            | ImpedanceVariant::Eq36
                            | ImpedanceVariant::Eq39,
                        ..
                    })
                );
                if !ok {
                    return Err(ControlError::Unsupported(
                        "implicit damping applies to a null-space impedance of Eq. (32), (36) or (39)".into(),
                    ));
                }
                if !(dt.is_finite() && dt > 0.0) {
                    return Err(ControlError::BadParameter(
                        "implicit damping dt must be positive".into(),
                    ));
                }
                Some(ImplicitDamping::new(n))
            }
        };
        let work = tasks
            .iter()
            .map(|t| TaskWork {
                jbar: DMatrix::zeros(t.m, n),
                inv: GeneralizedInverse::new(t.m, n),
                rhs: DVector::zeros(t.m),
                mj: DMatrix::zeros(n, t.m),
                phi: DMatrix::zeros(t.m, t.m),
                phi_inv: GeneralizedInverse::new(t.m, t.m),
                lrhs: DVector::zeros(t.m),
                tau: DVector::zeros(n),
            })
            .collect();
        Ok(Self {
            n,
            kind,
            singular,
            tol: config.rank_tolerance,
            compensate_tau_msr: config.compensate_tau_msr,
            implicit_dt: config.implicit_damping_dt,
            tasks,
            ws: Workspace {
                data: Data::new(model),
                j6: DMatrix::zeros(6, n),
                work,
                nproj: DMatrix::identity(n, n),
                qdd: DVector::zeros(n),
                tmp_n: DVector::zeros(n),
                tau_sum: DVector::zeros(n),
                stack,
                minimal,
                implicit,
            },
            out: ControlOutput {
                tau: DVector::zeros(n),
                qdd: DVector::zeros(n),
                reports: vec![TaskReport::default(); l],
            },
        })
    }

    /// Number of tasks `L`.
    pub fn task_count(&self) -> usize {
        self.tasks.len()
    }

    /// Task `k` (0 = highest priority): its `J`, drift, error, command, projector after it.
    pub fn task(&self, k: usize) -> Option<&TaskState> {
        self.tasks.get(k)
    }

    /// Sets the reference `(x_d, ẋ_d, ẍ_d)` of task `k` (layout in [`super::Reference`]).
    pub fn set_reference(
        &mut self,
        k: usize,
        x: &[f64],
        v: &[f64],
        a: &[f64],
    ) -> Result<(), ControlError> {
        let t = self.tasks.get_mut(k).ok_or(ControlError::NoSuchTask(k))?;
        let r = &mut t.reference;
        for (what, dst, src) in [
            ("x_d", &mut r.x, x),
            ("ẋ_d", &mut r.v, v),
            ("ẍ_d", &mut r.a, a),
        ] {
            if dst.len() != src.len() {
                return Err(ControlError::BadLength {
                    what: format!("task {k} reference {what}"),
                    expected: dst.len(),
                    got: src.len(),
                });
            }
            if src.iter().any(|s| !s.is_finite()) {
                return Err(ControlError::NonFinite("task reference"));
            }
            dst.copy_from_slice(src);
        }
        Ok(())
    }

    /// The dynamics workspace of the last step (`M`, its factor, `h`, FK, ...).
    pub fn data(&self) -> &Data {
        &self.ws.data
    }

    /// The minimal null-space basis of Eq. (41), if that task is configured.
    pub fn minimal_basis(&self) -> Option<&MinimalBasis> {
        self.ws.minimal.as_ref()
    }

    /// The output of the last step.
    pub fn output(&self) -> &ControlOutput {
        &self.out
    }

    /// One control step at `q, q̇` (n) with the measured interaction torque `τ_msr` (n; zeros
    /// when none): updates the dynamics (FK and derivatives, CRBA, Cholesky, `C q̇ + g`, and
    /// `C` for Eq. 41), evaluates the tasks, resolves the priorities and returns `τ`.
    pub fn step(
        &mut self,
        model: &RobotModel,
        q: &DVector<f64>,
        qd: &DVector<f64>,
        tau_msr: &DVector<f64>,
    ) -> Result<&ControlOutput, ControlError> {
        let n = self.n;
        for (what, v) in [("q", q), ("q̇", qd), ("τ_msr", tau_msr)] {
            if v.len() != n {
                return Err(ControlError::Dimension {
                    what,
                    expected: n,
                    got: v.len(),
                });
            }
            if v.iter().any(|x| !x.is_finite()) {
                return Err(ControlError::NonFinite(what));
            }
        }
        let data = &mut self.ws.data;
        if self.ws.minimal.is_some() {
            coriolis_matrix(model, data, q, qd);
        }
        forward_kinematics(model, data, q);
        forward_kinematics_derivatives(model, data, qd);
        crba(model, data, q);
        factor_mass_matrix(data)?;
        nonlinear_effects(model, data, q, qd);
        for t in &mut self.tasks {
            t.evaluate(model, &self.ws.data, q, qd, &mut self.ws.j6)?;
        }
        match self.kind {
            Some(kind) => priority::resolve(self, kind, q, qd, tau_msr)?,
            None => torque_level::resolve(self)?,
        }
        // Eq. (18)/(35): τ = M q̈_c + C q̇ + g (+ τ_msr).
        let data = &self.ws.data;
        self.out.qdd.copy_from(&self.ws.qdd);
        if self.kind.is_some() {
            self.out.tau.gemv(1.0, &data.m, &self.ws.qdd, 0.0);
        } else {
            // Eq. (47): τ = Σ τ_k + C q̇ + g.
            self.out.tau.copy_from(&self.ws.tau_sum);
        }
        self.out.tau += &data.nle;
        if self.compensate_tau_msr {
            self.out.tau += tau_msr;
        }
        if self.out.tau.iter().any(|x| !x.is_finite()) {
            return Err(ControlError::NonFinite("output torque"));
        }
        for (r, t) in self.out.reports.iter_mut().zip(&self.tasks) {
            *r = TaskReport {
                error_norm: t.error.norm(),
                sigma: t.sigma,
                lambda: t.lambda,
            };
        }
        Ok(&self.out)
    }
}
