//! The signed distance of two of the engine's colliders of any shape — the convex hulls and
//! triangle meshes of mesh links included — by parry's query dispatcher on the colliders
//! Rapier holds. For looking at a scene (`scene inspect`), not for the control loop:
//! [`Proximity`](super::Proximity) is the allocation-free distance a run uses (primitives and
//! convex hulls; no triangle meshes).

use nalgebra::Vector3;
use rapier3d_f64::parry::query::{self, ClosestPoints};
use rapier3d_f64::prelude::ColliderHandle;

use super::convert::to_na;
use super::proximity::collider_pose;
use super::world::SimWorld;
use super::SimError;

/// The distance of two colliders and their closest points (world frame).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ColliderDistance {
    /// Signed distance (m): > 0 apart, < 0 the depth of the penetration.
    pub distance: f64,
    /// The point of the first collider closest to (or deepest into) the second.
    pub point_a: Vector3<f64>,
    /// The point of the second collider closest to (or deepest into) the first.
    pub point_b: Vector3<f64>,
}

/// The [`ColliderDistance`] of colliders `a` and `b` of `sim` at their current poses: parry's
/// `distance` and `closest_points` when apart, its `contact` (the penetration depth and
/// points) when they overlap. For a triangle mesh (hollow) the depth is that of the nearest
/// triangle. An error names a collider missing or a shape pair parry has no query for.
///
/// ```
/// use nullspace::model::RobotModel;
/// use nullspace::sim::{collider_distance, EngineConfig, SimWorld};
///
/// let urdf = concat!(
///     env!("CARGO_MANIFEST_DIR"),
///     "/robots/panda/example-robot-data/robots/panda_description/urdf/panda.urdf"
/// );
/// let model = RobotModel::from_urdf_file(urdf, "panda_hand_tcp")?;
/// let sim = SimWorld::new(&model, &EngineConfig::default())?;
/// let links = sim.robot_colliders();
/// let (first, last) = (links[0].0, links[links.len() - 1].0);
/// let d = collider_distance(&sim, first, last)?;
/// assert!(d.distance.is_finite());
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn collider_distance(
    sim: &SimWorld,
    a: ColliderHandle,
    b: ColliderHandle,
) -> Result<ColliderDistance, SimError> {
    let colliders = &sim.physics().colliders;
    let shape = |h: ColliderHandle| {
        colliders
            .get(h)
            .map(|c| c.shape())
            .ok_or_else(|| SimError::Model("collider missing".into()))
    };
    let (sa, sb) = (shape(a)?, shape(b)?);
    let (pa, pb) = (collider_pose(sim, a)?, collider_pose(sim, b)?);
    let unsupported = |_| {
        SimError::Model(format!(
            "no distance query between a {:?} and a {:?}",
            sa.shape_type(),
            sb.shape_type()
        ))
    };
    let d = query::distance(&pa, sa, &pb, sb)
        .map_err(unsupported)?
        .distance;
    if d > 0.0 {
        let margin = 2.0 * d + 1e-9;
        if let ClosestPoints::WithinMargin(p, q) =
            query::closest_points(&pa, sa, &pb, sb, margin).map_err(unsupported)?
        {
            return Ok(ColliderDistance {
                distance: d,
                point_a: to_na(p),
                point_b: to_na(q),
            });
        }
    }
    let c = query::contact(&pa, sa, &pb, sb, 0.0).map_err(unsupported)?;
    Ok(match c {
        Some(c) => ColliderDistance {
            distance: c.dist.min(0.0),
            point_a: to_na(c.point1),
            point_b: to_na(c.point2),
        },
        None => ColliderDistance {
            distance: d,
            point_a: to_na(pa.translation),
            point_b: to_na(pb.translation),
        },
    })
}
