//! Distances between the robot's links and the obstacles, from the colliders the engine
//! holds: per (link, obstacle) pair, the signed distance, the closest points on both
//! surfaces, the separation normal and the velocity of the obstacle's closest point.
//!
//! Every collider is split into a core and a radius (a capsule is its segment and radius,
//! a ball its centre and radius, a box or cylinder itself with radius 0), as Flacco et al.
//! (ICRA 2012) and every capsule-based avoidance do: the distance of two shapes is the
//! distance of their cores minus both radii, and the normal is the direction between the
//! cores' closest points. Segment/point pairs (every capsule and ball pair) use the closed
//! form of the closest points of two segments (Ericson, *Real-Time Collision Detection*,
//! §5.1.9); a segment or point against a box runs parry's GJK on the two cores (exact on a
//! polytope); against a cylinder, a golden-section search along the segment with parry's
//! exact point projection (GJK stops about 1e-5 m short on a curved side); a cylinder
//! against a box runs GJK (to about 1e-5 m). Nothing allocates after [`Proximity::new`].
//!
//! Besides the exact distance, each pair carries the soft minimum of its distance over
//! points sampled along the segment cores of every (link collider, obstacle part) pair
//! ([`DistanceGradient`], `soft_min.rs`): the avoidance row's direction, continuous where the
//! exact closest point jumps.

use nalgebra::Vector3;
use rapier3d_f64::math::{Pose, Vector};
use rapier3d_f64::parry::query::details::closest_points_support_map_support_map_with_params;
use rapier3d_f64::parry::query::gjk::{GJKResult, VoronoiSimplex};
use rapier3d_f64::parry::query::PointQuery;
use rapier3d_f64::parry::shape::{Cuboid, Cylinder, Segment, Shape, SupportMap};
use rapier3d_f64::prelude::{ColliderHandle, RigidBodyHandle};

use super::convert::to_na;
use super::obstacle_handle::ObstacleHandle;
use super::soft_min::{DistanceGradient, SoftMin, SOFT_MIN_SAMPLES, SOFT_MIN_TEMPERATURE};
use super::world::SimWorld;
use super::SimError;
use crate::control::PairGeometry;
use crate::model::segment_segment;

/// Core distances below this (m) count as touching cores: the normal of the last step is
/// kept (the closest points of overlapping cores are not defined).
const CORE_TOUCH: f64 = 1e-9;

/// GJK returns closest points only below this distance (m): farther than any scene.
const GJK_MARGIN: f64 = 1e3;

/// The geometry of one (link, obstacle) pair at the last [`Proximity::update`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinkObstacleDistance {
    /// Body index of the link (1 = the first moving link).
    pub body: usize,
    /// The obstacle.
    pub obstacle: ObstacleHandle,
    /// The obstacle's part nearest the link (0-based, the order of its spec's parts).
    pub part: usize,
    /// Signed distance (m): > 0 apart, < 0 penetrating.
    pub distance: f64,
    /// Closest point on the link's surface (world, m).
    pub link_point: Vector3<f64>,
    /// Closest point on the obstacle's surface (world, m).
    pub obstacle_point: Vector3<f64>,
    /// Unit separation normal, from the obstacle towards the link (world).
    pub normal: Vector3<f64>,
    /// Velocity of the obstacle's material point at `obstacle_point` (world, m/s).
    pub obstacle_velocity: Vector3<f64>,
    /// The soft minimum of the distance and its gradient's terms: the avoidance row's
    /// direction ([`DistanceGradient`]).
    pub gradient: DistanceGradient,
}

impl LinkObstacleDistance {
    /// The pair as the avoidance task takes it
    /// ([`Controller::set_pair_geometry`](crate::control::Controller::set_pair_geometry)):
    /// the exact distance, the direction of the soft minimum's gradient.
    pub fn geometry(&self) -> PairGeometry {
        PairGeometry {
            distance: self.distance,
            link_point: self.gradient.point,
            normal: self.gradient.normal,
            couple: self.gradient.couple,
            obstacle_velocity: self.obstacle_velocity,
            other_point: self.gradient.other_point,
            other_couple: self.gradient.other_couple,
        }
    }
}

