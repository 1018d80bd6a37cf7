//! The controller: a [`ControllerModel`] checked once, a [`ControllerData`] allocated once,
//! and one [`Controller::step`] per control period as a list of named stages.

use nalgebra::DVector;

use super::config::ControllerConfig;
use super::controller_data::{ControlOutput, ControllerData, TaskReport};
use super::controller_model::ControllerModel;
use super::nullspace::MinimalBasis;
use super::reference::Reference;
use super::stack::Stack;
use super::task::{evaluate, Evaluation, PairGeometry, PairId, TaskData, TaskModel};
use super::{priority, ControlError};
use crate::dynamics::{
    coriolis_matrix, crba, factor_mass_matrix, forward_kinematics, forward_kinematics_derivatives,
    nonlinear_effects, Data,
};
use crate::model::RobotModel;

/// The multi-priority controller of one robot: the tasks' description (model side, never
/// written by a step) and every buffer a step writes (data side).
///
/// # Examples
///
/// Hold the tool of the LWR where it is, with the posture below it in the null space:
///
/// ```
/// use nalgebra::DVector;
/// use nullspace::control::{Controller, ControllerConfig, Reference, TaskConfig};
/// use nullspace::model::RobotModel;
///
/// let urdf = concat!(env!("CARGO_MANIFEST_DIR"), "/robots/lwr4.urdf");
/// let model = RobotModel::from_urdf_file(urdf, "tool")?;
/// let config = ControllerConfig::pseudo_inverse(vec![
///     TaskConfig::position("tool").kp(100.0).kd(20.0),
///     TaskConfig::configuration().kp(10.0).kd(5.0),
/// ]);
/// let mut controller = Controller::new(&model, config)?;
///
/// let q = DVector::from_element(7, 0.3);
/// let (qd, tau_msr) = (DVector::zeros(7), DVector::zeros(7));
/// let tool = controller.tool_position(&model, &q);
/// controller.set_reference(0, Reference::position(tool))?;
/// controller.set_reference(1, Reference::joints(q.as_slice()))?;
/// let out = controller.step(&model, &q, &qd, &tau_msr)?;
/// // At rest on target, τ is the gravity torque: M q̈_c = 0.
/// assert!(out.qdd.amax() < 1e-9);
/// assert!(out.reports[0].error_norm < 1e-12);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Debug)]
pub struct Controller {
    pub(crate) model: ControllerModel,
    pub(crate) data: ControllerData,
    /// The active tasks, their order and the transition under way (`stack.rs`).
    pub(crate) stack: Stack,
}

impl Controller {
    /// Checks `config` against `model` and allocates every buffer.
    pub fn new(model: &RobotModel, config: ControllerConfig) -> Result<Self, ControlError> {
        Self::built(model, ControllerModel::new(model, &config)?)
    }

    /// [`Controller::new`] for a loop of period `period`: the stack's transitions over time
    /// ([`Controller::insert`] and the other changes) count it.
    pub fn with_period(
        model: &RobotModel,
        config: ControllerConfig,
        period: super::ControlPeriod,
    ) -> Result<Self, ControlError> {
        let mut cm = ControllerModel::new(model, &config)?;
        cm.period = Some(period);
        Self::built(model, cm)
    }

    /// Allocates the data side and the stack of `cm`.
    fn built(model: &RobotModel, cm: ControllerModel) -> Result<Self, ControlError> {
        let data = ControllerData::new(model, &cm)?;
        let rows: Vec<usize> = cm.tasks.iter().map(|t| data_rows(&data, t)).collect();
        let stack = Stack::new(&cm.active, &rows, cm.n);
        Ok(Self {
            model: cm,
            data,
            stack,
        })
    }

    /// [`Controller::new`] with joint bounds kept inside the solve (see
    /// [`LimitsConfig`](super::LimitsConfig) and `docs/limits.md`), for a plant that
    /// integrates each period as `period` says: when the hierarchy's `q̈_c` meets every
    /// bound it is returned unchanged; otherwise the bounds are held above every task and
    /// each task, from the highest, keeps the largest scale of its command that fits.
    ///
    /// ```
    /// use nullspace::control::{ControlPeriod, Controller, ControllerConfig, LimitsConfig, TaskConfig};
    /// use nullspace::model::RobotModel;
    ///
    /// let urdf = concat!(env!("CARGO_MANIFEST_DIR"), "/robots/lwr4.urdf");
    /// let model = RobotModel::from_urdf_file(urdf, "tool")?;
    /// let config = ControllerConfig::pseudo_inverse(vec![
    ///     TaskConfig::position("tool").kp(100.0).kd(20.0),
    ///     TaskConfig::configuration().kp(10.0).kd(5.0),
    /// ]);
    /// let period = ControlPeriod::new(1e-3, 4)?;
    /// let controller = Controller::with_limits(&model, config, &LimitsConfig::all(), period)?;
    /// assert!(controller.limit_report().is_some());
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn with_limits(
        model: &RobotModel,
        config: ControllerConfig,
        limits: &super::LimitsConfig,
        period: super::ControlPeriod,
    ) -> Result<Self, ControlError> {
        let mut cm = ControllerModel::new(model, &config)?;
        cm.set_limits(model, limits, period)?;
        Self::built(model, cm)
    }

