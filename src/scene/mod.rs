//! Scenes: the scene file schema, its loading and validation, and the run loop.
//!
//! A scene file (TOML) names the robot, the engine settings, the tasks in priority order with
//! their references, the controller, the source of `τ_msr`, the contact model and the
//! obstacles; [`Scene::load`] checks all of it before a run, and [`run`](fn@run) steps it (a
//! [`Runner`] one step at a time).

mod check;
mod controller_section;
mod controller_toml;
mod engine_check;
mod event_section;
mod events;
mod file;
mod inspect;
mod interaction;
mod load;
mod loaded;
mod models;
mod obstacle_parts;
mod obstacle_specs;
mod options;
mod outcome;
mod path;
mod proximity;
mod references;
mod run;
mod run_error;
mod run_record;
mod runner;
mod schema;
mod sensing_check;
mod setup;
mod sink;
mod speed_separation;
mod ssm_stage;
mod stack_events;
mod stack_stage;
mod start_band;
mod summary_shape;

pub use check::check;
pub use controller_section::{ControllerChoice, ControllerSection, TaskSection};
pub use controller_toml::{controller_from_toml, CONTROLLER_TABLES};
pub use engine_check::setup_warnings;
pub use event_section::{Action, EventSection};
pub use file::{apply_override, deserialize, parse_toml, read_toml, SceneError};
pub use inspect::inspect;
pub use loaded::{ReferenceConfig, Scene};
pub use obstacle_parts::{obstacle_bodies, preset};
pub use obstacle_specs::{obstacle_mode, obstacle_specs, recorded_obstacles, OBSTACLE_COLOR};
pub use options::RunOptions;
pub use outcome::RunOutcome;
pub use path::{Keyframe, KeyframePath};
pub use proximity::proximity_columns;
pub use run::{run, run_with};
pub use run_error::{Cause, RunError};
pub use runner::Runner;
pub use schema::{
    ContactModel, ContactSection, MsrSection, MsrSource, ObstacleBody, ObstacleSection,
    PartSection, PartShape, PointSpec, RecordingSection, RobotSection, SceneFile,
};
pub use setup::{scene_engine, RUNAWAY_FACTOR, RUNAWAY_SPEED_UNLIMITED};
pub use sink::{run_spec, NoSink, RecordSink, RunSink};
pub use speed_separation::{SpeedSeparationSection, SSM_COLUMNS};
pub use stack_events::{StackChange, StackEvent};
pub use stack_stage::stack_columns;
pub use summary_shape::summary_shape;
