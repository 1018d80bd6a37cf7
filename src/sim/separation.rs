//! The separations of speed and separation monitoring (ISO/TS 15066): per monitored obstacle,
//! the smallest signed distance of the robot's links to it and the largest speed of a link's
//! closest point towards it; over the run, the largest speed of any closest point (`v̄`).
//!
//! The closest points are those of [`Proximity`](super::Proximity) (the same cores, closed
//! forms and GJK, `proximity.rs`), without its soft minimum; a segment against a cylinder
//! takes the root of the distance's slope along the segment (`slope_search.rs`: 494
//! instructions a call in `ssm_approach`, the golden-section search's 2578) instead: the
//! same distances to 1e-13 m, the closest points to about `ε/d″` of the segment where the
//! golden-section search resolves `√(ε d/d″)` (its speeds 1e-8 m/s apart). A pair whose colliders and obstacle parts are all capsules or balls takes the
//! closed form. Any other pair (a box, cylinder or hull: GJK or the search, each several times the
//! closed form's cost) first takes three bounds from the capsules that contain its colliders
//! ([`Rounded::cover`]):
//!
//! - its distance is at least the covers' distance;
//! - its closest point moves at most `max(|v(a)|, |v(b)|) + |ω| r` fast (`a`, `b` the cover
//!   segment's ends, `r` its radius: a rigid body's speed is convex in the point);
//! - its speed towards the obstacle `−n·v` is at most the largest `u·n` of `u = −v(a), −v(b)`
//!   over the normals `n` it can have, plus `|ω|` times how far the core reaches beyond the
//!   cover's segment: the normal runs from the obstacle core's point nearest the link core's
//!   closest point, and projection on a convex set moves by at most what its argument moves,
//!   so with the link's core inside a ball of radius `ρ` about `s`, `n` lies within
//!   `asin(2ρ/|w₀|)` of `w₀ = s − nearest(s)`.
//!
//! When none of the three could change its obstacle's smallest distance, largest speed
//! towards or `v̄` (by more than 1e-9), the exact query is skipped: the figures are those of
//! querying every pair. (A pair with a box, cylinder or hull against a box, cylinder or hull,
//! GJK, is always queried.) Nothing allocates after [`Separation::new`].
//!
//! With the same pairs measured for avoidance ([`Separation::share`]), those pairs take the
//! step's [`Proximity`](super::Proximity) results instead of querying again.

use nalgebra::Vector3;
use rapier3d_f64::math::{Pose, Vector};
use rapier3d_f64::prelude::RigidBodyHandle;

use super::convert::{to_glam, to_na};
use super::obstacle_handle::ObstacleHandle;
use super::proximity::{closest_with, link_colliders, obstacle_parts, Closest, Rounded};
use super::slope_search::segment_convex_slope;
use super::world::SimWorld;
use super::{Proximity, SimError};
use crate::model::segment_segment;

/// What a bound must clear (m, m/s) for its pair's exact query to be skipped: far above the
/// rounding of the bounds and of the queries it stands for.
const MARGIN: f64 = 1e-9;

/// One monitored obstacle at the last [`Separation::update`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObstacleApproach {
    /// The smallest signed distance of a link to it (m).
    pub distance: f64,
    /// The largest speed of a link's closest point towards it, `max(0, −n·v)` (m/s; `n` the
    /// normal from the obstacle to the link).
    pub towards: f64,
}

/// Where a pair's closest points come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Source {
    /// The closed form (capsules and balls only): always queried.
    Closed,
    /// A box, cylinder or hull: bounds first, queried only when they do not settle it.
    Bounded,
    /// A box, cylinder or hull against a box, cylinder or hull (GJK): always queried.
    Always,
    /// The result of this index of the shared [`Proximity`].
    Shared(usize),
}

/// One (link, obstacle) pair.
#[derive(Clone, Debug)]
struct Pair {
    body: usize,
    obstacle: ObstacleHandle,
    link: Vec<Rounded>,
    parts: Vec<(usize, Rounded)>,
    /// The obstacle's slot.
    slot: usize,
    /// The link's engine body (its velocity).
    handle: RigidBodyHandle,
    source: Source,
    /// The normal of the last exact query (kept where the cores touch).
    normal: Vector3<f64>,
}

