//! Rerun recordings of runs: one recording stream (file, spawned viewer or remote viewer)
//! shared by one or more runs, each under its own entity prefix.
//!
//! Layout (timeline `sim_time`, seconds; `P/` is the run's prefix, empty for a single run):
//! - `P/world/robot/<urdf name>/visual_geometries/...`: the robot's link geometry, logged by
//!   Rerun's own URDF importer (`re_importer::UrdfTree`), attached to named transform frames
//!   `P/<link>`; `P/world/robot/joints/<joint>`: one `Transform3D` per URDF joint per
//!   snapshot (parent link frame → child link frame), computed from our body placements;
//!   `P/world/robot/joints/base`: the root link in the world.
//! - `P/world/obstacles/<name>`: the obstacle's frame, a `Transform3D` per snapshot (the
//!   engine's body pose); `P/world/obstacles/<name>/<part>`: each part of the engine's
//!   obstacle spec, its static placement in that frame and its shape ([`Obstacle`]).
//! - `P/world/contacts` (points) and `P/world/contacts/force` (arrows, [`FORCE_ARROW_SCALE`]).
//! - `P/world/tool/actual`, `P/world/tool/desired`: the tool point at each snapshot;
//!   `P/world/tool_path/actual`, `P/world/tool_path/desired`: the whole paths (static).
//! - `P/plots/<group>/<i>`: one `Scalars` per column of the [`Trace`] (see [`series_path`]), or
//!   `P/plots/<group>` holding the group's columns as named series ([`SeriesLayout`]).
//! - `P/events`: text log; `P/scene`: the scene file as a text document.
//!
//! Writing is cheap: snapshots, trace rows and events are buffered and sent column-wise
//! (`send_columns`, one chunk per entity): every [`CHUNK_ROWS`] control steps for a file
//! ([`RunRecorder::with_chunk_rows`]),
//! and every [`LIVE_PERIOD`] of wall time for a viewer (so it follows the run as it goes);
//! the rest at [`RunRecorder::finish`]. Snapshots come at the rate the run loop calls
//! [`RunRecorder::snapshot`] (the scene's 3-D recording rate); the time series always hold
//! every control step.
//!
//! The rows come either from the run's whole [`Trace`] (given to `snapshot` and `finish`),
//! or one by one, [`RunRecorder::step`] after [`RunRecorder::streaming`]: then the recorder
//! holds at most [`CHUNK_ROWS`] rows and about [`TOOL_PATH_VERTICES`] tool-path vertices, so
//! its memory does not grow with the run. Both give the same entities and rows. (The Rerun
//! SDK itself keeps an index entry per chunk written to a file, for the `.rrd` footer, until
//! the file closes: about 2 kB per chunk, one chunk per entity per send — see
//! [`CHUNK_ROWS`].) A file is written by the SDK on its own thread; before each send the
//! recorder waits until the previous one is written, so sends cannot pile up in memory when
//! the writer is slower than the run.

mod clearance;
mod hulls;
mod layout;
mod obstacles;
mod robot;
mod series;

use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use nalgebra::Vector3;
use rerun::log::TimeColumn;
use rerun::{RecordingStream, RecordingStreamBuilder};
use thiserror::Error;

use crate::model::RobotModel;
use crate::record::{Event, EventKind, Snapshot, StepRecord, Trace};

pub use clearance::clearance_markdown;
pub use layout::{blueprint, run_color, CompareView, RunView, COMPARISON};
use obstacles::log_obstacle_parts;
pub use obstacles::Obstacle;
pub use robot::RobotFrames;
pub use series::{series_path, SeriesLayout};

/// Name of the one timeline of every recording.
pub const TIMELINE: &str = "sim_time";

/// Length of a contact-force arrow per newton (m/N).
pub const FORCE_ARROW_SCALE: f32 = 0.01;

/// How often a live recording sends what it buffered (wall time).
pub const LIVE_PERIOD: Duration = Duration::from_millis(100);

/// Control steps buffered at most before they are sent to a file, with the snapshots and
/// events of the same interval: 16.4 s at 1 kHz, 7.7 MB for 7 joints and 3 tasks. Each send
/// is one chunk per entity (about 75 for the LWR), and the SDK keeps about 2 kB of footer
/// index per chunk until the file closes (150 kB per send, 5.5 MB for 10 minutes at 1 kHz):
/// larger chunks hold more rows, smaller ones grow the index faster.
pub const CHUNK_ROWS: usize = 16_384;

