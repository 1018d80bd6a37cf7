//! The obstacles of a scene: the engine's [`ObstacleSpec`]s (the one definition of their
//! geometry) and, derived from them, what the recording draws.

use super::schema::{ContactModel, ObstacleBody, ObstacleSection, SceneFile};
use super::Scene;
use crate::record::Obstacle;
use crate::sim::{Coupling, ObstacleMode, ObstacleSpec};

/// Colour of the obstacles in the recording (skin, slightly transparent).
pub const OBSTACLE_COLOR: [u8; 4] = [230, 180, 150, 200];

/// How the obstacles of `file` move and meet the robot: coupled by the contact section's
/// spring for the engine's contact model, virtual (colliding with nothing) otherwise.
pub fn obstacle_mode(file: &SceneFile) -> ObstacleMode {
    match file.contact.model {
        ContactModel::Engine => ObstacleMode::Coupled(Coupling {
            stiffness: file.contact.stiffness,
            damping_ratio: file.contact.damping_ratio,
            gravity: false,
        }),
        ContactModel::Ideal | ContactModel::None => ObstacleMode::Virtual,
    }
}

/// The spec of one `[[obstacles]]` entry, named as the scene names it, at the start of its
/// driver path.
pub fn obstacle_spec(
    section: &ObstacleSection,
    pose: nalgebra::Isometry3<f64>,
    mode: ObstacleMode,
) -> ObstacleSpec {
    let spec = match section.body {
        ObstacleBody::Forearm => ObstacleSpec::forearm(pose, mode),
        ObstacleBody::ForearmAndHand => ObstacleSpec::forearm_and_hand(pose, mode),
        ObstacleBody::Torso => ObstacleSpec::torso(pose, mode),
    };
    ObstacleSpec {
        name: section.name.clone(),
        ..spec
    }
}

/// The engine's specs of the obstacles of `scene`, in the order of the scene file, each at
/// the start (`t = 0`) of its driver path.
pub fn obstacle_specs(scene: &Scene) -> Vec<ObstacleSpec> {
    let mode = obstacle_mode(&scene.file);
    scene
        .file
        .obstacles
        .iter()
        .zip(&scene.paths)
        .map(|(o, path)| obstacle_spec(o, path.at(0.0).0, mode))
        .collect()
}

/// The obstacles of `scene` as its recording shows them (in the order of the snapshots):
/// every part of the engine's specs ([`obstacle_specs`]), placed as the engine places it.
pub fn recorded_obstacles(scene: &Scene) -> Vec<Obstacle> {
    obstacle_specs(scene)
        .iter()
        .map(|s| Obstacle::from_spec(s, OBSTACLE_COLOR))
        .collect()
}
