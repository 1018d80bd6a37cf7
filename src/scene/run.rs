//! The run loop: engine, controller, contact model, τ_msr source and recording, one control
//! step at a time.
//!
//! Step `k` at `t_k = k·dt`: read `q_k, q̇_k` from the engine; update the observer with the
//! torque of step `k−1`; move the obstacle drivers; evaluate the references at `t_k`; the
//! controller computes `τ_k` from `q_k, q̇_k, τ_msr` (τ_msr of the ideal sensor is the true
//! `τ_ext` of step `k−1`); the engine applies `τ_k` (clamped) and steps; the contact forces of
//! that step give the true `τ_ext`; the row of step `k` is recorded.
//!
//! With `[sensing]` ([`crate::sensing`]) the controller and the observer get the measured
//! `q_k, q̇_k` (and `τ_msr` through the joint-torque sensor) instead, and the engine applies
//! the torque of `tau_delay` steps before; the record keeps the true state and adds the
//! measured one. With a model error the controller and the observer compute with
//! [`Scene::control_model`], the engine with the plant's [`Scene::model`].

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use nalgebra::{DVector, Rotation3, UnitQuaternion, Vector3, Vector6};

use super::obstacles::{obstacle_specs, safety_limits};
use super::options::RunOptions;
use super::proximity::ProximityStage;
use super::scene::{positive, ReferenceConfig, Scene};
use super::schema::{ContactModel, MsrSource};
use crate::control::{
    Controller, ControllerKind, Reference as TaskReference, SingularTreatment, TaskKind,
};
use crate::dynamics::Data;
use crate::estimation::{MomentumObserver, ObserverConfig};
use crate::record::{
    ClearanceSegment, Event, EventKind, Exceeded, LimitFigures, LimitStatus, Measured,
    SafetyMonitor, Snapshot, StepRecord, Summary, SummaryBuilder, TaskStatus, Trace,
};
use crate::sensing::Sensors;
use crate::sim::{EngineConfig, IdealContact, SimWorld};
use crate::trajectory::{
    quaternion_error, JointTrajectory, OrientationTrajectory, PointTrajectory,
};

/// The library error a setup or step failure comes from (its [`std::error::Error::source`]).
pub type Cause = Box<dyn std::error::Error + Send + Sync + 'static>;

/// Why a run could not start or did not finish. The message names the scene and what
/// failed; the cause, when there is one, is the [`source`](std::error::Error::source):
/// print the whole line with [`error_chain`](fn@crate::error_chain) (or `anyhow`'s `{:#}`).
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The scene cannot be run as given (bad input, found while building the run).
    #[error("{scene}{}", after_colon(what))]
    Setup {
        /// The scene file.
        scene: String,
        /// What failed: a field or a part of the run (empty when the cause says it all).
        what: String,
        /// The error it failed with.
        #[source]
        cause: Option<Cause>,
    },
    /// The state left the model's bounds (non-finite, or a joint running away).
    #[error("{scene}: diverged at t = {t:.4} s: {what}")]
    Diverged {
        /// The scene's name.
        scene: String,
        /// Simulated time of the step (s).
        t: f64,
        /// What diverged.
        what: String,
    },
    /// The run was told to stop (Ctrl-C).
    #[error("{scene}: interrupted at t = {t:.4} s")]
    Interrupted {
        /// The scene's name.
        scene: String,
        /// Simulated time of the step it stopped before (s).
        t: f64,
    },
    /// A stage of a step failed.
    #[error("{scene}: failed at t = {t:.4} s{}", after_colon(what))]
    Step {
        /// The scene's name.
        scene: String,
        /// Simulated time of the step (s).
        t: f64,
        /// The stage or part that failed (empty when the cause says it all).
        what: String,
        /// The error it failed with.
        #[source]
        cause: Option<Cause>,
    },
}

/// `": what"`, or nothing when `what` is empty.
fn after_colon(what: &str) -> String {
    if what.is_empty() {
        String::new()
    } else {
        format!(": {what}")
    }
}

