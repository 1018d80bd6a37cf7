//! The end of a run: why it stopped, the trace and the summary ([`Runner::finish`]).

use super::Runner;
use crate::record::{Event, EventKind};
use crate::scene::outcome::RunOutcome;
use crate::scene::run_error::RunError;
use crate::scene::sink::RunSink;
use crate::scene::ssm_stage::SsmStage;

impl Runner<'_> {
    /// Ends the run: records why it stopped early (if it did) as an event, and computes the
    /// summary.
    pub fn finish(mut self, stopped: Option<RunError>, sink: &mut dyn RunSink) -> RunOutcome {
        let dt = self.dt;
        if let Some(e) = &stopped {
            let ev = Event {
                t: self.rec.log.summary.len() as f64 * dt,
                kind: EventKind::Stopped,
                text: crate::error_chain(e),
            };
            self.rec.log.push_event(ev, sink);
        }
        let figures = (
            self.events.saturated_steps,
            self.sim.stop_hits(),
            self.wall.elapsed().as_secs_f64(),
        );
        let stages = (self.safety.as_ref(), self.proximity.as_ref());
        let (trace, mut summary) = self.rec.finish(self.scene, figures, stages, dt);
        summary.speed_separation = self.ssm.as_ref().map(SsmStage::figures);
        RunOutcome {
            trace,
            summary,
            stopped,
        }
    }
}
