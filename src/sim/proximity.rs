//! Distances between the robot's links and the obstacles, from the colliders the engine
//! holds: per (link, obstacle) pair, the signed distance, the closest points on both
//! surfaces, the separation normal and the velocity of the obstacle's closest point.
//!
//! Every collider is split into a core and a radius (a capsule is its segment and radius,
//! a ball its centre and radius, a box, cylinder or convex hull itself with radius 0), as
//! Flacco et al. (ICRA 2012) and every capsule-based avoidance do: the distance of two shapes
//! is the distance of their cores minus both radii, and the normal is the direction between
//! the cores' closest points. Segment/point pairs (every capsule and ball pair) use the closed
//! form of the closest points of two segments (Ericson, *Real-Time Collision Detection*,
//! §5.1.9); a segment or point against a box or hull, and a box or hull against a box or
//! hull, run parry's GJK on the two cores (exact on polytopes: it ends on their closest
//! features, within rounding: below 1e-10 m in the tests); against a cylinder, a golden-section
//! search along the segment with parry's exact point projection (GJK stops about 1e-5 m short
//! on a curved side); a cylinder against a box or hull runs GJK (to about 1e-5 m). Nothing
//! allocates after [`Proximity::new`]: GJK's simplex is on the stack, a hull's point
//! projection is parry's GJK against the point (no EPA: the cores' projections are solid).
//!
//! A convex hull is the collider's own `ConvexPolyhedron` (a mesh part of a scene, a mesh
//! link's `mesh_collision = "convex_hull"`), shared, not copied; a compound (a link's
//! `mesh_collision = "decomposition"`) gives one core per convex part, at its placement. A
//! triangle mesh (`"trimesh"`) is hollow, so has no inside and no signed distance: refused at
//! setup with one line naming the link. Where two cores overlap (a hull or box sunk into
//! another, or into a capsule's axis) the distance is `−(r₁ + r₂)` (0 for two hulls), the
//! normal the last step's: an upper bound of the penetration depth, as parry's EPA would
//! give it (EPA grows buffers, so it would allocate in the step). A hull's per-query cost is
//! its support map, a pass over its vertices per GJK iteration (docs/avoidance.md has the
//! figures).
//!
//! Besides the exact distance, each pair carries the soft minimum of its distance over
//! points sampled along the segment cores of every (link collider, obstacle part) pair
//! ([`DistanceGradient`], `soft_min.rs`): the avoidance row's direction, continuous where the
//! exact closest point jumps. A pair without a segment core (a box or hull against a box,
//! hull or cylinder) adds its exact closest points alone.

use std::any::Any;
use std::sync::Arc;

use nalgebra::Vector3;
use rapier3d_f64::math::{Pose, Vector};
use rapier3d_f64::parry::query::details::closest_points_support_map_support_map_with_params;
use rapier3d_f64::parry::query::gjk::{GJKResult, VoronoiSimplex};
use rapier3d_f64::parry::query::PointQuery;
use rapier3d_f64::parry::shape::{
    ConvexPolyhedron, Cuboid, Cylinder, Segment, Shape, SharedShape, SupportMap,
};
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
#[derive(Clone, Debug)]
pub(super) enum Core {
    /// A segment (a ball is the segment `a = b`).
    Segment(Segment),
    /// A box.
    Cuboid(Cuboid),
    /// A cylinder.
    Cylinder(Cylinder),
    /// A convex polyhedron (a mesh's convex hull, or one part of a convex decomposition):
    /// the collider's own shape, shared (cloning it copies a pointer).
    Hull(Arc<ConvexPolyhedron>),
}

impl Core {
    /// The projection of `x` (core frame) on the core and whether `x` is inside it. (A
    /// hull's is parry's GJK on its support map with a simplex on the stack: exact on a
    /// polytope, no allocation.)
    pub(super) fn project(&self, x: Vector) -> (Vector, bool) {
        let p = match self {
            Core::Segment(s) => s.project_local_point(x, true),
            Core::Cuboid(b) => b.project_local_point(x, true),
            Core::Cylinder(y) => y.project_local_point(x, true),
            Core::Hull(h) => h.project_local_point(x, true),
        };
        (p.point, p.is_inside)
    }

