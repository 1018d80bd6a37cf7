//! The events of a run: contact starting and ending, the treated task entering and leaving
//! its singular region, torque saturation, hard stops, the controller's bounds, and the
//! obstacles' safety limits. Each stage compares the step with the last one and logs what
//! changed.

use nalgebra::{DVector, Vector3};

use super::interaction::Contact;
use super::run_record::Log;
use super::sink::RunSink;
use crate::control::Controller;
use crate::record::TaskStatus;
use crate::record::{EventKind, Exceeded, SafetyMonitor};
use crate::sim::{BodyRegion, ObstacleHandle, SimWorld};
use rapier3d_f64::prelude::ColliderHandle;

/// What the events compare each step with: the state of the step before.
pub(super) struct Events {
    /// The treated task and `ε` of the singular region, if the scene has one.
    singular: Option<(usize, f64)>,
    was_contact: bool,
    was_singular: bool,
    was_saturated: bool,
    /// Steps with a torque clamped so far.
    pub(super) saturated_steps: usize,
    /// Per joint (n): at a hard stop after the last step.
    was_at_stop: Vec<bool>,
    /// Per joint (n): held at a bound by the controller.
    was_limited: Vec<bool>,
    /// Whether the last step's bounds were infeasible (relaxed).
    was_infeasible: bool,
}

impl Events {
    /// Nothing happened yet, for `n` joints and the treated task `singular`.
    pub(super) fn new(n: usize, singular: Option<(usize, f64)>) -> Self {
        Self {
            singular,
            was_contact: false,
            was_singular: false,
            was_saturated: false,
            saturated_steps: 0,
            was_at_stop: vec![false; n],
            was_limited: vec![false; n],
            was_infeasible: false,
        }
    }

    /// Contact start / end events.
    pub(super) fn contact(
        &mut self,
        t: f64,
        contact: &Contact,
        rec: &mut Log,
        sink: &mut dyn RunSink,
    ) {
        if contact.active == self.was_contact {
            return;
        }
        if contact.active {
            let text = format!("contact starts ({:.1} N)", contact.force.norm());
            rec.event(t, EventKind::ContactStart, text, sink);
        } else {
            rec.event(t, EventKind::ContactEnd, "contact ends".into(), sink);
        }
        self.was_contact = contact.active;
    }

    /// The treated task entering or leaving its singular region (`σ < ε`).
    pub(super) fn singular(
        &mut self,
        t: f64,
        statuses: &[TaskStatus],
        rec: &mut Log,
        sink: &mut dyn RunSink,
    ) {
        let Some((task, epsilon)) = self.singular else {
            return;
        };
        let sigma = statuses.get(task).map_or(f64::INFINITY, |s| s.sigma);
        let inside = sigma < epsilon;
        if inside == self.was_singular {
            return;
        }
        let k = task + 1;
        if inside {
            let text =
                format!("task {k} enters its singular region (σ = {sigma:.2e} < ε = {epsilon})");
            rec.event(t, EventKind::SingularEnter(k), text, sink);
        } else {
            let text = format!("task {k} leaves its singular region (σ = {sigma:.2e})");
            rec.event(t, EventKind::SingularLeave(k), text, sink);
        }
        self.was_singular = inside;
    }

    /// Counts saturated steps; an event when saturation starts, naming the joints whose
    /// applied torque differs from the commanded `tau`.
    pub(super) fn saturation(
        &mut self,
        t: f64,
        (saturated, applied, tau): (usize, &DVector<f64>, &DVector<f64>),
        rec: &mut Log,
        sink: &mut dyn RunSink,
    ) {
        if saturated > 0 {
            self.saturated_steps += 1;
        }
        if (saturated > 0) == self.was_saturated {
            return;
        }
        if saturated > 0 {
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
            rec.event(t, EventKind::Saturation(joints), text, sink);
        }
        self.was_saturated = saturated > 0;
    }

    /// A soft contact region found chattering ([`SoftChatter`](crate::sim::SoftChatter)):
    /// a warning naming the obstacle, the link, the damping number and what to change.
    pub(super) fn soft_chatter(
        &mut self,
        t: f64,
        sim: &SimWorld,
        rec: &mut Log,
        sink: &mut dyn RunSink,
    ) {
        for c in sim.soft_chatter() {
            let obstacle = sim
                .obstacle_spec(c.obstacle)
                .map_or("?", |s| s.name.as_str());
            let link = sim
                .model()
                .bodies
                .get(c.body)
                .map_or("?", |b| b.name.as_str());
            let mass = match c.effective_mass {
                Some(m) => format!(
                    "c·dt/m = {:.2} with its effective mass {m:.3} kg at the contact",
                    c.damping_number
                ),
                None => "a kinematic obstacle: the link's effective mass counts".into(),
            };
            let text = format!(
                "soft contact of {obstacle} on {link} chatters at dt = {} ms: in and out of \
                 contact every step or two ({mass}; the damping force, held over a step, \
                 reverses the approach above about 1): lower its contact_damping or [engine] dt",
                sim.config().dt * 1e3
            );
            rec.event(t, EventKind::Warning, text, sink);
        }
    }

