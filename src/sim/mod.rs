//! The Rapier world built from the same [`RobotModel`](crate::model::RobotModel) as the
//! controller's model: the robot as a multibody with a fixed base, driven by joint torques;
//! obstacles of rigid bodies; contact forces read back from the engine; the paper's ideal
//! spring contact.
//!
//! | file | concept |
//! |---|---|
//! | `config.rs` | [`EngineConfig`]: step, substeps, gravity, hard stops, actuator saturation |
//! | `stops.rs` | hard stops: which joints sit at a position limit, hits counted |
//! | `multibody.rs` | the robot's Rapier multibody built from the model: link bodies, colliders, joints, joint state |
//! | `world.rs` | [`SimWorld`]: building, state, the step; the public API of the sets below |
//! | `joint_losses.rs` | the URDF joint damping (implicit, exact for one joint: [`damping_diagonal`]) and Coulomb friction (a force-limited velocity constraint) inside Rapier's solver |
//! | `world_torques.rs` | [`SimWorld`]'s joint torques (clamp), the joint damping's per-step update, link forces, the stages of its step that apply them |
//! | `world_obstacles.rs` | [`SimWorld`]'s obstacles: adding, driving, reading back |
//! | `world_contacts.rs` | [`SimWorld`]'s contact read-out and `τ_ext` |
//! | `world_ideal.rs` | [`SimWorld`]'s ideal contact |
//! | `groups.rs` | collision groups: the robot's links meet obstacles only |
//! | `shape.rs` | [`ObstaclePart`], [`ObstacleShape`]: the one definition of obstacle geometry |
//! | `body_presets.rs` | [`ObstacleSpec`]'s hand, upper arm, chest and head: the body regions, sized from anthropometric tables |
//! | `region.rs` | [`BodyRegion`]: the body regions of ISO/TS 15066 and their contact limits |
//! | `obstacle.rs` | [`ObstacleSpec`], [`ObstacleMode`], [`Coupling`], [`Compliance`]: what an obstacle is |
//! | `obstacle_set.rs` | the world's set of obstacles: bodies, colliders, drivers, coupling springs |
//! | `soft.rs` | [`SoftPatch`]: soft-tissue contact, a penalty force on engine-detected manifolds |
//! | `contacts.rs` | [`LinkContact`]: contact forces on links read back, `τ_ext = −Σ J_cᵀ F` (Eq. 11) |
//! | `ideal.rs` | [`IdealContact`]: the paper's spring contact |
//! | `proximity.rs` | [`Proximity`]: link–obstacle distances, closest points and normals for avoidance |
//! | `separation.rs` | [`Separation`]: per obstacle the smallest distance and the largest approach speed, for speed and separation monitoring (exact, far pairs settled by bounds) |
//! | `soft_chatter.rs` | [`SoftChatter`]: a soft contact region that leaves and touches again every step or two (the step too long for its body) |
//! | `soft_min.rs` | [`DistanceGradient`]: the soft minimum of a link–obstacle distance, the avoidance row's continuous direction |
//!
//! Each set owns its fields and its handles; [`SimWorld`] passes them Rapier's body and
//! collider sets, so no file of the module imports [`SimWorld`] but its own `world*.rs`
//! (the parts of its `impl`, one concern each).
//!
//! Rapier's own step allocates internally (its multibody LU factors); the code here does
//! not allocate per step.

mod body_presets;
mod config;
mod contacts;
mod convert;
mod error;
mod groups;
mod ideal;
mod joint;
mod joint_losses;
mod mesh_collider;
mod multibody;
mod obstacle;
mod obstacle_handle;
mod obstacle_set;
mod proximity;
mod region;
mod self_proximity;
mod separation;
mod shape;
mod shape_distance;
mod slope_search;
mod soft;
mod soft_chatter;
mod soft_min;
mod stops;
mod world;
mod world_contacts;
mod world_ideal;
mod world_obstacles;
mod world_torques;

pub use body_presets::{REFERENCE_BODY_HEIGHT, REFERENCE_BODY_MASS};
pub use config::{CoriolisIntegration, EngineConfig, CONTACT_RECYCLE_DISTANCE};
pub use contacts::{LinkContact, MAX_CONTACTS};
pub use error::SimError;
pub use ideal::{IdealContact, IdealContactState};
pub(crate) use joint_losses::inverse_diagonal;
pub use joint_losses::{damping_diagonal, DAMPING_SERIES_BELOW};
pub use mesh_collider::{collider_triangles, MeshCollision, Triangles};
pub use obstacle::{
    hunt_crossley_restitution, Compliance, ContactLaw, Coupling, ObstacleMode, ObstacleSpec,
    FRICTION_DAMPING, FRICTION_STIFFNESS,
};
pub use obstacle_handle::ObstacleHandle;
pub use proximity::{LinkObstacleDistance, Proximity};
pub use region::BodyRegion;
pub use self_proximity::{LinkLinkDistance, SelfProximity};
pub use separation::{ObstacleApproach, Separation};
pub use shape::{mass_com_inertia, ObstaclePart, ObstacleShape};
pub use shape_distance::{collider_distance, ColliderDistance};
pub use soft::SoftPatch;
pub use soft_chatter::{SoftChatter, CHATTER_GAP, CHATTER_RETURNS, CHATTER_WINDOW};
pub use soft_min::{DistanceGradient, SOFT_MIN_SAMPLES, SOFT_MIN_TEMPERATURE};
pub use stops::STOP_TOLERANCE;
pub use world::SimWorld;