/// What a run reports while it goes: the recorder and the progress bar.
pub trait RunSink {
    /// A 3-D snapshot at the recording rate, with the trace so far (empty when the run does
    /// not keep it, [`RunOptions::keep_trace`]: take the rows from [`RunSink::step`]).
    fn snapshot(&mut self, _snapshot: &Snapshot, _trace: &Trace) {}
    /// An event.
    fn event(&mut self, _event: &Event) {}
    /// Every control step (for live time series; decimate inside).
    fn step(&mut self, _step: &StepRecord<'_>) {}
    /// Progress: simulated time reached.
    fn progress(&mut self, _t: f64) {}
}

/// A sink that ignores everything.
pub struct NoSink;
impl RunSink for NoSink {}

/// The result of a run: its trace (complete, or up to where it stopped) and summary.
#[derive(Debug)]
pub struct RunOutcome {
    /// Every control step recorded and the events; empty (no rows, no events) when the run
    /// was told not to keep it ([`RunOptions::keep_trace`]).
    pub trace: Trace,
    /// The metrics.
    pub summary: Summary,
    /// Why the run stopped early, if it did.
    pub stopped: Option<RunError>,
}

/// A joint is "running away" above this multiple of its URDF velocity limit.
pub const RUNAWAY_FACTOR: f64 = 10.0;

/// Runs `scene` for `duration` seconds (the scene's own when `None`), keeping the whole
/// trace ([`RunOptions::default`]). Set `stop` to end the run at the next step (Ctrl-C).
pub fn run(
    scene: &Scene,
    duration: Option<f64>,
    sink: &mut dyn RunSink,
    stop: &AtomicBool,
) -> Result<RunOutcome, RunError> {
    run_with(scene, duration, sink, stop, RunOptions::default())
}

/// [`run`] with options: `keep_trace: false` streams every step to `sink` and keeps none,
/// so memory stays flat however long the run.
pub fn run_with(
    scene: &Scene,
    duration: Option<f64>,
    sink: &mut dyn RunSink,
    stop: &AtomicBool,
    options: RunOptions,
) -> Result<RunOutcome, RunError> {
    let mut runner = Runner::with_options(scene, duration, options)?;
    let mut stopped = None;
    while !runner.is_done() {
        if stop.load(Ordering::Relaxed) {
            stopped = Some(RunError::Interrupted {
                scene: scene.name.clone(),
                t: runner.time(),
            });
            break;
        }
        if let Err(e) = runner.step(sink) {
            stopped = Some(e);
            break;
        }
    }
    Ok(runner.finish(stopped, sink))
}

/// A run in progress: the engine, the controller, the references, `τ_msr` and the trace of
/// one scene, advanced one control step at a time by [`Runner::step`] (what [`run`] loops
/// over; the benchmark `sim/full_step_case2` times exactly this step).
pub struct Runner<'s> {
    scene: &'s Scene,
    wall: Instant,
    dt: f64,
    steps: usize,
    k: usize,
    sim: SimWorld,
    controller: Controller,
    refs: Vec<Reference>,
    ori_ref: OrientationTrajectory,
    tool_frame: usize,
    observer: Option<MomentumObserver>,
    /// The sensors of `[sensing]` and the kinematics of the true state (the controller's
    /// data holds those of the measured one); `None`: the controller measures exactly.
    sensing: Option<(Sensors, Data)>,
    singular: Option<(usize, f64)>,
    keep: bool,
    trace: Trace,
    summary: SummaryBuilder,
    q: DVector<f64>,
    qd: DVector<f64>,
    tau_ext: DVector<f64>,
    tau_ext_prev: DVector<f64>,
    tau_msr: DVector<f64>,
    tau_prev: DVector<f64>,
    statuses: Vec<TaskStatus>,
    snapshot_every: usize,
    snapshot: Snapshot,
    was_contact: bool,
    was_singular: bool,
    was_saturated: bool,
    saturated_steps: usize,
    /// Safety figures per obstacle, when a scene obstacle has soft contact or a limit.
    safety: Option<SafetyMonitor>,
    /// Link–obstacle distances, for the avoidance task and the record (when configured).
    proximity: Option<ProximityStage>,
    /// Per joint: at a hard stop after the last step; held at a bound by the controller.
    was_at_stop: Vec<bool>,
    was_limited: Vec<bool>,
    /// Whether the last step's bounds were infeasible (relaxed).
    was_infeasible: bool,
    limits: LimitFigures,
}

impl<'s> Runner<'s> {
    /// Builds the engine, obstacles, controller, references and `τ_msr` source of `scene`
    /// for a run of `duration` seconds (the scene's own when `None`), at `t = 0`.
    pub fn new(scene: &'s Scene, duration: Option<f64>) -> Result<Self, RunError> {
        Self::with_options(scene, duration, RunOptions::default())
    }

    /// [`Runner::new`] with options: `keep_trace: false` keeps no trace (the steps go only to
    /// the sink and the summary).
    pub fn with_options(
        scene: &'s Scene,
        duration: Option<f64>,
        options: RunOptions,
    ) -> Result<Self, RunError> {
        let wall = Instant::now();
        let (n, dt) = (scene.model.nv(), scene.file.engine.dt);
        let steps = run_steps(scene, duration)?;
        let sim = build_engine(scene)?;
        let controller = scene
            .build_controller()
            .map_err(|e| setup_cause(scene, "controller", e))?;
        let (refs, tool_frame, ori_ref) = references_at_start(scene)?;
        let observer = build_observer(scene)?;
        let sensing = build_sensing(scene)?;
        let l = controller.task_count();
        let proximity =
            ProximityStage::new(scene, &sim, &controller).map_err(|m| setup_error(scene, m))?;
        let keep = options.keep_trace;
        let rate_3d = scene.file.recording.rate_3d;
        Ok(Self {
            scene,
            wall,
            dt,
            steps,
            k: 0,
            sim,
            controller,
            refs,
            ori_ref,
            tool_frame,
            observer,
            sensing,
            singular: singular_region(scene),
            keep,
            trace: scene.trace_layout(if keep { steps } else { 0 }),
            summary: SummaryBuilder::new(n, l, dt),
            q: DVector::zeros(n),
            qd: DVector::zeros(n),
            tau_ext: DVector::zeros(n),
            tau_ext_prev: DVector::zeros(n),
            tau_msr: DVector::zeros(n),
            tau_prev: DVector::zeros(n),
            statuses: vec![TaskStatus::default(); l],
            snapshot_every: ((1.0 / (rate_3d * dt)).round() as usize).max(1),
            snapshot: snapshot_buffer(scene),
            was_contact: false,
            was_singular: false,
            was_saturated: false,
            saturated_steps: 0,
            safety: safety_monitor(scene),
            proximity,
            was_at_stop: vec![false; n],
            was_limited: vec![false; n],
            was_infeasible: false,
            limits: LimitFigures::default(),
        })
    }

    /// Control steps of the whole run.
    pub fn total_steps(&self) -> usize {
        self.steps
    }

    /// Control steps taken.
    pub fn steps_taken(&self) -> usize {
        self.k
    }

    /// Whether every step of the run was taken.
    pub fn is_done(&self) -> bool {
        self.k >= self.steps
    }

