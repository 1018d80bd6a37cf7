//! The geometry of an obstacle: named parts, each a shape placed in the obstacle's frame.
//! This is the one definition of obstacle geometry: the engine builds its colliders from it
//! ([`SimWorld::add_obstacle`](super::SimWorld::add_obstacle)) and the recording draws it
//! ([`record::Obstacle::from_spec`](crate::record::Obstacle::from_spec)).

use nalgebra::{Isometry3, Vector3};
use rapier3d_f64::prelude::ColliderBuilder;

use super::convert::pose_to_glam;

/// Shape of one part of an obstacle, in the part's frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ObstacleShape {
    /// Capsule along the local z axis: the segment `z ∈ [−half_length, half_length]`
    /// swept by a ball of `radius` (m).
    Capsule {
        /// Radius (m).
        radius: f64,
        /// Half the length of the segment (the cylindrical part) (m).
        half_length: f64,
    },
    /// Sphere about the part's origin.
    Sphere {
        /// Radius (m).
        radius: f64,
    },
    /// Box centred on the part's origin, along its axes.
    Box {
        /// Half side lengths (m).
        half_extents: Vector3<f64>,
    },
}

impl ObstacleShape {
    /// Whether every size is finite and positive (a capsule's half length may be 0).
    pub fn is_valid(&self) -> bool {
        let pos = |x: f64| x.is_finite() && x > 0.0;
        match *self {
            ObstacleShape::Capsule {
                radius,
                half_length,
            } => pos(radius) && half_length.is_finite() && half_length >= 0.0,
            ObstacleShape::Sphere { radius } => pos(radius),
            ObstacleShape::Box { half_extents: e } => e.iter().all(|&x| pos(x)),
        }
    }

    /// The Rapier collider of this shape, centred on the part's frame.
    pub(crate) fn collider(&self) -> ColliderBuilder {
        match *self {
            ObstacleShape::Capsule {
                radius,
                half_length,
            } => ColliderBuilder::capsule_z(half_length, radius),
            ObstacleShape::Sphere { radius } => ColliderBuilder::ball(radius),
            ObstacleShape::Box { half_extents: e } => ColliderBuilder::cuboid(e.x, e.y, e.z),
        }
    }
}

/// A named shape placed in the obstacle's frame: one collider of the engine, one entity
/// `world/obstacles/<obstacle>/<part>` of the recording.
///
/// # Examples
///
/// ```
/// use nalgebra::Isometry3;
/// use nullspace::sim::{ObstaclePart, ObstacleShape};
///
/// let arm = ObstaclePart::capsule("forearm", 0.04, 0.11).at(Isometry3::translation(0.0, 0.0, -0.15));
/// assert_eq!(arm.name, "forearm");
/// assert_eq!(arm.shape, ObstacleShape::Capsule { radius: 0.04, half_length: 0.11 });
/// assert_eq!(arm.placement.translation.vector.z, -0.15);
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct ObstaclePart {
    /// Name of the part, unique in its obstacle (an entity path part: no `/`).
    pub name: String,
    /// The shape.
    pub shape: ObstacleShape,
    /// Its placement in the obstacle frame.
    pub placement: Isometry3<f64>,
}

impl ObstaclePart {
    /// A part of `shape` at the obstacle frame's origin.
    pub fn new(name: impl Into<String>, shape: ObstacleShape) -> Self {
        Self {
            name: name.into(),
            shape,
            placement: Isometry3::identity(),
        }
    }

    /// A capsule along z ([`ObstacleShape::Capsule`]) at the origin.
    pub fn capsule(name: impl Into<String>, radius: f64, half_length: f64) -> Self {
        Self::new(
            name,
            ObstacleShape::Capsule {
                radius,
                half_length,
            },
        )
    }

    /// A sphere ([`ObstacleShape::Sphere`]) at the origin.
    pub fn sphere(name: impl Into<String>, radius: f64) -> Self {
        Self::new(name, ObstacleShape::Sphere { radius })
    }

    /// A box ([`ObstacleShape::Box`]) with half side lengths `hx, hy, hz` at the origin.
    pub fn cuboid(name: impl Into<String>, hx: f64, hy: f64, hz: f64) -> Self {
        Self::new(
            name,
            ObstacleShape::Box {
                half_extents: Vector3::new(hx, hy, hz),
            },
        )
    }

    /// The same part placed at `placement` in the obstacle frame.
    pub fn at(mut self, placement: Isometry3<f64>) -> Self {
        self.placement = placement;
        self
    }

    /// The part's pose in the world when the obstacle frame is at `obstacle_pose`.
    pub fn world_pose(&self, obstacle_pose: &Isometry3<f64>) -> Isometry3<f64> {
        obstacle_pose * self.placement
    }

    /// The Rapier collider of this part, placed relative to its obstacle's rigid body.
    pub(crate) fn collider(&self) -> ColliderBuilder {
        self.shape
            .collider()
            .position(pose_to_glam(&self.placement))
    }
}