    /// What the bounds did at the last step (`None` without limits).
    pub fn limit_report(&self) -> Option<&super::LimitReport> {
        self.data.limits.as_ref().map(|l| &l.report)
    }

    /// Number of tasks `L`.
    pub fn task_count(&self) -> usize {
        self.model.tasks.len()
    }

    /// The workspace of task `k` (0 = highest priority) after the last step: its `J`, drift,
    /// error, command, projector after it.
    pub fn task(&self, k: usize) -> Option<&TaskData> {
        self.data.tasks.get(k)
    }

    /// The description of task `k` (0 = highest priority): name, rows.
    pub fn task_model(&self, k: usize) -> Option<&TaskModel> {
        self.model.tasks.get(k)
    }

    /// Sets the reference of task `k` (0-based); the variant must match the task's kind
    /// (see [`Reference`]). Allocates nothing.
    pub fn set_reference(&mut self, k: usize, reference: Reference) -> Result<(), ControlError> {
        let task = self.model.tasks.get(k).ok_or(ControlError::NoSuchTask(k))?;
        self.data.tasks[k].set_reference(task, k, &reference)
    }

    /// Sets the geometry of `pair` of avoidance task `k` for the next step (a handle of
    /// [`Controller::pair_ids`] or [`Controller::pair_id`]). Allocates nothing.
    pub fn set_pair_geometry(
        &mut self,
        k: usize,
        pair: PairId,
        geometry: PairGeometry,
    ) -> Result<(), ControlError> {
        let pair = pair.0;
        let not_avoidance = || {
            ControlError::Unsupported(format!("{} is not avoidance", super::error::task_label(k)))
        };
        let ad = self
            .data
            .tasks
            .get_mut(k)
            .ok_or(ControlError::NoSuchTask(k))?;
        let ad = ad.kind.avoidance_mut().ok_or_else(not_avoidance)?;
        let slot = ad.geometry.get_mut(pair).ok_or_else(|| {
            ControlError::BadParameter(format!(
                "avoidance {} has no pair {pair}",
                super::error::task_label(k)
            ))
        })?;
        let finite = geometry
            .link_point
            .iter()
            .chain(geometry.normal.iter())
            .chain(geometry.other_point.iter())
            .chain(geometry.other_couple.iter())
            .chain(geometry.couple.iter())
            .all(|x| x.is_finite());
        if geometry.distance.is_nan() || !finite {
            return Err(ControlError::NonFinite("avoidance pair geometry"));
        }
        *slot = geometry;
        Ok(())
    }

