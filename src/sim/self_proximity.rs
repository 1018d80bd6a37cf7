//! Distances between pairs of the robot's own links (self-collision avoidance), from the
//! colliders the engine holds, as [`Proximity`](super::Proximity) computes them between a
//! link and an obstacle: per pair the signed distance, the closest points on both links, the
//! separation normal, and the soft minimum's gradient terms on both sides
//! ([`DistanceGradient`], `soft_min.rs`). The cores, the closed forms and the sampling are
//! `proximity.rs`'s, with the second link in the obstacle's place. Nothing allocates after
//! [`SelfProximity::new`].
//!
//! With a cutoff ([`SelfProximity::with_cutoff`], the avoidance task's activation distance
//! in a scene) a pair first takes the distance of capsules that contain its colliders (one
//! closed form per collider pair); when that is at or beyond the cutoff, so is the
//! colliders' distance (the covers contain them), the pair is inactive, and it keeps the
//! covers' distance (a lower bound, flagged [`LinkLinkDistance::exact`] false) instead of
//! the exact query and the soft minimum's samples.

use nalgebra::Vector3;

use super::convert::to_na;
use super::proximity::{closest, link_colliders, soften, Rounded};
use super::soft_min::{DistanceGradient, SoftMin, SOFT_MIN_TEMPERATURE};
use super::world::SimWorld;
use super::SimError;
use crate::control::PairGeometry;
use crate::model::segment_segment;

/// The geometry of one link–link pair at the last [`SelfProximity::update`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinkLinkDistance {
    /// Body indices `(a, b)` of the two links, `a < b`.
    pub bodies: (usize, usize),
    /// Signed distance (m): > 0 apart, < 0 penetrating.
    pub distance: f64,
    /// Closest point on link `a`'s surface (world, m).
    pub point_a: Vector3<f64>,
    /// Closest point on link `b`'s surface (world, m).
    pub point_b: Vector3<f64>,
    /// Unit separation normal, from `b` towards `a` (world).
    pub normal: Vector3<f64>,
    /// The soft minimum of the distance and its gradient's terms on both links.
    pub gradient: DistanceGradient,
    /// Whether the distance is the colliders' (else the covers', beyond the cutoff: a lower
    /// bound of it, and the points and normal are the covers').
    pub exact: bool,
}

impl LinkLinkDistance {
    /// The pair as the avoidance task takes it
    /// ([`Controller::set_pair_geometry`](crate::control::Controller::set_pair_geometry)
    /// with a handle of [`Controller::self_pair_ids`](crate::control::Controller::self_pair_ids)):
    /// the exact distance, the soft minimum's direction on both links.
    pub fn geometry(&self) -> PairGeometry {
        PairGeometry {
            distance: self.distance,
            link_point: self.gradient.point,
            normal: self.gradient.normal,
            couple: self.gradient.couple,
            obstacle_velocity: Vector3::zeros(),
            other_point: self.gradient.other_point,
            other_couple: self.gradient.other_couple,
        }
    }
}

/// The distance of the covers of a pair's colliders.
struct Covers {
    distance: f64,
    point_a: Vector3<f64>,
    point_b: Vector3<f64>,
    normal: Vector3<f64>,
}

/// The colliders of one link–link pair.
#[derive(Clone, Debug)]
struct Pair {
    a: Vec<Rounded>,
    b: Vec<Rounded>,
}

/// The distance queries of a set of link–link pairs, their buffers allocated once.
///
/// # Examples
///
/// ```
/// use nalgebra::DVector;
/// use nullspace::model::RobotModel;
/// use nullspace::sim::{EngineConfig, SelfProximity, SimWorld};
///
/// let model = RobotModel::from_urdf_file("robots/lwr4.urdf", "tool")?;
/// let mut sim = SimWorld::new(&model, &EngineConfig::default())?;
/// sim.set_state(&DVector::zeros(7), &DVector::zeros(7))?;
/// let mut prox = SelfProximity::new(&sim, &[(1, 3)])?;
/// prox.update(&sim)?;
/// // Straight up: the segments of link 1's capsule (z 0.162..0.262 m) and link 3's (z 0.562..0.662 m),
/// // both of radius 6.5 cm.
/// let d = prox.pairs()[0].distance;
/// assert!((d - (0.562 - 0.262 - 0.13)).abs() < 1e-9, "{d}");
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Debug)]
pub struct SelfProximity {
    pairs: Vec<Pair>,
    results: Vec<LinkLinkDistance>,
    /// Pairs whose covers are this far apart (m) or farther skip the exact query.
    cutoff: f64,
}

