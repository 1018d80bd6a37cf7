//! The result of a run ([`super::Runner::finish`], [`run`](fn@super::run)).

use super::run_error::RunError;
use crate::record::{Summary, Trace};

/// The result of a run: its trace (complete, or up to where it stopped) and summary.
#[derive(Debug)]
pub struct RunOutcome {
    /// Every control step recorded and the events; empty (no rows, no events) when the run
    /// was told not to keep it ([`RunOptions::keep_trace`](super::RunOptions::keep_trace)).
    pub trace: Trace,
    /// The metrics.
    pub summary: Summary,
    /// Why the run stopped early, if it did.
    pub stopped: Option<RunError>,
}