/// The core of a convex collider: what remains after taking off its radius.
#[derive(Clone, Copy, Debug)]
pub(super) enum Core {
    /// A segment (a ball is the segment `a = b`).
    Segment(Segment),
    /// A box.
    Cuboid(Cuboid),
    /// A cylinder.
    Cylinder(Cylinder),
}

impl Core {
    /// The projection of `x` (core frame) on the core and whether `x` is inside it.
    pub(super) fn project(&self, x: Vector) -> (Vector, bool) {
        let p = match self {
            Core::Segment(s) => s.project_local_point(x, true),
            Core::Cuboid(b) => b.project_local_point(x, true),
            Core::Cylinder(y) => y.project_local_point(x, true),
        };
        (p.point, p.is_inside)
    }

    /// The core as a support map for GJK.
    fn support_map(&self) -> &dyn SupportMap {
        match self {
            Core::Segment(s) => s,
            Core::Cuboid(b) => b,
            Core::Cylinder(y) => y,
        }
    }
}

/// A collider as the distance query sees it: handle, core and radius.
#[derive(Clone, Copy, Debug)]
pub(super) struct Rounded {
    pub(super) handle: ColliderHandle,
    core: Core,
    radius: f64,
}

impl Rounded {
    /// A capsule that contains the collider, in the collider's frame: segment ends and
    /// radius (a box: its longest axis, with the other two's half diagonal; a cylinder: its
    /// axis, parry's y, with its radius).
    pub(super) fn cover(&self) -> (Vector, Vector, f64) {
        match &self.core {
            Core::Segment(s) => (s.a, s.b, self.radius),
            Core::Cuboid(c) => {
                let h = c.half_extents;
                let k = if h.x >= h.y && h.x >= h.z {
                    0
                } else if h.y >= h.z {
                    1
                } else {
                    2
                };
                let mut axis = Vector::ZERO;
                axis[k] = h[k];
                let rest = (h.length_squared() - h[k] * h[k]).max(0.0).sqrt();
                (-axis, axis, rest + self.radius)
            }
            Core::Cylinder(y) => {
                let axis = Vector::new(0.0, y.half_height, 0.0);
                (-axis, axis, y.radius + self.radius)
            }
        }
    }

    /// Whether the core is a segment (a capsule or a ball): its distance to another
    /// segment core is the closed form.
    pub(super) fn is_segment(&self) -> bool {
        matches!(self.core, Core::Segment(_))
    }

    /// How far (m) a point of the core can lie from the segment of [`Rounded::cover`]: 0 for
    /// a capsule or ball (the core is that segment), the cover's radius for a box or cylinder.
    pub(super) fn core_offset(&self) -> f64 {
        if self.is_segment() {
            0.0
        } else {
            self.cover().2
        }
    }

    /// The point of the core at `pose` nearest to `x` (world); `x` itself inside it.
    pub(super) fn nearest_core_point(&self, pose: &Pose, x: Vector) -> Vector {
        let (q, _) = self.core.project(pose.inverse_transform_point(x));
        pose.transform_point(q)
    }

    /// The core and radius of collider `handle`'s shape, or an error naming it.
    pub(super) fn of(
        handle: ColliderHandle,
        shape: &dyn Shape,
        what: &str,
    ) -> Result<Self, SimError> {
        let (core, radius) = if let Some(b) = shape.as_ball() {
            (
                Core::Segment(Segment::new(Vector::ZERO, Vector::ZERO)),
                b.radius,
            )
        } else if let Some(c) = shape.as_capsule() {
            (Core::Segment(c.segment), c.radius)
        } else if let Some(c) = shape.as_cuboid() {
            (Core::Cuboid(*c), 0.0)
        } else if let Some(c) = shape.as_cylinder() {
            (Core::Cylinder(*c), 0.0)
        } else {
            return Err(SimError::Obstacle(format!(
                "{what}: distances need a ball, capsule, box or cylinder collider"
            )));
        };
        Ok(Self {
            handle,
            core,
            radius,
        })
    }
}