    /// The `(body, obstacle)` of every row of avoidance task `k` (obstacle: index into the
    /// task's `obstacles`), or `None` if task `k` is not avoidance.
    pub fn avoidance_pairs(&self, k: usize) -> Option<impl Iterator<Item = (usize, usize)> + '_> {
        let av = self.model.tasks.get(k)?.spec.avoidance()?;
        Some((0..av.obstacle_pairs()).map(|i| av.pair(i)))
    }

    /// The link pairs `(a, b)` (body indices, `a < b`) of the self-collision rows of
    /// avoidance task `k`, or `None` if task `k` is not avoidance. With
    /// `self_collision = true`, the pairs that can come within the activation distance over
    /// the joint ranges (`control/task/self_pairs.rs`).
    ///
    /// ```
    /// use nullspace::control::{Controller, ControllerConfig, TaskConfig};
    /// use nullspace::model::RobotModel;
    ///
    /// let urdf = concat!(env!("CARGO_MANIFEST_DIR"), "/robots/lwr4.urdf");
    /// let model = RobotModel::from_urdf_file(urdf, "tool")?;
    /// let c = Controller::new(&model, ControllerConfig::pseudo_inverse(vec![
    ///     TaskConfig::position("tool").kp(100.0).kd(20.0),
    ///     TaskConfig::avoidance(&[], 0.1, 0.04, 100.0, 20.0).self_collision(&[("link_2", "link_5")]),
    /// ]))?;
    /// assert_eq!(c.avoidance_self_pairs(1).unwrap().collect::<Vec<_>>(), [(2, 5)]);
    /// let pair = c.self_pair_ids(1).unwrap().next().unwrap();
    /// # let _ = pair;
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn avoidance_self_pairs(
        &self,
        k: usize,
    ) -> Option<impl Iterator<Item = (usize, usize)> + '_> {
        let av = self.model.tasks.get(k)?.spec.avoidance()?;
        Some(av.self_pairs.iter().copied())
    }

    /// The handle of every self-collision pair of avoidance task `k`, in the order of
    /// [`Controller::avoidance_self_pairs`], or `None` if task `k` is not avoidance.
    pub fn self_pair_ids(&self, k: usize) -> Option<impl Iterator<Item = PairId> + '_> {
        let av = self.model.tasks.get(k)?.spec.avoidance()?;
        Some((av.obstacle_pairs()..av.pairs()).map(PairId))
    }

    /// The handle of every obstacle pair of avoidance task `k`, in the order of
    /// [`Controller::avoidance_pairs`], or `None` if task `k` is not avoidance.
    pub fn pair_ids(&self, k: usize) -> Option<impl Iterator<Item = PairId> + '_> {
        let av = self.model.tasks.get(k)?.spec.avoidance()?;
        Some((0..av.obstacle_pairs()).map(PairId))
    }

    /// The handle of the pair of `body` and obstacle `obstacle` (its index in the task's
    /// [`obstacles`](Controller::avoidance_obstacles)) of avoidance task `k`, if it has one.
    pub fn pair_id(&self, k: usize, body: usize, obstacle: usize) -> Option<PairId> {
        let av = self.model.tasks.get(k)?.spec.avoidance()?;
        (0..av.obstacle_pairs())
            .find(|&i| av.pair(i) == (body, obstacle))
            .map(PairId)
    }

    /// The obstacle names of avoidance task `k`, or `None` if task `k` is not avoidance.
    pub fn avoidance_obstacles(&self, k: usize) -> Option<&[String]> {
        let av = self.model.tasks.get(k)?.spec.avoidance()?;
        Some(av.obstacles.as_slice())
    }

    /// The dynamics workspace of the last step (`M`, its factor, `h`, FK, ...).
    pub fn data(&self) -> &Data {
        &self.data.dynamics
    }

    /// The minimal null-space basis of Eq. (41), if that task is configured.
    pub fn minimal_basis(&self) -> Option<&MinimalBasis> {
        self.data.minimal.as_ref()
    }

    /// The output of the last step.
    pub fn output(&self) -> &ControlOutput {
        &self.data.out
    }

    /// The position of the first task's point at `q` (the tool, for a position or pose task
    /// first; the tip frame otherwise): a convenience for setting a first reference.
    /// Runs forward kinematics in the controller's workspace.
    pub fn tool_position(
        &mut self,
        model: &RobotModel,
        q: &DVector<f64>,
    ) -> nalgebra::Vector3<f64> {
        let point = self.model.tasks[0]
            .spec
            .point()
            .unwrap_or_else(|| model.frame_point(model.tip, nalgebra::Vector3::zeros()));
        forward_kinematics(model, &mut self.data.dynamics, q);
        crate::dynamics::point_position(&self.data.dynamics, &point)
    }

    /// One control step at `q, q̇` (n) with the measured interaction torque `τ_msr` (n; zeros
    /// when none): updates the dynamics, evaluates the tasks, resolves the priorities and
    /// returns `τ`.
    pub fn step(
        &mut self,
        model: &RobotModel,
        q: &DVector<f64>,
        qd: &DVector<f64>,
        tau_msr: &DVector<f64>,
    ) -> Result<&ControlOutput, ControlError> {
        let (cm, cd, stack) = (&self.model, &mut self.data, &mut self.stack);
        check_inputs(cm.n, q, qd, tau_msr)?;
        super::transition_step::update_gains(cd, stack);
        super::transition_step::update_order(stack);
        update_dynamics(model, cd, q, qd)?;
        evaluate_tasks(model, cm, cd, q, qd)?;
        let x = priority::StepInput { q, qd, tau_msr };
        super::transition_step::resolve_stack(cm, cd, stack, &x)?;
        keep_bounds(cm, cd, &stack.order, &x)?;
        joint_torque(cm, cd, qd, tau_msr)?;
        write_reports(cd);
        super::transition_step::advance(cm, stack);
        Ok(&self.data.out)
    }
}

