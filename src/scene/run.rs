//! The run loop: a [`Runner`] stepped to the end of a scene (or until told to stop), and
//! what it gives back.

use std::sync::atomic::{AtomicBool, Ordering};

use super::loaded::Scene;
use super::options::RunOptions;
use super::outcome::RunOutcome;
use super::run_error::RunError;
use super::runner::Runner;
use super::sink::RunSink;

/// Runs `scene` for `duration` seconds (the scene's own when `None`), keeping the whole
/// trace ([`RunOptions::default`]). Set `stop` to end the run at the next step (Ctrl-C).
pub fn run(
    scene: &Scene,
    duration: Option<f64>,
    sink: &mut dyn RunSink,
    stop: &AtomicBool,
) -> Result<RunOutcome, RunError> {
    run_with(scene, duration, sink, stop, RunOptions::default())
}

/// [`run`] with options: `keep_trace: false` streams every step to `sink` and keeps none,
/// so memory stays flat however long the run.
pub fn run_with(
    scene: &Scene,
    duration: Option<f64>,
    sink: &mut dyn RunSink,
    stop: &AtomicBool,
    options: RunOptions,
) -> Result<RunOutcome, RunError> {
    let mut runner = Runner::with_options(scene, duration, options)?;
    let mut stopped = None;
    while !runner.is_done() {
        if stop.load(Ordering::Relaxed) {
            stopped = Some(RunError::Interrupted {
                scene: scene.name.clone(),
                t: runner.time(),
            });
            break;
        }
        if let Err(e) = runner.step(sink) {
            stopped = Some(e);
            break;
        }
    }
    Ok(runner.finish(stopped, sink))
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DVector;

    /// A failure keeps the library error it comes from as its `source`, and the one line
    /// the binaries print is the message followed by that cause.
    #[test]
    fn a_setup_failure_keeps_its_cause_as_the_source() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/case2_engine_msr.toml");
        let mut scene = Scene::load(std::path::Path::new(path), &[]).expect("scene loads");
        scene.q0 = DVector::zeros(3);
        let e = Runner::new(&scene, Some(0.01))
            .err()
            .expect("q0 of 3 joints fails");
        assert!(matches!(e, RunError::Setup { .. }));
        let cause = std::error::Error::source(&e).expect("the engine's error is the source");
        let line = crate::error_chain(&e);
        assert_eq!(line, format!("{}: {cause}", e), "{line}");
        assert!(line.starts_with(path), "{line}");
    }
}
