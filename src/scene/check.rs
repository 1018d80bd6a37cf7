//! `scene check`: everything a run checks before its first step, without running.

use super::loaded::Scene;
use super::options::RunOptions;
use super::run_error::RunError;
use super::runner::Runner;

/// Checks that `scene` can run for `duration` seconds (the scene's own when `None`): builds
/// the run exactly as [`Runner::new`] does — the engine with its obstacles, colliders, ideal
/// contact and start state, the controller, the references, the observer, the sensors and the
/// proximity stage — and drops it without taking a step. Returns the warnings the run would
/// log at its start ([`setup_warnings`](super::setup_warnings)); an error is the one
/// [`run`](fn@super::run) would stop with before its first step.
///
/// ```no_run
/// use nullspace::scene::{check, Scene};
/// let scene = Scene::load("scenes/case2_engine_msr.toml".as_ref(), &[])?;
/// for w in check(&scene, None)? {
///     eprintln!("warning: {w}");
/// }
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn check(scene: &Scene, duration: Option<f64>) -> Result<Vec<String>, RunError> {
    let runner = Runner::with_options(scene, duration, RunOptions { keep_trace: false })?;
    Ok(super::setup_warnings(scene, runner.sim()))
}
