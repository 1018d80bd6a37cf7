//! Engine colliders from URDF meshes: the convex hull (default, what real-time engines use
//! for robot links), a convex decomposition, or the triangle mesh itself.

use nalgebra::{Isometry3, Point3};
use rapier3d_f64::math::Vector;
use rapier3d_f64::prelude::ColliderBuilder;

use super::convert::{pose_to_na, to_glam, to_na};
use crate::model::MeshData;

/// Which collider the engine makes of a collision mesh (`[engine] mesh_collision`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MeshCollision {
    /// The convex hull of the mesh's vertices (parry's quickhull): one convex shape, the
    /// cheapest and most robust contact (default).
    #[default]
    ConvexHull,
    /// Parry's V-HACD convex decomposition: a compound of convex parts that follows
    /// concave links more closely, at a higher cost.
    Decomposition,
    /// The triangle mesh itself: exact surface, no volume (contacts only at the surface).
    Trimesh,
}

/// The collider of `mesh` (in its geometry frame) as `kind` says; an error message if
/// parry cannot build it (degenerate or flat vertices).
pub(crate) fn mesh_collider(
    mesh: &MeshData,
    kind: MeshCollision,
) -> Result<ColliderBuilder, String> {
    let points: Vec<_> = mesh.vertices.iter().map(|p| to_glam(&p.coords)).collect();
    match kind {
        MeshCollision::ConvexHull => ColliderBuilder::convex_hull(&points)
            .ok_or_else(|| "no convex hull (the vertices are flat or degenerate)".to_string()),
        MeshCollision::Decomposition => Ok(ColliderBuilder::convex_decomposition(
            &points,
            &mesh.triangles,
        )),
        MeshCollision::Trimesh => ColliderBuilder::trimesh(points, mesh.triangles.clone())
            .map_err(|e| format!("no triangle mesh: {e}")),
    }
}

/// A triangle surface: vertices and triangles as indices into them.
pub type Triangles<P = Point3<f64>> = (Vec<P>, Vec<[u32; 3]>);

/// The surface of the collider the engine makes of `mesh` ([`MeshCollision`]) as triangles
/// in the mesh's geometry frame: the hull, every part of the decomposition, or the mesh
/// itself. What the recording shows under `world/robot/collision_hulls`.
///
/// ```
/// use nalgebra::Vector3;
/// use nullspace::model::MeshData;
/// use nullspace::sim::{collider_triangles, MeshCollision};
///
/// let stl = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/meshes/box_binary.stl");
/// let mesh = MeshData::load(stl, &Vector3::repeat(1.0))?;
/// let (vertices, triangles) = collider_triangles(&mesh, MeshCollision::ConvexHull)?;
/// assert_eq!(vertices.len(), 8); // the box's corners
/// assert_eq!(triangles.len(), 12);
/// # Ok::<(), String>(())
/// ```
pub fn collider_triangles(mesh: &MeshData, kind: MeshCollision) -> Result<Triangles, String> {
    let builder = mesh_collider(mesh, kind)?;
    let placed = pose_to_na(&builder.position);
    let shape = &builder.shape;
    let parts: Vec<(Isometry3<f64>, Triangles<Vector>)> =
        if let Some(hull) = shape.as_convex_polyhedron() {
            vec![(Isometry3::identity(), hull.to_trimesh())]
        } else if let Some(compound) = shape.as_compound() {
            compound
                .shapes()
                .iter()
                .filter_map(|(pose, part)| {
                    Some((pose_to_na(pose), part.as_convex_polyhedron()?.to_trimesh()))
                })
                .collect()
        } else if let Some(trimesh) = shape.as_trimesh() {
            let (v, t) = (trimesh.vertices().to_vec(), trimesh.indices().to_vec());
            vec![(Isometry3::identity(), (v, t))]
        } else {
            return Err("collider is not a polyhedron".into());
        };
    let mut vertices = Vec::new();
    let mut triangles = Vec::new();
    for (pose, (v, t)) in parts {
        let base = vertices.len() as u32;
        let to_frame = placed * pose;
        vertices.extend(v.iter().map(|p| to_frame * Point3::from(to_na(*p))));
        triangles.extend(t.iter().map(|f| f.map(|i| i + base)));
    }
    Ok((vertices, triangles))
}
