//! The run loop's proximity stage: the link–obstacle distances of the engine's colliders
//! ([`Proximity`]) and the link–link distances of self-collision avoidance
//! ([`SelfProximity`]) each step, passed to the scene's avoidance task (when it has one) and
//! recorded: per obstacle its distance (trace column `dist_<obstacle>`, the smallest over
//! the links), the smallest link–link distance (`dist_self`, with self-collision pairs), per
//! pair of the task its activation (`act_<link>_<obstacle>`, `act_<link>_<link>`), and for
//! the summary the closest approach and the time closer than the safety distance.
//!
//! With `[engine] self_collision = true` the stage also watches the engine's link–link
//! contacts after each engine step: the column `self_contact` (1 while two of the robot's
//! links touch, else 0), the summary line "self-contact duration" and an event when one
//! starts and when the last one ends.
//!
//! A scene without an avoidance task records the same distances when its `[recording]`
//! sets `clearance` (its safety distance, m): the twin of an avoidance scene compares.

use crate::control::{Controller, PairId, TaskKind};
use crate::record::{ClearanceSegment, ObstacleClearance};
use crate::sim::{ObstacleHandle, Proximity, SelfProximity, SimWorld};

use super::loaded::Scene;

/// The name under which the summary and the plots show the link–link distances.
pub use crate::record::SELF_PAIRS;

/// The pairs a scene measures: the avoidance task's, or every link with a collision shape
/// against every obstacle for `[recording] clearance`.
#[derive(Clone, Debug, Default)]
struct Layout {
    /// The avoidance task (0-based), if the scene has one.
    task: Option<usize>,
    /// `(body, obstacle slot)` per pair, in the task's row order.
    pairs: Vec<(usize, usize)>,
    /// The avoidance task's handle of each pair (empty without the task).
    ids: Vec<PairId>,
    /// Obstacle names by slot.
    names: Vec<String>,
    /// The safety distance (m).
    safety: f64,
    /// The activation distance (m) of the avoidance task (0 without one).
    activation: f64,
    /// The link pairs `(a, b)` of the task's self-collision rows, after its obstacle rows.
    self_pairs: Vec<(usize, usize)>,
    /// Their handles.
    self_ids: Vec<PairId>,
    /// Whether the engine collides the robot with itself (`[engine] self_collision`).
    self_contact: bool,
}

/// The obstacles whose clearance a run of `scene` (`controller` built from it) measures, by
/// name: the avoidance task's, or every obstacle with `[recording] clearance`, then
/// [`SELF_PAIRS`] with self-collision pairs; empty when it measures none.
pub(super) fn measured_obstacles(scene: &Scene, controller: &Controller) -> Vec<String> {
    Layout::of(scene, controller).map_or_else(Vec::new, |l| {
        let link_pairs = (l.has_self() == 1).then(|| SELF_PAIRS.to_string());
        l.names.into_iter().chain(link_pairs).collect()
    })
}

impl Layout {
    /// The layout of `scene` (`controller` built from it), `None` when it measures nothing.
    fn of(scene: &Scene, controller: &Controller) -> Option<Self> {
        let self_contact = scene.file.engine.self_collision;
        let avoid = scene
            .controller
            .tasks
            .iter()
            .enumerate()
            .find_map(|(k, t)| match t.kind {
                TaskKind::Avoidance {
                    safety, activation, ..
                } => Some((k, safety, activation)),
                _ => None,
            });
        if let Some((k, safety, activation)) = avoid {
            return Some(Self {
                task: Some(k),
                pairs: controller.avoidance_pairs(k)?.collect(),
                ids: controller.pair_ids(k)?.collect(),
                names: controller.avoidance_obstacles(k)?.to_vec(),
                safety,
                activation,
                self_pairs: controller.avoidance_self_pairs(k)?.collect(),
                self_ids: controller.self_pair_ids(k)?.collect(),
                self_contact,
            });
        }
        let Some(safety) = scene.file.recording.clearance else {
            return self_contact.then(|| Self {
                self_contact,
                ..Self::default()
            });
        };
        let names = obstacle_names(scene);
        let o = names.len();
        let bodies = link_bodies(scene).into_iter();
        let pairs = bodies.flat_map(|b| (0..o).map(move |i| (b, i))).collect();
        Some(Self {
            pairs,
            names,
            safety,
            self_contact,
            ..Self::default()
        })
    }

    /// Whether the layout has self-collision pairs (and the column `dist_self`).
    fn has_self(&self) -> usize {
        usize::from(!self.self_pairs.is_empty())
    }

    /// Column names: `dist_<obstacle>` per obstacle, `dist_self` with self-collision pairs,
    /// then `act_<link>_<obstacle>` per pair and `act_<link>_<link>` per self pair of an
    /// avoidance task, then `self_contact` when the engine collides the robot with itself.
    fn columns(&self, scene: &Scene) -> Vec<String> {
        let mut c: Vec<String> = self.names.iter().map(|n| format!("dist_{n}")).collect();
        if self.has_self() == 1 {
            c.push("dist_self".into());
        }
        let body = |b: usize| scene.model.bodies[b].name.as_str();
        if self.task.is_some() {
            for &(b, o) in &self.pairs {
                c.push(format!("act_{}_{}", body(b), self.names[o]));
            }
            for &(a, b) in &self.self_pairs {
                c.push(format!("act_{}_{}", body(a), body(b)));
            }
        }
        if self.self_contact {
            c.push("self_contact".into());
        }
        c
    }
}