/// The colliders of one (link, obstacle) pair and its result.
#[derive(Clone, Debug)]
struct Pair {
    link: Vec<Rounded>,
    obstacle: Vec<(usize, Rounded)>,
    body: RigidBodyHandle,
    result: LinkObstacleDistance,
}

/// The distance queries of a set of (link, obstacle) pairs, their buffers allocated once.
///
/// # Examples
///
/// ```
/// use nalgebra::{DVector, Isometry3};
/// use nullspace::model::RobotModel;
/// use nullspace::sim::{EngineConfig, ObstacleMode, ObstaclePart, ObstacleSpec, Proximity, SimWorld};
///
/// let model = RobotModel::from_urdf_file("robots/lwr4.urdf", "tool")?;
/// let mut sim = SimWorld::new(&model, &EngineConfig::default())?;
/// let ball = ObstacleSpec::new("ball", ObstacleMode::Virtual)
///     .part(ObstaclePart::sphere("ball", 0.05))
///     .pose(Isometry3::translation(0.5, 0.0, 0.2));
/// let ball = sim.add_obstacle(ball)?;
/// sim.set_state(&DVector::zeros(7), &DVector::zeros(7))?;
/// let mut prox = Proximity::new(&sim, &[(1, ball), (4, ball)])?;
/// prox.update(&sim)?;
/// // Link 1 is the vertical capsule of radius 6.5 cm about the z axis, z from 0.162 to 0.262 m.
/// let d = prox.pairs()[0].distance;
/// assert!((d - (0.5 - 0.065 - 0.05)).abs() < 1e-9, "{d}");
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Debug)]
pub struct Proximity {
    pairs: Vec<Pair>,
    results: Vec<LinkObstacleDistance>,
}

impl Proximity {
    /// The queries of `pairs` (body index, obstacle) in `sim`: every collider of the
    /// body against every part of the obstacle. Errors for a body without a collider, an
    /// unknown obstacle or a shape that is not a ball, capsule, box or cylinder.
    pub fn new(sim: &SimWorld, pairs: &[(usize, ObstacleHandle)]) -> Result<Self, SimError> {
        let mut built = Vec::with_capacity(pairs.len());
        for &(body, obstacle) in pairs {
            let link = link_colliders(sim, body)?;
            let parts = obstacle_parts(sim, obstacle)?;
            let result = LinkObstacleDistance {
                body,
                obstacle,
                part: 0,
                distance: f64::INFINITY,
                link_point: Vector3::zeros(),
                obstacle_point: Vector3::zeros(),
                normal: Vector3::z(),
                obstacle_velocity: Vector3::zeros(),
                gradient: DistanceGradient::exact(f64::INFINITY, Vector3::zeros(), Vector3::z()),
            };
            let body = sim.obstacle_body(obstacle)?;
            built.push(Pair {
                link,
                obstacle: parts,
                body,
                result,
            });
        }
        let results = built.iter().map(|p| p.result).collect();
        Ok(Self {
            pairs: built,
            results,
        })
    }

