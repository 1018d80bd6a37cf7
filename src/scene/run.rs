//! The run loop: engine, controller, contact model, τ_msr source and recording, one control
//! step at a time.
//!
//! Step `k` at `t_k = k·dt`: read `q_k, q̇_k` from the engine; update the observer with the
//! torque of step `k−1`; move the obstacle drivers; evaluate the references at `t_k`; the
//! controller computes `τ_k` from `q_k, q̇_k, τ_msr` (τ_msr of the ideal sensor is the true
//! `τ_ext` of step `k−1`); the engine applies `τ_k` (clamped) and steps; the contact forces of
//! that step give the true `τ_ext`; the row of step `k` is recorded.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use nalgebra::{DVector, Rotation3, UnitQuaternion, Vector3, Vector6};

use super::options::RunOptions;
use super::scene::{positive, ReferenceConfig, Scene};
use super::schema::{ContactModel, MsrSource, ObstacleBody};
use crate::control::{
    Controller, ControllerKind, Reference as TaskReference, SingularTreatment, TaskKind,
};
use crate::estimation::{MomentumObserver, ObserverConfig};
use crate::record::{
    Event, EventKind, Snapshot, StepRecord, Summary, SummaryBuilder, TaskStatus, Trace,
};
use crate::sim::{Coupling, EngineConfig, IdealContact, ObstacleMode, ObstacleSpec, SimWorld};
use crate::trajectory::{
    quaternion_error, JointTrajectory, OrientationTrajectory, PointTrajectory,
};

