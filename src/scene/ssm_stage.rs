//! The run's stage of `[speed_separation]` (ISO/TS 15066 speed and separation monitoring):
//! every step the distances of every link with a collider to every monitored obstacle, the
//! robot's speed towards each, the protective separation distance `S_p` of each
//! ([`SpeedSeparationSection::protective`]), and the scale `ṡ = σ` of every
//! time-parameterized reference ([`crate::trajectory::Progress`]) from the jerk-limited
//! [`ScaleLaw`] of stopping time `T_s`.
//!
//! The law decelerates early enough that `separation ≥ S_p` at every step where the
//! references move: with the person at most `v_h` fast and the robot's closest points at most
//! `v̄` fast (`v̄`: the fastest the closest points have moved in the run so far), the margin
//! `m̄ = d − S_p(v̄)` (per obstacle, the smallest) shrinks at most at `c = v_h + v̄`; the next
//! period's scale is allowed only if a stop from it fits in the time `m̄/c − 2 dt`. The goal
//! of the law is the largest scale whose stop from rest fits in `m̄/c − 2 dt − 20 ms`; after a
//! stop it resumes once that goal is ≥ 0.05 (hysteresis).

use nalgebra::Vector3;

use super::proximity::ProximityStage;
use super::run_record::Log;
use super::sink::RunSink;
use super::speed_separation::{monitored, SpeedSeparationSection};
use super::stack_stage::StackStage;
use super::Scene;
use crate::record::{EventKind, SeparationFigures};
use crate::sim::{Proximity, SimWorld};
use crate::trajectory::{Progress, ProgressSegment, ScaleLaw, ScaleState};

/// The goal sits this much time (s) inside the stop's budget.
const GOAL_RESERVE: f64 = 0.02;
/// After a stop, the references resume once the goal scale is at least this.
const RESUME_SCALE: f64 = 0.05;

/// The smallest margin of a step over the monitored obstacles.
#[derive(Clone, Copy, Debug)]
struct Limiting {
    /// The obstacle slot.
    slot: usize,
    /// Its separation (m).
    distance: f64,
    /// Its `S_p` (m).
    protective: f64,
}

/// The stage: the distance queries, the scale's state and the statistics.
pub(crate) struct SsmStage {
    section: SpeedSeparationSection,
    law: ScaleLaw,
    names: Vec<String>,
    /// The obstacle slot of each distance pair.
    slots: Vec<usize>,
    /// The link body handle of each pair (for the velocity of its closest point).
    links: Vec<rapier3d_f64::prelude::RigidBodyHandle>,
    prox: Proximity,
    /// Per obstacle slot: the smallest distance and the largest speed towards it (m, m/s).
    distance: Vec<f64>,
    towards: Vec<f64>,
    /// `v̄`: the largest speed of a closest point so far (m/s).
    speed_bound: f64,
    /// The scale's state at the current step, its `τ`, and the period that led to it.
    state: ScaleState,
    tau: f64,
    segment: ProgressSegment,
    /// The goal of the last step (for its rate).
    goal: f64,
    /// Whether the last step's references were stopped, and whether the margin warning of
    /// this motion was given.
    stopped: bool,
    warned: bool,
    /// The extra trace values: the run's other extra columns, then the three of the stage.
    row: Vec<f64>,
    figures: SeparationFigures,
}

impl SsmStage {
    /// The stage of `scene` on `sim` (`None` without `[speed_separation]`), after `prior`
    /// other extra columns.
    pub fn new(scene: &Scene, sim: &SimWorld, prior: usize) -> Result<Option<Self>, String> {
        let Some(section) = scene.file.speed_separation.clone() else {
            return Ok(None);
        };
        let known: Vec<String> = scene
            .file
            .obstacles
            .iter()
            .map(|o| o.name.clone())
            .collect();
        let names = monitored(&section, &known);
        let (pairs, slots, links) = monitored_pairs(scene, sim, &names)?;
        let prox = Proximity::new(sim, &pairs).map_err(|e| format!("speed_separation: {e}"))?;
        let law = ScaleLaw::with_stopping_time(section.stopping_time);
        let o = names.len();
        let start = ScaleState {
            scale: 1.0,
            rate: 0.0,
        };
        Ok(Some(Self {
            section,
            law,
            names,
            slots,
            links,
            prox,
            distance: vec![f64::INFINITY; o],
            towards: vec![0.0; o],
            speed_bound: 0.0,
            state: start,
            tau: 0.0,
            segment: segment(0.0, 0.0, start, 0.0),
            goal: 1.0,
            stopped: false,
            warned: false,
            row: vec![f64::NAN; prior + 3],
            figures: SeparationFigures {
                min_margin_moving: f64::INFINITY,
                min_separation: f64::INFINITY,
                ..Default::default()
            },
        }))
    }

