//! What a [`Runner`] tells about its run: steps, time, the trace, the engine, the last
//! step's torques.

use nalgebra::DVector;

use super::Runner;
use crate::record::Trace;
use crate::sim::SimWorld;

impl Runner<'_> {
    /// Control steps of the whole run.
    pub fn total_steps(&self) -> usize {
        self.steps
    }

    /// Control steps taken.
    pub fn steps_taken(&self) -> usize {
        self.k
    }

    /// Whether every step of the run was taken.
    pub fn is_done(&self) -> bool {
        self.k >= self.steps
    }

    /// Simulated time of the next step, `t_k = k·dt` (s).
    pub fn time(&self) -> f64 {
        self.k as f64 * self.dt
    }

    /// The trace so far (empty when the run keeps none).
    pub fn trace(&self) -> &Trace {
        &self.rec.log.trace
    }

    /// The engine.
    pub fn sim(&self) -> &SimWorld {
        &self.sim
    }

    /// The true interaction torque `τ_ext` (n) of the last step (zero before the first).
    pub fn tau_ext(&self) -> &DVector<f64> {
        &self.torques.tau_ext
    }

    /// The `τ_msr` (n) the scene's source gave the last step (zero before the first).
    pub fn tau_msr(&self) -> &DVector<f64> {
        &self.torques.tau_msr
    }
}
