//! Plain configuration types of the controller (serde-friendly: a scene file lists the tasks
//! in priority order, then the controller kind).

use serde::Deserialize;

use super::inverse::InverseKind;

pub use crate::gain::Gain;
use crate::gain::GainSign;

/// The diagonal of `g` as `m` entries, each finite and `sign`; errors name `field`, the path
/// of the gain in the configuration.
pub(crate) fn gain_diagonal(
    g: &Gain,
    m: usize,
    field: &str,
    sign: GainSign,
) -> Result<nalgebra::DVector<f64>, super::ControlError> {
    g.diagonal(m, sign)
        .map_err(|source| super::ControlError::Gain {
            field: source.field(field),
            source,
        })
}

/// The desired inertia `M_d` of a null-space impedance.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DesiredInertia {
    /// `M_d = M(q)`, the robot's own inertia (Eq. 36 with `J#`, Eq. 39).
    Model,
    /// A constant diagonal `M_d` (n).
    Diagonal(Gain),
}

/// Which null-space impedance law (Section 6).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ImpedanceVariant {
    /// Eq. (32): `N [q̈_d + M_d⁻¹(B_d q̃̇ + K_d q̃ − τ_msr)]`, with `τ_msr` (torque per Eq. 18).
    Eq32,
    /// Eq. (36): `N [q̈_d + M_d⁻¹(B_d q̃̇ + K_d q̃)]`, no torque information.
    Eq36,
    /// Eq. (39): Eq. (36) with the dynamically consistent `N_#` and `M_d = M`.
    Eq39,
    /// Eq. (41): minimal null-space coordinates `v = Z# q̇`.
    Eq41,
}

/// The kind of a task and its command law.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind", deny_unknown_fields)]
pub enum TaskKind {
    /// Position of a point (m = 3); reference `x_d` (3), `ẋ_d`, `ẍ_d` (3).
    Position {
        /// Frame name.
        frame: String,
        /// Offset of the point in the frame's axes (m).
        #[serde(default)]
        offset: [f64; 3],
        /// `K_P`, `K_D` of Eq. (21).
        kp: Gain,
        kd: Gain,
    },
    /// Orientation of a frame (m = 3, angular velocity rows), unit-quaternion error;
    /// reference: quaternion `(w, x, y, z)` (4), `ω_d` (3), `ω̇_d` (3), base frame.
    Orientation { frame: String, kp: Gain, kd: Gain },
    /// Position and orientation (m = 6, linear rows then angular); reference
    /// `(p, w, x, y, z)` (7), `(ṗ, ω)` (6), `(p̈, ω̇)` (6).
    Pose {
        /// Frame name.
        frame: String,
        /// Offset of the point in the frame's axes (m).
        #[serde(default)]
        offset: [f64; 3],
        /// `K_P`, `K_D` of Eq. (21).
        kp: Gain,
        kd: Gain,
    },
    /// A subset of joints, numbered from 0 (a scene file numbers them from 1, as the paper,
    /// and converts), m = its length.
    Joints {
        joints: Vec<usize>,
        kp: Gain,
        kd: Gain,
    },
    /// The whole configuration `x = q` (m = n), PD command.
    Configuration { kp: Gain, kd: Gain },
    /// Null-space velocity `x = N q̇` of the tasks above (Eq. 23), m = n; reference `ξ` (n)
    /// and `ξ̇` (n) (acceleration slot unused); command `ẋ_d + K (x_d − x)`.
    NullSpaceVelocity {
        /// `K` (n), positive definite.
        k: Gain,
    },
    /// Null-space impedance below all other tasks (Eq. 32, 36, 39, 41); reference
    /// `q_d`, `q̇_d`, `q̈_d` (n).
    NullSpaceImpedance {
        variant: ImpedanceVariant,
        /// `M_d` (ignored by Eq. 39 and 41, which use `M`).
        #[serde(default = "default_inertia")]
        md: DesiredInertia,
        /// `B_d`: n values, or n − r for Eq. (41) (r = rows above).
        bd: Gain,
        /// `K_d` (n).
        kd: Gain,
        /// Eq. (41) only: the r joints (from 0; from 1 in a scene file) whose Jacobian columns form the invertible
        /// block of `Z = [−J_m⁻¹ J_r; I]`; chosen by column pivoting at the first step if absent.
        #[serde(default)]
        pivot: Option<Vec<usize>>,
    },
    /// Collision avoidance (`control::avoidance`): one repulsive row per (link, obstacle)
    /// pair along the separation normal, activated continuously below `activation`; no
    /// reference. Acceleration level with the pseudo-inverse only, above the null-space tasks.
    Avoidance {
        /// URDF link names; empty: every moving link with a collision shape.
        #[serde(default)]
        links: Vec<String>,
        /// Obstacle names (the geometry of each pair is set per step with
        /// [`Controller::set_pair_geometry`](super::Controller::set_pair_geometry)).
        #[serde(default)]
        obstacles: Vec<String>,
        /// Self-collision avoidance: a row for every pair of non-adjacent links with
        /// collision shapes whose colliders can come within `activation` of each other over
        /// the joint ranges (`task/self_pairs.rs`; default false).
        #[serde(default)]
        self_collision: bool,
        /// Self-collision avoidance for these link pairs only (URDF link names, two
        /// different, non-adjacent links each); rows after `self_collision`'s, if both.
        #[serde(default)]
        pairs: Vec<[String; 2]>,
        /// `d_a` (m): a pair is inactive at or beyond this distance.
        activation: f64,
        /// `d_s` (m): the distance the task keeps.
        safety: f64,
        /// `k_P` (1/s²) of the push below `safety`.
        kp: f64,
        /// `k_D` (1/s) of the braking of an approach.
        kd: f64,
        /// `λ` (m) of the activation-weighted damped least squares (default 0.05).
        #[serde(default)]
        damping: Option<f64>,
    },
}