    /// Step `k` at `t` (period `dt`): measures the distances and speeds at the engine's
    /// state, records the margin of the scale the step runs at, logs stops and resumes, and
    /// decides the next period's jerk. Returns the references' progress for this step: the
    /// period that led to it and the progress at `t`.
    pub fn update(
        &mut self,
        sim: &SimWorld,
        (t, dt): (f64, f64),
        log: &mut Log,
        sink: &mut dyn RunSink,
    ) -> Result<(ProgressSegment, Progress), String> {
        self.measure(sim)?;
        let limiting = self.limiting();
        let s = &self.section;
        let closing = s.human_speed + self.speed_bound;
        let bounded = self
            .distance
            .iter()
            .map(|d| d - s.protective(self.speed_bound))
            .fold(f64::INFINITY, f64::min);
        let budget = if closing > 0.0 {
            bounded / closing - 2.0 * dt
        } else {
            f64::INFINITY
        };
        let mut goal = self.law.allowed(budget - GOAL_RESERVE);
        if t == 0.0 {
            // The first step may start anywhere: at the goal, or stopped.
            let scale = if goal >= RESUME_SCALE { goal } else { 0.0 };
            self.state = ScaleState { scale, rate: 0.0 };
            self.segment = segment(t, 0.0, self.state, 0.0);
        }
        if self.state.scale == 0.0 && goal < RESUME_SCALE {
            goal = 0.0;
        }
        self.record(t, dt, limiting, log, sink);
        let now = Progress {
            tau: self.tau,
            rate: self.state.scale,
            accel: self.state.rate,
        };
        let led_here = self.segment;
        let goal_rate = if t == 0.0 {
            0.0
        } else {
            (goal - self.goal) / dt
        };
        self.goal = goal;
        let (jerk, next) = self.law.step(self.state, (goal, goal_rate), budget, dt);
        self.segment = ProgressSegment {
            t0: t,
            start: now,
            jerk,
        };
        self.tau = self.segment.at(t + dt).tau;
        self.state = next;
        Ok((led_here, now))
    }

    /// The distances, per obstacle the smallest and the largest speed of a link's closest
    /// point towards it, and the bound `v̄`.
    fn measure(&mut self, sim: &SimWorld) -> Result<(), String> {
        self.prox
            .update(sim)
            .map_err(|e| format!("speed_separation: {e}"))?;
        self.distance.fill(f64::INFINITY);
        self.towards.fill(0.0);
        let bodies = &sim.physics().bodies;
        for ((p, &slot), &h) in self.prox.pairs().iter().zip(&self.slots).zip(&self.links) {
            let v = bodies.get(h).map_or(Vector3::zeros(), |b| {
                let at =
                    rapier3d_f64::math::Vector::new(p.link_point.x, p.link_point.y, p.link_point.z);
                let v = b.velocity_at_point(at);
                Vector3::new(v.x, v.y, v.z)
            });
            // The normal points from the obstacle to the link: towards is −n·v.
            let towards = (-p.normal.dot(&v)).max(0.0);
            self.distance[slot] = self.distance[slot].min(p.distance);
            self.towards[slot] = self.towards[slot].max(towards);
            self.speed_bound = self.speed_bound.max(v.norm());
        }
        Ok(())
    }

    /// The obstacle with the smallest margin `d − S_p` at the robot's speeds towards each.
    fn limiting(&self) -> Limiting {
        let mut best = Limiting {
            slot: 0,
            distance: f64::INFINITY,
            protective: self.section.protective(0.0),
        };
        for (slot, (&d, &v)) in self.distance.iter().zip(&self.towards).enumerate() {
            let p = self.section.protective(v);
            if slot == 0 || d - p < best.distance - best.protective {
                best = Limiting {
                    slot,
                    distance: d,
                    protective: p,
                };
            }
        }
        best
    }