    /// A joint arriving at a hard stop of the engine.
    pub(super) fn stops(&mut self, t: f64, sim: &SimWorld, rec: &mut Log, sink: &mut dyn RunSink) {
        for i in 0..self.was_at_stop.len() {
            let at = sim.at_stop()[i];
            if at && !self.was_at_stop[i] {
                let text = format!("joint {} hits its hard stop", i + 1);
                rec.event(t, EventKind::StopHit(i + 1), text, sink);
            }
            self.was_at_stop[i] = at;
        }
    }

    /// A joint entering or leaving the controller's saturation (a bound row held); the
    /// start of a stretch of steps whose bounds could not all be met.
    pub(super) fn bounds(
        &mut self,
        t: f64,
        controller: &Controller,
        rec: &mut Log,
        sink: &mut dyn RunSink,
    ) {
        let relaxed = controller.limit_report().filter(|r| !r.feasible);
        let widen = relaxed.map(|r| r.relaxation);
        if let Some(widen) = widen.filter(|_| !self.was_infeasible) {
            let text = format!("bounds infeasible: the box rows relaxed by {widen:.3} rad/s²");
            rec.event(t, EventKind::BoundsInfeasible, text, sink);
        }
        self.was_infeasible = widen.is_some();
        for i in 0..self.was_limited.len() {
            let Some(now) = controller.limit_report().map(|r| r.joints[i]) else {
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
            rec.event(t, kind, text, sink);
        }
    }
}

/// Per obstacle: its total contact force and largest soft-patch pressure of the step into
/// the safety figures of `monitor`; an event when a limit is newly exceeded.
pub(super) fn safety_figures(
    monitor: &mut SafetyMonitor,
    sim: &SimWorld,
    (t, dt): (f64, f64),
    rec: &mut Log,
    sink: &mut dyn RunSink,
) {
    for h in sim.obstacle_handles() {
        let i = h.index();
        let (force, pressure) = obstacle_load(sim, h, None);
        let exceeded = monitor.push(i, (t, dt), force, pressure);
        limit_events(monitor, (i, i), exceeded, (t, rec, sink));
    }
    for j in 0..monitor.region_count() {
        let Some((k, i, region)) = monitor.region(j) else {
            continue;
        };
        let Some(h) = sim.obstacle_handle(i) else {
            continue;
        };
        let (force, pressure) = obstacle_load(sim, h, Some(region));
        let exceeded = monitor.push(k, (t, dt), force, pressure);
        limit_events(monitor, (k, i), exceeded, (t, rec, sink));
    }
}

/// An event for each limit of entry `k` (of obstacle `i`) newly exceeded.
fn limit_events(
    monitor: &SafetyMonitor,
    (k, i): (usize, usize),
    exceeded: [Option<Exceeded>; 2],
    (t, rec, sink): (f64, &mut Log, &mut dyn RunSink),
) {
    for e in exceeded.into_iter().flatten() {
        let text = monitor
            .get(k)
            .map_or_else(String::new, |s| limit_text(s, e));
        rec.event(t, EventKind::LimitExceeded(i), text, sink);
    }
}

/// Whether collider `c` is a part of obstacle `h` standing for `region` (any part of it
/// for `None`).
fn in_region(
    sim: &SimWorld,
    h: ObstacleHandle,
    c: ColliderHandle,
    region: Option<BodyRegion>,
) -> bool {
    let Some(region) = region else {
        return true;
    };
    let (Ok(colliders), Ok(spec)) = (sim.obstacle_colliders(h), sim.obstacle_spec(h)) else {
        return false;
    };
    (colliders.iter().zip(&spec.parts)).any(|(&pc, p)| pc == c && p.region == Some(region))
}

/// Obstacle `h`'s total contact force on the robot (N) and the largest pressure of its soft
/// patches (N/cm², [`SoftPatch::pressure`](crate::sim::SoftPatch::pressure)), if any: of
/// all its parts, or of those standing for `region`.
fn obstacle_load(
    sim: &SimWorld,
    h: ObstacleHandle,
    region: Option<BodyRegion>,
) -> (f64, Option<f64>) {
    let of =
        |c: &crate::sim::LinkContact| c.obstacle == Some(h) && in_region(sim, h, c.other, region);
    let contacts = sim.contacts().iter().filter(|c| of(c));
    let force = contacts.map(|c| c.force).sum::<Vector3<f64>>().norm();
    let pressure = sim
        .soft_contacts()
        .iter()
        .filter(|p| of(&p.contact))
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
