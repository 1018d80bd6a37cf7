//! Runs on every core: a thread pool of `--jobs` threads (rayon), one engine per run, results
//! in input order whatever order the runs finish in.

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use rayon::prelude::*;

use super::expect::{failures, Expectation};
use super::job::{run_job, Job, Progress};
use super::{Plan, Point, Row, SweepError};
use crate::record::Recorder;
use crate::scene::Scene;

/// `f` applied to every item on a pool of `jobs` threads (at least one); results in the
/// order of `items`.
pub fn parallel<T: Send, R: Send>(
    jobs: usize,
    items: Vec<T>,
    f: impl Fn(T) -> R + Sync + Send,
) -> Result<Vec<R>, SweepError> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs.max(1))
        .thread_name(|i| format!("run-{i}"))
        .build()
        .map_err(SweepError::Pool)?;
    Ok(pool.install(|| items.into_par_iter().map(f).collect()))
}

/// A sweep to run: the scene file, its fixed overrides and the plan of varied ones.
#[derive(Clone, Debug)]
pub struct SweepRun<'a> {
    /// The scene file.
    pub scene: &'a Path,
    /// `--set` overrides applied to every run, before the varied values.
    pub sets: &'a [String],
    /// The varied fields and the runs.
    pub plan: &'a Plan,
    /// Simulated time (s); the scene's own when `None`.
    pub duration: Option<f64>,
    /// Folder for one CSV per run (`run_NNNN.csv`), if any.
    pub csv_dir: Option<PathBuf>,
    /// Record every run into the recorder (under `run_NNNN`).
    pub record: bool,
    /// Checked on every run.
    pub expectations: &'a [Expectation],
    /// Simulated milliseconds of one run (what a run that does not load adds to the
    /// progress).
    pub run_ms: u64,
}

/// The name of run `run` in file names and the recording: `run_0007`.
pub fn run_name(run: usize) -> String {
    format!("run_{run:04}")
}

/// Runs `points` of `sweep` on `jobs` threads; one row per point, in the order given.
pub fn run_all(
    sweep: &SweepRun<'_>,
    points: &[Point],
    jobs: usize,
    recorder: &Recorder,
    progress: &Progress,
    stop: &AtomicBool,
) -> Result<Vec<Row>, SweepError> {
    let points: Vec<&Point> = points.iter().collect();
    parallel(jobs, points, |p| {
        run_point(sweep, p, recorder, progress, stop)
    })
}

/// Loads and runs one point of the sweep; a failure (the scene does not load with these
/// values, the run diverges) is a row with its error.
fn run_point(
    sweep: &SweepRun<'_>,
    point: &Point,
    recorder: &Recorder,
    progress: &Progress,
    stop: &AtomicBool,
) -> Row {
    let mut row = Row {
        run: point.run,
        values: sweep.plan.values(point),
        summary: None,
        error: None,
        failed: Vec::new(),
        warnings: Vec::new(),
    };
    let mut overrides = sweep.sets.to_vec();
    overrides.extend(sweep.plan.sets(point));
    let scene = match Scene::load(sweep.scene, &overrides) {
        Ok(s) => s,
        Err(e) => {
            progress.add(sweep.run_ms);
            row.error = Some(crate::error_chain(&e));
            return row;
        }
    };
    let name = run_name(point.run);
    let job = Job {
        scene: &scene,
        duration: sweep.duration,
        prefix: if sweep.record {
            name.clone()
        } else {
            String::new()
        },
        csv: sweep
            .csv_dir
            .as_ref()
            .map(|d| d.join(format!("{name}.csv"))),
        keep_trace: false,
    };
    match run_job(&job, recorder, progress, stop) {
        Ok(out) => {
            row.error = out.stopped.map(|e| crate::error_chain(&e));
            match failures(sweep.expectations, &name, &out.summary) {
                Ok(f) => row.failed = f,
                Err(e) => row.error = Some(e.to_string()),
            }
            row.summary = Some(out.summary);
            row.warnings = out.warnings;
        }
        Err(e) => {
            row.error = Some(crate::error_chain(&e));
        }
    }
    row
}