    /// Recomputes every pair at the colliders' current positions.
    pub fn update(&mut self, sim: &SimWorld) -> Result<(), SimError> {
        let world = sim.physics();
        for (pair, out) in self.pairs.iter_mut().zip(self.results.iter_mut()) {
            let mut best: Option<Closest> = None;
            let mut soft = SoftMin::new(SOFT_MIN_TEMPERATURE);
            for l in &pair.link {
                let pl = collider_pose(sim, l.handle)?;
                for (part, o) in &pair.obstacle {
                    let po = collider_pose(sim, o.handle)?;
                    let c = closest(&pl, l, &po, o, &pair.result.normal, *part);
                    soften(&pl, l, &po, o, &c, &mut soft);
                    if best.is_none_or(|b| c.distance < b.distance) {
                        best = Some(c);
                    }
                }
            }
            let Some(c) = best else { continue };
            let gradient = soft.finish().unwrap_or(DistanceGradient::exact(
                c.distance,
                c.link_point,
                c.normal,
            ));
            let body = world
                .bodies
                .get(pair.body)
                .ok_or_else(|| SimError::Model("obstacle body missing".into()))?;
            let v = body.velocity_at_point(super::convert::to_glam(&c.obstacle_point));
            pair.result = LinkObstacleDistance {
                part: c.part,
                distance: c.distance,
                link_point: c.link_point,
                obstacle_point: c.obstacle_point,
                normal: c.normal,
                obstacle_velocity: to_na(v),
                gradient,
                ..pair.result
            };
            *out = pair.result;
        }
        Ok(())
    }

    /// The pairs after the last update, in the order given to [`Proximity::new`].
    pub fn pairs(&self) -> &[LinkObstacleDistance] {
        &self.results
    }
}

/// The shape of collider `h` in `sim`.
fn collider_shape(sim: &SimWorld, h: ColliderHandle) -> Result<&dyn Shape, SimError> {
    let colliders = &sim.physics().colliders;
    colliders
        .get(h)
        .map(|c| c.shape())
        .ok_or_else(|| SimError::Model("collider missing".into()))
}

/// The colliders of link `body` (body index) as the distance queries see them; an error
/// naming the link when it has none or one of another shape.
pub(super) fn link_colliders(sim: &SimWorld, body: usize) -> Result<Vec<Rounded>, SimError> {
    let name = sim
        .model()
        .bodies
        .get(body)
        .map_or("?", |b| b.name.as_str());
    let mut out = Vec::new();
    for &(h, _) in sim.link_colliders().iter().filter(|(_, b)| *b == body) {
        out.push(Rounded::of(h, collider_shape(sim, h)?, name)?);
    }
    if out.is_empty() {
        return Err(SimError::Model(format!("link {name} has no collider")));
    }
    Ok(out)
}

/// The parts of `obstacle` with their index (the order of its spec's parts) as the distance
/// queries see them; an error naming the part of another shape.
pub(super) fn obstacle_parts(
    sim: &SimWorld,
    obstacle: ObstacleHandle,
) -> Result<Vec<(usize, Rounded)>, SimError> {
    let spec = sim.obstacle_spec(obstacle)?;
    let mut parts = Vec::new();
    for (p, &h) in sim.obstacle_colliders(obstacle)?.iter().enumerate() {
        let what = format!("{}/{}", spec.name, spec.parts[p].name);
        parts.push((p, Rounded::of(h, collider_shape(sim, h)?, &what)?));
    }
    Ok(parts)
}

/// The world pose of collider `h`: its parent body's pose (set by the engine's step, or by
/// [`SimWorld::set_state`] for the links) times its placement on the body, so the query
/// sees the state the controller reads even where the collider set is synchronised later.
pub(super) fn collider_pose(sim: &SimWorld, h: ColliderHandle) -> Result<Pose, SimError> {
    let world = sim.physics();
    let c = world
        .colliders
        .get(h)
        .ok_or_else(|| SimError::Model("collider missing".into()))?;
    match (c.parent(), c.position_wrt_parent()) {
        (Some(b), Some(rel)) => world
            .bodies
            .get(b)
            .map(|body| *body.position() * *rel)
            .ok_or_else(|| SimError::Model("collider body missing".into())),
        _ => Ok(*c.position()),
    }
}

/// The closest points of one link collider and one obstacle part.
#[derive(Clone, Copy, Debug)]
pub(super) struct Closest {
    pub(super) part: usize,
    pub(super) distance: f64,
    pub(super) link_point: Vector3<f64>,
    pub(super) obstacle_point: Vector3<f64>,
    pub(super) normal: Vector3<f64>,
}

