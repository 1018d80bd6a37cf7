//! The two models of a scene: the plant the engine simulates and the model the controller
//! (and the observer) computes with — the same unless the scene gives `robot.model_error` or
//! `robot.plant_urdf`.

use std::path::Path;

use super::schema::SceneFile;
use super::SceneError;
use crate::model::{MeshPaths, RobotModel};

/// The plant's model and, when it differs, the controller's: `robot.urdf` (the controller's
/// URDF) with `robot.model_error` applied, against `robot.plant_urdf` (default `robot.urdf`,
/// exact). A plant URDF must have the same joints, in the same order, as `robot.urdf`.
pub(super) fn scene_models(
    scene: &SceneFile,
    scene_path: &Path,
    urdf: &Path,
    file: &str,
) -> Result<(RobotModel, Option<RobotModel>), SceneError> {
    let robot = &scene.robot;
    let dir = scene_path.parent().unwrap_or(Path::new("."));
    let load = |path: &Path, field: &str| {
        let meshes = mesh_paths(scene, scene_path, path);
        RobotModel::from_urdf_file_with_meshes(path, &robot.tip, &meshes)
            .map_err(|e| SceneError::field(file, field, e.with_sources()))
    };
    let nominal = load(urdf, "robot")?;
    let plant = match &robot.plant_urdf {
        Some(p) => Some(load(&dir.join(p), "robot.plant_urdf")?),
        None => None,
    };
    if let Some(plant) = &plant {
        check_same_chain(plant, &nominal, file)?;
    }
    let controller = match &robot.model_error {
        Some(error) => error.apply(&nominal).map_err(|e| {
            SceneError::field(file, format!("robot.model_error.{}", e.field), e.message)
        })?,
        None => nominal.clone(),
    };
    Ok(match plant {
        Some(plant) => (plant, Some(controller)),
        None if robot.model_error.is_some() => (nominal, Some(controller)),
        None => (nominal, None),
    })
}

/// The plant must move the same joints as the controller's model.
fn check_same_chain(plant: &RobotModel, model: &RobotModel, file: &str) -> Result<(), SceneError> {
    let names = |m: &RobotModel| m.joints.iter().map(|j| j.name.clone()).collect::<Vec<_>>();
    if names(plant) != names(model) {
        return Err(SceneError::field(
            file,
            "robot.plant_urdf",
            format!(
                "its chain moves joints [{}], robot.urdf's [{}]: the plant must have the same",
                names(plant).join(", "),
                names(model).join(", ")
            ),
        ));
    }
    Ok(())
}

/// How the robot's mesh URIs are resolved: relative to the URDF, `package://` in the
/// scene's `[robot] package_dirs` (relative to the scene file's folder), then in
/// `ROS_PACKAGE_PATH`.
fn mesh_paths(scene: &SceneFile, path: &Path, urdf: &Path) -> MeshPaths {
    let scene_dir = path.parent().unwrap_or(Path::new("."));
    let urdf_dir = urdf.parent().unwrap_or(Path::new("."));
    let paths = scene.robot.package_dirs.iter().fold(
        MeshPaths::new(urdf_dir).missing(scene.robot.missing_meshes),
        |p, d| p.package_dir(scene_dir.join(d)),
    );
    paths.with_ros_package_path()
}
