//! Desired values with their derivatives, evaluated at a time `t` and allocation-free:
//!
//! - [`TimeLaw`]: `s(t) ∈ [0, 1]`, `ṡ`, `s̈` (linear, cosine, quintic; delay and hold);
//! - [`PointTrajectory`]: `x_d, ẋ_d, ẍ_d` of a point (constant, straight line);
//! - [`OrientationTrajectory`]: `R_d, ω_d, ω̇_d` (constant, slerp) and [`quaternion_error`];
//! - [`Progress`]: a reference evaluated at its own time `τ(t)`, `τ̇ = σ ∈ [0, 1]` (speed
//!   and separation monitoring), with the jerk-limited [`ScaleLaw`] of `σ`;
//! - [`JointTrajectory`]: `q_d, q̇_d, q̈_d` (constant, or the second-order [`Clik`] of the
//!   paper's Case II, integrated once per control step).
//!
//! Every kind has a serde config (`...Config`, `deny_unknown_fields`) whose `build` validates
//! it and names the offending field in a [`ConfigError`].

mod clik;
pub(crate) mod error;
mod integrator;
mod joint;
mod orientation;
mod point;
mod progress;
mod scale_law;
mod time_law;

pub use crate::gain::{Gain, GainSign};
pub use clik::{Clik, ClikConfig, ClikGains, ClikTask, ClikTaskConfig, PoseError};
pub use error::{ClikError, ConfigError};
pub use integrator::{Integrator, STEP_TOLERANCE};
pub use joint::{JointTrajectory, JointTrajectoryConfig};
pub use orientation::{
    quaternion_error, rotation_from_rows, OrientationSample, OrientationTrajectory,
    OrientationTrajectoryConfig, ROTATION_TOLERANCE,
};
pub use point::{PointSample, PointTrajectory, PointTrajectoryConfig};
pub use progress::{Progress, ProgressSegment};
pub use scale_law::{ScaleLaw, ScaleState};
pub use time_law::{TimeLaw, TimeLawConfig, TimeLawSample, TimeLawShape};