    /// Simulated time of the next step, `t_k = k·dt` (s).
    pub fn time(&self) -> f64 {
        self.k as f64 * self.dt
    }

    /// The trace so far (empty when the run keeps none).
    pub fn trace(&self) -> &Trace {
        &self.trace
    }

    /// The engine.
    pub fn sim(&self) -> &SimWorld {
        &self.sim
    }

    /// Step `k` (see the module doc), as a list of named stages: read the state, measure it
    /// (`[sensing]`), `τ_msr`,
    /// obstacle drivers and references at `t_k`; control; engine step; the true
    /// interaction; the trace row; events; the 3-D snapshot at the recording rate. An error
    /// is why the run stops at `t_k`; the step may be called past the run's duration (the
    /// trace grows beyond its reserve).
    pub fn step(&mut self, sink: &mut dyn RunSink) -> Result<(), RunError> {
        let t = self.time();
        if self.k == 0 {
            self.warning_events(sink);
        }
        self.read_state(t)?;
        self.measure_state();
        self.measure_tau_msr(t)?;
        self.measure_distances(t)?;
        self.drive_obstacles(t)?;
        let ee_d = self.set_references(t)?;
        self.control(t)?;
        let saturated = self.engine_step(t)?;
        let contact = self.true_interaction();
        self.record_row(t, ee_d, &contact, sink);
        self.contact_events(t, &contact, sink);
        self.singular_events(t, sink);
        self.saturation_events(t, saturated, sink);
        self.safety_figures(t, sink);
        self.stop_events(t, sink);
        self.limit_events(t, sink);
        if self.k % self.snapshot_every == 0 {
            self.snapshot(t, sink);
        }
        self.k += 1;
        Ok(())
    }

    /// Reads `q_k, q̇_k` from the engine; a non-finite or runaway state stops the run.
    fn read_state(&mut self, t: f64) -> Result<(), RunError> {
        let (q, qd) = (&mut self.q, &mut self.qd);
        if let Err(e) = self.sim.read_state(q, qd) {
            return Err(step_cause(self.scene, t, "", e));
        }
        match runaway(&self.scene.model, &self.q, &self.qd) {
            Some(what) => Err(RunError::Diverged {
                scene: self.scene.name.clone(),
                t,
                what,
            }),
            None => Ok(()),
        }
    }

    /// With `[sensing]`: the sensors measure `q_k, q̇_k` (what the controller and the
    /// observer use from here on), and the true state's kinematics are computed for the
    /// record (the tool position, the 3-D snapshot).
    fn measure_state(&mut self) {
        if let Some((sensors, truth)) = self.sensing.as_mut() {
            sensors.measure_state(&self.q, &self.qd);
            crate::dynamics::forward_kinematics(&self.scene.model, truth, &self.q);
        }
    }

    /// `τ_msr` of step `k`: zero, the true `τ_ext` of step `k−1` (ideal sensor, through the
    /// joint-torque sensor of `[sensing]` when there is one), or the observer's residual
    /// after its update with the torque of step `k−1` (and the measured `q_k, q̇_k`).
    fn measure_tau_msr(&mut self, t: f64) -> Result<(), RunError> {
        match self.scene.file.tau_msr.source {
            MsrSource::None => self.tau_msr.fill(0.0),
            MsrSource::Ideal => match self.sensing.as_mut() {
                Some((sensors, _)) => {
                    sensors.measure_tau(&self.tau_ext_prev);
                    self.tau_msr.copy_from(sensors.tau_msr());
                }
                None => self.tau_msr.copy_from(&self.tau_ext_prev),
            },
            MsrSource::Observer => {
                if let Some(obs) = self.observer.as_mut() {
                    if self.k > 0 {
                        let (model, dt) = (self.scene.control_model(), self.dt);
                        let (q, qd) = measured(&self.sensing, &self.q, &self.qd);
                        if let Err(e) = obs.update(model, q, qd, &self.tau_prev, dt) {
                            return Err(step_cause(self.scene, t, "", e));
                        }
                    }
                    self.tau_msr.copy_from(obs.residual());
                }
            }
        }
        Ok(())
    }

    /// The link–obstacle distances at `q_k` and the obstacles' poses after step `k−1`, into
    /// the avoidance task (when the scene measures distances).
    fn measure_distances(&mut self, t: f64) -> Result<(), RunError> {
        let Some(stage) = self.proximity.as_mut() else {
            return Ok(());
        };
        stage
            .update(&self.sim, &mut self.controller)
            .map_err(|message| step_error(self.scene, t, message))
    }

    /// Moves every obstacle's driver to its path's pose at `t`.
    fn drive_obstacles(&mut self, t: f64) -> Result<(), RunError> {
        for (i, path) in self.scene.paths.iter().enumerate() {
            if let Err(e) = self.sim.set_obstacle_driver(i, &path.at(t).0) {
                return Err(step_cause(self.scene, t, "", e));
            }
        }
        Ok(())
    }

    /// Sets every task's reference at `t`; returns the desired tool position of the first
    /// point reference.
    fn set_references(&mut self, t: f64) -> Result<Option<Vector3<f64>>, RunError> {
        let mut ee_d = None;
        for (i, r) in self.refs.iter_mut().enumerate() {
            let applied = r.apply(i, t, &self.scene.model, &mut self.controller, &mut ee_d);
            if let Err(cause) = applied {
                return Err(step_cause(self.scene, t, "", cause));
            }
        }
        Ok(ee_d)
    }

