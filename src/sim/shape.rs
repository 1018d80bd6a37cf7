//! The geometry of an obstacle: named parts, each a shape placed in the obstacle's frame.
//! This is the one definition of obstacle geometry: the engine builds its colliders from it
//! ([`SimWorld::add_obstacle`](super::SimWorld::add_obstacle)) and the recording draws it
//! ([`record::Obstacle::from_spec`](crate::record::Obstacle::from_spec)).

use std::sync::Arc;

use nalgebra::{Isometry3, Matrix3, Point3, Vector3};
use rapier3d_f64::prelude::{ColliderBuilder, MassProperties};

use super::convert::{pose_to_glam, to_glam, to_na};
use super::region::BodyRegion;

/// Shape of one part of an obstacle, in the part's frame.
#[derive(Clone, Debug, PartialEq)]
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
    /// A convex polyhedron: the convex hull of a mesh file's vertices (a scene's
    /// `shape = "mesh"`; concave meshes are filled in), as its triangles.
    Hull {
        /// The hull's vertices (m, in the part's frame).
        vertices: Arc<[Point3<f64>]>,
        /// The hull's faces as indices into `vertices`, outward.
        triangles: Arc<[[u32; 3]]>,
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
            ObstacleShape::Hull { ref vertices, .. } => {
                vertices.len() >= 4
                    && ColliderBuilder::convex_hull(&hull_points(vertices)).is_some()
            }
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
            // A hull of a hull's vertices is the hull itself; valid shapes only
            // (`is_valid`), else an empty ball.
            ObstacleShape::Hull { ref vertices, .. } => {
                ColliderBuilder::convex_hull(&hull_points(vertices))
                    .unwrap_or_else(|| ColliderBuilder::ball(0.0))
            }
        }
    }

    /// The mass properties of this shape at `density` (kg/m³), about the part's frame:
    /// parry's, the ones the engine gives the collider.
    pub fn mass_properties(&self, density: f64) -> MassProperties {
        self.collider().density(density).build().mass_properties()
    }
}

/// The vertices of a hull as the engine's points.
fn hull_points(vertices: &[Point3<f64>]) -> Vec<rapier3d_f64::math::Vector> {
    vertices.iter().map(|p| to_glam(&p.coords)).collect()
}

/// Mass (kg), centre of mass (m) and inertia about it (kg·m², in the frame's axes) of
/// `props`, in nalgebra's types.
pub fn mass_com_inertia(props: &MassProperties) -> (f64, Vector3<f64>, Matrix3<f64>) {
    let m = props.reconstruct_inertia_matrix();
    let cols = [m.x_axis, m.y_axis, m.z_axis].map(to_na);
    (
        props.mass(),
        to_na(props.local_com),
        Matrix3::from_columns(&cols),
    )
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
    /// The body region it stands for, if any: its contacts are compared with the region's
    /// ISO/TS 15066 limits in the safety figures ([`BodyRegion`]).
    pub region: Option<BodyRegion>,
}

impl ObstaclePart {
    /// A part of `shape` at the obstacle frame's origin.
    pub fn new(name: impl Into<String>, shape: ObstacleShape) -> Self {
        Self {
            name: name.into(),
            shape,
            placement: Isometry3::identity(),
            region: None,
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

    /// The same part standing for the body region `region`.
    pub fn region(mut self, region: BodyRegion) -> Self {
        self.region = Some(region);
        self
    }

    /// The mass properties of this part at `density` (kg/m³) in the obstacle frame
    /// ([`ObstacleShape::mass_properties`] moved by the placement).
    pub fn mass_properties(&self, density: f64) -> MassProperties {
        self.shape
            .mass_properties(density)
            .transform_by(&pose_to_glam(&self.placement))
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
