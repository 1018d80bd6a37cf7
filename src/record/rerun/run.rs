//! [`RunRecorder`]: the recording of one run — its static content, the buffered snapshots,
//! time series and events, and when they are sent.

use std::time::{Duration, Instant};

use rerun::log::TimeColumn;
use rerun::RecordingStream;

use super::constant_runs::{ConstantRuns, PoseRuns};
use super::joint_pose::JointPose;
use super::obstacles::log_obstacle_parts;
use super::tool_path::{tool_points, trace_tool_paths, ToolPath};
use super::{
    clearance, entity, hulls, iso_parts, series, v3, RecordError, RobotFrames, RunSpec, CHUNK_ROWS,
    FORCE_ARROW_SCALE, TIMELINE,
};
use crate::record::{Event, EventKind, Snapshot, StepRecord, Trace};

/// What a run of a comparison looks like: its colour in every view and its place in 3-D.
#[derive(Clone, Debug)]
pub(super) struct RunStyle {
    pub color: [u8; 4],
    pub offset: [f64; 3],
    /// Height of the name label above the base (m), staggered when runs overlap.
    pub label_height: f64,
}

/// An event as buffered for a file: time, text, level.
struct LoggedEvent {
    t: f64,
    text: String,
    level: &'static str,
}

/// Log level of an event kind.
fn event_level(kind: &EventKind) -> &'static str {
    match kind {
        EventKind::ContactStart
        | EventKind::ContactEnd
        | EventKind::LimitEnter(_)
        | EventKind::LimitLeave(_)
        | EventKind::SpeedSeparation => rerun::TextLogLevel::INFO,
        EventKind::StopHit(_) | EventKind::BoundsInfeasible => rerun::TextLogLevel::WARN,
        EventKind::SelfContactStart | EventKind::SelfContactEnd => rerun::TextLogLevel::WARN,
        EventKind::SingularEnter(_)
        | EventKind::SingularLeave(_)
        | EventKind::Saturation(_)
        | EventKind::Warning => rerun::TextLogLevel::WARN,
        EventKind::Stopped => rerun::TextLogLevel::ERROR,
        EventKind::LimitExceeded(_) => rerun::TextLogLevel::WARN,
        EventKind::TransitionStart | EventKind::TransitionEnd | EventKind::Stack => {
            rerun::TextLogLevel::INFO
        }
    }
}

/// Buffered 3-D data since the last send, one entry per snapshot.
#[derive(Default)]
struct SnapshotBuffer {
    t: Vec<f64>,
    /// Per snapshot, one transform per animated joint.
    joints: Vec<JointPose>,
    /// Per snapshot, one placement per obstacle.
    obstacles: Vec<([f32; 3], [f32; 4])>,
    /// Contact points and force-arrow vectors, flat; `contact_counts` per snapshot.
    contact_points: Vec<[f32; 3]>,
    contact_arrows: Vec<[f32; 3]>,
    contact_counts: Vec<usize>,
    /// Clearance segments, their colours and radii, flat; `clearance_counts` per snapshot.
    clearance_strips: Vec<[[f32; 3]; 2]>,
    clearance_colors: Vec<[u8; 4]>,
    clearance_radii: Vec<f32>,
    clearance_counts: Vec<usize>,
    /// Tool point (actual, desired) at each snapshot.
    tool: Vec<([f32; 3], [f32; 3])>,
}

impl SnapshotBuffer {
    /// Room for the snapshots of one send of the run of `spec` (more is fine), `n_j`
    /// animated transforms each.
    fn for_sends(spec: &RunSpec<'_>, n_j: usize) -> Self {
        let n_snap = spec.snapshots.min(1024);
        let n_extra = n_snap * spec.extra_columns.len();
        Self {
            t: Vec::with_capacity(n_snap),
            joints: Vec::with_capacity(n_snap * n_j),
            obstacles: Vec::with_capacity(n_snap * spec.obstacles.len()),
            contact_points: Vec::with_capacity(n_snap),
            contact_arrows: Vec::with_capacity(n_snap),
            contact_counts: Vec::with_capacity(n_snap),
            clearance_strips: Vec::with_capacity(n_extra),
            clearance_colors: Vec::with_capacity(n_extra),
            clearance_radii: Vec::with_capacity(n_extra),
            clearance_counts: Vec::with_capacity(n_snap),
            tool: Vec::with_capacity(n_snap),
        }
    }