    /// The controller's `τ_k` from `q_k, q̇_k, τ_msr`, and each task's status.
    fn control(&mut self, t: f64) -> Result<(), RunError> {
        let model = self.scene.control_model();
        let (q, qd) = measured(&self.sensing, &self.q, &self.qd);
        if let Err(e) = self.controller.step(model, q, qd, &self.tau_msr) {
            return Err(step_cause(self.scene, t, "controller", e));
        }
        if let Some(stage) = self.proximity.as_mut() {
            stage.record(&self.controller);
        }
        let out = self.controller.output();
        for (s, r) in self.statuses.iter_mut().zip(&out.reports) {
            *s = TaskStatus {
                err: r.error_norm,
                sigma: r.sigma,
                lambda: r.lambda,
            };
        }
        Ok(())
    }

    /// Applies `τ_k` (clamped; `τ_{k−d}` with a torque delay of `[sensing]`) and steps the
    /// engine; returns the number of saturated joints.
    fn engine_step(&mut self, t: f64) -> Result<usize, RunError> {
        let mut tau = &self.controller.output().tau;
        if let Some((sensors, _)) = self.sensing.as_mut() {
            sensors.delay_torque(tau);
            tau = sensors.torque();
        }
        let stepped = self
            .sim
            .apply_joint_torques(tau)
            .and_then(|saturated| self.sim.step().map(|()| saturated));
        stepped.map_err(|e| step_cause(self.scene, t, "", e))
    }

    /// The torque sent to the engine this step, before its clamp: the controller's `τ_k`, or
    /// `τ_{k−d}` through the torque delay of `[sensing]`.
    fn commanded_torque(&self) -> &DVector<f64> {
        match &self.sensing {
            Some((sensors, _)) => sensors.torque(),
            None => &self.controller.output().tau,
        }
    }

    /// The kinematics of the true state `q_k`: the controller's own without `[sensing]`
    /// (its model has the plant's kinematics; a model error changes inertia only).
    fn true_kinematics(&self) -> &Data {
        match &self.sensing {
            Some((_, truth)) => truth,
            None => self.controller.data(),
        }
    }

    /// The true interaction of the step just taken: `τ_ext` (kept for the ideal sensor of
    /// the next step, with the applied torque for the observer) and the contact force.
    fn true_interaction(&mut self) -> Contact {
        let (sim, tau_ext) = (&mut self.sim, &mut self.tau_ext);
        let contact = match self.scene.file.contact.model {
            ContactModel::Ideal => {
                let _ = sim.ideal_joint_torque(tau_ext);
                let f = sim.ideal_contact().map_or(Vector3::zeros(), |c| c.force);
                Contact {
                    force: f,
                    active: f.norm() > 0.0,
                }
            }
            ContactModel::Engine => {
                let _ = sim.contact_joint_torque(tau_ext);
                Contact {
                    force: sim.total_contact_force(),
                    active: !sim.contacts().is_empty(),
                }
            }
            ContactModel::None => {
                tau_ext.fill(0.0);
                Contact {
                    force: Vector3::zeros(),
                    active: false,
                }
            }
        };
        self.tau_ext_prev.copy_from(tau_ext);
        self.tau_prev.copy_from(sim.applied_torques());
        contact
    }

    /// The trace row of step `k`, into the trace (when kept), the summary and the sink.
    fn record_row(
        &mut self,
        t: f64,
        ee_d: Option<Vector3<f64>>,
        contact: &Contact,
        sink: &mut dyn RunSink,
    ) {
        let model = &self.scene.model;
        let data = self.true_kinematics();
        let tool_frame = self.tool_frame;
        let ee_point = model.frame_point(tool_frame, Vector3::zeros());
        let ee = crate::dynamics::point_position(data, &ee_point);
        let r_d = self.ori_ref.eval(t).r;
        let (eta, eps) = quaternion_error(
            &r_d,
            &Rotation3::from_matrix_unchecked(data.of_r[tool_frame]),
        );
        let record = StepRecord {
            t,
            q: &self.q,
            qd: &self.qd,
            tau: self.sim.applied_torques(),
            tau_ext: &self.tau_ext,
            tau_msr: &self.tau_msr,
            ee,
            ee_d: ee_d.unwrap_or(ee),
            ori_eta: eta,
            ori_eps: eps,
            tasks: &self.statuses,
            contact_force: contact.force,
            contact_active: contact.active,
            measured: self.sensing.as_ref().map(|(s, _)| Measured {
                q: s.q(),
                qd: s.qd(),
            }),
            extra: self.proximity.as_ref().map_or(&[], |p| p.values()),
            limits: self.controller.limit_report().map(|r| LimitStatus {
                active: r.active,
                infeasible: !r.feasible,
                scales: &r.scales,
            }),
        };
        let limited = record.limits.is_some_and(|l| l.active > 0);
        self.limits.steps_infeasible += usize::from(record.limits.is_some_and(|l| l.infeasible));
        let tau = &self.controller.output().tau;
        self.limits.push(model, &self.q, &self.qd, tau, limited);
        if self.keep {
            self.trace.push(&record);
        }
        self.summary.push(&record);
        sink.step(&record);
    }

    /// An event at `t`, to the sink and (when kept) the trace.
    fn event(&mut self, t: f64, kind: EventKind, text: String, sink: &mut dyn RunSink) {
        let e = Event { t, kind, text };
        sink.event(&e);
        if self.keep {
            self.trace.events.push(e);
        }
    }

    /// The model's and the engine's warnings ([`super::setup_warnings`]) as events at the
    /// start of the run.
    fn warning_events(&mut self, sink: &mut dyn RunSink) {
        for w in super::setup_warnings(self.scene, &self.sim) {
            self.event(0.0, EventKind::Warning, w, sink);
        }
    }

