//! Sweeps: many runs of one scene with fields varied (`scene sweep`), run in parallel on
//! every core, summarised one row per run, sharded over machines and merged; and runs that
//! check themselves (`--expect`).
//!
//! The pipeline of `scene sweep`, one stage per file:
//!
//! 1. [`vary`]: `--vary KEY=VALUES` → an [`Axis`] (values as TOML text);
//! 2. [`plan`]: the axes → the numbered runs of a [`Plan`] (`--grid` or `--zip`);
//! 3. [`shard`]: `--shard I/N` keeps a contiguous slice of the runs;
//! 4. [`job`] and [`pool`]: each run loads the scene with its `--set` overrides and runs with
//!    its own engine, on a thread pool of `--jobs` threads ([`run_all`]), one [`Row`] per run
//!    (a failure is a row with its error);
//! 5. [`expect`]: each run's [`Expectation`]s are checked against its summary;
//! 6. [`table`]: the rows → `summary.csv` ([`SummaryTable`]), merged across shards by
//!    [`merge`]; [`report`] prints them sorted by a figure ([`figure`](mod@figure): the named figures).

pub mod expect;
pub mod figure;
pub mod job;
pub mod plan;
pub mod plot;
pub mod pool;
pub mod report;
pub mod shard;
pub mod table;
pub mod vary;

use std::path::PathBuf;

pub use expect::{Expectation, Op};
pub use figure::{figure, figures, FigureDoc, FIGURES, WALL_TIME_FIGURES};
pub use job::{run_job, run_recorded, start_recording, Job, JobOutcome, Progress};
pub use plan::{Combine, Plan, Point};
pub use pool::{parallel, run_all, SweepRun};
pub use report::print_table;
pub use shard::{merge, missing_runs, Shard};
pub use table::{Row, SummaryTable};
pub use vary::Axis;

/// Why a sweep, a run of it or an expectation could not be set up.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// A `--vary` argument is malformed.
    #[error("--vary {arg} (from the command line): {message}")]
    Vary {
        /// The argument.
        arg: String,
        /// What is wrong.
        message: String,
    },
    /// The axes do not combine.
    #[error("{0}")]
    Plan(String),
    /// A `--shard` argument is malformed.
    #[error("--shard {0} (from the command line): expected I/N with 1 ≤ I ≤ N")]
    Shard(String),
    /// An `--expect` expression is malformed or names a figure the run does not have.
    #[error("--expect \"{expr}\" (from the command line): {message}")]
    Expect {
        /// The expression.
        expr: String,
        /// What is wrong.
        message: String,
    },
    /// A figure given to `--sort` or `--plot-y` is unknown, or one the scene's runs do not
    /// have.
    #[error("{flag} {name} (from the command line): {message}")]
    Figure {
        /// The flag.
        flag: String,
        /// The figure's name as given.
        name: String,
        /// What is wrong.
        message: String,
    },
    /// A `summary.csv` is malformed.
    #[error("{}: {message}", path.display())]
    Table {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// Tables do not merge.
    #[error("sweep-merge: {0}")]
    Merge(String),
    /// Reading or writing a file failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The scene did not load.
    #[error(transparent)]
    Scene(#[from] crate::scene::SceneError),
    /// The run could not start.
    #[error(transparent)]
    Run(#[from] crate::scene::RunError),
    /// The recording could not start or be written.
    #[error("recording: {0}")]
    Record(#[from] crate::record::RecordError),
    /// The sweep figure could not be drawn.
    #[error("figure: {0}")]
    Plot(#[from] crate::record::PlotError),
    /// The thread pool could not be built.
    #[error("thread pool")]
    Pool(#[source] rayon::ThreadPoolBuildError),
}