/// The separation figures of every link against a set of obstacles, their buffers allocated
/// once (module doc).
///
/// # Examples
///
/// ```
/// use nalgebra::{DVector, Isometry3};
/// use nullspace::model::RobotModel;
/// use nullspace::sim::{EngineConfig, ObstacleMode, ObstaclePart, ObstacleSpec, Separation, SimWorld};
///
/// let model = RobotModel::from_urdf_file("robots/lwr4.urdf", "tool")?;
/// let mut sim = SimWorld::new(&model, &EngineConfig::default())?;
/// let person = ObstacleSpec::new("person", ObstacleMode::Virtual)
///     .part(ObstaclePart::sphere("head", 0.1))
///     .pose(Isometry3::translation(0.6, 0.0, 0.2));
/// let person = sim.add_obstacle(person)?;
/// sim.set_state(&DVector::zeros(7), &DVector::zeros(7))?;
/// let links: Vec<usize> = (1..=7).collect();
/// let mut sep = Separation::new(&sim, &links, &[person])?;
/// sep.update(&sim, None)?;
/// // Link 1's capsule (radius 6.5 cm about the z axis, z from 0.162 to 0.262 m) is nearest.
/// let d = sep.approach()[0].distance;
/// assert!((d - (0.6 - 0.065 - 0.1)).abs() < 1e-9, "{d}");
/// assert_eq!(sep.approach()[0].towards, 0.0); // at rest
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Debug)]
pub struct Separation {
    pairs: Vec<Pair>,
    approach: Vec<ObstacleApproach>,
    speed_bound: f64,
    queried: usize,
}

impl Separation {
    /// The figures of `links` (body indices, each with a collider) against `obstacles` (one
    /// slot each, in that order). Errors for a link without a collider, an unknown obstacle
    /// or a triangle-mesh collider (hollow: no signed distance).
    pub fn new(
        sim: &SimWorld,
        links: &[usize],
        obstacles: &[ObstacleHandle],
    ) -> Result<Self, SimError> {
        let mut pairs = Vec::with_capacity(links.len() * obstacles.len());
        for (slot, &obstacle) in obstacles.iter().enumerate() {
            for &body in links {
                let link = link_colliders(sim, body)?;
                let parts = obstacle_parts(sim, obstacle)?;
                let segments = |r: &Rounded| r.is_segment();
                let source = if link.iter().all(segments) && parts.iter().all(|(_, o)| segments(o))
                {
                    Source::Closed
                } else if link.iter().any(|l| !l.is_segment())
                    && parts.iter().any(|(_, o)| !o.is_segment())
                {
                    Source::Always
                } else {
                    Source::Bounded
                };
                pairs.push(Pair {
                    body,
                    obstacle,
                    link,
                    parts,
                    slot,
                    handle: sim.body_handle(body)?,
                    source,
                    normal: Vector3::z(),
                });
            }
        }
        // The bounded pairs last: the others set the figures their bounds must clear.
        pairs.sort_by_key(|p| p.source == Source::Bounded);
        let empty = ObstacleApproach {
            distance: f64::INFINITY,
            towards: 0.0,
        };
        Ok(Self {
            pairs,
            approach: vec![empty; obstacles.len()],
            speed_bound: 0.0,
            queried: 0,
        })
    }

    /// Takes every pair that `prox` (the avoidance task's queries of the same run) measures
    /// from its results: [`Separation::update`] must then be given `prox` after its update of
    /// the same step.
    pub fn share(&mut self, prox: &Proximity) {
        for pair in &mut self.pairs {
            let found = prox
                .pairs()
                .iter()
                .position(|p| p.body == pair.body && p.obstacle == pair.obstacle);
            if let Some(i) = found {
                pair.source = Source::Shared(i);
            }
        }
    }

