//! The scene file: every section and field, with its default.
//!
//! Tasks and the controller section are the controller's own configuration types
//! ([`crate::control`], in `controller_section.rs`); references the trajectory types
//! ([`crate::trajectory`]).

use serde::Deserialize;

use super::controller_section::{ControllerSection, TaskSection};
use super::Keyframe;
use crate::model::MissingMeshes;
use crate::sim::EngineConfig;

/// The top level of a scene file. Unknown fields are rejected everywhere.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    /// One line for `scene list`.
    pub description: String,
    /// Simulated time (s), > 0.
    pub duration: f64,
    /// The robot and its initial state.
    pub robot: RobotSection,
    /// Engine parameters (`[engine]`: every field has its default).
    #[serde(default)]
    pub engine: EngineConfig,
    /// Controller kind and options: `kind = "priority"` (with `inverse`, `singular`) or
    /// `"torque_level"`, plus `rank_tolerance`, `implicit_damping`, `compensate_tau_msr`,
    /// `compensate_joint_losses` and `[controller.limits]`.
    pub controller: ControllerSection,
    /// Tasks in priority order: the controller's task fields plus a `reference` table.
    pub tasks: Vec<TaskSection>,
    /// Where `τ_msr` comes from.
    #[serde(default)]
    pub tau_msr: MsrSection,
    /// How obstacles meet the robot.
    #[serde(default)]
    pub contact: ContactSection,
    /// Human-like obstacles and their paths.
    #[serde(default)]
    pub obstacles: Vec<ObstacleSection>,
    /// Recording options.
    #[serde(default)]
    pub recording: RecordingSection,
    /// Imperfect sensing (noise, bias, quantization, low-pass, delays); absent: the
    /// controller measures the engine's exact state.
    #[serde(default)]
    pub sensing: Option<crate::sensing::SensorConfig>,
    /// Changes of the task stack while the robot runs (`stack_events.rs`, issue 31).
    #[serde(default)]
    pub events: Vec<super::event_section::EventSection>,
    /// Speed and separation monitoring (`speed_separation.rs`, issue 34); absent: none.
    #[serde(default)]
    pub speed_separation: Option<super::speed_separation::SpeedSeparationSection>,
}

/// `[robot]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSection {
    /// URDF file, relative to the scene file's folder.
    pub urdf: String,
    /// Tip link: the chain runs from the URDF root to it.
    pub tip: String,
    /// Initial joint positions (n, rad), within the joint limits.
    pub q0: Vec<f64>,
    /// Initial joint velocities (n, rad/s); zero if omitted.
    #[serde(default)]
    pub qd0: Option<Vec<f64>>,
    /// The controller's model error: its model is `urdf` with every body's inertia
    /// perturbed; absent: exact.
    #[serde(default)]
    pub model_error: Option<crate::model::InertialPerturbation>,
    /// The engine's URDF (the plant), relative to the scene file's folder: the same chain as
    /// `urdf`, other inertial values; absent: `urdf`.
    #[serde(default)]
    pub plant_urdf: Option<String>,
    /// Directories searched for `package://` mesh URIs, relative to the scene file's
    /// folder, before `ROS_PACKAGE_PATH` (each is a package named by its folder, or holds
    /// packages); none by default.
    #[serde(default)]
    pub package_dirs: Vec<String>,
    /// A mesh that cannot be found: `"error"` (default) or `"warn"` (a warning and the
    /// link's bounding capsule from its inertia in its place).
    #[serde(default)]
    pub missing_meshes: MissingMeshes,
    /// Moving links meant to have no collider: with `contact.model = "engine"`, any other
    /// link without one is an error. Empty by default.
    #[serde(default)]
    pub no_collider: Vec<String>,
}

/// Source of the interaction torque the controller is given.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MsrSource {
    /// No information: `τ_msr = 0`.
    #[default]
    None,
    /// A perfect joint-torque sensor: the true `τ_ext` of the previous step.
    Ideal,
    /// The generalized-momentum observer, from q, q̇, τ and the model only.
    Observer,
}

/// `[tau_msr]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MsrSection {
    /// `none` (default), `ideal` or `observer`.
    #[serde(default)]
    pub source: MsrSource,
    /// Observer gain `K_O` (1/s), one number or one per joint; default 50.
    #[serde(default = "default_observer_gain")]
    pub observer_gain: toml::Value,
}