impl SelfProximity {
    /// The queries of `pairs` (body indices `(a, b)`, `a ≠ b`) in `sim`: every collider of
    /// `a` against every collider of `b`. Errors for a body without a collider or a shape that
    /// is a triangle mesh (hollow: no signed distance).
    pub fn new(sim: &SimWorld, pairs: &[(usize, usize)]) -> Result<Self, SimError> {
        let mut built = Vec::with_capacity(pairs.len());
        let mut results = Vec::with_capacity(pairs.len());
        for &(a, b) in pairs {
            if a == b {
                return Err(SimError::Model(format!("self pair ({a}, {b}): one body")));
            }
            built.push(Pair {
                a: link_colliders(sim, a)?,
                b: link_colliders(sim, b)?,
            });
            results.push(LinkLinkDistance {
                bodies: (a, b),
                distance: f64::INFINITY,
                point_a: Vector3::zeros(),
                point_b: Vector3::zeros(),
                normal: Vector3::z(),
                gradient: DistanceGradient::exact(f64::INFINITY, Vector3::zeros(), Vector3::z()),
                exact: false,
            });
        }
        Ok(Self {
            pairs: built,
            results,
            cutoff: f64::INFINITY,
        })
    }

    /// Pairs whose containing capsules are `cutoff` (m) or farther apart take those
    /// capsules' distance, a lower bound, instead of the exact query (module doc). Default:
    /// infinite (every pair exact).
    ///
    /// ```
    /// use nalgebra::DVector;
    /// use nullspace::model::RobotModel;
    /// use nullspace::sim::{EngineConfig, SelfProximity, SimWorld};
    ///
    /// let model = RobotModel::from_urdf_file("robots/lwr4.urdf", "tool")?;
    /// let mut sim = SimWorld::new(&model, &EngineConfig::default())?;
    /// sim.set_state(&DVector::zeros(7), &DVector::zeros(7))?;
    /// let mut prox = SelfProximity::new(&sim, &[(1, 3), (3, 7)])?.with_cutoff(0.2);
    /// prox.update(&sim)?;
    /// // Links 1 and 3 are 0.17 m apart: exact; links 3 and 7 farther than 0.2 m: covers.
    /// assert!(prox.pairs()[0].exact && !prox.pairs()[1].exact);
    /// assert!(prox.pairs()[1].distance >= 0.2);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn with_cutoff(mut self, cutoff: f64) -> Self {
        self.cutoff = cutoff;
        self
    }

    /// The distance of the covers of `pair`'s colliders, with its points and normal
    /// (`b` → `a`).
    fn covers(sim: &SimWorld, pair: &Pair) -> Result<Covers, SimError> {
        let mut best = Covers {
            distance: f64::INFINITY,
            point_a: Vector3::zeros(),
            point_b: Vector3::zeros(),
            normal: Vector3::z(),
        };
        for la in &pair.a {
            let pa = la.pose(sim)?;
            let (a0, a1, ra) = la.cover();
            let (a0, a1) = (to_na(pa.transform_point(a0)), to_na(pa.transform_point(a1)));
            for lb in &pair.b {
                let pb = lb.pose(sim)?;
                let (b0, b1, rb) = lb.cover();
                let (b0, b1) = (to_na(pb.transform_point(b0)), to_na(pb.transform_point(b1)));
                let (p, q) = segment_segment(a0, a1, b0, b1);
                let gap = (p - q).norm();
                if gap - ra - rb < best.distance {
                    let n = if gap > 0.0 {
                        (p - q) / gap
                    } else {
                        Vector3::z()
                    };
                    best = Covers {
                        distance: gap - ra - rb,
                        point_a: p - ra * n,
                        point_b: q + rb * n,
                        normal: n,
                    };
                }
            }
        }
        Ok(best)
    }

    /// Recomputes every pair at the colliders' current positions.
    pub fn update(&mut self, sim: &SimWorld) -> Result<(), SimError> {
        for (pair, out) in self.pairs.iter().zip(self.results.iter_mut()) {
            if self.cutoff.is_finite() {
                let c = Self::covers(sim, pair)?;
                if c.distance >= self.cutoff {
                    out.distance = c.distance;
                    out.point_a = c.point_a;
                    out.point_b = c.point_b;
                    out.normal = c.normal;
                    out.gradient = DistanceGradient::exact(c.distance, c.point_a, c.normal);
                    out.exact = false;
                    continue;
                }
            }
            let mut best = None;
            let mut soft = SoftMin::new(SOFT_MIN_TEMPERATURE);
            for la in &pair.a {
                let pa = la.pose(sim)?;
                for lb in &pair.b {
                    let pb = lb.pose(sim)?;
                    let c = closest(&pa, la, &pb, lb, &out.normal, 0);
                    soften(&pa, la, &pb, lb, &c, &mut soft);
                    if best.is_none_or(|b: super::proximity::Closest| c.distance < b.distance) {
                        best = Some(c);
                    }
                }
            }
            let Some(c) = best else { continue };
            out.gradient = soft.finish().unwrap_or(DistanceGradient::exact(
                c.distance,
                c.link_point,
                c.normal,
            ));
            out.distance = c.distance;
            out.point_a = c.link_point;
            out.point_b = c.obstacle_point;
            out.normal = c.normal;
            out.exact = true;
        }
        Ok(())
    }

    /// The pairs after the last update, in the order given to [`SelfProximity::new`].
    pub fn pairs(&self) -> &[LinkLinkDistance] {
        &self.results
    }
}