    /// Contact start / end events.
    fn contact_events(&mut self, t: f64, contact: &Contact, sink: &mut dyn RunSink) {
        if contact.active == self.was_contact {
            return;
        }
        if contact.active {
            let text = format!("contact starts ({:.1} N)", contact.force.norm());
            self.event(t, EventKind::ContactStart, text, sink);
        } else {
            self.event(t, EventKind::ContactEnd, "contact ends".into(), sink);
        }
        self.was_contact = contact.active;
    }

    /// The treated task entering or leaving its singular region (`σ < ε`).
    fn singular_events(&mut self, t: f64, sink: &mut dyn RunSink) {
        let Some((task, epsilon)) = self.singular else {
            return;
        };
        let sigma = self.statuses.get(task).map_or(f64::INFINITY, |s| s.sigma);
        let inside = sigma < epsilon;
        if inside == self.was_singular {
            return;
        }
        let k = task + 1;
        if inside {
            let text =
                format!("task {k} enters its singular region (σ = {sigma:.2e} < ε = {epsilon})");
            self.event(t, EventKind::SingularEnter(k), text, sink);
        } else {
            let text = format!("task {k} leaves its singular region (σ = {sigma:.2e})");
            self.event(t, EventKind::SingularLeave(k), text, sink);
        }
        self.was_singular = inside;
    }

    /// Counts saturated steps; an event when saturation starts, naming the clamped joints.
    fn saturation_events(&mut self, t: f64, saturated: usize, sink: &mut dyn RunSink) {
        if saturated > 0 {
            self.saturated_steps += 1;
        }
        if (saturated > 0) == self.was_saturated {
            return;
        }
        if saturated > 0 {
            let (applied, tau) = (self.sim.applied_torques(), self.commanded_torque());
            let joints: Vec<usize> = (0..applied.len())
                .filter(|&i| (applied[i] - tau[i]).abs() > 1e-12)
                .map(|i| i + 1)
                .collect();
            let list = joints
                .iter()
                .map(|j| j.to_string())
                .collect::<Vec<_>>()
                .join(", ");
            let text = format!("torque saturated at joint(s) {list}");
            self.event(t, EventKind::Saturation(joints), text, sink);
        }
        self.was_saturated = saturated > 0;
    }

    /// Per obstacle: its total contact force and largest soft-patch pressure of the step into
    /// the safety figures; an event when a limit is newly exceeded.
    fn safety_figures(&mut self, t: f64, sink: &mut dyn RunSink) {
        if self.safety.is_none() {
            return;
        }
        for i in 0..self.sim.num_obstacles() {
            let (force, pressure) = obstacle_load(&self.sim, i);
            let Some(monitor) = self.safety.as_mut() else {
                return;
            };
            let exceeded = monitor.push(i, (t, self.dt), force, pressure);
            for e in exceeded.into_iter().flatten() {
                let text = self
                    .safety
                    .as_ref()
                    .and_then(|m| m.get(i))
                    .map_or_else(String::new, |s| limit_text(s, e));
                self.event(t, EventKind::LimitExceeded(i), text, sink);
            }
        }
    }

    /// A joint arriving at a hard stop of the engine.
    fn stop_events(&mut self, t: f64, sink: &mut dyn RunSink) {
        for i in 0..self.was_at_stop.len() {
            let at = self.sim.at_stop()[i];
            if at && !self.was_at_stop[i] {
                let text = format!("joint {} hits its hard stop", i + 1);
                self.event(t, EventKind::StopHit(i + 1), text, sink);
            }
            self.was_at_stop[i] = at;
        }
    }

    /// A joint entering or leaving the controller's saturation (a bound row held); the
    /// start of a stretch of steps whose bounds could not all be met.
    fn limit_events(&mut self, t: f64, sink: &mut dyn RunSink) {
        let relaxed = self.controller.limit_report().filter(|r| !r.feasible);
        let widen = relaxed.map(|r| r.relaxation);
        if let Some(widen) = widen.filter(|_| !self.was_infeasible) {
            let text = format!("bounds infeasible: the box rows relaxed by {widen:.3} rad/s²");
            self.event(t, EventKind::BoundsInfeasible, text, sink);
        }
        self.was_infeasible = widen.is_some();
        for i in 0..self.was_limited.len() {
            let Some(now) = self.controller.limit_report().map(|r| r.joints[i]) else {
                return;
            };
            if now == self.was_limited[i] {
                continue;
            }
            self.was_limited[i] = now;
            let (kind, text) = if now {
                (
                    EventKind::LimitEnter(i + 1),
                    format!("joint {} held at a bound", i + 1),
                )
            } else {
                (
                    EventKind::LimitLeave(i + 1),
                    format!("joint {} leaves its bound", i + 1),
                )
            };
            self.event(t, kind, text, sink);
        }
    }