impl Default for MsrSection {
    fn default() -> Self {
        Self {
            source: MsrSource::None,
            observer_gain: default_observer_gain(),
        }
    }
}

fn default_observer_gain() -> toml::Value {
    toml::Value::Float(50.0)
}

/// How obstacles and the robot interact.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ContactModel {
    /// Obstacles are shown but touch nothing.
    #[default]
    None,
    /// The paper's elastic contact: `F = k · penetration` of one robot point into an obstacle.
    Ideal,
    /// Rapier resolves the contacts of obstacle bodies, coupled to their drivers by a spring
    /// of the same stiffness, with every link collider.
    Engine,
}

/// A point on a robot link: a frame and an offset in its axes.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PointSpec {
    /// Frame (link) name.
    pub frame: String,
    /// Offset (m) in the frame's axes; default zero.
    #[serde(default)]
    pub offset: [f64; 3],
}

/// `[contact]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactSection {
    /// `none` (default), `ideal` or `engine`.
    #[serde(default)]
    pub model: ContactModel,
    /// Stiffness (N/m) of the ideal contact and of the engine model's coupling; default 1000.
    #[serde(default = "default_stiffness")]
    pub stiffness: f64,
    /// Damping ratio of the engine model's coupling; default 1 (critical).
    #[serde(default = "default_damping_ratio")]
    pub damping_ratio: f64,
    /// The robot point of the ideal model; default the origin of `link_4` (joint 4).
    #[serde(default = "default_point")]
    pub point: PointSpec,
    /// The obstacle of the ideal model (by name); default the first.
    #[serde(default)]
    pub obstacle: Option<String>,
}

impl Default for ContactSection {
    fn default() -> Self {
        Self {
            model: ContactModel::None,
            stiffness: default_stiffness(),
            damping_ratio: default_damping_ratio(),
            point: default_point(),
            obstacle: None,
        }
    }
}

fn default_stiffness() -> f64 {
    1000.0
}
fn default_damping_ratio() -> f64 {
    1.0
}
fn default_point() -> PointSpec {
    PointSpec {
        frame: "link_4".into(),
        offset: [0.0; 3],
    }
}

/// The body of an obstacle.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObstacleBody {
    /// A forearm: capsule of radius 4 cm, 26 cm long, ending at the obstacle frame (the wrist).
    Forearm,
    /// The forearm with a 9 × 2.5 × 9 cm hand beyond the wrist.
    ForearmAndHand,
    /// A torso: capsule of radius 15 cm, 40 cm cylinder (region `chest`).
    Torso,
    /// A hand (region `hand`): a 8.5 × 3 × 18.9 cm box from the wrist along +z, 0.45 kg.
    Hand,
    /// An upper arm (region `upper_arm`): a capsule of radius 5 cm, 32.6 cm from the elbow
    /// along −z, 2.1 kg.
    UpperArm,
    /// A chest (region `chest`): a box 22 cm deep (x), 32 cm broad, 30 cm high, 16.2 kg.
    Chest,
    /// A head (region `head`): a sphere of radius 10 cm, 6.1 kg.
    Head,
}

/// The shape of a user-made obstacle part (`parts[i].shape`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PartShape {
    /// `radius` and `length` (the cylinder between the caps' centres, ≥ 0) along the
    /// part's z axis.
    Capsule,
    /// `radius`.
    Sphere,
    /// `size = [x, y, z]`, the full side lengths.
    Box,
    /// `file` (relative to the scene file), scaled by `scale`, used as its convex hull.
    Mesh,
}

/// One part of an obstacle of the user's own shape (`[[obstacles]] parts = [...]`).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PartSection {
    /// Name of the part (unique in its obstacle; default `part<i>`).
    #[serde(default)]
    pub name: Option<String>,
    /// Its shape.
    pub shape: PartShape,
    /// Radius of a capsule or sphere (m, > 0).
    #[serde(default)]
    pub radius: Option<f64>,
    /// Length of a capsule's cylinder (m, ≥ 0).
    #[serde(default)]
    pub length: Option<f64>,
    /// Side lengths of a box (m, > 0).
    #[serde(default)]
    pub size: Option<[f64; 3]>,
    /// A mesh file (STL, OBJ, DAE), relative to the scene file.
    #[serde(default)]
    pub file: Option<String>,
    /// Scale of a mesh's coordinates (> 0; e.g. 0.001 for millimetres); default 1.
    #[serde(default)]
    pub scale: Option<f64>,
    /// Position of the part's frame in the obstacle frame (m); default the origin.
    #[serde(default)]
    pub position: [f64; 3],
    /// Roll, pitch, yaw of the part's frame in the obstacle frame (rad); default 0.
    #[serde(default)]
    pub rpy: [f64; 3],
    /// The body region it stands for (`hand`, `forearm`, `upper_arm`, `chest`, `head`):
    /// its contacts are compared with the region's ISO/TS 15066 limits. Default: none.
    #[serde(default)]
    pub region: Option<String>,
}

