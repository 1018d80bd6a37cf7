//! Scenes: the scene file schema, its loading and validation, and the run loop.
//!
//! A scene file (TOML) names the robot, the engine settings, the tasks in priority order with
//! their references, the controller, the source of `τ_msr`, the contact model and the
//! obstacles; [`Scene::load`] checks all of it before a run, and [`run`](fn@run) steps it (a
//! [`Runner`] one step at a time).

mod engine_check;
mod file;
mod models;
mod obstacles;
mod options;
mod path;
mod proximity;
mod run;
#[allow(clippy::module_inception)]
mod scene;
mod schema;
mod sensing;
mod sink;

pub use engine_check::setup_warnings;
pub use file::{apply_override, deserialize, parse_toml, read_toml, SceneError};
pub use obstacles::{
    obstacle_mode, obstacle_spec, obstacle_specs, recorded_obstacles, OBSTACLE_COLOR,
};
pub use options::RunOptions;
pub use path::{Keyframe, KeyframePath};
pub use proximity::proximity_columns;
pub use run::{
    run, run_with, scene_engine, NoSink, RunError, RunOutcome, RunSink, Runner, RUNAWAY_FACTOR,
    RUNAWAY_SPEED_UNLIMITED,
};
pub use scene::{ReferenceConfig, Scene};
pub use schema::{
    ContactModel, ContactSection, EngineSection, MsrSection, MsrSource, ObstacleBody,
    ObstacleSection, PointSpec, RecordingSection, RobotSection, SceneFile,
};
pub use sink::{run_spec, RecordSink};