    /// Empties the buffer, keeping its capacity.
    fn clear(&mut self) {
        self.t.clear();
        self.joints.clear();
        self.obstacles.clear();
        self.contact_points.clear();
        self.contact_arrows.clear();
        self.contact_counts.clear();
        self.clearance_strips.clear();
        self.clearance_colors.clear();
        self.clearance_radii.clear();
        self.clearance_counts.clear();
        self.tool.clear();
    }
}

/// The [`ConstantRuns`] of the snapshot entities: one per animated joint, one per obstacle,
/// the actual and the desired tool point.
#[derive(Debug, Default)]
struct SnapshotRuns {
    joints: Vec<ConstantRuns>,
    obstacles: Vec<PoseRuns>,
    tool: [ConstantRuns; 2],
}

impl SnapshotRuns {
    fn new(joints: usize, obstacles: usize) -> Self {
        Self {
            joints: vec![ConstantRuns::default(); joints],
            obstacles: vec![PoseRuns::default(); obstacles],
            tool: Default::default(),
        }
    }
}

/// The recording of one run; feed it snapshots and events, then [`RunRecorder::finish`] it.
pub struct RunRecorder {
    stream: Option<RecordingStream>,
    send_period: Option<Duration>,
    prefix: String,
    frames: Option<RobotFrames>,
    obstacle_paths: Vec<String>,
    series: Vec<series::Series>,
    ee_columns: Option<[usize; 6]>,
    /// An empty trace of this run's layout (joints, tasks, optional column groups): what
    /// its rows must match, and the template of the streamed rows' buffer.
    layout: Trace,
    buffer: SnapshotBuffer,
    events: Vec<LoggedEvent>,
    /// Trace rows already sent (rows from a trace).
    rows_sent: usize,
    /// Rows given one by one ([`RunRecorder::step`]) instead of from a trace.
    streamed: Option<Box<Streamed>>,
    /// Rows per send to a file.
    chunk_rows: usize,
    /// Sends so far.
    sends: usize,
    /// When buffered data was last sent.
    last_send: Instant,
    /// Scratch for one snapshot's joint transforms.
    scratch: Vec<JointPose>,
    /// Snapshot rows left out where nothing moves, per entity ([`ConstantRuns`]).
    snapshot_runs: SnapshotRuns,
    /// Colour of the actual tool point and path (the run's colour in a comparison).
    tool_color: [u8; 4],
    /// Put before each event's text: `[prefix] ` in a comparison, so the shared events log
    /// names the run of each entry.
    event_prefix: String,
}

impl RunRecorder {
    pub(super) fn disabled() -> Self {
        Self {
            stream: None,
            send_period: None,
            prefix: String::new(),
            frames: None,
            obstacle_paths: Vec::new(),
            series: Vec::new(),
            ee_columns: None,
            layout: Trace::with_limits(0, 0, 0, false),
            buffer: SnapshotBuffer::default(),
            events: Vec::new(),
            rows_sent: 0,
            streamed: None,
            chunk_rows: CHUNK_ROWS,
            sends: 0,
            last_send: Instant::now(),
            scratch: Vec::new(),
            snapshot_runs: SnapshotRuns::default(),
            tool_color: TOOL_ACTUAL,
            event_prefix: String::new(),
        }
    }

