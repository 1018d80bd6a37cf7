//! Rerun recordings of runs: one recording stream (file, spawned viewer or remote viewer)
//! shared by one or more runs, each under its own entity prefix.
//!
//! Layout (timeline `sim_time`, seconds; `P/` is the run's prefix, empty for a single run):
//! - `P/world/robot/<urdf name>/visual_geometries/...`: the robot's link geometry, logged by
//!   Rerun's own URDF importer (`re_importer::UrdfTree`), attached to named transform frames
//!   `P/<link>`; `P/world/robot/joints/<joint>`: one `Transform3D` per URDF joint per
//!   snapshot (parent link frame → child link frame), computed from our body placements;
//!   `P/world/robot/joints/base`: the root link in the world.
//! - `P/world/obstacles/<name>`: obstacle geometry, placed by a `Transform3D` per snapshot.
//! - `P/world/contacts` (points) and `P/world/contacts/force` (arrows, [`FORCE_ARROW_SCALE`]).
//! - `P/world/tool/actual`, `P/world/tool/desired`: the tool point at each snapshot;
//!   `P/world/tool_path/actual`, `P/world/tool_path/desired`: the whole paths (static).
//! - `P/plots/<group>/<i>`: one `Scalars` per column of the [`Trace`] (see [`series_path`]), or
//!   `P/plots/<group>` holding the group's columns as named series ([`SeriesLayout`]).
//! - `P/events`: text log; `P/scene`: the scene file as a text document.
//!
//! Writing is cheap: snapshots, trace rows and events are buffered and sent column-wise
//! (`send_columns`, one chunk per entity): all at once at [`RunRecorder::finish`] for a
//! file, every [`LIVE_PERIOD`] of wall time for a viewer (so it follows the run as it goes).
//! Snapshots come at the rate the run loop calls [`RunRecorder::snapshot`] (the scene's 3-D
//! recording rate); the time series always hold every control step.

mod layout;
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
use crate::record::{Event, EventKind, Snapshot, Trace};

pub use robot::RobotFrames;
pub use series::{series_path, SeriesLayout};

/// Name of the one timeline of every recording.
pub const TIMELINE: &str = "sim_time";

/// Length of a contact-force arrow per newton (m/N).
pub const FORCE_ARROW_SCALE: f32 = 0.01;

/// How often a live recording sends what it buffered (wall time).
pub const LIVE_PERIOD: Duration = Duration::from_millis(100);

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
    #[error("flushing the recording: {0}")]
    Flush(String),
}

/// Geometry of an obstacle, centred on its body frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ObstacleShape {
    /// Capsule along the local z axis: cylinder part from `−half_height` to `half_height`.
    Capsule {
        /// Radius (m).
        radius: f64,
        /// Half the length of the cylindrical part (m).
        half_height: f64,
    },
    /// Sphere.
    Sphere {
        /// Radius (m).
        radius: f64,
    },
    /// Box.
    Box {
        /// Half side lengths (m).
        half_extents: Vector3<f64>,
    },
}

/// An obstacle as the recording shows it.
#[derive(Clone, Debug, PartialEq)]
pub struct Obstacle {
    /// Entity name under `world/obstacles/`.
    pub name: String,
    /// Geometry.
    pub shape: ObstacleShape,
    /// RGBA colour.
    pub color: [u8; 4],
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
    /// Expected number of snapshots (buffers are reserved for it; more is fine).
    pub snapshots: usize,
    /// One `Scalars` entity per trace column (design paths) or per group.
    pub series: SeriesLayout,
}

