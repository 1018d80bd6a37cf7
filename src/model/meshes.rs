//! Stage *meshes* of loading a robot: every collision mesh of the model resolved
//! ([`MeshPaths`]) and read ([`MeshData`]); one that cannot be is an error naming the file,
//! the link and the URI, or with [`MissingMeshes::Warn`] a warning and the link's bounding
//! capsule from its inertia in its place. A visual mesh that cannot be found is a warning
//! then too (the recording leaves it out).

use std::sync::Arc;

use nalgebra::{Isometry3, Matrix3, SymmetricEigen, Translation3, UnitQuaternion, Vector3};

use super::{Geometry, Inertia, MeshData, MeshPaths, MissingMeshes, ModelError, RobotModel};

/// URDF pose → isometry (`rpy` is roll about x, then pitch about y, then yaw about z, fixed
/// axes); the loader's too.
pub(crate) fn pose(p: &urdf_rs::Pose) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(p.xyz[0], p.xyz[1], p.xyz[2]),
        UnitQuaternion::from_euler_angles(p.rpy[0], p.rpy[1], p.rpy[2]),
    )
}

/// Loads the mesh of every collision shape of `model` (the URDF `robot` it was built from,
/// `file` its name) as `paths` says; records `paths` in the model for the recording's
/// visuals.
pub(crate) fn load_collision_meshes(
    model: &mut RobotModel,
    robot: &urdf_rs::Robot,
    paths: &MeshPaths,
    file: &str,
) -> Result<(), ModelError> {
    for k in 0..model.collisions.len() {
        let Geometry::Mesh {
            filename, scale, ..
        } = &model.collisions[k].geometry
        else {
            continue;
        };
        let (uri, scale) = (filename.clone(), *scale);
        let link = model.collisions[k].link.clone();
        let loaded = paths.resolve(&uri).and_then(|path| {
            MeshData::load(&path, &scale).map_err(|e| format!("{}: {e}", path.display()))
        });
        match (loaded, paths.missing) {
            (Ok(mesh), _) => {
                model.collisions[k].geometry = Geometry::Mesh {
                    filename: uri,
                    scale,
                    data: Some(Arc::new(mesh)),
                };
            }
            (Err(message), MissingMeshes::Error) => {
                return Err(ModelError::Mesh {
                    file: file.to_string(),
                    link,
                    uri,
                    message,
                })
            }
            (Err(message), MissingMeshes::Warn) => {
                let (placement, geometry) = stand_in(model, robot, &link);
                model.warnings.push(format!(
                    "link '{link}': collision mesh {uri}: {message}; its bounding capsule from the inertia stands in"
                ));
                model.collisions[k].placement = placement;
                model.collisions[k].geometry = geometry;
            }
        }
    }
    warn_missing_visuals(model, robot, paths);
    model.mesh_paths = Some(paths.clone());
    Ok(())
}

/// With [`MissingMeshes::Warn`], a warning per visual mesh of `robot` that cannot be found
/// ([`MeshPaths::find`]): the recording leaves it out. (With `Error` the recording fails on
/// it, naming the link and the URI; the run itself does not need the visuals.)
fn warn_missing_visuals(model: &mut RobotModel, robot: &urdf_rs::Robot, paths: &MeshPaths) {
    if paths.missing != MissingMeshes::Warn {
        return;
    }
    for link in &robot.links {
        for visual in &link.visual {
            let urdf_rs::Geometry::Mesh { filename, .. } = &visual.geometry else {
                continue;
            };
            if let Err(message) = paths.find(filename) {
                model.warnings.push(format!(
                    "link '{}': visual mesh {filename}: {message}; left out of the recording",
                    link.name
                ));
            }
        }
    }
}

/// The bounding capsule of URDF link `link` from its own inertia, placed in its body frame:
/// see [`bounding_capsule`].
fn stand_in(model: &RobotModel, robot: &urdf_rs::Robot, link: &str) -> (Isometry3<f64>, Geometry) {
    let frame = model.frames.iter().find(|f| f.name == link);
    let inertial = robot
        .links
        .iter()
        .find(|l| l.name == link)
        .map(|l| &l.inertial);
    let (Some(frame), Some(inr)) = (frame, inertial) else {
        return (Isometry3::identity(), Geometry::Sphere { radius: 0.05 });
    };
    let x = pose(&inr.origin);
    let r = x.rotation.to_rotation_matrix();
    let i = &inr.inertia;
    let tensor = Matrix3::new(
        i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz,
    );
    let i_c = r.matrix() * tensor * r.matrix().transpose();
    let inertia = Inertia::from_com(inr.mass.value, x.translation.vector, i_c);
    let (local, geometry) = bounding_capsule(&inertia);
    (frame.placement * local, geometry)
}

/// The capsule of the solid ellipsoid with the same mass and inertia as `inertia`: the
/// ellipsoid's semi-axes are `a_i = √(5 (I_j + I_k − I_i) / 2m)` along the principal axes;
/// the capsule runs along the longest, with the largest other semi-axis as radius, centred
/// on the centre of mass. Degenerate inertias give a 5 cm sphere at the centre of mass.
pub fn bounding_capsule(inertia: &Inertia) -> (Isometry3<f64>, Geometry) {
    let m = inertia.mass;
    let com = Translation3::from(inertia.com());
    let eig = SymmetricEigen::new(inertia.inertia_at_com());
    let l = eig.eigenvalues;
    let semi = |i: usize| {
        let (j, k) = ((i + 1) % 3, (i + 2) % 3);
        (2.5 * (l[j] + l[k] - l[i]) / m).max(0.0).sqrt()
    };
    let a = Vector3::new(semi(0), semi(1), semi(2));
    let physical = m > 0.0 && a.iter().all(|x| x.is_finite()) && a.max() > 0.0;
    if !physical {
        return (com.into(), Geometry::Sphere { radius: 0.05 });
    }
    let long = a.imax();
    let radius = (0..3)
        .filter(|&i| i != long)
        .map(|i| a[i])
        .fold(0.0, f64::max);
    let axis = eig.eigenvectors.column(long).into_owned();
    let rot = UnitQuaternion::rotation_between(&Vector3::z(), &axis).unwrap_or_else(|| {
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
    });
    let length = 2.0 * (a[long] - radius).max(0.0);
    (
        Isometry3::from_parts(com, rot),
        Geometry::Capsule {
            radius: radius.max(1e-3),
            length,
        },
    )
}