/// The normal-force law of an obstacle's soft contact (`contact_model`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SoftContactModel {
    /// `F = max(0, k δ + c δ̇)`.
    KelvinVoigt,
    /// `F = max(0, k δⁿ (1 + c δ̇))`.
    HuntCrossley,
}

/// `[[obstacles]]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObstacleSection {
    /// Name, for recording and `contact.obstacle`.
    pub name: String,
    /// The body: a preset. Exactly one of `body` and `parts`.
    #[serde(default)]
    pub body: Option<ObstacleBody>,
    /// The body as the user's own parts, in the obstacle frame (the one `path` moves).
    #[serde(default)]
    pub parts: Option<Vec<PartSection>>,
    /// Mass (kg, > 0): needed with `parts`, optional with a preset (which has its own); the
    /// parts' density is uniform, the inertia that of their shapes.
    #[serde(default)]
    pub mass: Option<f64>,
    /// Keyframes of the driver (the obstacle frame's desired pose).
    pub path: Vec<Keyframe>,
    /// Repeat the keyframes every `period` seconds (s), from the first key's time on; the
    /// last keyframe must equal the first. Default: none (hold at the last key).
    #[serde(default)]
    pub period: Option<f64>,
    /// Soft-tissue contact stiffness `k` (> 0; engine contact only): when set, the contact
    /// force is `contact_model`'s of the penetration `δ` (`docs/contact.md`); N/m for
    /// Kelvin–Voigt, N/mⁿ for Hunt–Crossley. Default: none (Rapier's rigid contact).
    #[serde(default)]
    pub contact_stiffness: Option<f64>,
    /// Soft-tissue contact damping `c` (≥ 0; needs `contact_stiffness`): N·s/m for
    /// Kelvin–Voigt, s/m for Hunt–Crossley; default 0.
    #[serde(default)]
    pub contact_damping: Option<f64>,
    /// The soft contact's normal-force law (needs `contact_stiffness`): `"kelvin_voigt"`
    /// (`max(0, k δ + c δ̇)`, the default) or `"hunt_crossley"` (`max(0, k δⁿ (1 + c δ̇))`).
    #[serde(default)]
    pub contact_model: Option<SoftContactModel>,
    /// Hunt–Crossley's exponent `n` (> 0; needs `contact_model = "hunt_crossley"`);
    /// default 1.5.
    #[serde(default)]
    pub contact_exponent: Option<f64>,
    /// The soft contact's Coulomb friction coefficient `μ` (≥ 0; needs `contact_stiffness`),
    /// regularized by a tangential spring that slips (`docs/contact.md`); default 0. Rigid
    /// contact uses `engine.obstacle_friction`.
    #[serde(default)]
    pub friction: Option<f64>,
    /// Largest allowed contact force on this obstacle (N, > 0): the summary gives the peak's
    /// ratio to it and the recording an event when it is exceeded. Default: none.
    #[serde(default)]
    pub max_force: Option<f64>,
    /// Largest allowed contact pressure (N/cm², > 0; soft contact only, which has a contact
    /// area). Default: none.
    #[serde(default)]
    pub max_pressure: Option<f64>,
}

/// `[recording]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RecordingSection {
    /// Rate of the 3-D snapshots and of the live time series (Hz); default 100.
    #[serde(default = "default_rate")]
    pub rate_3d: f64,
    /// Record the distance of every link with a collision shape to every obstacle, with
    /// this safety distance (m) for the summary's time closer than it, in a scene without
    /// an avoidance task (one with a task records its own pairs): the twin of an avoidance
    /// scene gives the same columns.
    #[serde(default)]
    pub clearance: Option<f64>,
}

impl Default for RecordingSection {
    fn default() -> Self {
        Self {
            rate_3d: default_rate(),
            clearance: None,
        }
    }
}

fn default_rate() -> f64 {
    100.0
}
