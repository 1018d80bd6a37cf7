//! What the engine collides, in the recording: the collider of every collision mesh (the
//! convex hull by default, [`MeshCollision`]) as a `Mesh3D` under
//! `world/robot/collision_hulls/<link>/<k>`, attached to its body's frame; the layout leaves
//! these entities out of the 3-D view (add them back in the viewer to check the contacts).

use ::rerun::RecordingStream;
use nalgebra::Point3;

use super::{entity, RecordError};
use crate::model::{Geometry, RobotModel};
use crate::sim::{collider_triangles, MeshCollision};

/// Entity folder of the collision hulls, relative to a run's prefix.
pub const COLLISION_HULLS: &str = "world/robot/collision_hulls";

/// Colour of the hulls: translucent orange, apart from any run colour.
const HULL_COLOR: [u8; 4] = [255, 140, 0, 110];

/// Whether `model` has a loaded collision mesh, whose collider [`log_collision_hulls`] logs.
pub(super) fn has_hulls(model: &RobotModel) -> bool {
    model
        .collisions
        .iter()
        .any(|s| matches!(s.geometry, Geometry::Mesh { data: Some(_), .. }))
}

/// Logs (static) the engine's collider of every loaded collision mesh of `model`, in the
/// frame of its body (`frame_of(link)` names a link's transform frame).
pub(super) fn log_collision_hulls(
    stream: &RecordingStream,
    model: &RobotModel,
    kind: MeshCollision,
    prefix: &str,
    frame_of: impl Fn(&str) -> String,
) -> Result<(), RecordError> {
    let mut count = std::collections::HashMap::<&str, usize>::new();
    for shape in &model.collisions {
        let Geometry::Mesh {
            data: Some(mesh), ..
        } = &shape.geometry
        else {
            continue;
        };
        let Ok((vertices, triangles)) = collider_triangles(mesh, kind) else {
            continue; // The engine refuses such a mesh with its own error.
        };
        let k = count.entry(shape.link.as_str()).or_default();
        let path = entity(prefix, &format!("{COLLISION_HULLS}/{}/{k}", shape.link));
        *k += 1;
        let in_body = |p: &Point3<f64>| {
            let b = shape.placement * p;
            [b.x as f32, b.y as f32, b.z as f32]
        };
        let body = &model.bodies[shape.body].name;
        stream.log_static(
            path.as_str(),
            &::rerun::Mesh3D::new(vertices.iter().map(in_body))
                .with_triangle_indices(triangles.iter().map(|t| ::rerun::TriangleIndices::from(*t)))
                .with_albedo_factor(HULL_COLOR),
        )?;
        stream.log_static(
            path.as_str(),
            &::rerun::CoordinateFrame::new(frame_of(body)),
        )?;
    }
    Ok(())
}
