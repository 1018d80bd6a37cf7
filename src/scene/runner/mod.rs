//! The [`Runner`]: one control step at a time, as a list of named stages over their owners
//! (the order of a step: [`Runner::step`]). With `[sensing]` ([`crate::sensing`]) the
//! controller and the observer get the measured `q_k, q̇_k` (and `τ_msr` through the
//! joint-torque sensor), the engine the torque of `tau_delay` steps before; the record keeps
//! the true state and adds the measured one. The observer is given the commanded torque (the
//! controller's, before the delay and the clamp), never the applied one. With a model error
//! the controller and the observer compute with [`Scene::control_model`], the engine with
//! [`Scene::model`].

use std::time::Instant;

use nalgebra::{DVector, Rotation3, Vector3};

use super::events::{safety_figures, Events};
use super::interaction::{measure_tau_msr, true_interaction, Contact, Torques};
use super::loaded::Scene;
use super::options::RunOptions;
use super::proximity::{ProximityStage, SelfContactChange};
use super::references::References;
use super::run_error::{setup_cause, setup_error, step_cause, step_error, RunError};
use super::run_record::RunRecord;
use super::setup::{
    build_engine, build_observer, build_sensing, commanded_torque, measured, run_steps, runaway,
    safety_monitor, singular_region, true_kinematics,
};
use super::sink::RunSink;
use super::ssm_stage::{extra_row, SsmStage};
use super::stack_stage::StackStage;
use crate::control::Controller;
use crate::dynamics::Data;
use crate::estimation::MomentumObserver;
use crate::record::{EventKind, LimitStatus, Measured, SafetyMonitor, StepRecord, TaskStatus};
use crate::sensing::Sensors;
use crate::sim::SimWorld;
use crate::trajectory::quaternion_error;

mod access;
mod external;
mod finish;

use external::own_or_external;