/// One recording stream, shareable by several runs.
pub struct Recorder {
    stream: Option<RecordingStream>,
    target: RecordTarget,
    /// Prefixes of the runs so far, and whether the viewer layout still has to be sent.
    runs: Mutex<(Vec<String>, bool)>,
    /// How often runs send what they buffered; `None`: once, when they finish.
    send_period: Option<Duration>,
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
            runs: Mutex::new((Vec::new(), false)),
            send_period,
        })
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

    /// Starts recording one run: logs the robot geometry, the obstacles and the scene text.
    /// Each run of a recording needs its own prefix (an error otherwise).
    pub fn run(&self, spec: &RunSpec<'_>) -> Result<RunRecorder, RecordError> {
        let Some(stream) = self.stream.clone() else {
            return Ok(RunRecorder::disabled());
        };
        let prefix = spec.prefix.trim_matches('/').to_string();
        {
            let mut runs = self.runs.lock().map_err(|_| RecordError::Poisoned)?;
            if runs.0.contains(&prefix) {
                return Err(RecordError::DuplicatePrefix(prefix));
            }
            runs.0.push(prefix);
            runs.1 = true;
        }
        if self.is_live() {
            self.send_layout()?;
        }
        RunRecorder::start(stream, self.send_period, spec)
    }

    /// Sends the viewer layout for the runs so far, if it changed.
    fn send_layout(&self) -> Result<(), RecordError> {
        let Some(stream) = &self.stream else {
            return Ok(());
        };
        let mut runs = self.runs.lock().map_err(|_| RecordError::Poisoned)?;
        if runs.1 {
            layout::send(stream, &runs.0)?;
            runs.1 = false;
        }
        Ok(())
    }

    /// Sends the viewer layout (one view per group, overlaying every run) and blocks until
    /// everything logged so far has been written or sent. Call it once all runs finished.
    pub fn flush(&self) -> Result<(), RecordError> {
        self.send_layout()?;
        match &self.stream {
            Some(s) => s
                .flush_blocking()
                .map_err(|e| RecordError::Flush(e.to_string())),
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
        EventKind::ContactStart | EventKind::ContactEnd => rerun::TextLogLevel::INFO,
        EventKind::SingularEnter(_) | EventKind::SingularLeave(_) | EventKind::Saturation(_) => {
            rerun::TextLogLevel::WARN
        }
        EventKind::Stopped => rerun::TextLogLevel::ERROR,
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
    /// Values per trace row this run expects (`Trace::width` for its joints and tasks).
    width: usize,
    buffer: SnapshotBuffer,
    events: Vec<LoggedEvent>,
    /// Trace rows already sent.
    rows_sent: usize,
    /// When buffered data was last sent.
    last_send: Instant,
    /// Scratch for one snapshot's joint transforms.
    scratch: Vec<([f32; 3], [f32; 4])>,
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
            width: 0,
            buffer: SnapshotBuffer::default(),
            events: Vec::new(),
            rows_sent: 0,
            last_send: Instant::now(),
            scratch: Vec::new(),
        }
    }

    fn start(
        stream: RecordingStream,
        send_period: Option<Duration>,
        spec: &RunSpec<'_>,
    ) -> Result<Self, RecordError> {
        let prefix = spec.prefix.trim_matches('/').to_string();
        let path = |rel: &str| entity(&prefix, rel);
        let frames = RobotFrames::new(spec.model, spec.urdf, &prefix)?;
        frames.log_static(&stream)?;

        let mut obstacle_paths = Vec::with_capacity(spec.obstacles.len());
        for o in spec.obstacles {
            let p = path(&format!("world/obstacles/{}", o.name));
            log_obstacle_shape(&stream, &p, o)?;
            obstacle_paths.push(p);
        }

        let md = format!("```toml\n{}\n```\n", spec.scene_text.trim_end());
        stream.log_static(path("scene"), &rerun::TextDocument::from_markdown(md))?;

        let layout = Trace::new(spec.model.nv(), spec.tasks, 0);
        let series = series::layout(&layout, &prefix, spec.series);
        series::log_styles(&stream, &series, &layout, &prefix)?;
        let ee_columns = ["ee_x", "ee_y", "ee_z", "ee_xd", "ee_yd", "ee_zd"]
            .map(|c| layout.column_index(c))
            .iter()
            .copied()
            .collect::<Option<Vec<_>>>()
            .and_then(|v| <[usize; 6]>::try_from(v).ok());
        log_tool_styles(&stream, &prefix)?;

        // Sending periodically: room for the snapshots of one period (more is fine).
        let n_snap = match send_period {
            Some(_) => spec.snapshots.min(256),
            None => spec.snapshots,
        };
        let n_j = frames.len();
        let buffer = SnapshotBuffer {
            t: Vec::with_capacity(n_snap),
            joints: Vec::with_capacity(n_snap * n_j),
            obstacles: Vec::with_capacity(n_snap * spec.obstacles.len()),
            contact_points: Vec::with_capacity(n_snap),
            contact_arrows: Vec::with_capacity(n_snap),
            contact_counts: Vec::with_capacity(n_snap),
            tool: Vec::with_capacity(n_snap),
        };
        Ok(Self {
            stream: Some(stream),
            send_period,
            prefix,
            frames: Some(frames),
            obstacle_paths,
            series,
            ee_columns,
            width: layout.width(),
            buffer,
            events: Vec::with_capacity(64),
            rows_sent: 0,
            last_send: Instant::now(),
            scratch: Vec::with_capacity(n_j),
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
    /// point). Buffered (no allocation within the reserved capacity: `RunSpec::snapshots` for
    /// a file). Live (or with a send period), every [`LIVE_PERIOD`] of wall time the snapshots and trace rows
    /// buffered since the last send are sent, so the viewer follows the run at full rate.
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
        let tool = match (self.ee_columns, trace.len().checked_sub(1)) {
            (Some(c), Some(last)) => {
                let r = trace.row(last);
                Some((
                    [r[c[0]] as f32, r[c[1]] as f32, r[c[2]] as f32],
                    [r[c[3]] as f32, r[c[4]] as f32, r[c[5]] as f32],
                ))
            }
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
        b.tool.push(tool.unwrap_or(([f32::NAN; 3], [f32::NAN; 3])));
        if self
            .send_period
            .is_some_and(|p| self.last_send.elapsed() >= p)
        {
            self.send_pending(trace)?;
        }
        Ok(())
    }

    /// The trace must have the layout this run was started with.
    fn check_trace(&self, t: f64, trace: &Trace) -> Result<(), RecordError> {
        if trace.width() == self.width {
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

    /// Sends what was buffered since the last send: trace rows, snapshots, events.
    fn send_pending(&mut self, trace: &Trace) -> Result<(), RecordError> {
        let Some(stream) = &self.stream else {
            return Ok(());
        };
        let from = self.rows_sent.min(trace.len());
        series::send(stream, trace, from, &self.series)?;
        self.rows_sent = trace.len();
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
            text: e.text.clone(),
            level: event_level(&e.kind),
        });
        Ok(())
    }

    /// Sends what is still buffered (the time series of `trace`, every step, one
    /// `send_columns` per entity; snapshots; events) and the desired and actual tool paths.
    /// Call it also when a run stops early, with the trace so far.
    pub fn finish(mut self, trace: &Trace) -> Result<(), RecordError> {
        if self.stream.is_none() {
            return Ok(());
        }
        let t_end = trace.len().checked_sub(1).map_or(0.0, |i| trace.row(i)[0]);
        self.check_trace(t_end, trace)?;
        self.send_pending(trace)?;
        if let Some(stream) = self.stream.take() {
            self.send_tool_paths(&stream, trace)?;
        }
        Ok(())
    }

    fn send_tool_paths(&self, stream: &RecordingStream, trace: &Trace) -> Result<(), RecordError> {
        let Some(c) = self.ee_columns else {
            return Ok(());
        };
        if trace.is_empty() {
            return Ok(());
        }
        // At most ~5000 vertices per path: enough to look smooth, small to draw.
        let step = trace.len().div_ceil(5000).max(1);
        let rows = (0..trace.len()).step_by(step).chain([trace.len() - 1]);
        let mut actual = Vec::new();
        let mut desired = Vec::new();
        for i in rows {
            let r = trace.row(i);
            actual.push([r[c[0]] as f32, r[c[1]] as f32, r[c[2]] as f32]);
            desired.push([r[c[3]] as f32, r[c[4]] as f32, r[c[5]] as f32]);
        }
        stream.log_static(
            self.path("world/tool_path/actual"),
            &rerun::LineStrips3D::new([actual])
                .with_colors([TOOL_ACTUAL])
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
    /// its buffered snapshots and events, best effort; its time series need `finish`.
    fn drop(&mut self) {
        if let Some(stream) = self.stream.take() {
            let _ = self.send_snapshots(&stream);
            let _ = self.send_events(&stream);
        }
    }
}

/// Colour of the actual tool point and path.
const TOOL_ACTUAL: [u8; 4] = [30, 120, 255, 255];
/// Colour of the desired tool point and path.
const TOOL_DESIRED: [u8; 4] = [40, 200, 80, 255];
/// Colour of contact points and force arrows.
const CONTACT: [u8; 4] = [230, 30, 30, 255];

fn log_tool_styles(stream: &RecordingStream, prefix: &str) -> Result<(), RecordError> {
    for (rel, color) in [
        ("world/tool/actual", TOOL_ACTUAL),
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

fn log_obstacle_shape(
    stream: &RecordingStream,
    path: &str,
    o: &Obstacle,
) -> Result<(), RecordError> {
    let fill = rerun::FillMode::Solid;
    match o.shape {
        ObstacleShape::Capsule {
            radius,
            half_height,
        } => stream.log_static(
            path,
            &rerun::Capsules3D::from_lengths_and_radii([2.0 * half_height as f32], [radius as f32])
                .with_translations([[0.0, 0.0, -half_height as f32]])
                .with_colors([o.color])
                .with_fill_mode(fill),
        )?,
        ObstacleShape::Sphere { radius } => stream.log_static(
            path,
            &rerun::Ellipsoids3D::from_radii([radius as f32])
                .with_colors([o.color])
                .with_fill_mode(fill),
        )?,
        ObstacleShape::Box { half_extents } => stream.log_static(
            path,
            &rerun::Boxes3D::from_half_sizes([v3(&half_extents)])
                .with_colors([o.color])
                .with_fill_mode(fill),
        )?,
    }
    Ok(())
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
