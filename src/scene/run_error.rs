//! Why a run could not start or did not finish ([`RunError`]), and the helpers that build
//! one naming the scene.

use super::loaded::Scene;

/// The library error a setup or step failure comes from (its [`std::error::Error::source`]).
pub type Cause = Box<dyn std::error::Error + Send + Sync + 'static>;

/// Why a run could not start or did not finish. The message names the scene and what
/// failed; the cause, when there is one, is the [`source`](std::error::Error::source):
/// print the whole line with [`error_chain`](fn@crate::error_chain) (or `anyhow`'s `{:#}`).
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The scene cannot be run as given (bad input, found while building the run).
    #[error("{scene}{}", after_colon(what))]
    Setup {
        /// The scene file.
        scene: String,
        /// What failed: a field or a part of the run (empty when the cause says it all).
        what: String,
        /// The error it failed with.
        #[source]
        cause: Option<Cause>,
    },
    /// The state left the model's bounds (non-finite, or a joint running away).
    #[error("{scene}: diverged at t = {t:.4} s: {what}")]
    Diverged {
        /// The scene's name.
        scene: String,
        /// Simulated time of the step (s).
        t: f64,
        /// What diverged.
        what: String,
    },
    /// The run was told to stop (Ctrl-C).
    #[error("{scene}: interrupted at t = {t:.4} s")]
    Interrupted {
        /// The scene's name.
        scene: String,
        /// Simulated time of the step it stopped before (s).
        t: f64,
    },
    /// A stage of a step failed.
    #[error("{scene}: failed at t = {t:.4} s{}", after_colon(what))]
    Step {
        /// The scene's name.
        scene: String,
        /// Simulated time of the step (s).
        t: f64,
        /// The stage or part that failed (empty when the cause says it all).
        what: String,
        /// The error it failed with.
        #[source]
        cause: Option<Cause>,
    },
}

/// `": what"`, or nothing when `what` is empty.
fn after_colon(what: &str) -> String {
    if what.is_empty() {
        String::new()
    } else {
        format!(": {what}")
    }
}

/// A setup error of `scene`: bad input, naming the scene file (and the field).
pub(super) fn setup_error(scene: &Scene, message: String) -> RunError {
    RunError::Setup {
        scene: scene.path.display().to_string(),
        what: message,
        cause: None,
    }
}

/// A setup error of `scene` in `what` (a field or a part; may be empty), caused by `cause`.
pub(super) fn setup_cause(scene: &Scene, what: &str, cause: impl Into<Cause>) -> RunError {
    RunError::Setup {
        scene: scene.path.display().to_string(),
        what: what.to_string(),
        cause: Some(cause.into()),
    }
}

/// Step `t` of `scene` failed: `message` says why.
pub(super) fn step_error(scene: &Scene, t: f64, message: String) -> RunError {
    RunError::Step {
        scene: scene.name.clone(),
        t,
        what: message,
        cause: None,
    }
}

/// Step `t` of `scene` failed in `what` (may be empty), caused by `cause`.
pub(super) fn step_cause(scene: &Scene, t: f64, what: &str, cause: impl Into<Cause>) -> RunError {
    RunError::Step {
        scene: scene.name.clone(),
        t,
        what: what.to_string(),
        cause: Some(cause.into()),
    }
}