    /// The core as a support map for GJK.
    fn support_map(&self) -> &dyn SupportMap {
        match self {
            Core::Segment(s) => s,
            Core::Cuboid(b) => b,
            Core::Cylinder(y) => y,
            Core::Hull(h) => &**h,
        }
    }

    /// Whether the core is a polytope (a segment, point, box or hull): GJK on two of them
    /// ends on the exact closest points.
    fn is_polytope(&self) -> bool {
        !matches!(self, Core::Cylinder(_))
    }

    /// A capsule that contains the core, radius `radius` added (module doc of `cover`).
    fn cover(&self, radius: f64) -> (Vector, Vector, f64) {
        // The longest axis of the box `centre ± h` through its centre, with the other two's
        // half diagonal: every point of the box is within it of the segment.
        let along_longest = |centre: Vector, h: Vector| {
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
            (centre - axis, centre + axis, rest + radius)
        };
        match self {
            Core::Segment(s) => (s.a, s.b, radius),
            Core::Cuboid(c) => along_longest(Vector::ZERO, c.half_extents),
            Core::Cylinder(y) => {
                let axis = Vector::new(0.0, y.half_height, 0.0);
                (-axis, axis, y.radius + radius)
            }
            // The hull lies in its local AABB: that box's cover.
            Core::Hull(h) => {
                let aabb = h.compute_local_aabb();
                along_longest(aabb.center(), aabb.half_extents())
            }
        }
    }
}

/// A collider as the distance query sees it: handle, core and radius. A compound collider
/// (a mesh's convex decomposition) gives one per part, each with its placement in the
/// collider.
#[derive(Clone, Debug)]
pub(super) struct Rounded {
    pub(super) handle: ColliderHandle,
    /// The core's placement in the collider's frame (identity but for a compound's parts).
    local: Pose,
    core: Core,
    radius: f64,
    /// [`Rounded::cover`], computed once (a hull's takes a pass over its vertices).
    cover: (Vector, Vector, f64),
}

impl Rounded {
    /// A capsule that contains the collider, in the core's frame ([`Rounded::pose`]):
    /// segment ends and radius. A box: its longest axis, with the other two's half
    /// diagonal; a cylinder: its axis, parry's y, with its radius; a hull: the cover of its
    /// local axis-aligned bounding box, so its radius is at most the hull's half diagonal of
    /// the two shorter sides of that box (the box's corners lie on the cover).
    pub(super) fn cover(&self) -> (Vector, Vector, f64) {
        self.cover
    }

    /// Whether the core is a segment (a capsule or a ball): its distance to another
    /// segment core is the closed form.
    pub(super) fn is_segment(&self) -> bool {
        matches!(self.core, Core::Segment(_))
    }

    /// How far (m) a point of the core can lie from the segment of [`Rounded::cover`]: 0 for
    /// a capsule or ball (the core is that segment), the cover's radius for a box, cylinder
    /// or hull.
    pub(super) fn core_offset(&self) -> f64 {
        if self.is_segment() {
            0.0
        } else {
            self.cover.2
        }
    }

    /// The point of the core at `pose` nearest to `x` (world); `x` itself inside it.
    pub(super) fn nearest_core_point(&self, pose: &Pose, x: Vector) -> Vector {
        let (q, _) = self.core.project(pose.inverse_transform_point(x));
        pose.transform_point(q)
    }

    /// The world pose of the core: its collider's ([`collider_pose`]) times its placement in
    /// the collider.
    pub(super) fn pose(&self, sim: &SimWorld) -> Result<Pose, SimError> {
        Ok(collider_pose(sim, self.handle)? * self.local)
    }