    /// The figures at the colliders' current positions and the engine's velocities; `prox`:
    /// the shared queries' results of this step ([`Separation::share`]).
    pub fn update(&mut self, sim: &SimWorld, prox: Option<&Proximity>) -> Result<(), SimError> {
        for a in &mut self.approach {
            *a = ObstacleApproach {
                distance: f64::INFINITY,
                towards: 0.0,
            };
        }
        self.queried = 0;
        for k in 0..self.pairs.len() {
            let pair = &self.pairs[k];
            let found = match pair.source {
                Source::Shared(i) => {
                    let p = prox.and_then(|p| p.pairs().get(i)).ok_or_else(|| {
                        SimError::Model("separation: the shared distances are missing".into())
                    })?;
                    Some((p.distance, p.link_point, p.normal))
                }
                Source::Bounded if self.settled(sim, pair)? => None,
                _ => {
                    let c = query(sim, pair)?;
                    self.queried += 1;
                    self.pairs[k].normal = c.normal;
                    Some((c.distance, c.link_point, c.normal))
                }
            };
            if let Some((distance, point, normal)) = found {
                self.fold(sim, k, distance, point, normal);
            }
        }
        Ok(())
    }

    /// Adds pair `k`'s closest point (`distance`, the link's `point`, `normal`) to its
    /// obstacle's figures and to `v̄`.
    fn fold(
        &mut self,
        sim: &SimWorld,
        k: usize,
        distance: f64,
        point: Vector3<f64>,
        normal: Vector3<f64>,
    ) {
        let pair = &self.pairs[k];
        let v = sim
            .physics()
            .bodies
            .get(pair.handle)
            .map_or(Vector3::zeros(), |b| {
                to_na(b.velocity_at_point(to_glam(&point)))
            });
        let a = &mut self.approach[pair.slot];
        a.distance = a.distance.min(distance);
        a.towards = a.towards.max((-normal.dot(&v)).max(0.0));
        self.speed_bound = self.speed_bound.max(v.norm());
    }

    /// Whether `pair`'s bounds show that its exact query cannot change the figures.
    fn settled(&self, sim: &SimWorld, pair: &Pair) -> Result<bool, SimError> {
        let b = bounds(sim, pair)?;
        let a = &self.approach[pair.slot];
        Ok(b.distance - MARGIN > a.distance
            && b.towards + MARGIN <= a.towards
            && b.speed + MARGIN <= self.speed_bound)
    }

    /// Per obstacle (the order given to [`Separation::new`]) after the last update.
    pub fn approach(&self) -> &[ObstacleApproach] {
        &self.approach
    }

    /// `v̄`: the largest speed of a closest point (over every pair) in every update so far
    /// (m/s).
    pub fn speed_bound(&self) -> f64 {
        self.speed_bound
    }

    /// How many pairs the last update queried (the others taken from the shared
    /// [`Proximity`] or settled by their bounds).
    pub fn queried(&self) -> usize {
        self.queried
    }
}

/// The exact closest points of `pair`: [`Proximity::update`](super::Proximity::update)'s,
/// without the soft minimum, a segment against a cylinder by the slope's root.
fn query(sim: &SimWorld, pair: &Pair) -> Result<Closest, SimError> {
    let mut best: Option<Closest> = None;
    for l in &pair.link {
        let pl = l.pose(sim)?;
        for (part, o) in &pair.parts {
            let po = o.pose(sim)?;
            let c = closest_with(&pl, l, &po, o, &pair.normal, *part, segment_convex_slope);
            if best.is_none_or(|b| c.distance < b.distance) {
                best = Some(c);
            }
        }
    }
    best.ok_or_else(|| SimError::Model("a distance pair without colliders".into()))
}

/// Bounds of a pair's figures (module doc).
struct Bounds {
    /// At most its distance (m).
    distance: f64,
    /// At least its closest point's speed (m/s).
    speed: f64,
    /// At least its closest point's speed towards the obstacle (m/s).
    towards: f64,
}

