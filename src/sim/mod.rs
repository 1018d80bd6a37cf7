//! The Rapier world built from the same [`RobotModel`](crate::model::RobotModel) as the
//! controller's model: the robot as a multibody with a fixed base, driven by joint torques;
//! obstacles of rigid bodies; contact forces read back from the engine; the paper's ideal
//! spring contact.
//!
//! | file | concept |
//! |---|---|
//! | `config.rs` | [`EngineConfig`]: step, substeps, gravity |
//! | `world.rs` | [`SimWorld`]: building, state, torques, external forces, the step |
//! | `contacts.rs` | [`LinkContact`]: contact forces on links, `τ_ext = −Σ J_cᵀ F` (Eq. 11) |
//! | `shape.rs` | [`ObstaclePart`], [`ObstacleShape`]: the one definition of obstacle geometry |
//! | `obstacle.rs` | obstacles ([`ObstacleSpec`]) and the ideal contact ([`IdealContact`]) |
//!
//! Rapier's own step allocates internally (its multibody LU factors); the code here does
//! not allocate per step.

mod config;
mod contacts;
mod convert;
mod error;
mod obstacle;
mod shape;
mod world;

pub use config::EngineConfig;
pub use contacts::LinkContact;
pub use error::SimError;
pub use obstacle::{Coupling, IdealContact, IdealContactState, ObstacleMode, ObstacleSpec};
pub use shape::{ObstaclePart, ObstacleShape};
pub use world::{SimWorld, CONTACT_RECYCLE_DISTANCE, MAX_CONTACTS};