/// The scene's obstacles' names, in the order of its `[[obstacles]]`.
pub(super) fn obstacle_names(scene: &Scene) -> Vec<String> {
    scene
        .file
        .obstacles
        .iter()
        .map(|o| o.name.clone())
        .collect()
}

/// The robot's links with a collision shape (body indices, from 1): the links measured
/// against every obstacle (`[recording] clearance`, `[speed_separation]`).
pub(super) fn link_bodies(scene: &Scene) -> Vec<usize> {
    let model = &scene.model;
    (1..model.bodies.len())
        .filter(|&b| model.collisions.iter().any(|s| s.body == b))
        .collect()
}

/// The engine's handles of the obstacles `names`, or which one is unknown.
pub(super) fn obstacle_handles(
    sim: &SimWorld,
    names: &[String],
) -> Result<Vec<ObstacleHandle>, String> {
    names
        .iter()
        .map(|name| {
            sim.obstacle_named(name)
                .ok_or_else(|| format!("no obstacle named '{name}'"))
        })
        .collect()
}

/// The extra trace columns of `scene` run by `controller` (empty when it measures no
/// distances), as the run records them: for a streamed CSV header.
pub fn proximity_columns(scene: &Scene, controller: &Controller) -> Vec<String> {
    Layout::of(scene, controller)
        .map(|l| l.columns(scene))
        .unwrap_or_default()
}

/// The engine's link–link contacts over a run.
#[derive(Clone, Debug, Default)]
struct SelfContacts {
    /// Whether two links touched after the last engine step.
    active: bool,
    /// Steps with a link–link contact.
    steps: usize,
}

/// A link–link contact that started or ended at an engine step: its text for the event.
pub(crate) enum SelfContactChange {
    /// Two links began to touch (`link_2–link_5, 12.3 N`).
    Start(String),
    /// The last link–link contact ended.
    End,
}

/// The proximity stage of a run: the queries, the statistics, the row values.
pub(crate) struct ProximityStage {
    layout: Layout,
    prox: Proximity,
    self_prox: SelfProximity,
    /// Per obstacle slot, then the link–link pairs: the smallest distance of the run (m).
    min: Vec<f64>,
    /// Per obstacle slot, then the link–link pairs: steps closer than `safety`.
    below: Vec<usize>,
    /// Steps with some link closer than `safety` to some obstacle (the link–link pairs
    /// left out).
    below_any: usize,
    /// The engine's self-contacts.
    contacts: SelfContacts,
    /// The extra trace values of the step ([`Layout::columns`]).
    values: Vec<f64>,
}

impl ProximityStage {
    /// The stage of `scene` on `sim`, `None` when the scene measures no distances.
    pub fn new(
        scene: &Scene,
        sim: &SimWorld,
        controller: &Controller,
    ) -> Result<Option<Self>, String> {
        let Some(layout) = Layout::of(scene, controller) else {
            return Ok(None);
        };
        let handles = obstacle_handles(sim, &layout.names)?;
        let pairs: Vec<_> = layout
            .pairs
            .iter()
            .map(|&(b, slot)| (b, handles[slot]))
            .collect();
        let prox = Proximity::new(sim, &pairs).map_err(|e| format!("avoidance: {e}"))?;
        // A link pair whose covers are beyond the activation distance is inactive: the
        // covers' distance (a lower bound) spares the exact query.
        let self_prox = SelfProximity::new(sim, &layout.self_pairs)
            .map_err(|e| format!("self-collision avoidance: {e}"))?
            .with_cutoff(layout.activation);
        let slots = layout.names.len() + layout.has_self();
        let width = layout.columns(scene).len();
        Ok(Some(Self {
            layout,
            prox,
            self_prox,
            min: vec![f64::INFINITY; slots],
            below: vec![0; slots],
            below_any: 0,
            contacts: SelfContacts::default(),
            values: vec![f64::NAN; width],
        }))
    }

    /// Distances at the state the engine holds; the avoidance task's pair geometry.
    pub fn update(&mut self, sim: &SimWorld, controller: &mut Controller) -> Result<(), String> {
        self.prox
            .update(sim)
            .map_err(|e| format!("proximity: {e}"))?;
        self.self_prox
            .update(sim)
            .map_err(|e| format!("self proximity: {e}"))?;
        let Some(k) = self.layout.task else {
            return Ok(());
        };
        for (&id, p) in self.layout.ids.iter().zip(self.prox.pairs()) {
            controller
                .set_pair_geometry(k, id, p.geometry())
                .map_err(|e| format!("avoidance: {e}"))?;
        }
        for (&id, p) in self.layout.self_ids.iter().zip(self.self_prox.pairs()) {
            controller
                .set_pair_geometry(k, id, p.geometry())
                .map_err(|e| format!("self-collision avoidance: {e}"))?;
        }
        Ok(())
    }