/// The bounds of `pair` from its colliders' covers.
fn bounds(sim: &SimWorld, pair: &Pair) -> Result<Bounds, SimError> {
    let body = sim
        .physics()
        .bodies
        .get(pair.handle)
        .ok_or_else(|| SimError::Model("link body missing".into()))?;
    let spin = body.angvel().length();
    let vel = |x: Vector| to_na(body.velocity_at_point(x));
    let mut out = Bounds {
        distance: f64::INFINITY,
        speed: 0.0,
        towards: f64::NEG_INFINITY,
    };
    for l in &pair.link {
        let pl = l.pose(sim)?;
        let (a, b, r) = l.cover();
        let (a, b) = (pl.transform_point(a), pl.transform_point(b));
        let (va, vb) = (vel(a), vel(b));
        out.speed = out.speed.max(va.norm().max(vb.norm()) + spin * r);
        // The link's core lies within `rho` of the cover segment's middle.
        let offset = l.core_offset();
        let (mid, rho) = ((a + b) * 0.5, 0.5 * (b - a).length() + offset);
        for (_, o) in &pair.parts {
            let po = o.pose(sim)?;
            out.distance = out.distance.min(cover_distance((a, b, r), &po, o));
            let w0 = to_na(mid - o.nearest_core_point(&po, mid));
            let towards = cone_max(-va, &w0, 2.0 * rho).max(cone_max(-vb, &w0, 2.0 * rho));
            out.towards = out.towards.max(towards + spin * offset);
        }
    }
    Ok(out)
}

/// The distance (m) of the world cover `(a, b, r)` and the cover of part `o` at `po`: at
/// most the distance of the shapes they contain.
fn cover_distance((a, b, r): (Vector, Vector, f64), po: &Pose, o: &Rounded) -> f64 {
    let (c, d, ro) = o.cover();
    let (c, d) = (po.transform_point(c), po.transform_point(d));
    let (p, q) = segment_segment(to_na(a), to_na(b), to_na(c), to_na(d));
    (p - q).norm() - r - ro
}

/// The largest `n·u` over the unit vectors `n` within `asin(spread/|w0|)` of `w0` (every
/// direction when `|w0| ≤ spread`).
fn cone_max(u: Vector3<f64>, w0: &Vector3<f64>, spread: f64) -> f64 {
    let (norm, len) = (u.norm(), w0.norm());
    if len <= spread {
        return norm;
    }
    let n0 = w0 / len;
    let along = u.dot(&n0);
    let across = (u - n0 * along).norm();
    let sin = spread / len;
    let cos = (1.0 - sin * sin).sqrt();
    if along >= 0.0 && across * cos <= along * sin {
        norm
    } else {
        along * cos + across * sin
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The cone's largest projection against sampled directions inside it.
    #[test]
    fn cone_max_bounds_every_direction_in_the_cone() {
        let w0: Vector3<f64> = Vector3::new(0.3, -0.2, 0.5);
        let spread: f64 = 0.2;
        let half = (spread / w0.norm()).asin();
        let n0 = w0.normalize();
        let e1 = n0.cross(&Vector3::x()).normalize();
        let e2 = n0.cross(&e1);
        for u in [
            Vector3::new(1.0, 0.0, 0.0),
            Vector3::new(-0.3, 0.9, 0.1),
            -w0,
            w0,
            Vector3::new(0.0, 0.0, -2.0),
        ] {
            let bound = cone_max(u, &w0, spread);
            let mut best = f64::NEG_INFINITY;
            for i in 0..=40 {
                for j in 0..80 {
                    let (t, p) = (
                        half * i as f64 / 40.0,
                        std::f64::consts::TAU * j as f64 / 80.0,
                    );
                    let n = n0 * t.cos() + (e1 * p.cos() + e2 * p.sin()) * t.sin();
                    best = best.max(n.dot(&u));
                }
            }
            assert!(best <= bound + 1e-12, "{u:?}: {best} > {bound}");
            assert!(bound - best < 1e-3 * u.norm(), "{u:?}: {bound} ≫ {best}");
        }
    }
}
