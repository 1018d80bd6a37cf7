//! Obstacles in a recording: `P/world/obstacles/<name>` is the obstacle's frame (one
//! `Transform3D` per snapshot, the engine's body pose), `P/world/obstacles/<name>/<part>`
//! each part of the engine's spec: its placement in the obstacle frame (a static
//! `Transform3D`) and its shape (static). The geometry is the engine's ([`ObstaclePart`]),
//! never a copy of it.

use rerun::RecordingStream;

use super::{iso_parts, v3, RecordError};
use crate::sim::{ObstaclePart, ObstacleShape, ObstacleSpec};

/// An obstacle as the recording shows it: the engine's parts, and a colour.
#[derive(Clone, Debug, PartialEq)]
pub struct Obstacle {
    /// Entity name under `world/obstacles/`.
    pub name: String,
    /// The parts, as the engine builds its colliders from them
    /// ([`ObstacleSpec::parts`]).
    pub parts: Vec<ObstaclePart>,
    /// RGBA colour.
    pub color: [u8; 4],
}

impl Obstacle {
    /// The obstacle of `spec` (its name and parts) in `color`.
    pub fn from_spec(spec: &ObstacleSpec, color: [u8; 4]) -> Self {
        Self {
            name: spec.name.clone(),
            parts: spec.parts.clone(),
            color,
        }
    }

    /// Entity path (relative to the run's prefix) of the obstacle's frame.
    pub fn entity(&self) -> String {
        format!("world/obstacles/{}", self.name)
    }

    /// Entity path (relative to the run's prefix) of part `part`.
    pub fn part_entity(&self, part: &ObstaclePart) -> String {
        format!("world/obstacles/{}/{}", self.name, part.name)
    }
}

/// Logs the static geometry of `o` under `path` (its frame's entity): every part's
/// placement and shape.
pub(super) fn log_obstacle_parts(
    stream: &RecordingStream,
    path: &str,
    o: &Obstacle,
) -> Result<(), RecordError> {
    for part in &o.parts {
        let p = format!("{path}/{}", part.name);
        let (t, q) = iso_parts(&part.placement);
        stream.log_static(
            p.as_str(),
            &rerun::Transform3D::from_translation_rotation(t, rerun::Quaternion::from_xyzw(q)),
        )?;
        log_shape(stream, &p, &part.shape, o.color)?;
    }
    Ok(())
}

/// Logs `shape`, centred on the entity's frame, at `path`.
fn log_shape(
    stream: &RecordingStream,
    path: &str,
    shape: &ObstacleShape,
    color: [u8; 4],
) -> Result<(), RecordError> {
    let fill = rerun::FillMode::Solid;
    match *shape {
        // Rerun's capsule runs from its translation along +z by its length.
        ObstacleShape::Capsule {
            radius,
            half_length,
        } => stream.log_static(
            path,
            &rerun::Capsules3D::from_lengths_and_radii([2.0 * half_length as f32], [radius as f32])
                .with_translations([[0.0, 0.0, -half_length as f32]])
                .with_colors([color])
                .with_fill_mode(fill),
        )?,
        ObstacleShape::Sphere { radius } => stream.log_static(
            path,
            &rerun::Ellipsoids3D::from_radii([radius as f32])
                .with_colors([color])
                .with_fill_mode(fill),
        )?,
        ObstacleShape::Box { half_extents } => stream.log_static(
            path,
            &rerun::Boxes3D::from_half_sizes([v3(&half_extents)])
                .with_colors([color])
                .with_fill_mode(fill),
        )?,
        ObstacleShape::Hull {
            ref vertices,
            ref triangles,
        } => stream.log_static(
            path,
            &rerun::Mesh3D::new(
                vertices
                    .iter()
                    .map(|p| [p.x as f32, p.y as f32, p.z as f32]),
            )
            .with_triangle_indices(triangles.iter().map(|t| rerun::TriangleIndices::from(*t)))
            .with_albedo_factor(color),
        )?,
    }
    Ok(())
}