/// The closest points (world) of a segment (world ends) and a box or cylinder core at a
/// pose; `None` when they overlap.
pub(super) type SegmentConvex =
    fn(Vector, Vector, &Pose, &Core) -> (Option<Vector3<f64>>, Option<Vector3<f64>>);

/// Distance, surface points and normal (obstacle → link) of the link collider `l` at `pl`
/// and the obstacle part `o` at `po`; `last_normal` when the cores touch.
pub(super) fn closest(
    pl: &Pose,
    l: &Rounded,
    po: &Pose,
    o: &Rounded,
    last_normal: &Vector3<f64>,
    part: usize,
) -> Closest {
    closest_with(pl, l, po, o, last_normal, part, segment_convex)
}

/// [`closest`] with `segment_convex` for a segment against a cylinder.
pub(super) fn closest_with(
    pl: &Pose,
    l: &Rounded,
    po: &Pose,
    o: &Rounded,
    last_normal: &Vector3<f64>,
    part: usize,
    segment_convex: SegmentConvex,
) -> Closest {
    let (cl, co) = match (&l.core, &o.core) {
        (Core::Segment(a), Core::Segment(b)) => {
            let (a0, a1) = (pl.transform_point(a.a), pl.transform_point(a.b));
            let (b0, b1) = (po.transform_point(b.a), po.transform_point(b.b));
            let (p, q) = segment_segment(to_na(a0), to_na(a1), to_na(b0), to_na(b1));
            (Some(p), Some(q))
        }
        // GJK terminates exactly on a polytope (a box against a segment or point).
        (Core::Segment(_), Core::Cuboid(_)) | (Core::Cuboid(_), Core::Segment(_)) => {
            gjk_cores(pl, &l.core, po, &o.core)
        }
        (Core::Segment(a), _) => {
            let (a0, a1) = (pl.transform_point(a.a), pl.transform_point(a.b));
            segment_convex(a0, a1, po, &o.core)
        }
        (_, Core::Segment(b)) => {
            let (b0, b1) = (po.transform_point(b.a), po.transform_point(b.b));
            let (q, p) = segment_convex(b0, b1, pl, &l.core);
            (p, q)
        }
        _ => gjk_cores(pl, &l.core, po, &o.core),
    };
    let (normal, core_distance) = match (cl, co) {
        (Some(p), Some(q)) if (p - q).norm() > CORE_TOUCH => ((p - q).normalize(), (p - q).norm()),
        _ => (*last_normal, 0.0),
    };
    let (cl, co) = match (cl, co) {
        (Some(p), Some(q)) => (p, q),
        // Overlapping cores: the link's origin and the obstacle's, as the points.
        _ => (to_na(pl.translation), to_na(po.translation)),
    };
    Closest {
        part,
        distance: core_distance - l.radius - o.radius,
        link_point: cl - l.radius * normal,
        obstacle_point: co + o.radius * normal,
        normal,
    }
}

/// Adds the soft minimum's candidates of the link collider `l` at `pl` and the obstacle part
/// `o` at `po` (`soft_min.rs`): points sampled along whichever core is a segment (the
/// link's if both), each with the nearest point of the other core; the exact closest points
/// `exact` alone when neither core is a segment (a cylinder against a box) or every sample
/// lies inside the other core.
pub(super) fn soften(
    pl: &Pose,
    l: &Rounded,
    po: &Pose,
    o: &Rounded,
    exact: &Closest,
    soft: &mut SoftMin,
) {
    let radii = l.radius + o.radius;
    let mut added = false;
    let mut add = |a: Vector, onto: &Pose, core: &Core, link_side: bool| {
        let (q, inside) = core.project(onto.inverse_transform_point(a));
        let (a, q) = (to_na(a), to_na(onto.transform_point(q)));
        let gap = (a - q).norm();
        if inside || gap <= CORE_TOUCH {
            return;
        }
        // Normal from the obstacle's core to the link's; both material points.
        let (n, core_point, other_core) = if link_side {
            ((a - q) / gap, a, q)
        } else {
            ((q - a) / gap, q, a)
        };
        let other = other_core + o.radius * n;
        soft.add(gap - radii, core_point - l.radius * n, other, n);
        added = true;
    };
    match (&l.core, &o.core) {
        (Core::Segment(s), _) => {
            for k in samples(s) {
                add(pl.transform_point(s.a + (s.b - s.a) * k), po, &o.core, true);
            }
        }
        (_, Core::Segment(s)) => {
            for k in samples(s) {
                add(
                    po.transform_point(s.a + (s.b - s.a) * k),
                    pl,
                    &l.core,
                    false,
                );
            }
        }
        _ => {}
    }
    if !added {
        soft.add(
            exact.distance,
            exact.link_point,
            exact.obstacle_point,
            exact.normal,
        );
    }
}

