//! A triangle mesh read from a URDF mesh file (STL binary or ASCII, OBJ, COLLADA/DAE) with
//! openrr's `mesh-loader`, scaled as the URDF says.

use std::path::{Path, PathBuf};

use nalgebra::{Point3, Vector3};

/// A triangle mesh in its link's geometry frame (URDF `scale` applied), all of the file's
/// meshes merged into one.
///
/// # Examples
///
/// ```
/// use nalgebra::Vector3;
/// use nullspace::model::MeshData;
///
/// let stl = concat!(env!("CARGO_MANIFEST_DIR"),
///     "/robots/panda/example-robot-data/robots/panda_description/meshes/collision/link3.stl");
/// let mesh = MeshData::load(stl, &Vector3::repeat(1.0))?;
/// assert!(mesh.vertices.len() > 100);
/// assert!(mesh.triangles.iter().flatten().all(|&i| (i as usize) < mesh.vertices.len()));
/// # Ok::<(), String>(())
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct MeshData {
    /// The file it was read from.
    pub path: PathBuf,
    /// Vertex positions (m), scaled (`nv`).
    pub vertices: Vec<Point3<f64>>,
    /// Triangles as indices into `vertices` (`nt`).
    pub triangles: Vec<[u32; 3]>,
}

impl MeshData {
    /// Reads `path` (its format from its content and extension) and scales every vertex by
    /// `scale` (per axis). A file that cannot be read or parsed, or holds no triangle, is an
    /// error message (without the path: the caller names file, link and URI).
    pub fn load(path: impl AsRef<Path>, scale: &Vector3<f64>) -> Result<Self, String> {
        let path = path.as_ref();
        let scene = mesh_loader::Loader::default()
            .merge_meshes(true)
            .load(path)
            .map_err(|e| e.to_string())?;
        let mut vertices = Vec::new();
        let mut triangles = Vec::new();
        for mesh in &scene.meshes {
            let base = u32::try_from(vertices.len()).map_err(|_| "too many vertices")?;
            vertices.extend(mesh.vertices.iter().map(|v| {
                Point3::new(
                    f64::from(v[0]) * scale.x,
                    f64::from(v[1]) * scale.y,
                    f64::from(v[2]) * scale.z,
                )
            }));
            triangles.extend(mesh.faces.iter().map(|f| f.map(|i| i + base)));
        }
        let nv = vertices.len();
        if triangles.is_empty() || triangles.iter().flatten().any(|&i| i as usize >= nv) {
            return Err("the file holds no valid triangle".into());
        }
        if vertices
            .iter()
            .any(|p| !p.coords.iter().all(|x| x.is_finite()))
        {
            return Err("a vertex has a non-finite coordinate".into());
        }
        Ok(Self {
            path: path.to_path_buf(),
            vertices,
            triangles,
        })
    }
}