    pub(super) fn start(
        stream: RecordingStream,
        send_period: Option<Duration>,
        spec: &RunSpec<'_>,
        style: Option<RunStyle>,
    ) -> Result<Self, RecordError> {
        let prefix = spec.prefix.trim_matches('/').to_string();
        let color = style.as_ref().map(|s| s.color);
        let (frames, obstacle_paths) = log_static_scene(&stream, spec, &prefix, style.as_ref())?;
        let layout = Trace::with_limits(spec.model.nv(), spec.tasks, 0, spec.limits)
            .with_extra(spec.extra_columns);
        let layout = match spec.measured {
            true => layout.with_measured(),
            false => layout,
        };
        let series = series::layout(&layout, &prefix, spec.series);
        series::log_styles(&stream, &series, &layout, &prefix, color)?;
        let ee_columns = ee_columns(&layout);
        let tool_color = color.unwrap_or(TOOL_ACTUAL);
        log_tool_styles(&stream, &prefix, tool_color)?;
        let n_j = frames.len();
        let buffer = SnapshotBuffer::for_sends(spec, n_j);
        Ok(Self {
            stream: Some(stream),
            send_period,
            frames: Some(frames),
            obstacle_paths,
            series,
            ee_columns,
            layout,
            buffer,
            events: Vec::with_capacity(64),
            rows_sent: 0,
            streamed: None,
            chunk_rows: CHUNK_ROWS,
            sends: 0,
            last_send: Instant::now(),
            scratch: Vec::with_capacity(n_j),
            snapshot_runs: SnapshotRuns::new(n_j, spec.obstacles.len()),
            tool_color,
            event_prefix: if prefix.is_empty() {
                String::new()
            } else {
                format!("[{prefix}] ")
            },
            prefix,
        })
    }

    /// Entity path of `rel` under this run's prefix.
    pub fn path(&self, rel: &str) -> String {
        entity(&self.prefix, rel)
    }

    /// Records a 3-D snapshot; `trace` is the run's trace so far (its last row gives the tool
    /// point; streaming: the last step does). Buffered (no allocation within the reserved
    /// capacity). The snapshots and rows buffered since the last send are sent when
    /// [`CHUNK_ROWS`] rows (or snapshots) are waiting, and live (or with a send period) every
    /// [`LIVE_PERIOD`] of wall time, so the viewer follows the run at full rate.
    pub fn snapshot(&mut self, snap: &Snapshot, trace: &Trace) -> Result<(), RecordError> {
        let (Some(_), Some(frames)) = (&self.stream, &self.frames) else {
            return Ok(());
        };
        if snap.obstacles.len() != self.obstacle_paths.len() {
            return Err(RecordError::Snapshot {
                t: snap.t,
                message: format!(
                    "{} obstacle placements for {} obstacles",
                    snap.obstacles.len(),
                    self.obstacle_paths.len()
                ),
            });
        }
        self.check_trace(snap.t, trace)?;
        self.scratch.clear();
        frames
            .joint_transforms(&snap.bodies, &mut self.scratch)
            .map_err(|message| RecordError::Snapshot { t: snap.t, message })?;
        let tool = match (&self.streamed, self.ee_columns, trace.len().checked_sub(1)) {
            (Some(st), _, _) => st.last_tool,
            (None, Some(c), Some(last)) => Some(tool_points(trace.row(last), c)),
            _ => None,
        };

        let b = &mut self.buffer;
        b.t.push(snap.t);
        b.joints.extend_from_slice(&self.scratch);
        b.obstacles.extend(snap.obstacles.iter().map(iso_parts));
        for (p, f) in &snap.contacts {
            b.contact_points.push(v3(p));
            b.contact_arrows.push(v3(&(f * FORCE_ARROW_SCALE as f64)));
        }
        b.contact_counts.push(snap.contacts.len());
        for s in &snap.clearance {
            let (strip, color, radius) = clearance::strip(s);
            b.clearance_strips.push(strip);
            b.clearance_colors.push(color);
            b.clearance_radii.push(radius);
        }
        b.clearance_counts.push(snap.clearance.len());
        b.tool.push(tool.unwrap_or(([f32::NAN; 3], [f32::NAN; 3])));
        let unsent = match &self.streamed {
            Some(s) => s.pending.len(),
            None => trace.len().saturating_sub(self.rows_sent),
        };
        // The first snapshot goes out at once: the robot's link frames are then connected
        // to the world from the start of the file, so a viewer still loading the rest shows
        // the robot instead of an error for frames without a path to the view's origin.
        if self.sends == 0
            || unsent >= self.chunk_rows
            || b.t.len() >= self.chunk_rows
            || self
                .send_period
                .is_some_and(|p| self.last_send.elapsed() >= p)
        {
            self.send_pending(Some(trace))?;
        }
        Ok(())
    }