    /// The row values and statistics of the step, after the controller's step (its
    /// activations).
    pub fn record(&mut self, controller: &Controller) {
        let o = self.layout.names.len();
        let slots = o + self.layout.has_self();
        self.values[..slots].fill(f64::INFINITY);
        for (p, &(_, slot)) in self.prox.pairs().iter().zip(&self.layout.pairs) {
            self.values[slot] = self.values[slot].min(p.distance);
        }
        for p in self.self_prox.pairs() {
            self.values[o] = self.values[o].min(p.distance);
        }
        let mut any = false;
        for slot in 0..slots {
            let d = self.values[slot];
            self.min[slot] = self.min[slot].min(d);
            if d < self.layout.safety {
                self.below[slot] += 1;
                any |= slot < o;
            }
        }
        self.below_any += usize::from(any);
        let h = self
            .layout
            .task
            .and_then(|k| controller.task(k))
            .and_then(|t| t.avoidance());
        if let Some(ad) = h {
            self.values[slots..slots + ad.h.len()].copy_from_slice(ad.h.as_slice());
        }
    }

    /// After the engine's step: whether two of the robot's links touch (with
    /// `[engine] self_collision`), into the row; the change to report, if any.
    pub fn self_contact(&mut self, sim: &SimWorld) -> Option<SelfContactChange> {
        if !self.layout.self_contact {
            return None;
        }
        let robot = sim.robot_colliders();
        let body_of = |h| robot.iter().find(|(c, _)| *c == h).map(|&(_, b)| b);
        let mut first = None;
        let mut force = 0.0;
        for c in sim.contacts().iter().filter(|c| c.obstacle.is_none()) {
            if let Some(other) = body_of(c.other) {
                first = first.or(Some((c.body.min(other), c.body.max(other))));
                force += c.force.norm();
            }
        }
        let active = first.is_some();
        if let Some(v) = self.values.last_mut() {
            *v = f64::from(u8::from(active));
        }
        self.contacts.steps += usize::from(active);
        let was = std::mem::replace(&mut self.contacts.active, active);
        let name = |b: usize| sim.model().bodies[b].name.as_str();
        match (was, first) {
            // Each contact is reported on both links: half the sum is the pair's force.
            (false, Some((a, b))) => Some(SelfContactChange::Start(format!(
                "{}–{}, {:.1} N",
                name(a),
                name(b),
                0.5 * force
            ))),
            (true, None) => Some(SelfContactChange::End),
            _ => None,
        }
    }

    /// The link–obstacle queries, at the last update.
    pub fn queries(&self) -> &Proximity {
        &self.prox
    }

    /// The extra trace values of the last step.
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    /// The closest-point segments of the last update (link–obstacle pairs, then link–link
    /// pairs from `b`'s point to `a`'s), with each pair's activation (0 without a task).
    pub fn segments<'a>(
        &'a self,
        controller: &'a Controller,
    ) -> impl Iterator<Item = ClearanceSegment> + 'a {
        let ad = self
            .layout
            .task
            .and_then(|k| controller.task(k))
            .and_then(|t| t.avoidance());
        let h = move |i: usize| ad.map_or(0.0, |a| a.h[i]);
        let first = self.prox.pairs().len();
        let obstacles = self
            .prox
            .pairs()
            .iter()
            .enumerate()
            .map(move |(i, p)| ClearanceSegment {
                link: p.link_point,
                obstacle: p.obstacle_point,
                distance: p.distance,
                activation: h(i),
            });
        let links = self
            .self_prox
            .pairs()
            .iter()
            .enumerate()
            .map(move |(i, p)| ClearanceSegment {
                link: p.point_a,
                obstacle: p.point_b,
                distance: p.distance,
                activation: h(first + i),
            });
        obstacles.chain(links)
    }

    /// The time with some link closer than `safety` to some obstacle (`dt` per step).
    pub fn time_below_any(&self, dt: f64) -> f64 {
        self.below_any as f64 * dt
    }

    /// Per obstacle, then for the link–link pairs ([`SELF_PAIRS`]): the closest approach and
    /// the time closer than `safety` (`dt` per step).
    pub fn clearance(&self, dt: f64) -> Vec<ObstacleClearance> {
        let names = self.layout.names.iter().map(String::as_str);
        let names = names.chain((self.layout.has_self() == 1).then_some(SELF_PAIRS));
        names
            .enumerate()
            .map(|(s, name)| ObstacleClearance {
                obstacle: name.to_string(),
                min_distance: self.min[s],
                time_below_safety: self.below[s] as f64 * dt,
                safety: self.layout.safety,
            })
            .collect()
    }

    /// The time two of the robot's links touched in the engine (s), `None` unless the engine
    /// collides the robot with itself.
    pub fn self_contact_time(&self, dt: f64) -> Option<f64> {
        self.layout
            .self_contact
            .then_some(self.contacts.steps as f64 * dt)
    }
}