/// Vertices of the static tool paths (`world/tool_path/*`), about: every `⌈N/5000⌉`-th of
/// the `N` control steps, and the last.
pub const TOOL_PATH_VERTICES: usize = 5000;

/// Default address of a viewer to connect to (`--connect` without an address).
pub const DEFAULT_CONNECT: &str = "127.0.0.1:9876";

/// Where a recording goes.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum RecordTarget {
    /// Write an `.rrd` file (parent directories are created).
    File(PathBuf),
    /// Start a viewer (`rerun` from `$PATH`) bound to 127.0.0.1 and stream to it.
    Spawn,
    /// Stream to a running viewer: `host:port` or a full `rerun+http://host:port/proxy` URL.
    Connect(String),
    /// Record nothing.
    None,
}

/// What can go wrong while recording.
#[derive(Debug, Error)]
pub enum RecordError {
    /// The Rerun SDK refused (sink, spawn, connection, chunk).
    #[error("rerun: {0}")]
    Rerun(#[from] rerun::RecordingStreamError),
    /// Data could not be serialized to Arrow.
    #[error("rerun serialization: {0}")]
    Serialization(#[from] rerun::SerializationError),
    /// The recording file's directory could not be created.
    #[error("cannot create {path}: {source}")]
    Io {
        /// The directory.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// The URDF could not be imported or does not match the model.
    #[error("URDF {path}: {message}")]
    Urdf {
        /// The URDF file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A snapshot does not match the run it is given to.
    #[error("snapshot at t = {t} s: {message}")]
    Snapshot {
        /// Its time.
        t: f64,
        /// What is wrong.
        message: String,
    },
    /// The application id is not valid.
    #[error("application id: {0}")]
    AppId(String),
    /// Two runs of one recording were given the same prefix.
    #[error("two runs under the same entity prefix {0:?}")]
    DuplicatePrefix(String),
    /// A thread panicked while holding the recorder's lock.
    #[error("recorder lock poisoned")]
    Poisoned,
    /// Flushing the stream before exit failed.
    #[error("flushing the recording")]
    Flush(#[source] rerun::sink::SinkFlushError),
}

/// The static content of one run.
#[derive(Clone, Copy, Debug)]
pub struct RunSpec<'a> {
    /// Entity prefix (`""` for a single run, a short name per run in a comparison).
    pub prefix: &'a str,
    /// The robot model (the same URDF as `urdf`).
    pub model: &'a RobotModel,
    /// The URDF file the model was loaded from (imported by Rerun for the link geometry).
    pub urdf: &'a Path,
    /// The scene file text (shown as a document).
    pub scene_text: &'a str,
    /// Obstacles, in the order of [`Snapshot::obstacles`].
    pub obstacles: &'a [Obstacle],
    /// Number of tasks in the trace (as in `Trace::new`).
    pub tasks: usize,
    /// Whether the trace holds the measured state (`Trace::with_measured`: a run with
    /// `[sensing]`), recorded as `plots/q_meas/i`, `plots/qd_meas/i`.
    pub measured: bool,
    /// The trace's extra columns (as in `Trace::with_columns`; empty for none).
    pub extra_columns: &'a [String],
    /// Whether the trace has the columns of the controller's bounds
    /// ([`Trace::with_limits`]).
    pub limits: bool,
    /// Expected number of snapshots (buffers are reserved for it; more is fine).
    pub snapshots: usize,
    /// One `Scalars` entity per trace column (design paths) or per group.
    pub series: SeriesLayout,
    /// The engine's collider of each collision mesh (logged under
    /// `world/robot/collision_hulls`, hidden in the layout).
    pub mesh_collision: crate::sim::MeshCollision,
}

/// One recording stream, shareable by several runs.
pub struct Recorder {
    stream: Option<RecordingStream>,
    target: RecordTarget,
    /// The runs announced or started, in order (the order gives each its colour and place).
    runs: Mutex<Runs>,
    /// How often runs send what they buffered; `None`: once, when they finish.
    send_period: Option<Duration>,
    /// How a comparison places its runs in the 3-D view.
    view: CompareView,
}

/// The runs of a recording, as the layout needs them.
#[derive(Default)]
struct Runs {
    /// Every run announced or started, in order.
    views: Vec<RunView>,
    /// Whether each of them has started (a prefix records one run).
    started: Vec<bool>,
    /// Whether the layout changed since it was last sent.
    changed: bool,
}

impl Runs {
    /// Registers `view` (if new); returns its index.
    fn register(&mut self, view: RunView) -> usize {
        match self.views.iter().position(|v| v.prefix == view.prefix) {
            Some(i) => i,
            None => {
                self.views.push(view);
                self.started.push(false);
                self.changed = true;
                self.views.len() - 1
            }
        }
    }
}

/// What a run of a comparison looks like: its colour in every view and its place in 3-D.
#[derive(Clone, Debug)]
struct RunStyle {
    color: [u8; 4],
    offset: [f64; 3],
    /// Height of the name label above the base (m), staggered when runs overlap.
    label_height: f64,
}

impl Recorder {
    /// Opens the recording `app_id` on `target`.
    pub fn new(target: RecordTarget, app_id: &str) -> Result<Self, RecordError> {
        let builder = RecordingStreamBuilder::new(
            rerun::ApplicationId::try_new(app_id).map_err(|e| RecordError::AppId(e.to_string()))?,
        );
        let stream = match &target {
            RecordTarget::None => None,
            RecordTarget::File(path) => {
                if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
                    std::fs::create_dir_all(dir).map_err(|source| RecordError::Io {
                        path: dir.to_path_buf(),
                        source,
                    })?;
                }
                Some(builder.save(path)?)
            }
            RecordTarget::Spawn => {
                let opts = rerun::SpawnOptions {
                    extra_args: vec!["--bind".into(), "127.0.0.1".into()],
                    wait_for_bind: true,
                    ..Default::default()
                };
                Some(builder.spawn_opts(&opts)?)
            }
            RecordTarget::Connect(addr) => Some(builder.connect_grpc_opts(connect_url(addr))?),
        };
        if let Some(s) = &stream {
            s.set_log_time_enabled(false);
            s.set_log_tick_enabled(false);
        }
        let send_period = match target {
            RecordTarget::Spawn | RecordTarget::Connect(_) => Some(LIVE_PERIOD),
            RecordTarget::File(_) | RecordTarget::None => None,
        };
        Ok(Self {
            stream,
            target,
            runs: Mutex::new(Runs::default()),
            send_period,
            view: CompareView::default(),
        })
    }

    /// Places the runs of a comparison side by side or overlaid (default: side by side).
    pub fn with_compare_view(mut self, view: CompareView) -> Self {
        self.view = view;
        self
    }

    /// Sets how often runs send what they buffered (wall time; `None`: once, when a run
    /// finishes). Defaults: [`LIVE_PERIOD`] for a viewer, `None` for a file.
    pub fn with_send_period(mut self, period: Option<Duration>) -> Self {
        self.send_period = period;
        self
    }

    /// Where this recording goes.
    pub fn target(&self) -> &RecordTarget {
        &self.target
    }

    /// Whether data goes to a viewer as it is logged (spawn, connect).
    pub fn is_live(&self) -> bool {
        matches!(self.target, RecordTarget::Spawn | RecordTarget::Connect(_))
    }

    /// The shell command that opens the recording, for a file target.
    pub fn open_command(&self) -> Option<String> {
        match &self.target {
            RecordTarget::File(p) => Some(format!("rerun {}", p.display())),
            _ => None,
        }
    }

    /// Announces the runs this recording will hold, before any of them starts, and sends the
    /// viewer layout for all of them now, ahead of their data: a viewer opening the file then
    /// finds the layout before the data (one that meets the data first builds an automatic
    /// layout of its own). Runs started without being announced are added to the layout
    /// when they start.
    pub fn announce(&self, specs: &[RunSpec<'_>]) -> Result<(), RecordError> {
        {
            let mut runs = self.runs.lock().map_err(|_| RecordError::Poisoned)?;
            for spec in specs {
                runs.register(run_view(spec));
            }
        }
        self.send_layout()
    }

    /// Starts recording one run: logs the robot geometry, the obstacles and the scene text.
    /// Each run of a recording needs its own prefix (an error otherwise). A run with a prefix
    /// is one of a comparison: it gets its colour in every view and its place in the 3-D
    /// view (its index among the runs, [`Recorder::with_compare_view`]).
    pub fn run(&self, spec: &RunSpec<'_>) -> Result<RunRecorder, RecordError> {
        let Some(stream) = self.stream.clone() else {
            return Ok(RunRecorder::disabled());
        };
        let view = run_view(spec);
        let index = {
            let mut runs = self.runs.lock().map_err(|_| RecordError::Poisoned)?;
            let i = runs.register(view.clone());
            if runs.started[i] {
                return Err(RecordError::DuplicatePrefix(view.prefix));
            }
            runs.started[i] = true;
            i
        };
        self.send_layout()?;
        let style = (!view.prefix.is_empty()).then(|| RunStyle {
            color: layout::run_color(index),
            offset: self.view.offset(index),
            label_height: match self.view {
                CompareView::Overlay => 1.3 + 0.08 * index as f64,
                CompareView::SideBySide { .. } => 1.3,
            },
        });
        RunRecorder::start(stream, self.send_period, spec, style)
    }

    /// Logs a document at the root of the recording (e.g. a comparison's summary table,
    /// [`COMPARISON`]), as Markdown.
    pub fn document(&self, rel: &str, markdown: &str) -> Result<(), RecordError> {
        if let Some(stream) = &self.stream {
            stream.log_static(rel, &rerun::TextDocument::from_markdown(markdown))?;
        }
        Ok(())
    }

    /// Sends the viewer layout for the runs so far, if it changed.
    fn send_layout(&self) -> Result<(), RecordError> {
        let Some(stream) = &self.stream else {
            return Ok(());
        };
        let mut runs = self.runs.lock().map_err(|_| RecordError::Poisoned)?;
        if runs.changed {
            layout::send(stream, &runs.views)?;
            runs.changed = false;
        }
        Ok(())
    }

    /// Sends the viewer layout (one view per group, overlaying every run) and blocks until
    /// everything logged so far has been written or sent. Call it once all runs finished.
    pub fn flush(&self) -> Result<(), RecordError> {
        self.send_layout()?;
        match &self.stream {
            Some(s) => s.flush_blocking().map_err(RecordError::Flush),
            None => Ok(()),
        }
    }
}

impl Drop for Recorder {
    fn drop(&mut self) {
        // Best effort: an explicit `flush` reports errors.
        let _ = self.flush();
    }
}

/// What the layout needs of a run.
fn run_view(spec: &RunSpec<'_>) -> RunView {
    RunView {
        prefix: spec.prefix.trim_matches('/').to_string(),
        joints: spec.model.nv(),
        tasks: spec.tasks,
        series: spec.series,
        hulls: hulls::has_hulls(spec.model),
    }
}

/// `host:port` or a URL → the gRPC proxy URL of a viewer.
fn connect_url(addr: &str) -> String {
    let addr = addr.trim();
    if addr.is_empty() {
        format!("rerun+http://{DEFAULT_CONNECT}/proxy")
    } else if addr.contains("://") {
        addr.to_string()
    } else {
        format!("rerun+http://{addr}/proxy")
    }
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
        | EventKind::LimitLeave(_) => rerun::TextLogLevel::INFO,
        EventKind::StopHit(_) => rerun::TextLogLevel::WARN,
        EventKind::SingularEnter(_)
        | EventKind::SingularLeave(_)
        | EventKind::Saturation(_)
        | EventKind::Warning => rerun::TextLogLevel::WARN,
        EventKind::Stopped => rerun::TextLogLevel::ERROR,
        EventKind::LimitExceeded(_) => rerun::TextLogLevel::WARN,
    }
}

/// Buffered 3-D data since the last send, one entry per snapshot.
#[derive(Default)]
struct SnapshotBuffer {
    t: Vec<f64>,
    /// Per snapshot, one transform per animated joint (translation, quaternion xyzw).
    joints: Vec<([f32; 3], [f32; 4])>,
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
    scratch: Vec<([f32; 3], [f32; 4])>,
    /// Colour of the actual tool point and path (the run's colour in a comparison).
    tool_color: [u8; 4],
    /// Put before each event's text: `[prefix] ` in a comparison, so the shared events log
    /// names the run of each entry.
    event_prefix: String,
}

impl RunRecorder {
    fn disabled() -> Self {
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
            tool_color: TOOL_ACTUAL,
            event_prefix: String::new(),
        }
    }

    fn start(
        stream: RecordingStream,
        send_period: Option<Duration>,
        spec: &RunSpec<'_>,
        style: Option<RunStyle>,
    ) -> Result<Self, RecordError> {
        let prefix = spec.prefix.trim_matches('/').to_string();
        let path = |rel: &str| entity(&prefix, rel);
        let color = style.as_ref().map(|s| s.color);
        let frames = RobotFrames::new(spec.model, spec.urdf, &prefix)?;
        frames.log_static(&stream, color)?;
        hulls::log_collision_hulls(&stream, spec.model, spec.mesh_collision, &prefix, |l| {
            frames.frame_of(l)
        })?;
        if let Some(style) = &style {
            log_run_place(&stream, &prefix, style)?;
        }

        let mut obstacle_paths = Vec::with_capacity(spec.obstacles.len());
        for o in spec.obstacles {
            let p = path(&o.entity());
            log_obstacle_parts(&stream, &p, o)?;
            obstacle_paths.push(p);
        }

        let md = format!("```toml\n{}\n```\n", spec.scene_text.trim_end());
        stream.log_static(path("scene"), &rerun::TextDocument::from_markdown(md))?;

        let layout = Trace::with_limits(spec.model.nv(), spec.tasks, 0, spec.limits)
            .with_extra(spec.extra_columns);
        let layout = match spec.measured {
            true => layout.with_measured(),
            false => layout,
        };
        let series = series::layout(&layout, &prefix, spec.series);
        series::log_styles(&stream, &series, &layout, &prefix, color)?;
        let ee_columns = ["ee_x", "ee_y", "ee_z", "ee_xd", "ee_yd", "ee_zd"]
            .map(|c| layout.column_index(c))
            .iter()
            .copied()
            .collect::<Option<Vec<_>>>()
            .and_then(|v| <[usize; 6]>::try_from(v).ok());
        let tool_color = color.unwrap_or(TOOL_ACTUAL);
        log_tool_styles(&stream, &prefix, tool_color)?;

        // Room for the snapshots of one send (more is fine).
        let n_snap = spec.snapshots.min(1024);
        let n_j = frames.len();
        let buffer = SnapshotBuffer {
            t: Vec::with_capacity(n_snap),
            joints: Vec::with_capacity(n_snap * n_j),
            obstacles: Vec::with_capacity(n_snap * spec.obstacles.len()),
            contact_points: Vec::with_capacity(n_snap),
            contact_arrows: Vec::with_capacity(n_snap),
            contact_counts: Vec::with_capacity(n_snap),
            clearance_strips: Vec::with_capacity(n_snap * spec.extra_columns.len()),
            clearance_colors: Vec::with_capacity(n_snap * spec.extra_columns.len()),
            clearance_radii: Vec::with_capacity(n_snap * spec.extra_columns.len()),
            clearance_counts: Vec::with_capacity(n_snap),
            tool: Vec::with_capacity(n_snap),
        };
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
            tool_color,
            event_prefix: if prefix.is_empty() {
                String::new()
            } else {
                format!("[{prefix}] ")
            },
            prefix,
        })
    }