    /// Takes the rows one by one from now on ([`RunRecorder::step`]), not from the trace
    /// given to `snapshot` and `finish` (which may then be empty; its layout is still
    /// checked). `expected_steps` sizes the tool-path decimation as for a trace of that many
    /// rows (0 if unknown: the decimation then adapts, keeping at most twice
    /// [`TOOL_PATH_VERTICES`]). Memory stays bounded however many steps come.
    pub fn streaming(mut self, expected_steps: usize) -> Self {
        if self.stream.is_some() && self.streamed.is_none() {
            let rows = self.chunk_rows;
            let pending = self.pending_trace(rows);
            self.streamed = Some(Box::new(Streamed::new(pending, expected_steps)));
        }
        self
    }

    /// Sends to a file every `rows` control steps (≥ 1) instead of [`CHUNK_ROWS`].
    pub fn with_chunk_rows(mut self, rows: usize) -> Self {
        self.chunk_rows = rows.max(1);
        let pending = self.pending_trace(self.chunk_rows);
        if let Some(st) = self.streamed.as_deref_mut() {
            if st.pending.is_empty() {
                st.pending = pending;
            }
        }
        self
    }

    /// One control step, streamed (see [`RunRecorder::streaming`], which this switches on,
    /// with an unknown number of steps, if it was not). Buffered; every [`CHUNK_ROWS`]
    /// steps ([`RunRecorder::with_chunk_rows`]) the buffer is sent. No allocation between sends.
    pub fn step(&mut self, s: &StepRecord<'_>) -> Result<(), RecordError> {
        if self.stream.is_none() {
            return Ok(());
        }
        let (n, l) = (self.layout.joints(), self.layout.task_count());
        let lengths = [s.q, s.qd, s.tau, s.tau_ext, s.tau_msr].map(|v| v.len());
        if lengths.iter().any(|&k| k != n) || s.tasks.len() != l {
            return Err(RecordError::Snapshot {
                t: s.t,
                message: format!(
                    "a step of {} joints and {} tasks, the run was started with {n} and {l}",
                    s.q.len(),
                    s.tasks.len()
                ),
            });
        }
        let rows = self.chunk_rows;
        if self.streamed.is_none() {
            self.streamed = Some(Box::new(Streamed::new(self.pending_trace(rows), 0)));
        }
        let Some(st) = self.streamed.as_deref_mut() else {
            return Ok(());
        };
        st.push(s, self.ee_columns);
        if st.pending.len() >= rows {
            self.send_pending(None)?;
        }
        Ok(())
    }

    /// An empty trace of this run's layout, room for `rows` rows.
    fn pending_trace(&self, rows: usize) -> Trace {
        self.layout.empty_like(rows)
    }

    /// The trace must have the layout this run was started with.
    fn check_trace(&self, t: f64, trace: &Trace) -> Result<(), RecordError> {
        if trace.width() == self.layout.width() {
            return Ok(());
        }
        Err(RecordError::Snapshot {
            t,
            message: format!(
                "trace of {} joints and {} tasks, the run was started with another layout",
                trace.joints(),
                trace.task_count()
            ),
        })
    }

    /// Sends what was buffered since the last send: rows (streamed, or of `trace` since the
    /// last send), snapshots, events.
    fn send_pending(&mut self, trace: Option<&Trace>) -> Result<(), RecordError> {
        let Some(stream) = self.stream.take() else {
            return Ok(());
        };
        let sent = self.send_pending_to(&stream, trace);
        self.stream = Some(stream);
        sent
    }