    /// The 3-D snapshot at `t`: body placements, obstacle frames and contacts, to the sink.
    fn snapshot(&mut self, t: f64, sink: &mut dyn RunSink) {
        let data = match &self.sensing {
            Some((_, truth)) => truth,
            None => self.controller.data(),
        };
        let (sim, snapshot) = (&self.sim, &mut self.snapshot);
        snapshot.t = t;
        snapshot.bodies.clear();
        snapshot
            .bodies
            .extend((0..=self.scene.model.nv()).map(|i| data.body_pose(i)));
        snapshot.obstacles.clear();
        snapshot
            .obstacles
            .extend((0..sim.num_obstacles()).filter_map(|i| sim.obstacle_pose(i).ok()));
        snapshot.contacts.clear();
        match self.scene.file.contact.model {
            ContactModel::Ideal => snapshot.contacts.extend(
                sim.ideal_contact()
                    .filter(|c| c.force.norm() > 0.0)
                    .map(|c| (c.point, c.force)),
            ),
            ContactModel::Engine => snapshot
                .contacts
                .extend(sim.contacts().iter().map(|c| (c.point, c.force))),
            ContactModel::None => {}
        }
        snapshot.clearance.clear();
        if let Some(stage) = &self.proximity {
            let pairs = stage
                .pairs(&self.controller)
                .map(|(p, h)| ClearanceSegment {
                    link: p.link_point,
                    obstacle: p.obstacle_point,
                    distance: p.distance,
                    activation: h,
                });
            snapshot.clearance.extend(pairs);
        }
        sink.snapshot(snapshot, &self.trace);
        sink.progress(t);
    }

    /// Ends the run: records why it stopped early (if it did) as an event, and computes the
    /// summary.
    pub fn finish(mut self, stopped: Option<RunError>, sink: &mut dyn RunSink) -> RunOutcome {
        let dt = self.dt;
        if let Some(e) = &stopped {
            let ev = Event {
                t: self.summary.len() as f64 * dt,
                kind: EventKind::Stopped,
                text: crate::error_chain(e),
            };
            sink.event(&ev);
            if self.keep {
                self.trace.events.push(ev);
            }
        }
        let mut summary = self.summary.finish(
            &self.scene.name,
            self.saturated_steps,
            self.wall.elapsed().as_secs_f64(),
        );
        if let Some(m) = &self.safety {
            summary.safety = m.figures().to_vec();
        }
        summary.joint_dynamics = crate::record::joint_dynamics_line(&self.scene.model.joints);
        if let Some(stage) = &self.proximity {
            summary.avoidance = stage.clearance(dt);
        }
        self.limits.stops_hit = self.sim.stop_hits();
        self.limits.steps_clamped = self.saturated_steps;
        if self.scene.limits.is_some() || self.limits.stops_hit > 0 {
            summary.limits = Some(self.limits);
        }
        RunOutcome {
            trace: self.trace,
            summary,
            stopped,
        }
    }
}

/// The speed (rad/s or m/s) above which a joint with no velocity limit is running away.
pub const RUNAWAY_SPEED_UNLIMITED: f64 = 100.0;

/// A non-finite or runaway state: the first offending joint, as a message (joints counted
/// from 1, as in the scene file). A joint runs away above [`RUNAWAY_FACTOR`] × its URDF
/// velocity limit, or above [`RUNAWAY_SPEED_UNLIMITED`] when it has none.
fn runaway(
    model: &crate::model::RobotModel,
    q: &DVector<f64>,
    qd: &DVector<f64>,
) -> Option<String> {
    for (i, j) in model.joints.iter().enumerate() {
        if !q[i].is_finite() || !qd[i].is_finite() {
            return Some(format!(
                "joint {} state is not finite (q = {}, q̇ = {})",
                i + 1,
                q[i],
                qd[i]
            ));
        }
        let v = j.limits.velocity;
        let (limit, bound) = if v.is_finite() {
            (
                RUNAWAY_FACTOR * v,
                format!("{RUNAWAY_FACTOR}× its limit {v:.2} rad/s"),
            )
        } else {
            (
                RUNAWAY_SPEED_UNLIMITED,
                format!("{RUNAWAY_SPEED_UNLIMITED} rad/s (it has no velocity limit)"),
            )
        };
        if qd[i].abs() > limit {
            return Some(format!(
                "joint {} speed {:.1} rad/s exceeds {bound}",
                i + 1,
                qd[i]
            ));
        }
    }
    None
}

/// Control steps of a run of `duration` seconds (the scene's own when `None`).
fn run_steps(scene: &Scene, duration: Option<f64>) -> Result<usize, RunError> {
    let duration = duration.unwrap_or(scene.file.duration);
    if !positive(duration) {
        let message = format!("--duration must be > 0, got {duration}");
        return Err(setup_error(scene, message));
    }
    Ok((duration / scene.file.engine.dt).round() as usize)
}

/// The references of `scene`'s tasks, starting from the pose at `q0`; the tool frame and
/// the orientation reference the recording compares the tool with.
fn references_at_start(
    scene: &Scene,
) -> Result<(Vec<Reference>, usize, OrientationTrajectory), RunError> {
    let mut data0 = crate::dynamics::Data::new(&scene.model);
    crate::dynamics::forward_kinematics(&scene.model, &mut data0, &scene.q0);
    let refs = build_references(scene, &data0)?;
    let tool_frame = tool_frame(scene);
    let ori_ref = orientation_reference(&refs, &data0, tool_frame);
    Ok((refs, tool_frame, ori_ref))
}

/// The 3-D snapshot buffer, reserved for the robot's bodies, the obstacles and 64 contacts.
fn snapshot_buffer(scene: &Scene) -> Snapshot {
    Snapshot {
        t: 0.0,
        bodies: Vec::with_capacity(scene.model.nv() + 1),
        obstacles: Vec::with_capacity(scene.file.obstacles.len()),
        contacts: Vec::with_capacity(64),
        clearance: Vec::with_capacity(scene.extra_columns.len()),
    }
}

/// A setup error of `scene`: bad input, naming the scene file (and the field).
fn setup_error(scene: &Scene, message: String) -> RunError {
    RunError::Setup {
        scene: scene.path.display().to_string(),
        what: message,
        cause: None,
    }
}

