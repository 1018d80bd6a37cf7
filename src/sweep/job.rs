//! One run of a scene as `scene run`, `compare` and `sweep` do it: recorded under a prefix
//! into a shared [`Recorder`], its CSV streamed to a file, its progress added to a shared
//! bar; nothing of the run is kept unless the trace is asked for (figures).

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use indicatif::ProgressBar;

use super::SweepError;
use crate::record::{
    CsvWriter, Event, EventKind, Recorder, RunRecorder, Snapshot, StepRecord, Summary, Trace,
};
use crate::scene::{
    recorded_obstacles, run_spec, run_with, RecordSink, RunError, RunOptions, RunSink, Scene,
};

/// One run to do.
#[derive(Clone, Debug)]
pub struct Job<'a> {
    /// The loaded scene.
    pub scene: &'a Scene,
    /// Simulated time (s); the scene's duration when `None`.
    pub duration: Option<f64>,
    /// Prefix of the run's entities in the recording (`""`: at the root).
    pub prefix: String,
    /// Where to write the run's CSV.
    pub csv: Option<PathBuf>,
    /// Keep the whole trace in [`JobOutcome::trace`] (for figures); otherwise memory stays
    /// flat however long the run.
    pub keep_trace: bool,
}

/// What a run produced.
#[derive(Debug)]
pub struct JobOutcome {
    /// The trace (empty unless [`Job::keep_trace`]).
    pub trace: Trace,
    /// The metrics.
    pub summary: Summary,
    /// Why it stopped early, if it did.
    pub stopped: Option<RunError>,
    /// Why the recording is incomplete, if it is (the run itself is fine).
    pub recording_warning: Option<crate::record::RecordError>,
    /// The run's warning events in order: the model's and the engine's
    /// ([`setup_warnings`](crate::scene::setup_warnings)), what `scene` prints.
    pub warnings: Vec<String>,
}

/// A shared progress bar counting simulated milliseconds over all runs (none: no bar).
#[derive(Clone, Debug, Default)]
pub struct Progress {
    bar: Option<ProgressBar>,
}

impl Progress {
    /// Progress shown on `bar`, if any.
    pub fn new(bar: Option<ProgressBar>) -> Self {
        Self { bar }
    }

    /// Adds `ms` simulated milliseconds.
    pub fn add(&self, ms: u64) {
        if let Some(b) = &self.bar {
            b.inc(ms);
        }
    }

    /// Removes the bar.
    pub fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

/// The CSV file of a run, written step by step.
type CsvFile = CsvWriter<std::io::BufWriter<std::fs::File>>;

/// Feeds the recorder, the CSV file and the progress while a run goes.
struct Sink<'p> {
    rec: RecordSink,
    csv: Option<CsvFile>,
    csv_error: Option<std::io::Error>,
    progress: &'p Progress,
    /// Simulated milliseconds reported so far.
    ms: u64,
    /// The text of every warning event.
    warnings: Vec<String>,
}

impl RunSink for Sink<'_> {
    fn snapshot(&mut self, snapshot: &Snapshot, trace: &Trace) {
        self.rec.snapshot(snapshot, trace);
    }
    fn event(&mut self, event: &Event) {
        if event.kind == EventKind::Warning {
            self.warnings.push(event.text.clone());
        }
        self.rec.event(event);
    }
    fn step(&mut self, step: &StepRecord<'_>) {
        self.rec.step(step);
        if let (Some(csv), None) = (self.csv.as_mut(), &self.csv_error) {
            if let Err(e) = csv.push(step) {
                self.csv_error = Some(e);
            }
        }
    }
    fn progress(&mut self, t: f64) {
        let ms = (t * 1000.0) as u64;
        self.progress.add(ms.saturating_sub(self.ms));
        self.ms = self.ms.max(ms);
    }
}

/// The simulated milliseconds of `scene` run for `duration` (the progress a run adds).
pub fn run_ms(scene: &Scene, duration: Option<f64>) -> u64 {
    (duration.unwrap_or(scene.file.duration) * 1000.0) as u64
}

/// Starts the recording of `job` in `recorder`: logs the robot, the obstacles and the scene
/// text, and registers the run's prefix (the viewer's layout lists the runs in the order they
/// started).
pub fn start_recording(job: &Job<'_>, recorder: &Recorder) -> Result<RunRecorder, SweepError> {
    let scene = job.scene;
    let duration = job.duration.unwrap_or(scene.file.duration);
    let dt = scene.file.engine.dt;
    let steps = if duration.is_finite() && duration > 0.0 {
        (duration / dt).round() as usize
    } else {
        0
    };
    let obstacles = recorded_obstacles(scene);
    let spec = run_spec(scene, &job.prefix, &obstacles, duration);
    Ok(recorder.run(&spec)?.streaming(steps))
}

/// Runs `job` into `recorder` ([`start_recording`], then [`run_recorded`]).
pub fn run_job(
    job: &Job<'_>,
    recorder: &Recorder,
    progress: &Progress,
    stop: &AtomicBool,
) -> Result<JobOutcome, SweepError> {
    run_recorded(job, start_recording(job, recorder)?, progress, stop)
}

/// Runs `job` into its started recording `rec`; its progress goes to `progress` (completed
/// to the run's length when it ends early). An error when it could not start (no CSV file is
/// left then) or its CSV could not be written.
pub fn run_recorded(
    job: &Job<'_>,
    rec: RunRecorder,
    progress: &Progress,
    stop: &AtomicBool,
) -> Result<JobOutcome, SweepError> {
    let scene = job.scene;
    let csv = match &job.csv {
        Some(path) => Some(create_csv(scene, path)?),
        None => None,
    };
    let mut sink = Sink {
        rec: RecordSink::new(rec),
        csv,
        csv_error: None,
        progress,
        ms: 0,
        warnings: Vec::new(),
    };
    let options = RunOptions {
        keep_trace: job.keep_trace,
    };
    let result = run_with(scene, job.duration, &mut sink, stop, options);
    progress.add(run_ms(scene, job.duration).saturating_sub(sink.ms));
    let outcome = match result {
        Ok(o) => o,
        Err(e) => {
            // Nothing ran: no CSV file, as before a run.
            if let (Some(path), Some(file)) = (&job.csv, sink.csv.take()) {
                drop(file);
                let _ = std::fs::remove_file(path);
            }
            return Err(e.into());
        }
    };
    let recording_warning = sink.rec.finish(&outcome.trace);
    if let (Some(path), Some(file)) = (&job.csv, sink.csv.take()) {
        let written = match sink.csv_error.take() {
            Some(e) => Err(e),
            None => file.finish().map(drop),
        };
        written.map_err(|source| SweepError::Io {
            path: path.clone(),
            source,
        })?;
    }
    Ok(JobOutcome {
        trace: outcome.trace,
        summary: outcome.summary,
        stopped: outcome.stopped,
        recording_warning,
        warnings: sink.warnings,
    })
}

/// Creates the CSV file of `scene` at `path` (and its folder) and writes the header.
fn create_csv(scene: &Scene, path: &Path) -> Result<CsvFile, SweepError> {
    let io = |p: &Path| {
        let p = p.to_path_buf();
        move |source| SweepError::Io { path: p, source }
    };
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(io(dir))?;
    }
    let file = std::fs::File::create(path).map_err(io(path))?;
    CsvWriter::with_layout(std::io::BufWriter::new(file), &scene.trace_layout(0)).map_err(io(path))
}
