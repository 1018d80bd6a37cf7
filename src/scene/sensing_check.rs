//! The scene's `[sensing]` section, checked against the rest of the scene.

use super::schema::{MsrSource, SceneFile};
use super::SceneError;

/// Every `[sensing]` value valid for `n` joints, and the joint-torque sensor settings only
/// with the sensor (`tau_msr.source = "ideal"`: the observer estimates `τ_ext` from `q`, `q̇`
/// and the torque, whose imperfections it gets through the measured `q`, `q̇`).
pub(super) fn check_sensing(scene: &SceneFile, n: usize, file: &str) -> Result<(), SceneError> {
    let Some(sensing) = &scene.sensing else {
        return Ok(());
    };
    sensing
        .channels(n)
        .map_err(|e| SceneError::field(file, format!("sensing.{}", e.field), e.message))?;
    if sensing.touches_tau() && scene.tau_msr.source != MsrSource::Ideal {
        let field = match (&sensing.tau_sigma, &sensing.tau_bias) {
            (Some(_), _) => "sensing.tau_sigma",
            (None, Some(_)) => "sensing.tau_bias",
            (None, None) => "sensing.tau_cutoff",
        };
        return Err(SceneError::field(
            file,
            field,
            "the joint-torque sensor's settings need tau_msr.source = \"ideal\"",
        ));
    }
    Ok(())
}
