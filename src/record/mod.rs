//! What a run leaves behind: the columnar trace of every control step (CSV), 3-D snapshots
//! and events (Rerun), and the summary.

mod csv;
mod limit_figures;
pub mod plot;
pub mod rerun;
mod safety;
mod summary;
mod trace;

pub use self::rerun::{
    Obstacle, RecordError, RecordTarget, Recorder, RunRecorder, RunSpec, SeriesLayout,
};
pub use csv::{write_csv, CsvWriter};
pub use limit_figures::LimitFigures;
pub use plot::{plot_compare, plot_run, plot_sweep, PlotError, SweepPanel, SweepSeries};
pub use safety::{safety_markdown, Exceeded, ObstacleSafety, SafetyLimits, SafetyMonitor};
pub use summary::{
    joint_dynamics_line, summary_table, ObstacleClearance, SeparationFigures, Summary,
    SummaryBuilder, SELF_PAIRS,
};
pub use trace::{
    ClearanceSegment, Event, EventKind, LimitStatus, Measured, Snapshot, StepRecord, TaskStatus,
    Trace,
};
