//! Your own controller in a scene: a step with the caller's torque
//! ([`Runner::step_with_torque`]).

use nalgebra::DVector;

use super::Runner;
use crate::control::Controller;
use crate::scene::run_error::{step_error, RunError};
use crate::scene::sink::RunSink;

impl Runner<'_> {
    /// [`Runner::step`] with the caller's joint torque `tau` (n) applied instead of the
    /// controller's: your own controller in the scene. Every other stage runs as in
    /// [`Runner::step`] (the obstacles on their paths, the contacts, the record, the events;
    /// the scene's controller still computes its task errors for the record and summary).
    /// The engine clamps `tau` to the robot's limits, as it clamps the controller's.
    pub fn step_with_torque(
        &mut self,
        tau: &[f64],
        sink: &mut dyn RunSink,
    ) -> Result<(), RunError> {
        let n = self.q.len();
        if tau.len() != n {
            let message = format!(
                "tau: expected {n} values (one per joint), got {}",
                tau.len()
            );
            return Err(step_error(self.scene, self.time(), message));
        }
        self.external.1.copy_from_slice(tau);
        self.external.0 = true;
        let stepped = self.step(sink);
        self.external.0 = false;
        stepped
    }
}

/// The torque the step commands: the caller's ([`Runner::step_with_torque`]) or the
/// controller's.
pub(super) fn own_or_external<'a>(
    (on, external): &'a (bool, DVector<f64>),
    c: &'a Controller,
) -> &'a DVector<f64> {
    match on {
        true => external,
        false => &c.output().tau,
    }
}
