//! `nullspace`: dynamic multi-priority control of redundant robots (Sadeghian, Villani,
//! Keshmiri, Siciliano, *Robotica* 31(7), 2013) with an exact rigid-body model, simulated
//! in Rapier and recorded to Rerun.

pub mod control;
pub mod dynamics;
mod error_chain;
pub mod estimation;
pub mod gain;
pub mod model;
pub mod record;
pub mod scene;
pub mod sensing;
pub mod sim;
pub mod sweep;
pub mod trajectory;

pub use error_chain::error_chain;
