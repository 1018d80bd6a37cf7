//! Imperfect sensing: what the controller measures of the true joint state and interaction
//! torque, and the delay of the torque it commands.
//!
//! A [`SensorConfig`] (the scene's `[sensing]` section, all off by default) builds
//! [`Sensors`]: one [`Channel`] per measured signal (`q`, `q̇`, `τ_msr`), each the pipeline
//! *bias + white noise → quantization → first-order low-pass → delay of whole steps*, and a
//! [`DelayLine`] on the applied torque. Every buffer is allocated when the sensors are built;
//! a step allocates nothing. The noise comes from a seeded ChaCha8 generator, so the same
//! seed gives the same run.

mod channel;
mod config;
mod delay;
mod sensors;

pub use channel::{Channel, ChannelSpec};
pub use config::{SensingError, SensorConfig};
pub use delay::DelayLine;
pub use sensors::Sensors;