    fn send_pending_to(
        &mut self,
        stream: &RecordingStream,
        trace: Option<&Trace>,
    ) -> Result<(), RecordError> {
        if self.send_period.is_none() && self.sends > 0 {
            // Back-pressure for a file: the SDK writes on its own thread from an unbounded
            // queue; wait until the previous send is written (it usually is: it left one
            // chunk of steps ago) so that a slow disk or a busy machine cannot pile up sends.
            stream.flush_blocking().map_err(RecordError::Flush)?;
        }
        self.sends += 1;
        match (self.streamed.as_deref_mut(), trace) {
            (Some(st), _) => {
                series::send(stream, &st.pending, 0, &mut self.series)?;
                st.pending.clear();
            }
            (None, Some(trace)) => {
                let from = self.rows_sent.min(trace.len());
                series::send(stream, trace, from, &mut self.series)?;
                self.rows_sent = trace.len();
            }
            (None, None) => {}
        }
        self.send_snapshots(stream)?;
        self.send_events(stream)?;
        self.buffer.clear();
        self.events.clear();
        self.last_send = Instant::now();
        Ok(())
    }

    /// Records an event (sent with the next batch; events are rare).
    pub fn event(&mut self, e: &Event) -> Result<(), RecordError> {
        if self.stream.is_none() {
            return Ok(());
        }
        if e.kind == EventKind::Stack {
            // The order as a document of its own, in time (not in the events log).
            if let Some(stream) = self.stream.as_ref() {
                let time = TimeColumn::new_duration_secs(TIMELINE, [e.t]);
                let cols = rerun::TextDocument::update_fields()
                    .with_text(stack_markdown(&e.text))
                    .with_media_type(rerun::MediaType::markdown())
                    .columns_of_unit_batches()?;
                stream.send_columns(self.path("stack"), [time], cols)?;
            }
            return Ok(());
        }
        self.events.push(LoggedEvent {
            t: e.t,
            text: format!("{}{}", self.event_prefix, e.text),
            level: event_level(&e.kind),
        });
        Ok(())
    }

    /// Sends what is still buffered (the time series — of `trace`, or the streamed steps —
    /// one `send_columns` per entity; snapshots; events) and the desired and actual tool
    /// paths. Call it also when a run stops early, with the trace so far (streaming: any
    /// trace of the run's layout, an empty one is fine).
    pub fn finish(mut self, trace: &Trace) -> Result<(), RecordError> {
        if self.stream.is_none() {
            return Ok(());
        }
        let t_end = trace.len().checked_sub(1).map_or(0.0, |i| trace.row(i)[0]);
        self.check_trace(t_end, trace)?;
        self.send_pending(Some(trace))?;
        let (actual, desired) = match self.streamed.take() {
            Some(st) => st.path.finish(),
            None => match self.ee_columns {
                Some(c) => trace_tool_paths(trace, c),
                None => (Vec::new(), Vec::new()),
            },
        };
        if let Some(stream) = self.stream.take() {
            self.send_tool_paths(&stream, actual, desired)?;
        }
        Ok(())
    }

    fn send_tool_paths(
        &self,
        stream: &RecordingStream,
        actual: Vec<[f32; 3]>,
        desired: Vec<[f32; 3]>,
    ) -> Result<(), RecordError> {
        if self.ee_columns.is_none() || actual.is_empty() {
            return Ok(());
        }
        stream.log_static(
            self.path("world/tool_path/actual"),
            &rerun::LineStrips3D::new([actual])
                .with_colors([self.tool_color])
                .with_radii([0.002]),
        )?;
        stream.log_static(
            self.path("world/tool_path/desired"),
            &rerun::LineStrips3D::new([desired])
                .with_colors([TOOL_DESIRED])
                .with_radii([0.002]),
        )?;
        Ok(())
    }

