//! The run loop's proximity stage: the link–obstacle distances of the engine's colliders
//! ([`Proximity`]) each step, passed to the scene's avoidance task (when it has one) and
//! recorded: per obstacle its distance (trace column `dist_<obstacle>`, the smallest over
//! the links), per pair of the task its activation (`act_<link>_<obstacle>`), and for the
//! summary the closest approach and the time closer than the safety distance.
//!
//! A scene without an avoidance task records the same distances when its `[recording]`
//! sets `clearance` (its safety distance, m): the twin of an avoidance scene compares.

use crate::control::{Controller, PairId, TaskKind};
use crate::record::ObstacleClearance;
use crate::sim::{LinkObstacleDistance, Proximity, SimWorld};

use super::loaded::Scene;

/// The pairs a scene measures: the avoidance task's, or every link with a collision shape
/// against every obstacle for `[recording] clearance`.
#[derive(Clone, Debug)]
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
}

/// The obstacles whose clearance a run of `scene` (`controller` built from it) measures, by
/// name: the avoidance task's, or every obstacle with `[recording] clearance`; empty when it
/// measures none.
pub(super) fn measured_obstacles(scene: &Scene, controller: &Controller) -> Vec<String> {
    Layout::of(scene, controller).map_or_else(Vec::new, |l| l.names)
}

impl Layout {
    /// The layout of `scene` (`controller` built from it), `None` when it measures nothing.
    fn of(scene: &Scene, controller: &Controller) -> Option<Self> {
        let avoid = scene
            .controller
            .tasks
            .iter()
            .enumerate()
            .find_map(|(k, t)| match t.kind {
                TaskKind::Avoidance { safety, .. } => Some((k, safety)),
                _ => None,
            });
        if let Some((k, safety)) = avoid {
            return Some(Self {
                task: Some(k),
                pairs: controller.avoidance_pairs(k)?.collect(),
                ids: controller.pair_ids(k)?.collect(),
                names: controller.avoidance_obstacles(k)?.to_vec(),
                safety,
            });
        }
        let safety = scene.file.recording.clearance?;
        let model = &scene.model;
        let bodies =
            (1..model.bodies.len()).filter(|&b| model.collisions.iter().any(|s| s.body == b));
        let names: Vec<String> = scene
            .file
            .obstacles
            .iter()
            .map(|o| o.name.clone())
            .collect();
        let o = names.len();
        let pairs = bodies.flat_map(|b| (0..o).map(move |i| (b, i))).collect();
        Some(Self {
            task: None,
            pairs,
            ids: Vec::new(),
            names,
            safety,
        })
    }

    /// Column names: `dist_<obstacle>` per obstacle, then `act_<link>_<obstacle>` per pair
    /// of an avoidance task.
    fn columns(&self, scene: &Scene) -> Vec<String> {
        let mut c: Vec<String> = self.names.iter().map(|n| format!("dist_{n}")).collect();
        if self.task.is_some() {
            for &(b, o) in &self.pairs {
                c.push(format!(
                    "act_{}_{}",
                    scene.model.bodies[b].name, self.names[o]
                ));
            }
        }
        c
    }
}

/// The extra trace columns of `scene` run by `controller` (empty when it measures no
/// distances), as the run records them: for a streamed CSV header.
pub fn proximity_columns(scene: &Scene, controller: &Controller) -> Vec<String> {
    Layout::of(scene, controller)
        .map(|l| l.columns(scene))
        .unwrap_or_default()
}

/// The proximity stage of a run: the queries, the statistics, the row values.
pub(crate) struct ProximityStage {
    layout: Layout,
    prox: Proximity,
    /// Per obstacle slot: the smallest distance of the run (m).
    min: Vec<f64>,
    /// Per obstacle slot: steps closer than `safety`.
    below: Vec<usize>,
    /// Steps with some slot closer than `safety`.
    below_any: usize,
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
        let mut pairs = Vec::with_capacity(layout.pairs.len());
        for &(b, slot) in &layout.pairs {
            let name = &layout.names[slot];
            let h = sim
                .obstacle_named(name)
                .ok_or_else(|| format!("no obstacle named '{name}'"))?;
            pairs.push((b, h));
        }
        let prox = Proximity::new(sim, &pairs).map_err(|e| format!("avoidance: {e}"))?;
        let o = layout.names.len();
        let width = layout.columns(scene).len();
        Ok(Some(Self {
            layout,
            prox,
            min: vec![f64::INFINITY; o],
            below: vec![0; o],
            below_any: 0,
            values: vec![f64::NAN; width],
        }))
    }

    /// Distances at the state the engine holds; the avoidance task's pair geometry.
    pub fn update(&mut self, sim: &SimWorld, controller: &mut Controller) -> Result<(), String> {
        self.prox
            .update(sim)
            .map_err(|e| format!("proximity: {e}"))?;
        let Some(k) = self.layout.task else {
            return Ok(());
        };
        for (&id, p) in self.layout.ids.iter().zip(self.prox.pairs()) {
            controller
                .set_pair_geometry(k, id, p.geometry())
                .map_err(|e| format!("avoidance: {e}"))?;
        }
        Ok(())
    }

    /// The row values and statistics of the step, after the controller's step (its
    /// activations).
    pub fn record(&mut self, controller: &Controller) {
        let o = self.layout.names.len();
        self.values[..o].fill(f64::INFINITY);
        for (p, &(_, slot)) in self.prox.pairs().iter().zip(&self.layout.pairs) {
            self.values[slot] = self.values[slot].min(p.distance);
        }
        let mut any = false;
        for slot in 0..o {
            let d = self.values[slot];
            self.min[slot] = self.min[slot].min(d);
            if d < self.layout.safety {
                self.below[slot] += 1;
                any = true;
            }
        }
        self.below_any += usize::from(any);
        let h = self
            .layout
            .task
            .and_then(|k| controller.task(k))
            .and_then(|t| t.avoidance());
        if let Some(ad) = h {
            self.values[o..].copy_from_slice(ad.h.as_slice());
        }
    }

    /// The extra trace values of the last step.
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    /// The pairs of the last update, with each pair's activation (0 without a task).
    pub fn pairs<'a>(
        &'a self,
        controller: &'a Controller,
    ) -> impl Iterator<Item = (&'a LinkObstacleDistance, f64)> + 'a {
        let ad = self
            .layout
            .task
            .and_then(|k| controller.task(k))
            .and_then(|t| t.avoidance());
        self.prox
            .pairs()
            .iter()
            .enumerate()
            .map(move |(i, p)| (p, ad.map_or(0.0, |a| a.h[i])))
    }

    /// The time with some link closer than `safety` to some obstacle (`dt` per step).
    pub fn time_below_any(&self, dt: f64) -> f64 {
        self.below_any as f64 * dt
    }

    /// Per obstacle: the closest approach and the time closer than `safety` (`dt` per step).
    pub fn clearance(&self, dt: f64) -> Vec<ObstacleClearance> {
        (0..self.layout.names.len())
            .map(|s| ObstacleClearance {
                obstacle: self.layout.names[s].clone(),
                min_distance: self.min[s],
                time_below_safety: self.below[s] as f64 * dt,
                safety: self.layout.safety,
            })
            .collect()
    }
}
