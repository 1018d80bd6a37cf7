//! `sensing.qd_source`: whether `q̇` is measured on its own or from the encoder.

use serde::Deserialize;

/// `sensing.qd_source`: what the measured `q̇` is made from.
///
/// ```
/// use nullspace::sensing::{QdSource, SensorConfig};
///
/// let config: SensorConfig = toml::from_str("q_counts = 1048576\nqd_source = \"encoder\"")?;
/// assert_eq!(config.qd_source, QdSource::Encoder);
/// assert_eq!(SensorConfig::default().qd_source, QdSource::Independent);
/// # Ok::<(), toml::de::Error>(())
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum QdSource {
    /// `"independent"`: the true `q̇` with its own bias and noise (`qd_bias`, `qd_sigma`),
    /// low-passed and delayed.
    #[default]
    Independent,
    /// `"encoder"`: the backward difference of the `q` channel's reading (quantized by
    /// `q_counts`, with `q`'s bias and noise) before its delay, `v_k = (q̃_k − q̃_{k−1})/dt`,
    /// then the `q̇` channel's low-pass (`qd_cutoff`) and delay. `qd_sigma` and `qd_bias`
    /// are refused (the velocity's errors are the encoder's).
    Encoder,
}
