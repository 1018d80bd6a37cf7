//! Engine parameters.

use nalgebra::Vector3;

use super::{MeshCollision, SimError};

/// Parameters of the Rapier world.
///
/// The defaults were chosen by measurement on the LWR (see `docs/engine.md`):
/// `dt = 1 ms` (the control rate of the paper's study) and `substeps = 4`.
#[derive(Clone, Debug, PartialEq)]
pub struct EngineConfig {
    /// Step length (s), the control period; default `1e-3`.
    pub dt: f64,
    /// Solver substeps per step (Rapier's `num_solver_iterations`): the multibody is
    /// integrated with semi-implicit Euler at `dt / substeps`; default `4`.
    pub substeps: usize,
    /// Gravity in the world (= robot base) frame (m/s²); default `[0, 0, −9.81]`.
    pub gravity: Vector3<f64>,
    /// Coulomb friction coefficient of the obstacle colliders; default `0.5` (Rapier's).
    pub obstacle_friction: f64,
    /// The collider made of each collision mesh; default [`MeshCollision::ConvexHull`].
    pub mesh_collision: MeshCollision,
    /// Whether non-adjacent links collide with each other; default `false` (adjacent links
    /// never do).
    pub self_collision: bool,
    /// Hard stops: the URDF position limits become Rapier multibody joint limits (a joint
    /// cannot rotate through its stop); default `true`. `false`: free joints.
    pub joint_limits: bool,
    /// Actuator saturation: the torque of [`SimWorld::apply_joint_torques`](super::SimWorld)
    /// is clamped to the URDF effort limits; default `true`. `false`: applied as given.
    pub clamp_torques: bool,
}

impl Default for EngineConfig {
    fn default() -> Self {
        Self {
            dt: 1e-3,
            substeps: 4,
            gravity: Vector3::new(0.0, 0.0, -9.81),
            obstacle_friction: 0.5,
            mesh_collision: MeshCollision::ConvexHull,
            self_collision: false,
            joint_limits: true,
            clamp_torques: true,
        }
    }
}

impl EngineConfig {
    /// Checks the ranges: `dt > 0` finite, `1 ≤ substeps ≤ 1000`, finite gravity,
    /// friction ≥ 0.
    pub fn validate(&self) -> Result<(), SimError> {
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return Err(SimError::Config(format!("dt must be > 0, got {}", self.dt)));
        }
        if self.substeps == 0 || self.substeps > 1000 {
            return Err(SimError::Config(format!(
                "substeps must be in 1..=1000, got {}",
                self.substeps
            )));
        }
        if self.gravity.iter().any(|g| !g.is_finite()) {
            return Err(SimError::NotFinite("gravity"));
        }
        if !(self.obstacle_friction.is_finite() && self.obstacle_friction >= 0.0) {
            return Err(SimError::Config(format!(
                "obstacle_friction must be >= 0, got {}",
                self.obstacle_friction
            )));
        }
        Ok(())
    }
}