    /// Whether anything is recorded.
    pub fn is_enabled(&self) -> bool {
        self.stream.is_some()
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
        let Some(stream) = &self.stream else {
            return Ok(());
        };
        if self.send_period.is_none() && self.sends > 0 {
            // Back-pressure for a file: the SDK writes on its own thread from an unbounded
            // queue; wait until the previous send is written (it usually is: it left one
            // chunk of steps ago) so that a slow disk or a busy machine cannot pile up sends.
            stream.flush_blocking().map_err(RecordError::Flush)?;
        }
        self.sends += 1;
        match (self.streamed.as_deref_mut(), trace) {
            (Some(st), _) => {
                series::send(stream, &st.pending, 0, &self.series)?;
                st.pending.clear();
            }
            (None, Some(trace)) => {
                let from = self.rows_sent.min(trace.len());
                series::send(stream, trace, from, &self.series)?;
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

    fn send_snapshots(&self, stream: &RecordingStream) -> Result<(), RecordError> {
        let b = &self.buffer;
        if b.t.is_empty() {
            return Ok(());
        }
        let time = || TimeColumn::new_duration_secs(TIMELINE, b.t.iter().copied());
        if let Some(frames) = &self.frames {
            frames.send_joint_columns(stream, &b.t, &b.joints)?;
        }
        let n_o = self.obstacle_paths.len();
        for (k, p) in self.obstacle_paths.iter().enumerate() {
            let (t, q): (Vec<_>, Vec<_>) = b.obstacles.iter().skip(k).step_by(n_o).copied().unzip();
            let cols = rerun::Transform3D::update_fields()
                .with_many_translation(t)
                .with_many_quaternion(q.into_iter().map(rerun::Quaternion::from_xyzw))
                .columns_of_unit_batches()?;
            stream.send_columns(p.as_str(), [time()], cols)?;
        }
        let counts = b.contact_counts.iter().copied();
        stream.send_columns(
            self.path("world/contacts"),
            [time()],
            contact_points(b.contact_points.clone()).columns(counts.clone())?,
        )?;
        stream.send_columns(
            self.path("world/contacts/force"),
            [time()],
            contact_arrows(b.contact_points.clone(), b.contact_arrows.clone()).columns(counts)?,
        )?;
        if !b.clearance_strips.is_empty() {
            let counts = b.clearance_counts.iter().copied();
            let s = clearance::strips(&b.clearance_strips, &b.clearance_colors, &b.clearance_radii);
            stream.send_columns(self.path("world/clearance"), [time()], s.columns(counts)?)?;
        }
        let (a, d): (Vec<_>, Vec<_>) = b.tool.iter().copied().unzip();
        stream.send_columns(
            self.path("world/tool/actual"),
            [time()],
            rerun::Points3D::new(a).columns_of_unit_batches()?,
        )?;
        stream.send_columns(
            self.path("world/tool/desired"),
            [time()],
            rerun::Points3D::new(d).columns_of_unit_batches()?,
        )?;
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

impl Drop for RunRecorder {
    /// A run dropped without [`RunRecorder::finish`] (an error in the run loop) still sends
    /// its buffered snapshots and events, and its streamed steps, best effort; the time
    /// series of a trace need `finish`.
    fn drop(&mut self) {
        if let Some(stream) = self.stream.take() {
            if let Some(st) = &self.streamed {
                let _ = series::send(&stream, &st.pending, 0, &self.series);
            }
            let _ = self.send_snapshots(&stream);
            let _ = self.send_events(&stream);
        }
    }
}

/// The tool paths of a whole trace: every `⌈N/TOOL_PATH_VERTICES⌉`-th row and the last.
fn trace_tool_paths(trace: &Trace, c: [usize; 6]) -> (Vec<[f32; 3]>, Vec<[f32; 3]>) {
    let mut path = ToolPath::new(trace.len());
    for i in 0..trace.len() {
        let r = trace.row(i);
        path.push(tool_points(r, c));
    }
    path.finish()
}

/// The actual and desired tool points of a trace row.
fn tool_points(r: &[f64], c: [usize; 6]) -> ([f32; 3], [f32; 3]) {
    (
        [r[c[0]] as f32, r[c[1]] as f32, r[c[2]] as f32],
        [r[c[3]] as f32, r[c[4]] as f32, r[c[5]] as f32],
    )
}

/// The decimated tool paths, built step by step: rows `0, s, 2s, …` and the last, with
/// `s = ⌈expected/TOOL_PATH_VERTICES⌉` (so `expected` rows give exactly the vertices of the
/// whole trace). More rows than expected double `s` whenever the vertices reach twice
/// [`TOOL_PATH_VERTICES`], dropping every other vertex: bounded memory.
struct ToolPath {
    stride: usize,
    rows: usize,
    actual: Vec<[f32; 3]>,
    desired: Vec<[f32; 3]>,
    last: Option<([f32; 3], [f32; 3])>,
}

impl ToolPath {
    fn new(expected: usize) -> Self {
        let stride = expected.div_ceil(TOOL_PATH_VERTICES).max(1);
        let cap = expected.div_ceil(stride).min(2 * TOOL_PATH_VERTICES) + 1;
        Self {
            stride,
            rows: 0,
            actual: Vec::with_capacity(cap),
            desired: Vec::with_capacity(cap),
            last: None,
        }
    }

    fn push(&mut self, (a, d): ([f32; 3], [f32; 3])) {
        if self.rows.is_multiple_of(self.stride) {
            if self.actual.len() >= 2 * TOOL_PATH_VERTICES {
                // Keep rows 0, 2s, 4s, …: the path of stride 2s.
                let keep = |v: &mut Vec<[f32; 3]>| {
                    let mut i = 0;
                    v.retain(|_| {
                        i += 1;
                        (i - 1) % 2 == 0
                    });
                };
                keep(&mut self.actual);
                keep(&mut self.desired);
                self.stride *= 2;
            }
            if self.rows.is_multiple_of(self.stride) {
                self.actual.push(a);
                self.desired.push(d);
            }
        }
        self.rows += 1;
        self.last = Some((a, d));
    }

    fn finish(mut self) -> (Vec<[f32; 3]>, Vec<[f32; 3]>) {
        if let Some((a, d)) = self.last {
            self.actual.push(a);
            self.desired.push(d);
        }
        (self.actual, self.desired)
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

/// `prefix/rel`, or `rel` without a prefix.
fn entity(prefix: &str, rel: &str) -> String {
    if prefix.is_empty() {
        rel.to_string()
    } else {
        format!("{prefix}/{rel}")
    }
}

fn v3(v: &Vector3<f64>) -> [f32; 3] {
    [v.x as f32, v.y as f32, v.z as f32]
}

/// Translation and quaternion (x, y, z, w) of a placement, in f32.
fn iso_parts(iso: &nalgebra::Isometry3<f64>) -> ([f32; 3], [f32; 4]) {
    let q = iso.rotation.quaternion();
    (
        v3(&iso.translation.vector),
        [q.i as f32, q.j as f32, q.k as f32, q.w as f32],
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn point(i: usize) -> ([f32; 3], [f32; 3]) {
        let x = i as f32;
        ([x, 0.0, 0.0], [x, 1.0, 0.0])
    }

    /// The rows the whole-trace decimation keeps: every `⌈N/5000⌉`-th and the last.
    fn whole(len: usize) -> Vec<f32> {
        let step = len.div_ceil(TOOL_PATH_VERTICES).max(1);
        (0..len)
            .step_by(step)
            .chain([len - 1])
            .map(|i| i as f32)
            .collect()
    }

    #[test]
    fn the_streamed_tool_path_is_the_whole_traces_when_the_length_is_known() {
        for len in [1, 2, 4999, 5000, 5001, 12_345, 600_000] {
            let mut p = ToolPath::new(len);
            (0..len).for_each(|i| p.push(point(i)));
            let (a, d) = p.finish();
            let xs: Vec<f32> = a.iter().map(|v| v[0]).collect();
            assert_eq!(xs, whole(len), "{len} rows");
            assert!(d.iter().all(|v| v[1] == 1.0));
        }
    }

    #[test]
    fn the_streamed_tool_path_stays_bounded_when_the_length_is_unknown() {
        for (expected, len) in [(0, 600_000), (1000, 100_000), (0, 3)] {
            let mut p = ToolPath::new(expected);
            (0..len).for_each(|i| p.push(point(i)));
            let (a, _) = p.finish();
            assert!(a.len() <= 2 * TOOL_PATH_VERTICES + 1, "{}", a.len());
            // Evenly spaced from row 0, and the last row.
            let xs: Vec<f32> = a.iter().map(|v| v[0]).collect();
            assert_eq!(xs[0], 0.0);
            assert_eq!(*xs.last().unwrap(), (len - 1) as f32);
            if xs.len() > 3 {
                let s = xs[1] - xs[0];
                assert!(xs[..xs.len() - 1].windows(2).all(|w| w[1] - w[0] == s));
            }
        }
    }
}
