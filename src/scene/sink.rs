//! What a run reports while it goes ([`RunSink`]), and the sink of a recorded run: the
//! run's snapshots and events into a [`RunRecorder`].

use super::loaded::Scene;
use crate::record::{
    Event, Obstacle, RecordError, RunRecorder, RunSpec, SeriesLayout, Snapshot, StepRecord, Trace,
};

/// What a run reports while it goes: the recorder and the progress bar.
pub trait RunSink {
    /// A 3-D snapshot at the recording rate, with the trace so far (empty when the run does
    /// not keep it, [`RunOptions::keep_trace`](super::RunOptions::keep_trace): take the rows from [`RunSink::step`]).
    fn snapshot(&mut self, _snapshot: &Snapshot, _trace: &Trace) {}
    /// An event.
    fn event(&mut self, _event: &Event) {}
    /// Every control step (for live time series; decimate inside).
    fn step(&mut self, _step: &StepRecord<'_>) {}
    /// Progress: simulated time reached.
    fn progress(&mut self, _t: f64) {}
}

/// A sink that ignores everything.
pub struct NoSink;
impl RunSink for NoSink {}

/// What the recording of a `duration`-second run of `scene` under `prefix` holds: its
/// robot, scene text, `obstacles` (from [`recorded_obstacles`](super::recorded_obstacles)), tasks and the time series of
/// the interface's entity paths (one entity per group).
pub fn run_spec<'a>(
    scene: &'a Scene,
    prefix: &'a str,
    obstacles: &'a [Obstacle],
    duration: f64,
) -> RunSpec<'a> {
    RunSpec {
        prefix,
        model: &scene.model,
        urdf: &scene.urdf,
        scene_text: &scene.text,
        obstacles,
        tasks: scene.controller.tasks.len(),
        measured: scene.has_measured(),
        extra_columns: &scene.extra_columns,
        limits: scene.limits.is_some(),
        snapshots: (duration * scene.file.recording.rate_3d).ceil() as usize + 1,
        series: SeriesLayout::PerGroup,
        mesh_collision: scene.file.engine.mesh_collision,
    }
}

/// Feeds a [`RunRecorder`] while a run goes (what `scene run --save` does); the first
/// recording error stops the recording, not the run.
pub struct RecordSink {
    rec: Option<RunRecorder>,
    error: Option<RecordError>,
}

impl RecordSink {
    /// Records into `rec`.
    pub fn new(rec: RunRecorder) -> Self {
        Self {
            rec: Some(rec),
            error: None,
        }
    }

    /// Sends what the recorder still buffers, with the run's final `trace`; returns the
    /// first recording error, if any.
    pub fn finish(mut self, trace: &Trace) -> Option<RecordError> {
        if let (Some(rec), None) = (self.rec.take(), &self.error) {
            if let Err(e) = rec.finish(trace) {
                self.error = Some(e);
            }
        }
        self.error
    }
}

impl RunSink for RecordSink {
    fn snapshot(&mut self, snapshot: &Snapshot, trace: &Trace) {
        if let (Some(rec), None) = (self.rec.as_mut(), &self.error) {
            if let Err(e) = rec.snapshot(snapshot, trace) {
                self.error = Some(e);
            }
        }
    }
    fn event(&mut self, event: &Event) {
        if let (Some(rec), None) = (self.rec.as_mut(), &self.error) {
            if let Err(e) = rec.event(event) {
                self.error = Some(e);
            }
        }
    }
    /// The step's row: the recorder sends the time series as they come ([`RunRecorder::step`]).
    fn step(&mut self, step: &StepRecord<'_>) {
        if let (Some(rec), None) = (self.rec.as_mut(), &self.error) {
            if let Err(e) = rec.step(step) {
                self.error = Some(e);
            }
        }
    }
}
