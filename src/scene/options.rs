//! Options of a run ([`super::run_with`]).

/// How a run keeps what it produces.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RunOptions {
    /// Keep every step in [`RunOutcome::trace`](crate::scene::RunOutcome::trace) (about 8 bytes per CSV column per step: 470 B
    /// for 7 joints and 3 tasks, 280 MB for 10 minutes at 1 kHz). Without it the run holds no
    /// growing buffer: the sink gets every step ([`RunSink::step`](crate::scene::RunSink::step)) and the summary is
    /// accumulated online ([`SummaryBuilder`](crate::record::SummaryBuilder)), with the same numbers. Default `true`.
    pub keep_trace: bool,
}

impl Default for RunOptions {
    fn default() -> Self {
        Self { keep_trace: true }
    }
}
