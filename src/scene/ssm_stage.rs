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

use super::proximity::{link_bodies, obstacle_handles, obstacle_names, ProximityStage};
use super::run_record::Log;
use super::sink::RunSink;
use super::speed_separation::{monitored, SpeedSeparationSection};
use super::stack_stage::StackStage;
use super::Scene;
use crate::record::{EventKind, SeparationFigures};
use crate::sim::{Proximity, Separation, SimWorld};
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
    /// Per obstacle slot: the smallest distance and the largest speed of a closest point
    /// towards it; `v̄`, the largest speed of a closest point so far.
    sep: Separation,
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
    /// other extra columns; the pairs `proximity` measures are taken from it
    /// ([`SsmStage::update`] must then be given its queries of the step).
    pub fn new(
        scene: &Scene,
        sim: &SimWorld,
        prior: usize,
        proximity: Option<&ProximityStage>,
    ) -> Result<Option<Self>, String> {
        let Some(section) = scene.file.speed_separation.clone() else {
            return Ok(None);
        };
        let names = monitored(&section, &obstacle_names(scene));
        let links = link_bodies(scene);
        if links.is_empty() {
            return Err("speed_separation: the robot has no link with a collider".into());
        }
        let obstacles =
            obstacle_handles(sim, &names).map_err(|e| format!("speed_separation: {e}"))?;
        let mut sep = Separation::new(sim, &links, &obstacles)
            .map_err(|e| format!("speed_separation: {e}"))?;
        if let Some(p) = proximity {
            sep.share(p.queries());
        }
        let law = ScaleLaw::with_stopping_time(section.stopping_time);
        let start = ScaleState {
            scale: 1.0,
            rate: 0.0,
        };
        Ok(Some(Self {
            section,
            law,
            names,
            sep,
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
    /// state (the shared pairs from `prox`, the proximity stage's queries of the step),
    /// records the margin of the scale the step runs at, logs stops and resumes, and
    /// decides the next period's jerk. Returns the references' progress for this step: the
    /// period that led to it and the progress at `t`.
    pub fn update(
        &mut self,
        (sim, prox): (&SimWorld, Option<&Proximity>),
        (t, dt): (f64, f64),
        log: &mut Log,
        sink: &mut dyn RunSink,
    ) -> Result<(ProgressSegment, Progress), String> {
        self.sep
            .update(sim, prox)
            .map_err(|e| format!("speed_separation: {e}"))?;
        let limiting = self.limiting();
        let s = &self.section;
        let speed_bound = self.sep.speed_bound();
        let closing = s.human_speed + speed_bound;
        let bounded = self
            .sep
            .approach()
            .iter()
            .map(|a| a.distance - s.protective(speed_bound))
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

    /// The obstacle with the smallest margin `d − S_p` at the robot's speeds towards each.
    fn limiting(&self) -> Limiting {
        let mut best = Limiting {
            slot: 0,
            distance: f64::INFINITY,
            protective: self.section.protective(0.0),
        };
        for (slot, a) in self.sep.approach().iter().enumerate() {
            let (d, p) = (a.distance, self.section.protective(a.towards));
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
        f.min_separation = f.min_separation.min(
            self.sep
                .approach()
                .iter()
                .fold(f64::INFINITY, |a, b| a.min(b.distance)),
        );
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