    /// The cores and radii of collider `handle`'s shape, pushed onto `out`, or a one-line
    /// message naming it (`what`): a ball, capsule, box, cylinder, convex polyhedron, or a
    /// compound of those (a convex decomposition). A triangle mesh is hollow, so has no
    /// inside and no signed distance: refused, pointing at the convex hull or decomposition.
    pub(super) fn push(
        out: &mut Vec<Self>,
        handle: ColliderHandle,
        shape: &SharedShape,
        local: Pose,
        what: &str,
    ) -> Result<(), String> {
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
        } else if let Some(hull) = convex_polyhedron(shape) {
            (Core::Hull(hull), 0.0)
        } else if let Some(compound) = shape.as_compound() {
            for (pose, part) in compound.shapes() {
                Self::push(out, handle, part, local * *pose, what)?;
            }
            return Ok(());
        } else if shape.as_trimesh().is_some() {
            return Err(format!(
                "{what}: a triangle-mesh collider is hollow (no inside, so no signed distance): \
                 use its convex hull or convex decomposition ([engine] mesh_collision = \
                 \"convex_hull\" or \"decomposition\")"
            ));
        } else {
            return Err(format!(
                "{what}: distances need a ball, capsule, box, cylinder or convex-mesh collider \
                 (a {:?})",
                shape.shape_type()
            ));
        };
        let cover = core.cover(radius);
        out.push(Self {
            handle,
            local,
            core,
            radius,
            cover,
        });
        Ok(())
    }
}

