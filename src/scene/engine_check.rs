//! What the engine of a scene could not represent: its warnings, and the links obstacles
//! would go through.

use super::schema::ContactModel;
use super::Scene;
use crate::sim::SimWorld;

/// Every warning of a scene's robot: the model's (what the loader simplified or stood in
/// for), then the engine's (what it could not represent), each one line naming its link,
/// then a start outside the bounds' margin band (one line per joint).
pub fn setup_warnings(scene: &Scene, sim: &SimWorld) -> Vec<String> {
    let model = scene.model.warnings.iter().map(|w| format!("model: {w}"));
    let engine = sim.warnings().iter().map(|w| format!("engine: {w}"));
    let band = super::start_band::start_band_warnings(scene);
    model.chain(engine).chain(band).collect()
}

/// With `contact.model = "engine"`, every moving link must have a collider, unless the
/// scene lists it in `[robot] no_collider`: an error message naming the links without one.
pub(crate) fn check_colliders(scene: &Scene, sim: &SimWorld) -> Result<(), String> {
    if scene.file.contact.model != ContactModel::Engine {
        return Ok(());
    }
    let meant = &scene.file.robot.no_collider;
    let bare: Vec<&str> = sim
        .bodies_without_collider()
        .into_iter()
        .filter(|l| !meant.iter().any(|m| m == l))
        .collect();
    if bare.is_empty() {
        return Ok(());
    }
    Err(format!(
        "contact.model = \"engine\" but link(s) {} have no collider (obstacles would pass \
         through them): give them collision geometry, or list them in [robot] no_collider",
        bare.join(", ")
    ))
}