    fn send_snapshots(&mut self, stream: &RecordingStream) -> Result<(), RecordError> {
        let b = &self.buffer;
        if b.t.is_empty() {
            return Ok(());
        }
        let time = || TimeColumn::new_duration_secs(TIMELINE, b.t.iter().copied());
        let runs = &mut self.snapshot_runs;
        if let Some(frames) = &self.frames {
            frames.send_joint_columns(stream, &b.t, &b.joints, &mut runs.joints)?;
        }
        let n_o = self.obstacle_paths.len();
        for (k, p) in self.obstacle_paths.iter().enumerate() {
            let poses: Vec<_> = b.obstacles.iter().skip(k).step_by(n_o).copied().collect();
            runs.obstacles[k].send(stream, p.as_str(), &b.t, &poses)?;
        }
        let counts = b.contact_counts.iter().copied();
        stream.send_columns(
            entity(&self.prefix, "world/contacts"),
            [time()],
            contact_points(b.contact_points.clone()).columns(counts.clone())?,
        )?;
        stream.send_columns(
            entity(&self.prefix, "world/contacts/force"),
            [time()],
            contact_arrows(b.contact_points.clone(), b.contact_arrows.clone()).columns(counts)?,
        )?;
        if !b.clearance_strips.is_empty() {
            let counts = b.clearance_counts.iter().copied();
            let s = clearance::strips(&b.clearance_strips, &b.clearance_colors, &b.clearance_radii);
            stream.send_columns(
                entity(&self.prefix, "world/clearance"),
                [time()],
                s.columns(counts)?,
            )?;
        }
        let (a, d): (Vec<_>, Vec<_>) = b.tool.iter().copied().unzip();
        let [runs_a, runs_d] = &mut runs.tool;
        for (points, runs, rel) in [
            (a, runs_a, "world/tool/actual"),
            (d, runs_d, "world/tool/desired"),
        ] {
            let keep = runs.kept(&points, |p, v| v.extend_from_slice(p));
            let time = TimeColumn::new_duration_secs(TIMELINE, keep.iter().map(|i| b.t[*i]));
            let points = rerun::Points3D::new(keep.iter().map(|i| points[*i]));
            stream.send_columns(
                entity(&self.prefix, rel),
                [time],
                points.columns_of_unit_batches()?,
            )?;
        }
        Ok(())
    }

    fn send_events(&self, stream: &RecordingStream) -> Result<(), RecordError> {
        if self.events.is_empty() {
            return Ok(());
        }
        let time = TimeColumn::new_duration_secs(TIMELINE, self.events.iter().map(|e| e.t));
        let cols = rerun::TextLog::update_fields()
            .with_many_text(self.events.iter().map(|e| e.text.as_str()))
            .with_many_level(self.events.iter().map(|e| e.level))
            .columns_of_unit_batches()?;
        stream.send_columns(self.path("events"), [time], cols)?;
        Ok(())
    }
}

/// The static part of a run's recording under `prefix`: the robot (its frames, meshes and
/// collision hulls), the run's place (with a `style`), the obstacles' parts and the scene
/// text. Returns the robot's frames and each obstacle's entity path.
fn log_static_scene(
    stream: &RecordingStream,
    spec: &RunSpec<'_>,
    prefix: &str,
    style: Option<&RunStyle>,
) -> Result<(RobotFrames, Vec<String>), RecordError> {
    let path = |rel: &str| entity(prefix, rel);
    let frames = RobotFrames::new(spec.model, spec.urdf, prefix)?;
    frames.log_static(stream, style.map(|s| s.color))?;
    hulls::log_collision_hulls(stream, spec.model, spec.mesh_collision, prefix, |l| {
        frames.frame_of(l)
    })?;
    if let Some(style) = style {
        log_run_place(stream, prefix, style)?;
    }
    let mut obstacle_paths = Vec::with_capacity(spec.obstacles.len());
    for o in spec.obstacles {
        let p = path(&o.entity());
        log_obstacle_parts(stream, &p, o)?;
        obstacle_paths.push(p);
    }
    let md = format!("```toml\n{}\n```\n", spec.scene_text.trim_end());
    stream.log_static(path("scene"), &rerun::TextDocument::from_markdown(md))?;
    Ok((frames, obstacle_paths))
}

/// The columns of the tool's actual and desired position in `layout`, if it has them all.
fn ee_columns(layout: &Trace) -> Option<[usize; 6]> {
    ["ee_x", "ee_y", "ee_z", "ee_xd", "ee_yd", "ee_zd"]
        .map(|c| layout.column_index(c))
        .iter()
        .copied()
        .collect::<Option<Vec<_>>>()
        .and_then(|v| <[usize; 6]>::try_from(v).ok())
}

