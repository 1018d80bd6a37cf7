//! The shape of a scene's summary before it runs: its tasks, the obstacles with safety or
//! clearance figures, the limit figures, all zero. What `--expect`, `--sort` and `--plot-y`
//! are checked against before the first run ([`crate::sweep::figure::figure_names_of`]).

use super::loaded::Scene;
use super::proximity::measured_obstacles;
use super::setup::safety_monitor;
use crate::record::{LimitFigures, ObstacleClearance, Summary};

/// An empty summary with the figures every run of `scene` will have (values zero).
///
/// ```
/// # fn main() -> Result<(), Box<dyn std::error::Error>> {
/// use nullspace::scene::{summary_shape, Scene};
/// let file = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/avoid_forearm.toml");
/// let scene = Scene::load(std::path::Path::new(file), &[])?;
/// let shape = summary_shape(&scene);
/// assert_eq!(shape.task_err_max.len(), 3);
/// assert_eq!(shape.avoidance[0].obstacle, "forearm");
/// # Ok(()) }
/// ```
pub fn summary_shape(scene: &Scene) -> Summary {
    let tasks = scene.controller.tasks.len();
    let avoidance = scene
        .build_controller()
        .map(|c| measured_obstacles(scene, &c))
        .unwrap_or_default()
        .into_iter()
        .map(|obstacle| ObstacleClearance {
            obstacle,
            ..Default::default()
        })
        .collect();
    Summary {
        name: scene.name.clone(),
        task_err_max: vec![0.0; tasks],
        task_err_rms: vec![0.0; tasks],
        task_names: scene
            .controller
            .tasks
            .iter()
            .map(|t| t.name.clone())
            .collect(),
        safety: safety_monitor(scene).map_or_else(Vec::new, |m| m.figures().to_vec()),
        avoidance,
        self_contact_time: scene.file.engine.self_collision.then_some(0.0),
        limits: Some(LimitFigures {
            shown: scene.limits.is_some(),
            ..Default::default()
        }),
        ..Default::default()
    }
}
