//! Imperfect sensing: what the controller measures of the true joint state and interaction
//! torque, and the delay of the torque it commands.
//!
//! A [`SensorConfig`] (the scene's `[sensing]` section, all off by default) builds
//! [`Sensors`]: one [`Channel`] per measured signal (`q`, `q̇`, `τ_msr`), each the pipeline
//! *bias + white noise → quantization → first-order low-pass → delay of whole steps*, and a
//! [`DelayLine`] on the applied torque; `q̇` is either measured on its own or, with
//! `qd_source = "encoder"`, the filtered backward difference of the measured `q`. Every buffer
//! is allocated when the sensors are built; a step allocates nothing. Each joint of each
//! channel draws its noise from its own ChaCha8 stream, derived from the scene's seed and the
//! channel's name and joint ([`noise_stream`]), so the same seed gives the same run and one
//! channel's settings never change another's noise.

mod channel;
mod config;
mod delay;
mod qd_source;
mod sensors;

pub use channel::{noise_stream, stream_id, Channel, ChannelSpec};
pub use config::{SensingError, SensorConfig};
pub use delay::DelayLine;
pub use qd_source::QdSource;
pub use sensors::Sensors;