fn default_inertia() -> DesiredInertia {
    DesiredInertia::Model
}

/// One task of the stack (priority = position in [`ControllerConfig::tasks`]).
///
/// Every PD task (position, orientation, pose, joints, configuration) commands Eq. (21):
/// `ẍ_c = ẍ_d + K_D (ẋ_d − ẋ) + K_P e`, `e` its error.
#[derive(Clone, Debug, PartialEq, Deserialize)]
pub struct TaskConfig {
    /// Name for reports (optional).
    #[serde(default)]
    pub name: String,
    /// Kind, point and gains.
    #[serde(flatten)]
    pub kind: TaskKind,
    /// Whether the task is in the stack when the controller starts (default true); an
    /// inactive task waits for [`Controller::insert`](super::Controller::insert).
    #[serde(default = "yes")]
    pub active: bool,
}

/// Treatment of an algorithmically singular task (Eq. 30–31).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind", deny_unknown_fields)]
pub enum SingularTreatment {
    /// No damping: rank-thresholded inverses only.
    None,
    /// Eq. (30) without its last term: damped least squares with λ of Eq. (31) for `task`.
    Dls {
        /// Task index (0 = highest priority).
        task: usize,
        /// `ε`, size of the singular region in `σ`.
        epsilon: f64,
        /// `λ_M`, the largest damping.
        lambda_max: f64,
    },
    /// Eq. (30) in full: DLS plus `k λ N_{k−1} [−B q̇ + K (q_ds − q)]` at the task's priority.
    Damped {
        task: usize,
        epsilon: f64,
        lambda_max: f64,
        /// `B` (n).
        b: Gain,
        /// The gain `k` of `k·λ`.
        k: f64,
        /// `K` (n); zero for damping only.
        #[serde(default = "zero_gain")]
        stiffness: Gain,
        /// `q_ds` (n), only used when `K ≠ 0`.
        #[serde(default)]
        q_ds: Option<Vec<f64>>,
    },
}

fn zero_gain() -> Gain {
    Gain::Scalar(0.0)
}

/// The controller kind.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind", deny_unknown_fields)]
pub enum ControllerKind {
    /// Acceleration-level priority resolution, Eq. (14)–(17), torque by Eq. (18)/(35).
    Priority {
        inverse: InverseKind,
        #[serde(default = "no_treatment")]
        singular: SingularTreatment,
    },
    /// Torque-level hierarchy of Sentis–Khatib, Eq. (47).
    TorqueLevel,
}

fn no_treatment() -> SingularTreatment {
    SingularTreatment::None
}

/// Everything [`Controller::new`](super::Controller::new) needs besides the model.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerConfig {
    /// Tasks in priority order (first = highest).
    pub tasks: Vec<TaskConfig>,
    /// Priority (with its inverse and singular treatment) or torque level.
    pub controller: ControllerKind,
    /// Singular values at or below this count as zero in every inverse (default 1e-9).
    #[serde(default = "default_tolerance")]
    pub rank_tolerance: f64,
    /// Add `τ_msr` to the torque, Eq. (18) (true), or not, Eq. (35) (false). Default true;
    /// pass zeros as `τ_msr` when there is no measurement.
    #[serde(default = "yes")]
    pub compensate_tau_msr: bool,
    /// Control period `dt` (s) for implicit null-space damping: the damping of a null-space
    /// impedance is evaluated at the predicted velocity `q̇ + dt q̈_c`,
    /// `q̈_c = (I + dt N M_d⁻¹ B_d)⁻¹ q̈_c,explicit` (see `docs/controller.md`).
    #[serde(default)]
    pub implicit_damping_dt: Option<f64>,
    /// Add the torque that cancels the joints' URDF damping and Coulomb friction (the
    /// model's [`JointDynamics`](crate::model::JointDynamics)) as the engine applies them,
    /// outside the hierarchy like `n(q, q̇)` (default true; no effect on a model without
    /// `<dynamics>`; see `docs/controller.md`, joint losses).
    #[serde(default = "yes")]
    pub compensate_joint_losses: bool,
}

fn default_tolerance() -> f64 {
    1e-9
}

fn yes() -> bool {
    true
}