    /// The row values and statistics of the step at the scale it runs at; the stop, resume
    /// and margin events.
    fn record(&mut self, t: f64, dt: f64, lim: Limiting, log: &mut Log, sink: &mut dyn RunSink) {
        let scale = self.state.scale;
        let p = self.row.len() - 3;
        self.row[p] = lim.distance;
        self.row[p + 1] = lim.protective;
        self.row[p + 2] = scale;
        let margin = lim.distance - lim.protective;
        let f = &mut self.figures;
        f.min_separation = f
            .min_separation
            .min(self.distance.iter().fold(f64::INFINITY, |a, &b| a.min(b)));
        let name = &self.names[lim.slot];
        if scale > 0.0 {
            f.min_margin_moving = f.min_margin_moving.min(margin);
            if self.stopped {
                let text = format!(
                    "ssm: resumed, {name} at {:.3} m (S_p {:.3} m)",
                    lim.distance, lim.protective
                );
                log.event(t, EventKind::SpeedSeparation, text, sink);
                self.warned = false;
            }
            if margin < 0.0 && !self.warned {
                let text = format!(
                    "ssm: moving {:.4} m inside S_p of {name} ({:.3} m < {:.3} m)",
                    -margin, lim.distance, lim.protective
                );
                log.event(t, EventKind::Warning, text, sink);
                self.warned = true;
            }
        } else {
            f.time_stopped += dt;
            if !self.stopped {
                f.stops += 1;
                let text = format!(
                    "ssm: stopped, {name} at {:.3} m (S_p {:.3} m)",
                    lim.distance, lim.protective
                );
                log.event(t, EventKind::SpeedSeparation, text, sink);
            }
        }
        self.stopped = scale == 0.0;
    }

    /// The extra trace values of the step: `prior` (the run's other extra values) then the
    /// stage's separation, `S_p` and scale.
    pub fn row(&mut self, prior: &[f64]) -> &[f64] {
        let p = self.row.len() - 3;
        let n = p.min(prior.len());
        self.row[..n].copy_from_slice(&prior[..n]);
        &self.row
    }

    /// The run's figures.
    pub fn figures(&self) -> SeparationFigures {
        self.figures.clone()
    }
}

/// Every link with a collider against every monitored obstacle: the pairs, each pair's
/// obstacle slot and link body handle.
type Pairs = (
    Vec<(usize, crate::sim::ObstacleHandle)>,
    Vec<usize>,
    Vec<rapier3d_f64::prelude::RigidBodyHandle>,
);

/// The distance pairs of the monitored obstacles `names` (every link with a collider).
fn monitored_pairs(scene: &Scene, sim: &SimWorld, names: &[String]) -> Result<Pairs, String> {
    let model = &scene.model;
    let bodies: Vec<usize> = (1..model.bodies.len())
        .filter(|&b| sim.link_colliders().iter().any(|&(_, lb)| lb == b))
        .collect();
    let (mut pairs, mut slots, mut links) = (Vec::new(), Vec::new(), Vec::new());
    for (slot, name) in names.iter().enumerate() {
        let h = sim
            .obstacle_named(name)
            .ok_or_else(|| format!("speed_separation: no obstacle named '{name}'"))?;
        for &b in &bodies {
            pairs.push((b, h));
            slots.push(slot);
            links.push(sim.body_handle(b).map_err(|e| e.to_string())?);
        }
    }
    if pairs.is_empty() {
        return Err("speed_separation: the robot has no link with a collider".into());
    }
    Ok((pairs, slots, links))
}

/// The extra trace values of a step: the stack stage's (which hold the proximity stage's),
/// else the proximity stage's, then the speed and separation stage's.
pub(super) fn extra_row<'a>(
    stack: &'a Option<StackStage>,
    proximity: &'a Option<ProximityStage>,
    ssm: &'a mut Option<SsmStage>,
) -> &'a [f64] {
    let prior = match (stack, proximity) {
        (Some(s), _) => s.row(),
        (None, p) => p.as_ref().map_or(&[][..], |p| p.values()),
    };
    match ssm.as_mut() {
        Some(ssm) => ssm.row(prior),
        None => prior,
    }
}

/// The period from `t0` at `state` (progress `tau`) with `jerk`.
fn segment(t0: f64, tau: f64, state: ScaleState, jerk: f64) -> ProgressSegment {
    ProgressSegment {
        t0,
        start: Progress {
            tau,
            rate: state.scale,
            accel: state.rate,
        },
        jerk,
    }
}
