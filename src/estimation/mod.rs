//! Estimation of the external joint torque `τ_ext` of Eq. (11) from `q`, `q̇`, the applied
//! `τ` and the model: the generalized-momentum residual observer ([`MomentumObserver`]).

mod error;
mod momentum_observer;

pub use error::ObserverError;
pub use momentum_observer::{MomentumObserver, ObserverConfig, STICK_VELOCITY};