/// A setup error of `scene` in `what` (a field or a part; may be empty), caused by `cause`.
fn setup_cause(scene: &Scene, what: &str, cause: impl Into<Cause>) -> RunError {
    RunError::Setup {
        scene: scene.path.display().to_string(),
        what: what.to_string(),
        cause: Some(cause.into()),
    }
}

/// The engine of `scene` at `t = 0`: the world, its obstacles ([`obstacle_specs`]), the
/// ideal contact (when the scene's contact model is ideal) and the initial state.
fn build_engine(scene: &Scene) -> Result<SimWorld, RunError> {
    let (model, file) = (&scene.model, &scene.file);
    let config = EngineConfig {
        dt: file.engine.dt,
        substeps: file.engine.substeps,
        gravity: model.gravity,
        obstacle_friction: file.engine.obstacle_friction,
        mesh_collision: file.engine.mesh_collision,
        self_collision: file.engine.self_collision,
        joint_limits: file.engine.joint_limits,
        clamp_torques: file.engine.clamp_torques,
        contact_recycle_distance: file.engine.contact_recycle_distance,
    };
    let mut sim = SimWorld::new(model, &config).map_err(|e| setup_cause(scene, "", e))?;
    for spec in obstacle_specs(scene) {
        let name = spec.name.clone();
        sim.add_obstacle(spec)
            .map_err(|e| setup_cause(scene, &format!("obstacle '{name}'"), e))?;
    }
    if file.contact.model == ContactModel::Ideal {
        sim.set_ideal_contact(Some(ideal_contact(scene)?))
            .map_err(|e| setup_cause(scene, "contact", e))?;
    }
    sim.set_state(&scene.q0, &scene.qd0)
        .map_err(|e| setup_cause(scene, "", e))?;
    super::engine_check::check_colliders(scene, &sim).map_err(|m| setup_error(scene, m))?;
    Ok(sim)
}

/// The engine `scene` runs on (as [`Runner::new`] builds it), e.g. to inspect its colliders
/// or its warnings ([`super::setup_warnings`]) without a run (a run logs them as warning
/// events, which `scene` prints).
pub fn scene_engine(scene: &Scene) -> Result<SimWorld, RunError> {
    build_engine(scene)
}

/// Obstacle `i`'s total contact force on the robot (N) and the largest pressure of its soft
/// patches (N/cm², [`SoftPatch::pressure`](crate::sim::SoftPatch::pressure)), if any.
fn obstacle_load(sim: &SimWorld, i: usize) -> (f64, Option<f64>) {
    let of = |o: Option<usize>| o == Some(i);
    let contacts = sim.contacts().iter().filter(|c| of(c.obstacle));
    let force = contacts.map(|c| c.force).sum::<Vector3<f64>>().norm();
    let pressure = sim
        .soft_contacts()
        .iter()
        .filter(|p| of(p.contact.obstacle))
        .filter_map(|p| p.pressure())
        .reduce(f64::max);
    (force, pressure)
}

/// The event text of a limit exceeded.
fn limit_text(s: &crate::record::ObstacleSafety, e: Exceeded) -> String {
    match e {
        Exceeded::Force(f) => format!(
            "{}: contact force {f:.1} N above max_force {} N",
            s.name,
            s.limits.max_force.unwrap_or(0.0)
        ),
        Exceeded::Pressure(p) => format!(
            "{}: contact pressure {p:.2} N/cm² above max_pressure {} N/cm²",
            s.name,
            s.limits.max_pressure.unwrap_or(0.0)
        ),
    }
}

/// The safety monitor of `scene`'s obstacles, when one has soft contact or a limit.
fn safety_monitor(scene: &Scene) -> Option<SafetyMonitor> {
    let obstacles = &scene.file.obstacles;
    let any = obstacles.iter().any(|o| {
        o.contact_stiffness.is_some() || o.max_force.is_some() || o.max_pressure.is_some()
    });
    any.then(|| SafetyMonitor::new(obstacles.iter().map(|o| (o.name.clone(), safety_limits(o)))))
}

