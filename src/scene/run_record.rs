//! What a run keeps of its steps: the trace (when kept), the online summary, the tasks'
//! status of the step, the limit figures and the 3-D snapshot buffer; every row and event
//! goes through here to the sink.

use super::loaded::Scene;
use super::proximity::ProximityStage;
use super::schema::ContactModel;
use super::sink::RunSink;
use crate::control::Controller;
use crate::dynamics::Data;
use crate::record::{
    Event, EventKind, LimitFigures, SafetyMonitor, Snapshot, StepRecord, Summary, SummaryBuilder,
    TaskStatus, Trace,
};
use crate::sim::SimWorld;

/// What a snapshot shows: the true kinematics, the engine, the contact model, and the
/// proximity stage with the controller (for the activations), when the run has one.
pub(super) type Shown<'a> = (
    &'a Data,
    &'a SimWorld,
    ContactModel,
    Option<(&'a ProximityStage, &'a Controller)>,
);

/// The record of a run in progress.
pub(super) struct RunRecord {
    /// Where rows and events go.
    pub(super) log: Log,
    /// Each task's error, σ and λ of the step (L).
    pub(super) statuses: Vec<TaskStatus>,
    /// Control steps between two 3-D snapshots.
    pub(super) snapshot_every: usize,
    /// The 3-D snapshot buffer, reserved for the robot's bodies, the obstacles, 64 contacts
    /// and the clearance segments.
    pub(super) snapshot: Snapshot,
    /// Position margins, velocity and torque ratios, stops and clamped steps.
    pub(super) limits: LimitFigures,
}

impl RunRecord {
    /// The record of a run of `scene` over `steps` steps at `dt` (the trace reserved for
    /// them when `keep`).
    pub(super) fn new(scene: &Scene, steps: usize, dt: f64, keep: bool) -> Self {
        let (n, l) = (scene.model.nv(), scene.controller.tasks.len());
        let rate_3d = scene.file.recording.rate_3d;
        Self {
            log: Log {
                keep,
                trace: scene.trace_layout(if keep { steps } else { 0 }),
                summary: SummaryBuilder::new(n, l, dt),
            },
            statuses: vec![TaskStatus::default(); l],
            snapshot_every: ((1.0 / (rate_3d * dt)).round() as usize).max(1),
            snapshot: Snapshot {
                t: 0.0,
                bodies: Vec::with_capacity(n + 1),
                obstacles: Vec::with_capacity(scene.file.obstacles.len()),
                contacts: Vec::with_capacity(64),
                clearance: Vec::with_capacity(scene.extra_columns.len()),
            },
            limits: LimitFigures::default(),
        }
    }

    /// The trace and the summary of the run of `scene` at its end: the summary
    /// accumulated row by row with the run's `(saturated steps, hard stops hit, wall time)`,
    /// the safety figures and clearances of its stages, the joint dynamics line and the
    /// limit figures (shown with `[controller.limits]` or a stop hit).
    pub(super) fn finish(
        self,
        scene: &Scene,
        (saturated_steps, stops_hit, wall): (usize, u64, f64),
        (safety, proximity): (Option<&SafetyMonitor>, Option<&ProximityStage>),
        dt: f64,
    ) -> (Trace, Summary) {
        let mut summary = self.log.summary.finish(&scene.name, saturated_steps, wall);
        if let Some(m) = safety {
            summary.safety = m.figures().to_vec();
        }
        summary.joint_dynamics = crate::record::joint_dynamics_line(&scene.model.joints);
        summary.task_names = scene
            .controller
            .tasks
            .iter()
            .map(|t| t.name.clone())
            .collect();
        if let Some(stage) = proximity {
            summary.avoidance = stage.clearance(dt);
            summary.clearance_time = stage.time_below_any(dt);
            summary.self_contact_time = stage.self_contact_time(dt);
        }
        let mut limits = self.limits;
        limits.stops_hit = stops_hit;
        limits.steps_clamped = saturated_steps;
        limits.shown = scene.limits.is_some() || limits.stops_hit > 0;
        summary.limits = Some(limits);
        (self.log.trace, summary)
    }

    /// The 3-D snapshot at `t` to the sink, with the trace so far: the body placements of
    /// the true kinematics `data`, the obstacle frames and contacts of `sim` under the
    /// contact model, the closest-point segments of the proximity stage (with the
    /// controller's activations).
    pub(super) fn snapshot(
        &mut self,
        t: f64,
        (data, sim, contact, proximity): Shown<'_>,
        sink: &mut dyn RunSink,
    ) {
        let snapshot = &mut self.snapshot;
        snapshot.t = t;
        snapshot.bodies.clear();
        snapshot
            .bodies
            .extend((0..=data.nv()).map(|i| data.body_pose(i)));
        snapshot.obstacles.clear();
        snapshot.obstacles.extend(
            sim.obstacle_handles()
                .filter_map(|h| sim.obstacle_pose(h).ok()),
        );
        snapshot.contacts.clear();
        match contact {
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
        if let Some((stage, controller)) = proximity {
            snapshot.clearance.extend(stage.segments(controller));
        }
        sink.snapshot(snapshot, &self.log.trace);
        sink.progress(t);
    }
}

/// Where a run's rows and events go: the trace (when kept), the summary, the sink.
pub(super) struct Log {
    /// Whether [`Log::trace`] keeps the rows and events.
    keep: bool,
    /// The rows and events so far (empty when not kept).
    pub(super) trace: Trace,
    /// The summary, accumulated row by row.
    pub(super) summary: SummaryBuilder,
}

impl Log {
    /// The row of a step into the trace (when kept), the summary and the sink.
    pub(super) fn push(&mut self, record: &StepRecord<'_>, sink: &mut dyn RunSink) {
        if self.keep {
            self.trace.push(record);
        }
        self.summary.push(record);
        sink.step(record);
    }

    /// An event at `t`, to the sink and (when kept) the trace.
    pub(super) fn event(&mut self, t: f64, kind: EventKind, text: String, sink: &mut dyn RunSink) {
        self.push_event(Event { t, kind, text }, sink);
    }

    /// `e` to the sink and (when kept) the trace.
    pub(super) fn push_event(&mut self, e: Event, sink: &mut dyn RunSink) {
        sink.event(&e);
        if self.keep {
            self.trace.events.push(e);
        }
    }
}