/// The convex polyhedron of `shape`, sharing its storage; `None` for another shape.
fn convex_polyhedron(shape: &SharedShape) -> Option<Arc<ConvexPolyhedron>> {
    shape.as_convex_polyhedron()?;
    let any: Arc<dyn Any + Send + Sync> = shape.0.clone();
    any.downcast::<ConvexPolyhedron>().ok()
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
    /// unknown obstacle or a triangle-mesh collider (hollow: no signed distance).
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
                let pl = l.pose(sim)?;
                for (part, o) in &pair.obstacle {
                    let po = o.pose(sim)?;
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
fn collider_shape(sim: &SimWorld, h: ColliderHandle) -> Result<&SharedShape, SimError> {
    let colliders = &sim.physics().colliders;
    colliders
        .get(h)
        .map(|c| c.shared_shape())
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
        let what = format!("link {name}");
        Rounded::push(&mut out, h, collider_shape(sim, h)?, Pose::IDENTITY, &what)
            .map_err(SimError::Model)?;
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
        let mut cores = Vec::new();
        Rounded::push(
            &mut cores,
            h,
            collider_shape(sim, h)?,
            Pose::IDENTITY,
            &what,
        )
        .map_err(SimError::Obstacle)?;
        parts.extend(cores.into_iter().map(|c| (p, c)));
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
        // GJK terminates exactly on a polytope (a box or hull against a segment or point).
        (Core::Segment(_), c) | (c, Core::Segment(_)) if c.is_polytope() => {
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

#[cfg(test)]
mod tests {
    //! Hull cores against parry's exact queries (the oracle, as `shape_distance.rs` calls
    //! them) and against brute force over the polytopes' features.

    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use rapier3d_f64::parry::query::{self, ClosestPoints};
    use rapier3d_f64::parry::shape::{Ball, FeatureId, Triangle};

    /// GJK on two polytopes ends on their closest features; what it leaves is rounding
    /// (measured below 1e-12 m here, asserted at 1e-9 m).
    const TOL: f64 = 1e-9;

    /// A hull of 14 points on a rough ellipsoid about an off-origin centre (its AABB is not
    /// centred on the frame: the cover must follow it).
    fn hull_shape(rng: &mut ChaCha8Rng) -> SharedShape {
        let points: Vec<Vector> = (0..14)
            .map(|_| {
                let d = Vector::new(
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                )
                .normalize();
                let s = rng.random_range(0.8..1.0);
                Vector::new(0.01, -0.02, 0.005) + Vector::new(0.08, 0.05, 0.03) * d * s
            })
            .collect();
        SharedShape::convex_hull(&points).unwrap()
    }

    fn rounded(shape: &SharedShape) -> Rounded {
        let mut out = Vec::new();
        Rounded::push(
            &mut out,
            ColliderHandle::invalid(),
            shape,
            Pose::IDENTITY,
            "t",
        )
        .unwrap();
        assert_eq!(out.len(), 1);
        out.pop().unwrap()
    }

    /// The core as a parry shape of its own (a ball's: a ball of radius 0).
    fn core_shape(r: &Rounded) -> SharedShape {
        match &r.core {
            Core::Segment(s) if s.a == s.b => SharedShape::new(Ball::new(0.0)),
            Core::Segment(s) => SharedShape::new(*s),
            Core::Cuboid(c) => SharedShape::new(*c),
            Core::Cylinder(c) => SharedShape::new(*c),
            Core::Hull(h) => SharedShape::new((**h).clone()),
        }
    }

    /// The core's vertices, edges and triangles (world, at `pose`).
    type Features = (Vec<Vector>, Vec<(Vector, Vector)>, Vec<Triangle>);

    fn features(r: &Rounded, pose: &Pose) -> Features {
        let hull = match &r.core {
            Core::Segment(s) => {
                let (a, b) = (pose.transform_point(s.a), pose.transform_point(s.b));
                return (vec![a, b], vec![(a, b)], vec![]);
            }
            Core::Cuboid(c) => {
                let h = c.half_extents;
                let corners: Vec<Vector> = (0..8)
                    .map(|k| {
                        let s = |bit: usize| if k & bit == 0 { -1.0 } else { 1.0 };
                        Vector::new(s(1) * h.x, s(2) * h.y, s(4) * h.z)
                    })
                    .collect();
                ConvexPolyhedron::from_convex_hull(&corners).unwrap()
            }
            Core::Hull(h) => (**h).clone(),
            Core::Cylinder(_) => unreachable!("not a polytope"),
        };
        let at = |p: Vector| pose.transform_point(p);
        let verts: Vec<Vector> = hull.points().iter().map(|&p| at(p)).collect();
        let edges = hull
            .edges()
            .iter()
            .map(|e| (verts[e.vertices[0] as usize], verts[e.vertices[1] as usize]))
            .collect();
        let (v, t) = hull.to_trimesh();
        let tris = t
            .iter()
            .map(|f| {
                Triangle::new(
                    at(v[f[0] as usize]),
                    at(v[f[1] as usize]),
                    at(v[f[2] as usize]),
                )
            })
            .collect();
        (verts, edges, tris)
    }

    /// The distance of two disjoint polytopes by brute force: every vertex against every
    /// triangle of the other (closed-form projection), every edge against every edge
    /// (closed form of two segments).
    fn brute_force(a: &Features, b: &Features) -> f64 {
        let mut best = f64::INFINITY;
        for (verts, tris) in [(&a.0, &b.2), (&b.0, &a.2)] {
            for &v in verts {
                for t in tris {
                    let p = t.project_local_point(v, true).point;
                    best = best.min((p - v).length());
                }
            }
        }
        for &(a0, a1) in &a.1 {
            for &(b0, b1) in &b.1 {
                let (p, q) = segment_segment(to_na(a0), to_na(a1), to_na(b0), to_na(b1));
                best = best.min((p - q).norm());
            }
        }
        best
    }

    fn random_pose(rng: &mut ChaCha8Rng, reach: f64) -> Pose {
        let t = Vector::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        let axis = Vector::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        Pose::new(t * reach, axis * 3.0)
    }

    /// What the samples reached.
    #[derive(Default, Debug)]
    struct Reached {
        apart: usize,
        touching: usize,
        rounded_penetration: usize,
        cores_overlap: usize,
        /// The hull's closest feature: vertex, edge, face.
        hull_feature: [usize; 3],
    }

    /// One sample of [`check_pair`]: the shapes, their rounded forms and cores, at poses.
    struct Sample<'a> {
        k: usize,
        shapes: (&'a SharedShape, &'a SharedShape),
        rounded: (&'a Rounded, &'a Rounded),
        cores: (&'a SharedShape, &'a SharedShape),
        poses: (Pose, Pose),
    }

    impl Sample<'_> {
        fn radii(&self) -> f64 {
            self.rounded.0.radius + self.rounded.1.radius
        }

        /// Whether a core is a segment of nonzero length (a capsule: curved for parry).
        fn curved(&self) -> bool {
            [&self.rounded.0.core, &self.rounded.1.core]
                .iter()
                .any(|c| matches!(c, Core::Segment(s) if s.a != s.b))
        }
    }

    /// `samples` random poses of `link` against `obstacle`, each checked against parry on
    /// the cores (and on the whole shapes) and brute force; a quarter of them moved along
    /// the normal to a target distance in [−2 r, 1e-3] m (near touching and penetrating).
    fn check_pair(
        rng: &mut ChaCha8Rng,
        link: &SharedShape,
        obstacle: &SharedShape,
        samples: usize,
    ) -> Reached {
        let (l, o) = (rounded(link), rounded(obstacle));
        let (cl, co) = (core_shape(&l), core_shape(&o));
        let mut reached = Reached::default();
        let mut worst: f64 = 0.0;
        for k in 0..samples {
            let pl = random_pose(rng, 0.05);
            let mut po = random_pose(rng, 0.2);
            let mut s = Sample {
                k,
                shapes: (link, obstacle),
                rounded: (&l, &o),
                cores: (&cl, &co),
                poses: (pl, po),
            };
            if k % 4 == 0 {
                move_to_target(rng, &s, &mut po);
                s.poses.1 = po;
            }
            let c = closest(&pl, &l, &po, &o, &Vector3::z(), 0);
            let core_d = query::distance(&pl, &*cl, &po, &*co).unwrap().distance;
            if core_d > 0.0 {
                worst = worst.max(check_apart(&s, &c, core_d));
                count_apart(&s, &c, &mut reached);
            } else {
                check_overlap(&s, &c);
                reached.cores_overlap += 1;
            }
        }
        eprintln!("largest deviation from parry {worst:e} m; {reached:?}");
        reached
    }

    /// Moves the obstacle along the cores' normal to a target signed distance (near
    /// touching, or penetrating the radii or the cores).
    fn move_to_target(rng: &mut ChaCha8Rng, s: &Sample, po: &mut Pose) {
        let (pl, (cl, co)) = (&s.poses.0, s.cores);
        let d0 = query::distance(pl, &**cl, po, &**co).unwrap().distance;
        if d0 <= 0.0 {
            return;
        }
        if let ClosestPoints::WithinMargin(p, q) =
            query::closest_points(pl, &**cl, po, &**co, 2.0 * d0 + 1e-9).unwrap()
        {
            let n = (p - q).normalize();
            let r = s.rounded.0.radius.max(s.rounded.1.radius);
            let target = match s.k % 16 {
                0 => rng.random_range(1e-7..1e-4),
                4 => -rng.random_range(0.0..1.0) * r,
                8 => rng.random_range(1e-4..1e-3),
                _ => -rng.random_range(0.0..0.02) - s.radii(),
            } + s.radii();
            po.translation += n * (d0 - target);
        }
    }

    /// Cores apart: ours against parry's closest points on the cores (rounded by the
    /// radii), the brute force over the features, and parry on the whole shapes; the
    /// deviation from parry.
    fn check_apart(s: &Sample, c: &Closest, core_d: f64) -> f64 {
        let ((pl, po), (cl, co), (l, o), k) = (&s.poses, s.cores, s.rounded, s.k);
        let ClosestPoints::WithinMargin(p, q) =
            query::closest_points(pl, &**cl, po, &**co, 2.0 * core_d + 1e-9).unwrap()
        else {
            panic!("no closest points at {core_d}");
        };
        let n = to_na((p - q) / core_d);
        let (p, q) = (to_na(p) - l.radius * n, to_na(q) + o.radius * n);
        let want = core_d - s.radii();
        let mut err = (c.distance - want).abs();
        // Touching cores (within `CORE_TOUCH`) keep the normal given: points and normal are
        // compared beyond.
        if core_d > 10.0 * CORE_TOUCH {
            err = err
                .max((c.link_point - p).norm())
                .max((c.obstacle_point - q).norm())
                .max((c.normal - n).norm());
        }
        assert!(
            err < TOL,
            "sample {k}: {c:?} against parry {want} {p:?} {q:?}"
        );
        let brute = brute_force(&features(l, pl), &features(o, po));
        assert!(
            (core_d - brute).abs() < TOL,
            "sample {k}: cores {core_d} against brute force {brute}"
        );
        check_whole(s, want);
        err
    }

    /// The whole shapes: parry's distance apart, its contact's depth when the rounded shapes
    /// penetrate. Exact for a ball (a point projection) and for radius 0; on a capsule parry
    /// runs GJK or EPA on its curved support map, which stops short from above (GJK's points
    /// lie on the shapes, EPA's polytope inside their difference): parry's above ours, by at
    /// most 5e-5 m apart (1.3e-5 m seen), 3e-3 m penetrating (2.1e-4 m seen; 1.9 mm where the
    /// capsule's axis is inside the hull).
    fn check_whole(s: &Sample, want: f64) {
        let ((pl, po), (link, obstacle)) = (&s.poses, s.shapes);
        let whole_tol = match (s.curved(), want > 0.0) {
            (false, _) => TOL,
            (true, true) => 5e-5,
            (true, false) => 3e-3,
        };
        let whole = if want > 0.0 {
            query::distance(pl, &**link, po, &**obstacle)
                .unwrap()
                .distance
        } else {
            query::contact(pl, &**link, po, &**obstacle, 0.0)
                .unwrap()
                .map_or(f64::NAN, |c| c.dist)
        };
        assert!(
            whole - want < whole_tol && want - whole < TOL,
            "sample {}: whole shapes {whole} against {want}",
            s.k
        );
    }

    /// Counts what an apart sample reached: its distance class and the hull's feature
    /// nearest the other core (on the obstacle side if both are hulls).
    fn count_apart(s: &Sample, c: &Closest, reached: &mut Reached) {
        let ((pl, po), (l, o)) = (&s.poses, s.rounded);
        if c.distance > 1e-3 {
            reached.apart += 1;
        } else if c.distance >= 0.0 {
            reached.touching += 1;
        } else {
            reached.rounded_penetration += 1;
        }
        let (hull, other, ph) = match (&o.core, &l.core) {
            (Core::Hull(h), _) => (h, c.link_point + l.radius * c.normal, po),
            (_, Core::Hull(h)) => (h, c.obstacle_point - o.radius * c.normal, pl),
            _ => unreachable!(),
        };
        let x = ph.inverse_transform_point(super::super::convert::to_glam(&other));
        match hull.project_local_point_and_get_feature(x).1 {
            FeatureId::Vertex(_) => reached.hull_feature[0] += 1,
            FeatureId::Edge(_) => reached.hull_feature[1] += 1,
            FeatureId::Face(_) => reached.hull_feature[2] += 1,
            FeatureId::Unknown => {}
        }
    }

    /// Overlapping or exactly touching cores: no closest points; the distance is
    /// −(r_l + r_o), the upper bound of parry's depth, the normal the one given.
    fn check_overlap(s: &Sample, c: &Closest) {
        let ((pl, po), (link, obstacle)) = (&s.poses, s.shapes);
        let depth = query::contact(pl, &**link, po, &**obstacle, 1e-9)
            .unwrap()
            .map(|c| c.dist)
            .unwrap_or(f64::NAN);
        assert_eq!(c.distance, -s.radii());
        assert!(
            s.curved() || depth <= -s.radii() + 1e-6,
            "sample {}: depth {depth}",
            s.k
        );
        assert_eq!(c.normal, Vector3::z());
    }

    fn assert_reached(r: &Reached, rounded: bool) {
        assert!(r.apart > 100 && r.touching > 20, "{r:?}");
        assert!(r.cores_overlap > 20, "{r:?}");
        assert!(!rounded || r.rounded_penetration > 20, "{r:?}");
        assert!(r.hull_feature.iter().all(|&n| n > 10), "{r:?}");
    }

    #[test]
    fn hull_against_ball_and_capsule_matches_parry() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let hull = hull_shape(&mut rng);
        let ball = SharedShape::ball(0.03);
        let capsule = SharedShape::capsule(
            Vector::new(0.0, 0.0, -0.06),
            Vector::new(0.0, 0.0, 0.06),
            0.025,
        );
        for other in [&ball, &capsule] {
            // Both sides: the hull as the link and as the obstacle.
            assert_reached(&check_pair(&mut rng, &hull, other, 2000), true);
            assert_reached(&check_pair(&mut rng, other, &hull, 2000), true);
        }
    }

    #[test]
    fn hull_against_box_and_hull_matches_parry() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let hull = hull_shape(&mut rng);
        let other = hull_shape(&mut rng);
        let cuboid = SharedShape::cuboid(0.06, 0.03, 0.02);
        assert_reached(&check_pair(&mut rng, &hull, &cuboid, 2000), false);
        assert_reached(&check_pair(&mut rng, &cuboid, &hull, 2000), false);
        assert_reached(&check_pair(&mut rng, &hull, &other, 2000), false);
    }

    /// The cover of a hull contains it: every vertex within its radius of its segment.
    #[test]
    fn a_hull_lies_in_its_cover() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for _ in 0..20 {
            let shape = hull_shape(&mut rng);
            let r = rounded(&shape);
            let Core::Hull(h) = &r.core else { panic!() };
            let (a, b, radius) = r.cover();
            let aabb = h.compute_local_aabb();
            let e = aabb.half_extents();
            let mut sorted = [e.x, e.y, e.z];
            sorted.sort_by(f64::total_cmp);
            assert!((radius - (sorted[0].powi(2) + sorted[1].powi(2)).sqrt()).abs() < 1e-15);
            for &p in h.points() {
                let s = Segment::new(a, b).project_local_point(p, true).point;
                assert!((p - s).length() <= radius + 1e-15);
            }
        }
    }

    /// A compound of two hulls (a convex decomposition) is its parts, each at its
    /// placement: the distance is parry's on the compound.
    #[test]
    fn a_compound_is_its_parts() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let parts = vec![
            (
                Pose::new(Vector::new(0.1, 0.0, 0.0), Vector::new(0.0, 0.0, 0.4)),
                hull_shape(&mut rng),
            ),
            (
                Pose::new(Vector::new(-0.1, 0.02, 0.0), Vector::ZERO),
                hull_shape(&mut rng),
            ),
        ];
        let compound = SharedShape::compound(parts);
        let mut cores = Vec::new();
        let local = Pose::new(Vector::new(0.0, 0.0, 0.01), Vector::ZERO);
        Rounded::push(&mut cores, ColliderHandle::invalid(), &compound, local, "c").unwrap();
        assert_eq!(cores.len(), 2);
        let ball = SharedShape::ball(0.02);
        let o = rounded(&ball);
        for _ in 0..200 {
            let (pl, po) = (random_pose(&mut rng, 0.05), random_pose(&mut rng, 0.4));
            let d = cores
                .iter()
                .map(|l| closest(&(pl * l.local), l, &po, &o, &Vector3::z(), 0).distance)
                .fold(f64::INFINITY, f64::min);
            let want = query::distance(&(pl * local), &*compound, &po, &*ball)
                .unwrap()
                .distance;
            if want > 0.0 {
                assert!((d - want).abs() < TOL, "{d} against {want}");
            }
        }
    }

    /// A triangle mesh is refused in one line that says why and what to use instead.
    #[test]
    fn a_triangle_mesh_is_refused() {
        let v = vec![Vector::ZERO, Vector::X, Vector::Y, Vector::Z];
        let t = vec![[0, 1, 2], [0, 1, 3], [0, 2, 3], [1, 2, 3]];
        let mesh = SharedShape::trimesh(v, t).unwrap();
        let e = Rounded::push(
            &mut Vec::new(),
            ColliderHandle::invalid(),
            &mesh,
            Pose::IDENTITY,
            "link panda_link3",
        )
        .unwrap_err();
        assert!(
            e.contains("link panda_link3") && e.contains("hollow"),
            "{e}"
        );
        assert!(e.contains("mesh_collision = \"convex_hull\""), "{e}");
        assert_eq!(e.lines().count(), 1, "{e}");
    }
}
