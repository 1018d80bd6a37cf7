//! Engine parameters.

use nalgebra::Vector3;
use serde::Deserialize;

use super::{MeshCollision, SimError};

/// Default relative motion (m) of a collider pair below which Rapier keeps its contact
/// points instead of recomputing them ("contact recycling";
/// [`EngineConfig::contact_recycle_distance`]). Rapier's default, 5 cm, would let an
/// obstacle sliding along a link press at points up to 5 cm stale; without recycling (or at
/// 2 mm and below) a box resting on a link rocks with growing amplitude (Rapier's frozen
/// lever arms are what keeps resting contacts stable). 5 mm keeps both right
/// (`tests/engine_contact.rs`). A pair first updated short of touching keeps the features of
/// that update until it has moved this far: see `docs/engine.md` (contact at first touch)
/// for when a smaller value is right.
pub const CONTACT_RECYCLE_DISTANCE: f64 = 0.005;

/// Parameters of the Rapier world; a scene file's `[engine]` section (every field optional,
/// unknown fields rejected; `gravity` is not read from the file but taken from the model).
///
/// The defaults were chosen by measurement on the LWR (see `docs/engine.md`):
/// `dt = 1 ms` (the control rate of the paper's study) and `substeps = 4`. They are written
/// here only, in [`EngineConfig::default`].
///
/// ```
/// use nullspace::sim::EngineConfig;
/// let c: EngineConfig = toml::from_str("dt = 0.0005").unwrap();
/// assert_eq!((c.dt, c.substeps), (0.0005, EngineConfig::default().substeps));
/// ```
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EngineConfig {
    /// Step length (s), the control period; default `1e-3`.
    pub dt: f64,
    /// Solver substeps per step (Rapier's `num_solver_iterations`): the multibody is
    /// integrated with semi-implicit Euler at `dt / substeps`; default `4`.
    pub substeps: usize,
    /// Gravity in the world (= robot base) frame (m/s²); default `[0, 0, −9.81]`. Not a
    /// field of the scene file: a scene runs with its model's.
    #[serde(skip)]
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
    /// Relative motion (m) of a collider pair below which Rapier keeps the pair's contact
    /// points and normal instead of recomputing them; default
    /// [`CONTACT_RECYCLE_DISTANCE`] (5 mm), `0`: recomputed every step. Smaller values keep
    /// the contact features fresh while a contact starts (no touch–release–touch at the first
    /// touch on a mesh hull, `docs/engine.md`); at 2 mm and below a box resting on a link
    /// rocks.
    pub contact_recycle_distance: f64,
    /// How each substep integrates the robot's Coriolis and gyroscopic forces; default
    /// [`CoriolisIntegration::Implicit`].
    pub coriolis: CoriolisIntegration,
}

/// How the engine's substeps integrate the robot's Coriolis and gyroscopic forces `h(q, q̇)`
/// (`Multibody::set_implicit_coriolis` of the vendored Rapier); a scene file's
/// `[engine] coriolis`.
///
/// The default is Rapier's own, by measurement (`docs/engine.md`, "Coriolis forces"): the
/// velocity-implicit form adds `dt ∂h/∂q̇` to the mass matrix, which damps the motion (a
/// passive swing of the LWR loses a tenth of its energy in 5 s at 4 substeps) but keeps it
/// stable. The explicit form integrates our model's equations `M q̈ = τ − h` exactly at each
/// substep (one substep's acceleration equals the model's to rounding) and runs about a
/// quarter fewer instructions per engine step, but it gains energy: the same passive swing gains 7 J of its
/// 49 J in 5 s and diverges within a minute. It suits a controlled arm (every scene in
/// `scenes/` passes its tests with it), not a passive one.
///
/// ```
/// use nullspace::sim::{CoriolisIntegration, EngineConfig};
/// let c: EngineConfig = toml::from_str(r#"coriolis = "explicit""#).unwrap();
/// assert_eq!(c.coriolis, CoriolisIntegration::Explicit);
/// assert_eq!(EngineConfig::default().coriolis, CoriolisIntegration::Implicit);
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CoriolisIntegration {
    /// `M q̈ = τ − h(q, q̇)`, `h` at the substep's start (semi-implicit Euler, as MuJoCo's
    /// `Euler` integrator): our model's forward dynamics exactly, but energy-gaining on a
    /// passive arm.
    Explicit,
    /// `(M + dt ∂h/∂q̇) q̈ = τ − h(q, q̇)` (Rapier's own), with Rapier's fallback to the plain
    /// mass matrix when the linearized solve adds energy: the default.
    #[default]
    Implicit,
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
            contact_recycle_distance: CONTACT_RECYCLE_DISTANCE,
            coriolis: CoriolisIntegration::Implicit,
        }
    }
}

impl EngineConfig {
    /// Checks the ranges: `dt > 0` finite, `1 ≤ substeps ≤ 1000`, finite gravity,
    /// friction ≥ 0, recycle distance ≥ 0.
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
        let r = self.contact_recycle_distance;
        if !(r.is_finite() && r >= 0.0) {
            return Err(SimError::Config(format!(
                "contact_recycle_distance must be >= 0, got {r}"
            )));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_defaults_pass_and_each_range_is_checked() {
        assert!(EngineConfig::default().validate().is_ok());
        fn with(f: impl FnOnce(&mut EngineConfig)) -> Result<(), SimError> {
            let mut c = EngineConfig::default();
            f(&mut c);
            c.validate()
        }
        assert!(with(|c| c.dt = 0.0).is_err());
        assert!(with(|c| c.substeps = 0).is_err());
        assert!(with(|c| c.obstacle_friction = -0.1).is_err());
        assert!(with(|c| c.contact_recycle_distance = 0.0).is_ok());
        for bad in [-1e-4, f64::NAN, f64::INFINITY] {
            let Err(SimError::Config(m)) = with(|c| c.contact_recycle_distance = bad) else {
                panic!("{bad} accepted");
            };
            assert!(m.contains("contact_recycle_distance"), "{m}");
        }
    }
}