/// The bounded resolution (`bounded.rs`), when the controller has limits; at the torque
/// level a bounded `q̈` gives `Σ τ_k = M q̈`.
fn keep_bounds(
    cm: &ControllerModel,
    cd: &mut ControllerData,
    order: &[usize],
    x: &priority::StepInput,
) -> Result<(), ControlError> {
    let (Some(lm), Some(mut ld)) = (cm.limits.as_ref(), cd.limits.take()) else {
        return Ok(());
    };
    let changed = super::bounded::enforce(cm, lm, cd, &mut ld, order, x);
    cd.limits = Some(ld);
    if changed? && cm.kind.is_none() {
        cd.tau_sum.gemv(1.0, &cd.dynamics.m, &cd.qdd, 0.0);
    }
    Ok(())
}

/// `q`, `q̇`, `τ_msr` have n finite values.
fn check_inputs(
    n: usize,
    q: &DVector<f64>,
    qd: &DVector<f64>,
    tau_msr: &DVector<f64>,
) -> Result<(), ControlError> {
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
    Ok(())
}

/// FK and its derivatives, CRBA and its Cholesky factor, `C q̇ + g`, and `C` for Eq. (41).
fn update_dynamics(
    model: &RobotModel,
    cd: &mut ControllerData,
    q: &DVector<f64>,
    qd: &DVector<f64>,
) -> Result<(), ControlError> {
    let data = &mut cd.dynamics;
    if cd.minimal.is_some() {
        coriolis_matrix(model, data, q, qd);
    }
    forward_kinematics(model, data, q);
    forward_kinematics_derivatives(model, data, qd);
    crba(model, data, q);
    factor_mass_matrix(data)?;
    nonlinear_effects(model, data, q, qd);
    Ok(())
}

/// `J`, drift, error and command of every PD task (Eq. 21).
fn evaluate_tasks(
    model: &RobotModel,
    cm: &ControllerModel,
    cd: &mut ControllerData,
    q: &DVector<f64>,
    qd: &DVector<f64>,
) -> Result<(), ControlError> {
    let mut ev = Evaluation {
        model,
        data: &cd.dynamics,
        q,
        qd,
        j6: &mut cd.j6,
        need_jdot: false,
    };
    for (task, td) in cm.tasks.iter().zip(cd.tasks.iter_mut()) {
        evaluate(task, td, &mut ev)?;
    }
    Ok(())
}

/// Eq. (18)/(35): `τ = M q̈_c + C q̇ + g (+ τ_msr)`; torque level Eq. (47): `Σ τ_k + C q̇ + g`;
/// plus the joint losses' `τ_loss` (`joint_losses.rs`) when the model has them.
fn joint_torque(
    cm: &ControllerModel,
    cd: &mut ControllerData,
    qd: &DVector<f64>,
    tau_msr: &DVector<f64>,
) -> Result<(), ControlError> {
    let (data, out) = (&cd.dynamics, &mut cd.out);
    out.qdd.copy_from(&cd.qdd);
    if cm.kind.is_some() {
        out.tau.gemv(1.0, &data.m, &cd.qdd, 0.0);
    } else {
        out.tau.copy_from(&cd.tau_sum);
    }
    out.tau += &data.nle;
    if let (Some(lm), Some(ld)) = (cm.losses.as_ref(), cd.losses.as_mut()) {
        super::joint_losses::loss_torque(lm, ld, data, qd, &cd.qdd, cm.period);
        out.tau += &ld.tau;
    }
    if cm.compensate_tau_msr {
        out.tau += tau_msr;
    }
    if out.tau.iter().any(|x| !x.is_finite()) {
        return Err(ControlError::NonFinite("output torque"));
    }
    Ok(())
}

/// `‖e‖`, `σ`, `λ` of every task into the output.
fn write_reports(cd: &mut ControllerData) {
    for (r, t) in cd.out.reports.iter_mut().zip(&cd.tasks) {
        *r = TaskReport {
            error_norm: t.error.norm(),
            sigma: t.sigma,
            lambda: t.lambda,
        };
    }
}

/// The gain rows of task `t` (m for a PD kind, 0 otherwise).
fn data_rows(cd: &ControllerData, t: &TaskModel) -> usize {
    cd.tasks[t.priority].gains.kp.len()
}