/// A run in progress, one control step at a time ([`Runner::step`], what [`run`](fn@super::run)
/// loops over and the benchmark `sim/full_step_case2` times). It keeps the order of the
/// stages; each stage's data has its owner (sensors, observer, proximity, safety, events, record).
pub struct Runner<'s> {
    scene: &'s Scene,
    wall: Instant,
    dt: f64,
    steps: usize,
    k: usize,
    sim: SimWorld,
    controller: Controller,
    refs: References,
    /// The true `q_k`, `q̇_k` read from the engine (n each).
    q: DVector<f64>,
    qd: DVector<f64>,
    /// `τ_ext`, `τ_msr` and the torque applied at the last step.
    torques: Torques,
    /// The momentum observer, when `τ_msr` comes from one.
    observer: Option<MomentumObserver>,
    /// The sensors of `[sensing]` and the kinematics of the true state (the controller's
    /// data holds those of the measured one); `None`: the controller measures exactly.
    sensing: Option<(Sensors, Data)>,
    /// Safety figures per obstacle, when a scene obstacle has soft contact or a limit.
    safety: Option<SafetyMonitor>,
    /// Link–obstacle distances, for the avoidance task and the record (when configured).
    proximity: Option<ProximityStage>,
    /// The changes of the task stack (`[[events]]`), when the scene has some.
    stack: Option<StackStage>,
    /// Speed and separation monitoring (`[speed_separation]`), when the scene has it.
    ssm: Option<SsmStage>,
    events: Events,
    rec: RunRecord,
    /// The caller's torque (n), applied instead of the controller's while the flag is set
    /// ([`Runner::step_with_torque`]).
    external: (bool, DVector<f64>),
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
        let refs = References::new(scene)?;
        let observer = build_observer(scene)?;
        let sensing = build_sensing(scene)?;
        let proximity =
            ProximityStage::new(scene, &sim, &controller).map_err(|m| setup_error(scene, m))?;
        let extra = proximity.as_ref().map_or(0, |p| p.values().len());
        let stack = StackStage::new(&scene.stack_events, scene.task_labels(), extra);
        let prior = stack.as_ref().map_or(extra, |s| s.row().len());
        let ssm = SsmStage::new(scene, &sim, prior, proximity.as_ref())
            .map_err(|m| setup_error(scene, m))?;
        Ok(Self {
            scene,
            wall,
            dt,
            steps,
            k: 0,
            sim,
            controller,
            refs,
            q: DVector::zeros(n),
            qd: DVector::zeros(n),
            torques: Torques::zeros(n),
            observer,
            sensing,
            safety: safety_monitor(scene),
            proximity,
            stack,
            ssm,
            events: Events::new(n, singular_region(scene)),
            rec: RunRecord::new(scene, steps, dt, options.keep_trace),
            external: (false, DVector::zeros(n)),
        })
    }

    /// Step `k` at `t_k = k·dt`, as a list of named stages: read `q_k, q̇_k` from the engine
    /// and measure them (`[sensing]`); `τ_msr` (the ideal sensor's is the true `τ_ext` of
    /// step `k−1`, the observer is updated with the torque commanded at step `k−1`); the
    /// distances, the obstacle drivers and the references at `t_k`; the controller's `τ_k`; the engine
    /// applies it (clamped) and steps; the true interaction of that step; the trace row;
    /// the events; the 3-D snapshot at the recording rate. An error is why the run stops at `t_k`; the step may be called
    /// past the run's duration (the trace grows beyond its reserve).
    pub fn step(&mut self, sink: &mut dyn RunSink) -> Result<(), RunError> {
        let t = self.time();
        if self.k == 0 {
            for w in super::setup_warnings(self.scene, &self.sim) {
                self.rec.log.event(0.0, EventKind::Warning, w, sink);
            }
        }
        self.read_state(t)?;
        self.measure_state();
        self.measure_tau_msr(t)?;
        self.measure_distances(t)?;
        self.drive_obstacles(t)?;
        // `[speed_separation]`: the separations, `S_p` and the references' progress.
        let prox = self.proximity.as_ref().map(|p| p.queries());
        let (sim, log, dt) = (&self.sim, &mut self.rec.log, self.dt);
        let ssm = self
            .ssm
            .as_mut()
            .map(|s| s.update((sim, prox), (t, dt), log, sink));
        let progress = ssm.transpose().map_err(|m| step_error(self.scene, t, m))?;
        let ee_d = self
            .refs
            .set(t, progress, &self.scene.model, &mut self.controller)
            .map_err(|cause| step_cause(self.scene, t, "", cause))?;
        if let Some(stage) = self.stack.as_mut() {
            let (c, log) = (&mut self.controller, &mut self.rec.log);
            let started = stage.start((t, self.dt), c, log, sink);
            started.map_err(|m| step_error(self.scene, t, m))?;
        }
        self.control(t)?;
        if let Some(stage) = self.stack.as_mut() {
            let values = self.proximity.as_ref().map_or(&[][..], |p| p.values());
            let (c, log) = (&self.controller, &mut self.rec.log);
            stage.after((t, self.dt), c, values, log, sink);
        }
        let saturated = self.engine_step(t)?;
        let contact = true_interaction(
            &mut self.sim,
            self.scene.file.contact.model,
            &mut self.torques,
            &self.controller.output().tau,
        );
        self.watch_self_contact(t, sink);
        self.record_row(t, ee_d, &contact, sink);
        self.log_events(t, saturated, &contact, sink);
        if self.k.is_multiple_of(self.rec.snapshot_every) {
            let data = true_kinematics(&self.sensing, &self.controller);
            let proximity = self.proximity.as_ref().map(|p| (p, &self.controller));
            let contact = self.scene.file.contact.model;
            self.rec
                .snapshot(t, (data, &self.sim, contact, proximity), sink);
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

    /// `τ_msr` of step `k` ([`measure_tau_msr`]).
    fn measure_tau_msr(&mut self, t: f64) -> Result<(), RunError> {
        let (model, q, qd) = (self.scene.control_model(), &self.q, &self.qd);
        let observer = self.observer.as_mut().map(|o| (o, self.k > 0));
        let source = (self.scene.file.tau_msr.source, &mut self.sensing, observer);
        measure_tau_msr(source, &mut self.torques, (model, q, qd), self.dt)
            .map_err(|e| step_cause(self.scene, t, "", e))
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
        for (h, path) in self.sim.obstacle_handles().zip(&self.scene.paths) {
            if let Err(e) = self.sim.set_obstacle_driver(h, &path.at(t).0) {
                return Err(step_cause(self.scene, t, "", e));
            }
        }
        Ok(())
    }

    /// The controller's `τ_k` from `q_k, q̇_k, τ_msr`, and each task's status.
    fn control(&mut self, t: f64) -> Result<(), RunError> {
        let model = self.scene.control_model();
        let (q, qd) = measured(&self.sensing, &self.q, &self.qd);
        if let Err(e) = self.controller.step(model, q, qd, &self.torques.tau_msr) {
            return Err(step_cause(self.scene, t, "controller", e));
        }
        if let Some(stage) = self.proximity.as_mut() {
            stage.record(&self.controller);
        }
        let out = self.controller.output();
        for (s, r) in self.rec.statuses.iter_mut().zip(&out.reports) {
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
        let mut tau = own_or_external(&self.external, &self.controller);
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

    /// With `[engine] self_collision`: whether two links touch after the engine's step, into
    /// the row (and the stack stage's copy of it), an event when a self-contact starts or the
    /// last one ends.
    fn watch_self_contact(&mut self, t: f64, sink: &mut dyn RunSink) {
        let Some(stage) = self.proximity.as_mut() else {
            return;
        };
        let change = stage.self_contact(&self.sim);
        if let Some(s) = self.stack.as_mut() {
            s.copy_proximity(stage.values());
        }
        let log = &mut self.rec.log;
        match change {
            Some(SelfContactChange::Start(pair)) => {
                let text = format!("self-contact starts ({pair})");
                log.event(t, EventKind::SelfContactStart, text, sink);
            }
            Some(SelfContactChange::End) => {
                let text = "self-contact ends".to_string();
                log.event(t, EventKind::SelfContactEnd, text, sink);
            }
            None => {}
        }
    }

    /// The trace row of step `k`, into the record (trace when kept, summary, sink).
    fn record_row(
        &mut self,
        t: f64,
        ee_d: Option<Vector3<f64>>,
        contact: &Contact,
        sink: &mut dyn RunSink,
    ) {
        let model = &self.scene.model;
        let data = true_kinematics(&self.sensing, &self.controller);
        let tool_frame = self.refs.tool_frame;
        let ee_point = model.frame_point(tool_frame, Vector3::zeros());
        let ee = crate::dynamics::point_position(data, &ee_point);
        let r_d = self.refs.orientation.eval(t).r;
        let (eta, eps) = quaternion_error(
            &r_d,
            &Rotation3::from_matrix_unchecked(data.of_r[tool_frame]),
        );
        let record = StepRecord {
            t,
            q: &self.q,
            qd: &self.qd,
            tau: self.sim.applied_torques(),
            tau_ext: &self.torques.tau_ext,
            tau_msr: &self.torques.tau_msr,
            ee,
            ee_d: ee_d.unwrap_or(ee),
            ori_eta: eta,
            ori_eps: eps,
            tasks: &self.rec.statuses,
            contact_force: contact.force,
            contact_active: contact.active,
            measured: self.scene.has_measured().then(|| {
                let (q, qd) = measured(&self.sensing, &self.q, &self.qd);
                let tau_cmd = &self.controller.output().tau;
                Measured { q, qd, tau_cmd }
            }),
            extra: extra_row(&self.stack, &self.proximity, &mut self.ssm),
            limits: self.controller.limit_report().map(|r| LimitStatus {
                active: r.active,
                infeasible: !r.feasible,
                scales: &r.scales,
            }),
        };
        let tau = own_or_external(&self.external, &self.controller);
        let bounds = record.limits.as_ref();
        self.rec.limits.push(model, &self.q, &self.qd, tau, bounds);
        self.rec.log.push(&record, sink);
    }

    /// The events of the step: contact, the singular region, saturation, safety limits,
    /// hard stops and the controller's bounds, in that order.
    fn log_events(&mut self, t: f64, saturated: usize, contact: &Contact, sink: &mut dyn RunSink) {
        let (events, rec) = (&mut self.events, &mut self.rec.log);
        events.contact(t, contact, rec, sink);
        events.singular(t, &self.rec.statuses, rec, sink);
        let applied = self.sim.applied_torques();
        let commanded = match &self.sensing {
            Some(_) => commanded_torque(&self.sensing, &self.controller),
            None => own_or_external(&self.external, &self.controller),
        };
        events.saturation(t, (saturated, applied, commanded), rec, sink);
        if let Some(monitor) = self.safety.as_mut() {
            safety_figures(monitor, &self.sim, (t, self.dt), rec, sink);
        }
        events.stops(t, &self.sim, rec, sink);
        events.soft_chatter(t, &self.sim, rec, sink);
        events.bounds(t, &self.controller, rec, sink);
    }
}
