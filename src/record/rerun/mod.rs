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
//! - `P/plots/<group>`: one `Scalars` entity per quantity (`plots/q`, `plots/tau`, …),
//!   holding one named series per column of the [`Trace`] (`q1` … `q7`), in `f32`
//!   ([`SeriesLayout::PerGroup`], [`group_of`] the [`series_path`] of each column); or
//!   `P/plots/<group>/<i>`, one entity per column ([`SeriesLayout::PerColumn`]).
//! - `P/events`: text log; `P/scene`: the scene file as a text document.
//!
//! Rows inside a run of equal rows of an entity (a series that holds still, a joint or an
//! obstacle at rest) are left out: the first and last of each run are sent, and every send
//! ends with the entity's latest row (`constant_runs.rs`); what the viewer draws and what a
//! latest-at query returns are the same.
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
mod constant_runs;
mod hulls;
mod joint_pose;
mod layout;
mod obstacles;
mod recorder;
mod robot;
mod run;
mod series;
mod tool_path;

use std::path::{Path, PathBuf};
use std::time::Duration;

use nalgebra::Vector3;
use thiserror::Error;

use crate::model::RobotModel;

pub use clearance::clearance_markdown;
pub use joint_pose::{JointPose, Revolute};
pub use layout::{blueprint, run_color, CompareView, RunView, COMPARISON};
pub use obstacles::Obstacle;
pub use recorder::Recorder;
pub use robot::RobotFrames;
pub use run::RunRecorder;
pub use series::{group_of, scalars_descriptor, series_path, SeriesLayout};

/// Name of the one timeline of every recording.
pub const TIMELINE: &str = "sim_time";

/// Length of a contact-force arrow per newton (m/N).
pub const FORCE_ARROW_SCALE: f32 = 0.01;

/// How often a live recording sends what it buffered (wall time).
pub const LIVE_PERIOD: Duration = Duration::from_millis(100);

/// Control steps buffered at most before they are sent to a file, with the snapshots and
/// events of the same interval: 16.4 s at 1 kHz, 7.7 MB for 7 joints and 3 tasks. Each send
/// is one chunk per entity (about 30 for the LWR with one entity per group), and the SDK
/// keeps about 2 kB of footer index per chunk until the file closes: larger chunks hold
/// more rows, smaller ones grow the index faster.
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
    /// Whether the trace holds the measured state and the commanded torque
    /// (`Trace::with_measured`: a run with `[sensing]` or an observer), recorded as
    /// `plots/q_meas/i`, `plots/qd_meas/i`, `plots/tau_cmd/i`.
    pub measured: bool,
    /// The trace's extra columns (as in `Trace::with_extra`; empty for none).
    pub extra_columns: &'a [String],
    /// Whether the trace has the columns of the controller's bounds
    /// ([`Trace::with_limits`]).
    pub limits: bool,
    /// Expected number of snapshots (buffers are reserved for it; more is fine).
    pub snapshots: usize,
    /// One `Scalars` entity per group (the design paths, the default) or per trace column.
    pub series: SeriesLayout,
    /// The engine's collider of each collision mesh (logged under
    /// `world/robot/collision_hulls`, hidden in the layout).
    pub mesh_collision: crate::sim::MeshCollision,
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