/// The sample parameters along segment `s`: `SOFT_MIN_SAMPLES` from 0 to 1, or 0 alone for
/// a point (a ball's core).
fn samples(s: &Segment) -> impl Iterator<Item = f64> {
    let count = if s.a == s.b { 1 } else { SOFT_MIN_SAMPLES };
    let step = 1.0 / (count.max(2) - 1) as f64;
    (0..count).map(move |k| k as f64 * step)
}

/// The closest points (world) of the segment `[a0, a1]` (world) and the box or cylinder
/// core `c` at `pc`: the distance of a point to a convex set is convex along the segment,
/// so a golden-section search of it with parry's exact point projection finds the closest
/// point of the segment to 1e-12 of its length (GJK stops short of that on a cylinder's
/// curved side); a point (`a0 = a1`) takes one projection. `None` when they overlap.
fn segment_convex(
    a0: Vector,
    a1: Vector,
    pc: &Pose,
    c: &Core,
) -> (Option<Vector3<f64>>, Option<Vector3<f64>>) {
    let (l0, l1) = (
        pc.inverse_transform_point(a0),
        pc.inverse_transform_point(a1),
    );
    let project = |x: Vector| c.project(x);
    let at = |t: f64| l0 + (l1 - l0) * t;
    let gap = |t: f64| {
        let (q, inside) = project(at(t));
        if inside {
            0.0
        } else {
            (at(t) - q).length()
        }
    };
    let t = if l0 == l1 {
        0.0
    } else {
        const G: f64 = 0.618_033_988_749_894_8;
        let (mut lo, mut hi) = (0.0, 1.0);
        let (mut x1, mut x2) = (hi - G * (hi - lo), lo + G * (hi - lo));
        let (mut f1, mut f2) = (gap(x1), gap(x2));
        while hi - lo > 1e-12 {
            if f1 <= f2 {
                (hi, x2, f2) = (x2, x1, f1);
                x1 = hi - G * (hi - lo);
                f1 = gap(x1);
            } else {
                (lo, x1, f1) = (x1, x2, f2);
                x2 = lo + G * (hi - lo);
                f2 = gap(x2);
            }
        }
        0.5 * (lo + hi)
    };
    let (q, inside) = project(at(t));
    if inside {
        return (None, None);
    }
    (
        Some(to_na(pc.transform_point(at(t)))),
        Some(to_na(pc.transform_point(q))),
    )
}

/// The closest points (world) of two cores by GJK; `None` when they overlap. (A ball's
/// core, the segment `a = b`, is a support map as well.)
fn gjk_cores(
    pl: &Pose,
    l: &Core,
    po: &Pose,
    o: &Core,
) -> (Option<Vector3<f64>>, Option<Vector3<f64>>) {
    let pos12 = pl.inv_mul(po);
    let mut simplex = VoronoiSimplex::new();
    let found = closest_points_support_map_support_map_with_params(
        &pos12,
        l.support_map(),
        o.support_map(),
        GJK_MARGIN,
        &mut simplex,
        None,
    );
    match found {
        // Both points in the link collider's frame.
        GJKResult::ClosestPoints(a, b, _) => (
            Some(to_na(pl.transform_point(a))),
            Some(to_na(pl.transform_point(b))),
        ),
        _ => (None, None),
    }
}