impl Drop for RunRecorder {
    /// A run dropped without [`RunRecorder::finish`] (an error in the run loop) still sends
    /// its buffered snapshots and events, and its streamed steps, best effort; the time
    /// series of a trace need `finish`.
    fn drop(&mut self) {
        if let Some(stream) = self.stream.take() {
            if let Some(st) = &self.streamed {
                let _ = series::send(&stream, &st.pending, 0, &mut self.series);
            }
            let _ = self.send_snapshots(&stream);
            let _ = self.send_events(&stream);
        }
    }
}

/// The state of a run whose rows come one by one.
struct Streamed {
    /// Rows not sent yet (at most the chunk size).
    pending: Trace,
    path: ToolPath,
    /// The tool points of the last step (for the next snapshot).
    last_tool: Option<([f32; 3], [f32; 3])>,
}

impl Streamed {
    /// Rows buffered in `pending` (empty, of the run's layout), `expected` rows in all.
    fn new(pending: Trace, expected: usize) -> Self {
        Self {
            pending,
            path: ToolPath::new(expected),
            last_tool: None,
        }
    }

    fn push(&mut self, s: &StepRecord<'_>, ee_columns: Option<[usize; 6]>) {
        self.pending.push(s);
        if let (Some(c), Some(i)) = (ee_columns, self.pending.len().checked_sub(1)) {
            let p = tool_points(self.pending.row(i), c);
            self.path.push(p);
            self.last_tool = Some(p);
        }
    }
}

/// Colour of the actual tool point and path.
const TOOL_ACTUAL: [u8; 4] = [30, 120, 255, 255];
/// Colour of the desired tool point and path.
const TOOL_DESIRED: [u8; 4] = [40, 200, 80, 255];
/// Colour of contact points and force arrows.
const CONTACT: [u8; 4] = [230, 30, 30, 255];

/// The tool points' colours: `actual` (the run's colour in a comparison) and the desired one.
fn log_tool_styles(
    stream: &RecordingStream,
    prefix: &str,
    actual: [u8; 4],
) -> Result<(), RecordError> {
    for (rel, color) in [
        ("world/tool/actual", actual),
        ("world/tool/desired", TOOL_DESIRED),
    ] {
        stream.log_static(
            entity(prefix, rel),
            &rerun::Points3D::update_fields()
                .with_colors([color])
                .with_radii([0.01]),
        )?;
    }
    Ok(())
}

/// A comparison run's place in the 3-D view: its world offset (a static transform of
/// `P/world`, which moves the robot, obstacles, contacts and tool paths together) and its
/// name as a label above its base, in its colour.
fn log_run_place(
    stream: &RecordingStream,
    prefix: &str,
    style: &RunStyle,
) -> Result<(), RecordError> {
    let [x, y, z] = style.offset.map(|v| v as f32);
    stream.log_static(
        entity(prefix, "world"),
        &rerun::Transform3D::from_translation([x, y, z]),
    )?;
    stream.log_static(
        entity(prefix, "world/label"),
        &rerun::Points3D::new([[0.0, 0.0, style.label_height as f32]])
            .with_labels([prefix])
            .with_colors([style.color])
            .with_radii([0.015])
            .with_show_labels(true),
    )?;
    Ok(())
}

fn contact_points(points: Vec<[f32; 3]>) -> rerun::Points3D {
    let n = points.len();
    rerun::Points3D::new(points)
        .with_colors(std::iter::repeat_n(CONTACT, n))
        .with_radii(std::iter::repeat_n(0.012, n))
}

fn contact_arrows(origins: Vec<[f32; 3]>, vectors: Vec<[f32; 3]>) -> rerun::Arrows3D {
    let n = origins.len();
    rerun::Arrows3D::from_vectors(vectors)
        .with_origins(origins)
        .with_colors(std::iter::repeat_n(CONTACT, n))
}

/// The `stack: 1 tool, 2 elbow (0.40)` line of a [`EventKind::Stack`] event as a numbered
/// markdown list, highest level first.
pub fn stack_markdown(line: &str) -> String {
    let items = line.strip_prefix("stack: ").unwrap_or(line);
    let mut md = String::from("**Task stack** (level, task, activation while it changes)\n\n");
    for item in items.split(", ") {
        let (level, rest) = item.split_once(' ').unwrap_or(("", item));
        md.push_str(&format!("{level}. {rest}\n"));
    }
    md
}
