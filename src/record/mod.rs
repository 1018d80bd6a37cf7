//! What a run leaves behind: the columnar trace of every control step (CSV), 3-D snapshots
//! and events (Rerun), and the summary.

mod csv;
mod limits;
pub mod plot;
pub mod rerun;
mod summary;
mod trace;

pub use self::rerun::{
    Obstacle, RecordError, RecordTarget, Recorder, RunRecorder, RunSpec, SeriesLayout,
};
pub use csv::{write_csv, CsvWriter};
pub use limits::LimitFigures;
pub use plot::{plot_compare, plot_run, plot_sweep, PlotError, SweepPanel, SweepSeries};
pub use summary::{summary_table, Summary, SummaryBuilder};
pub use trace::{Event, EventKind, LimitStatus, Snapshot, StepRecord, TaskStatus, Trace};
