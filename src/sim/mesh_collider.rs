//! Engine colliders from URDF meshes: the convex hull (default, what real-time engines use
//! for robot links), a convex decomposition, or the triangle mesh itself.

use rapier3d_f64::prelude::ColliderBuilder;

use super::convert::to_glam;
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