/// The ideal contact of `scene`: its `contact.obstacle` (the first when unnamed) against
/// `contact.point`, at the contact stiffness.
fn ideal_contact(scene: &Scene) -> Result<IdealContact, RunError> {
    let (model, file) = (&scene.model, &scene.file);
    let obstacle = match &file.contact.obstacle {
        Some(o) => file
            .obstacles
            .iter()
            .position(|x| &x.name == o)
            .unwrap_or(0),
        None => 0,
    };
    let frame = model
        .frame_id(&file.contact.point.frame)
        .ok_or_else(|| setup_error(scene, "contact.point.frame: unknown frame".into()))?;
    Ok(IdealContact {
        obstacle,
        point: model.frame_point(frame, Vector3::from(file.contact.point.offset)),
        stiffness: file.contact.stiffness,
    })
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
fn build_references(
    scene: &Scene,
    data0: &crate::dynamics::Data,
) -> Result<Vec<Reference>, RunError> {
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
    data0: &crate::dynamics::Data,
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

/// `q_k, q̇_k` as the controller sees them: the sensors' measurement with `[sensing]`, else
/// the true `q`, `q̇`.
fn measured<'a>(
    sensing: &'a Option<(Sensors, Data)>,
    q: &'a DVector<f64>,
    qd: &'a DVector<f64>,
) -> (&'a DVector<f64>, &'a DVector<f64>) {
    match sensing {
        Some((sensors, _)) => (sensors.q(), sensors.qd()),
        None => (q, qd),
    }
}

/// The sensors of `scene`'s `[sensing]` and a workspace for the true state's kinematics.
fn build_sensing(scene: &Scene) -> Result<Option<(Sensors, Data)>, RunError> {
    let Some(config) = &scene.file.sensing else {
        return Ok(None);
    };
    let (n, dt) = (scene.model.nv(), scene.file.engine.dt);
    let sensors = config
        .build(n, dt)
        .map_err(|e| setup_error(scene, format!("sensing.{e}")))?;
    Ok(Some((sensors, Data::new(&scene.model))))
}

/// The momentum observer of `scene`, when `τ_msr` comes from one.
fn build_observer(scene: &Scene) -> Result<Option<MomentumObserver>, RunError> {
    if scene.file.tau_msr.source != MsrSource::Observer {
        return Ok(None);
    }
    let cfg: ObserverConfig = scene
        .file
        .tau_msr
        .observer_gain
        .clone()
        .try_into()
        .map(|gain| ObserverConfig { gain })
        .map_err(|e| setup_cause(scene, "tau_msr.observer_gain", e))?;
    let obs = cfg
        .build("tau_msr", scene.control_model(), &scene.q0, &scene.qd0)
        .map_err(|e| setup_cause(scene, "", e))?;
    Ok(Some(obs))
}

/// The treated task and `ε` of the singular region whose entering and leaving are events.
fn singular_region(scene: &Scene) -> Option<(usize, f64)> {
    match &scene.controller.controller {
        ControllerKind::Priority { singular, .. } => match singular {
            SingularTreatment::Dls { task, epsilon, .. }
            | SingularTreatment::Damped { task, epsilon, .. } => Some((*task, *epsilon)),
            SingularTreatment::None => None,
        },
        ControllerKind::TorqueLevel => None,
    }
}

/// Where a task of `kind` starts (`data0`: the kinematics at `q0`): its point and its
/// frame's orientation (the tip's for tasks without a frame).
fn task_start(
    model: &crate::model::RobotModel,
    data0: &crate::dynamics::Data,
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
    data0: &crate::dynamics::Data,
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

/// Step `t` of `scene` failed: `message` says why.
fn step_error(scene: &Scene, t: f64, message: String) -> RunError {
    RunError::Step {
        scene: scene.name.clone(),
        t,
        what: message,
        cause: None,
    }
}

/// Step `t` of `scene` failed in `what` (may be empty), caused by `cause`.
fn step_cause(scene: &Scene, t: f64, what: &str, cause: impl Into<Cause>) -> RunError {
    RunError::Step {
        scene: scene.name.clone(),
        t,
        what: what.to_string(),
        cause: Some(cause.into()),
    }
}

/// The contact of one step: the total force on the robot (N, world) and whether any acts.
struct Contact {
    force: Vector3<f64>,
    active: bool,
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
        t: f64,
        model: &crate::model::RobotModel,
        controller: &mut Controller,
        ee_d: &mut Option<Vector3<f64>>,
    ) -> Result<(), Cause> {
        let reference = match self {
            Reference::Point(p) => {
                let s = p.eval(t);
                ee_d.get_or_insert(s.x);
                TaskReference::Position {
                    p: s.x,
                    v: s.dx,
                    a: s.ddx,
                }
            }
            Reference::Orientation(o) => {
                let s = o.eval(t);
                TaskReference::Orientation {
                    q: UnitQuaternion::from_rotation_matrix(&s.r),
                    w: s.w,
                    dw: s.dw,
                }
            }
            Reference::Pose(p, o) => {
                let (a, b) = (p.eval(t), o.eval(t));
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::RobotModel;

    fn lwr() -> RobotModel {
        let urdf = concat!(env!("CARGO_MANIFEST_DIR"), "/robots/lwr4.urdf");
        RobotModel::from_urdf_file(urdf, "tool").expect("LWR URDF loads")
    }

    /// A runaway message names the joint's limit, or says it has none (never "limit inf").
    #[test]
    fn runaway_message_names_the_limit_or_its_absence() {
        let mut model = lwr();
        let (q, mut qd) = (DVector::zeros(7), DVector::zeros(7));
        assert_eq!(runaway(&model, &q, &qd), None);
        qd[2] = 30.0;
        let msg = runaway(&model, &q, &qd).expect("22.3 rad/s exceeded");
        assert_eq!(
            msg,
            "joint 3 speed 30.0 rad/s exceeds 10× its limit 2.23 rad/s"
        );
        model.joints[2].limits.velocity = f64::INFINITY;
        assert_eq!(
            runaway(&model, &q, &qd),
            None,
            "30 rad/s is fine without a limit"
        );
        qd[2] = -150.0;
        let msg = runaway(&model, &q, &qd).expect("100 rad/s exceeded");
        assert_eq!(
            msg,
            "joint 3 speed -150.0 rad/s exceeds 100 rad/s (it has no velocity limit)"
        );
        assert!(!msg.contains("inf"));
    }

    /// A failure keeps the library error it comes from as its `source`, and the one line
    /// the binaries print is the message followed by that cause.
    #[test]
    fn a_setup_failure_keeps_its_cause_as_the_source() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/case2_engine_msr.toml");
        let mut scene = Scene::load(std::path::Path::new(path), &[]).expect("scene loads");
        scene.q0 = DVector::zeros(3);
        let e = Runner::new(&scene, Some(0.01))
            .err()
            .expect("q0 of 3 joints fails");
        assert!(matches!(e, RunError::Setup { .. }));
        let cause = std::error::Error::source(&e).expect("the engine's error is the source");
        let line = crate::error_chain(&e);
        assert_eq!(line, format!("{}: {cause}", e), "{line}");
        assert!(line.starts_with(path), "{line}");
    }
}