/// Why a run could not start or did not finish.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error("{scene}: {message}")]
    Setup { scene: String, message: String },
    #[error("{scene}: diverged at t = {t:.4} s: {what}")]
    Diverged { scene: String, t: f64, what: String },
    #[error("{scene}: interrupted at t = {t:.4} s")]
    Interrupted { scene: String, t: f64 },
    #[error("{scene}: failed at t = {t:.4} s: {message}")]
    Step {
        scene: String,
        t: f64,
        message: String,
    },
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
        // A setup error is bad input: it names the scene file (and the field).
        let name = scene.path.display().to_string();
        let setup = |message: String| RunError::Setup {
            scene: name.clone(),
            message,
        };
        let model = &scene.model;
        let n = model.nv();
        let file = &scene.file;
        let dt = file.engine.dt;
        let duration = duration.unwrap_or(file.duration);
        if !positive(duration) {
            return Err(setup(format!("--duration must be > 0, got {duration}")));
        }
        let steps = (duration / dt).round() as usize;

        // The engine and the obstacles.
        let config = EngineConfig {
            dt,
            substeps: file.engine.substeps,
            gravity: model.gravity,
            obstacle_friction: file.engine.obstacle_friction,
        };
        let mut sim = SimWorld::new(model, &config).map_err(|e| setup(e.to_string()))?;
        let mode = match file.contact.model {
            ContactModel::Engine => ObstacleMode::Coupled(Coupling {
                stiffness: file.contact.stiffness,
                damping_ratio: file.contact.damping_ratio,
                gravity: false,
            }),
            ContactModel::Ideal | ContactModel::None => ObstacleMode::Virtual,
        };
        for (o, path) in file.obstacles.iter().zip(&scene.paths) {
            let pose = path.at(0.0).0;
            let mut spec = match o.body {
                ObstacleBody::Forearm | ObstacleBody::ForearmAndHand => {
                    ObstacleSpec::forearm_and_hand(pose, mode)
                }
                ObstacleBody::Torso => ObstacleSpec::torso(pose, mode),
            };
            if o.body == ObstacleBody::Forearm {
                spec.parts.truncate(1);
            }
            spec.name = o.name.clone();
            sim.add_obstacle(spec)
                .map_err(|e| setup(format!("obstacle '{}': {e}", o.name)))?;
        }
        if file.contact.model == ContactModel::Ideal {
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
                .ok_or_else(|| setup("contact.point.frame: unknown frame".into()))?;
            let point = model.frame_point(frame, Vector3::from(file.contact.point.offset));
            sim.set_ideal_contact(Some(IdealContact {
                obstacle,
                point,
                stiffness: file.contact.stiffness,
            }))
            .map_err(|e| setup(format!("contact: {e}")))?;
        }
        sim.set_state(&scene.q0, &scene.qd0)
            .map_err(|e| setup(e.to_string()))?;

        // The controller and the references.
        let controller = Controller::new(model, scene.controller.clone())
            .map_err(|e| setup(format!("controller: {e}")))?;
        let mut data0 = crate::dynamics::Data::new(model);
        crate::dynamics::forward_kinematics(model, &mut data0, &scene.q0);
        let tool_frame = scene
            .controller
            .tasks
            .iter()
            .find_map(|t| match &t.kind {
                TaskKind::Position { frame, .. } | TaskKind::Pose { frame, .. } => {
                    model.frame_id(frame)
                }
                _ => None,
            })
            .unwrap_or(model.tip);
        let mut refs = Vec::with_capacity(scene.references.len());
        for (k, (r, t)) in scene
            .references
            .iter()
            .zip(&scene.controller.tasks)
            .enumerate()
        {
            let field = format!("tasks[{k}].reference");
            let frame = match &t.kind {
                TaskKind::Position { frame, .. }
                | TaskKind::Pose { frame, .. }
                | TaskKind::Orientation { frame, .. } => model.frame_id(frame).unwrap_or(model.tip),
                _ => model.tip,
            };
            let offset = match &t.kind {
                TaskKind::Position { offset, .. } | TaskKind::Pose { offset, .. } => {
                    Vector3::from(*offset)
                }
                _ => Vector3::zeros(),
            };
            let start_p =
                crate::dynamics::point_position(&data0, &model.frame_point(frame, offset));
            let start_r = Rotation3::from_matrix_unchecked(data0.of_r[frame]);
            let built = match r {
                ReferenceConfig::Point(c) => {
                    Reference::Point(c.build(&field, start_p).map_err(|e| setup(e.to_string()))?)
                }
                ReferenceConfig::Orientation(c) => Reference::Orientation(
                    c.build(&field, start_r).map_err(|e| setup(e.to_string()))?,
                ),
                ReferenceConfig::Pose(p, o) => Reference::Pose(
                    p.build(&format!("{field}.position"), start_p)
                        .map_err(|e| setup(e.to_string()))?,
                    o.build(&format!("{field}.orientation"), start_r)
                        .map_err(|e| setup(e.to_string()))?,
                ),
                ReferenceConfig::Joints(v) => {
                    let joints = match &t.kind {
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
                        .map_err(|e| setup(e.to_string()))?,
                )),
                ReferenceConfig::Zero => Reference::Zero(vec![0.0; n]),
            };
            refs.push(built);
        }
        // The tool's desired orientation for the (η, ε) columns: the first orientation or pose
        // task, else the orientation a CLIK joint trajectory follows, else the start orientation.
        let ori_ref: OrientationTrajectory = refs
            .iter()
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
            ));

        // τ_msr.
        let observer: Option<MomentumObserver> = match file.tau_msr.source {
            MsrSource::Observer => {
                let cfg: ObserverConfig = file
                    .tau_msr
                    .observer_gain
                    .clone()
                    .try_into()
                    .map(|gain| ObserverConfig { gain })
                    .map_err(|e| setup(format!("tau_msr.observer_gain: {e}")))?;
                Some(
                    cfg.build("tau_msr", model, &scene.q0, &scene.qd0)
                        .map_err(|e| setup(e.to_string()))?,
                )
            }
            _ => None,
        };
        // Events of the singular region of the treated task.
        let singular = match &scene.controller.controller {
            ControllerKind::Priority { singular, .. } => match singular {
                SingularTreatment::Dls { task, epsilon, .. }
                | SingularTreatment::Damped { task, epsilon, .. } => Some((*task, *epsilon)),
                SingularTreatment::None => None,
            },
            ControllerKind::TorqueLevel => None,
        };

        let l = controller.task_count();
        let keep = options.keep_trace;
        let trace = Trace::new(n, l, if keep { steps } else { 0 });
        let summary = SummaryBuilder::new(n, l, dt);
        let (q, qd) = (DVector::zeros(n), DVector::zeros(n));
        let tau_ext = DVector::zeros(n);
        let tau_ext_prev = DVector::zeros(n);
        let tau_msr = DVector::zeros(n);
        let tau_prev = DVector::zeros(n);
        let statuses = vec![TaskStatus::default(); l];
        let snapshot_every = ((1.0 / (file.recording.rate_3d * dt)).round() as usize).max(1);
        let snapshot = Snapshot {
            t: 0.0,
            bodies: Vec::with_capacity(n + 1),
            obstacles: Vec::with_capacity(file.obstacles.len()),
            contacts: Vec::with_capacity(64),
        };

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
            singular,
            keep,
            trace,
            summary,
            q,
            qd,
            tau_ext,
            tau_ext_prev,
            tau_msr,
            tau_prev,
            statuses,
            snapshot_every,
            snapshot,
            was_contact: false,
            was_singular: false,
            was_saturated: false,
            saturated_steps: 0,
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

    /// Step `k` (see the module doc): read the state, `τ_msr`, obstacles and references at
    /// `t_k`, control, engine step, the true interaction, the trace row, events, and the 3-D
    /// snapshot at the recording rate. An error is why the run stops at `t_k`; the step may be
    /// called past the run's duration (the trace grows beyond its reserve).
    pub fn step(&mut self, sink: &mut dyn RunSink) -> Result<(), RunError> {
        let scene = self.scene;
        let model = &scene.model;
        let file = &scene.file;
        let n = model.nv();
        let k = self.k;
        let t = k as f64 * self.dt;
        let fail = |message: String| RunError::Step {
            scene: scene.name.clone(),
            t,
            message,
        };
        let sim = &mut self.sim;
        let (q, qd) = (&mut self.q, &mut self.qd);
        sim.read_state(q, qd).map_err(|e| fail(e.to_string()))?;
        if let Some(what) = runaway(model, q, qd) {
            return Err(RunError::Diverged {
                scene: scene.name.clone(),
                t,
                what,
            });
        }
        // τ_msr for this step.
        match file.tau_msr.source {
            MsrSource::None => self.tau_msr.fill(0.0),
            MsrSource::Ideal => self.tau_msr.copy_from(&self.tau_ext_prev),
            MsrSource::Observer => {
                if let Some(obs) = self.observer.as_mut() {
                    if k > 0 {
                        obs.update(model, q, qd, &self.tau_prev, self.dt)
                            .map_err(|e| fail(e.to_string()))?;
                    }
                    self.tau_msr.copy_from(obs.residual());
                }
            }
        }
        // Obstacles and references at t.
        for (i, path) in scene.paths.iter().enumerate() {
            sim.set_obstacle_driver(i, &path.at(t).0)
                .map_err(|e| fail(e.to_string()))?;
        }
        let controller = &mut self.controller;
        let mut ee_d = None;
        for (i, r) in self.refs.iter_mut().enumerate() {
            r.apply(i, t, model, controller, &mut ee_d).map_err(fail)?;
        }
        // Control.
        controller
            .step(model, q, qd, &self.tau_msr)
            .map_err(|e| fail(format!("controller: {e}")))?;
        let out = controller.output();
        for (s, r) in self.statuses.iter_mut().zip(&out.reports) {
            *s = TaskStatus {
                err: r.error_norm,
                sigma: r.sigma,
                lambda: r.lambda,
            };
        }
        let saturated = sim
            .apply_joint_torques(&out.tau)
            .map_err(|e| fail(e.to_string()))?;
        sim.step().map_err(|e| fail(e.to_string()))?;
        // The true interaction of the step just taken.
        let tau_ext = &mut self.tau_ext;
        let (contact_force, contact_active) = match file.contact.model {
            ContactModel::Ideal => {
                let _ = sim.ideal_joint_torque(tau_ext);
                let f = sim.ideal_contact().map_or(Vector3::zeros(), |c| c.force);
                (f, f.norm() > 0.0)
            }
            ContactModel::Engine => {
                let _ = sim.contact_joint_torque(tau_ext);
                (sim.total_contact_force(), !sim.contacts().is_empty())
            }
            ContactModel::None => {
                tau_ext.fill(0.0);
                (Vector3::zeros(), false)
            }
        };
        self.tau_ext_prev.copy_from(tau_ext);
        self.tau_prev.copy_from(sim.applied_torques());
        // The row.
        let data = controller.data();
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
            q,
            qd,
            tau: sim.applied_torques(),
            tau_ext,
            tau_msr: &self.tau_msr,
            ee,
            ee_d: ee_d.unwrap_or(ee),
            ori_eta: eta,
            ori_eps: eps,
            tasks: &self.statuses,
            contact_force,
            contact_active,
        };
        let (trace, keep) = (&mut self.trace, self.keep);
        if keep {
            trace.push(&record);
        }
        self.summary.push(&record);
        sink.step(&record);
        // Events.
        let mut event = |kind: EventKind, text: String| {
            let e = Event { t, kind, text };
            sink.event(&e);
            if keep {
                trace.events.push(e);
            }
        };
        if contact_active != self.was_contact {
            if contact_active {
                event(
                    EventKind::ContactStart,
                    format!("contact starts ({:.1} N)", contact_force.norm()),
                );
            } else {
                event(EventKind::ContactEnd, "contact ends".into());
            }
            self.was_contact = contact_active;
        }
        if let Some((task, epsilon)) = self.singular {
            let sigma = self.statuses.get(task).map_or(f64::INFINITY, |s| s.sigma);
            let inside = sigma < epsilon;
            if inside != self.was_singular {
                if inside {
                    event(
                        EventKind::SingularEnter(task + 1),
                        format!(
                            "task {} enters its singular region (σ = {sigma:.2e} < ε = {epsilon})",
                            task + 1
                        ),
                    );
                } else {
                    event(
                        EventKind::SingularLeave(task + 1),
                        format!(
                            "task {} leaves its singular region (σ = {sigma:.2e})",
                            task + 1
                        ),
                    );
                }
                self.was_singular = inside;
            }
        }
        if saturated > 0 {
            self.saturated_steps += 1;
        }
        if (saturated > 0) != self.was_saturated {
            if saturated > 0 {
                let joints: Vec<usize> = (0..n)
                    .filter(|&i| (sim.applied_torques()[i] - out.tau[i]).abs() > 1e-12)
                    .map(|i| i + 1)
                    .collect();
                let list = joints
                    .iter()
                    .map(|j| j.to_string())
                    .collect::<Vec<_>>()
                    .join(", ");
                event(
                    EventKind::Saturation(joints),
                    format!("torque saturated at joint(s) {list}"),
                );
            }
            self.was_saturated = saturated > 0;
        }
        // 3-D at the recording rate.
        if k % self.snapshot_every == 0 {
            let snapshot = &mut self.snapshot;
            snapshot.t = t;
            snapshot.bodies.clear();
            snapshot.bodies.extend((0..=n).map(|i| data.body_pose(i)));
            snapshot.obstacles.clear();
            snapshot
                .obstacles
                .extend((0..file.obstacles.len()).filter_map(|i| sim.obstacle_pose(i).ok()));
            snapshot.contacts.clear();
            match file.contact.model {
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
            sink.snapshot(snapshot, trace);
            sink.progress(t);
        }
        self.k += 1;
        Ok(())
    }

    /// Ends the run: records why it stopped early (if it did) as an event, and computes the
    /// summary.
    pub fn finish(mut self, stopped: Option<RunError>, sink: &mut dyn RunSink) -> RunOutcome {
        let dt = self.dt;
        if let Some(e) = &stopped {
            let ev = Event {
                t: self.summary.len() as f64 * dt,
                kind: EventKind::Stopped,
                text: e.to_string(),
            };
            sink.event(&ev);
            if self.keep {
                self.trace.events.push(ev);
            }
        }
        let summary = self.summary.finish(
            &self.scene.name,
            self.saturated_steps,
            self.wall.elapsed().as_secs_f64(),
        );
        RunOutcome {
            trace: self.trace,
            summary,
            stopped,
        }
    }
}

/// A non-finite or runaway state: the first offending joint, as a message.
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
        let limit = if j.limits.velocity.is_finite() {
            RUNAWAY_FACTOR * j.limits.velocity
        } else {
            100.0
        };
        if qd[i].abs() > limit {
            return Some(format!(
                "joint {} speed {:.1} rad/s exceeds {RUNAWAY_FACTOR}× its limit {:.2} rad/s",
                i + 1,
                qd[i],
                j.limits.velocity
            ));
        }
    }
    None
}

/// A built reference, evaluated each step.
enum Reference {
    Point(PointTrajectory),
    Orientation(OrientationTrajectory),
    Pose(PointTrajectory, OrientationTrajectory),
    Joints(Vec<f64>),
    Joint(Box<JointTrajectory>),
    Zero(Vec<f64>),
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
    ) -> Result<(), String> {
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
                j.advance_to(model, t).map_err(|e| e.to_string())?;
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
        };
        controller
            .set_reference(k, reference)
            .map_err(|e| e.to_string())
    }
}
