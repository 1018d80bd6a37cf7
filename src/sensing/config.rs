//! `[sensing]`: the imperfections of the measurements, as a scene file gives them.

use nalgebra::DVector;
use serde::Deserialize;

use super::{ChannelSpec, QdSource, Sensors};
use crate::gain::{Gain, GainError, GainSign};

/// The scene's `[sensing]` section. Every field is off by default; per-joint values are one
/// number (every joint) or a list of `n`.
///
/// ```toml
/// [sensing]
/// seed = 7
/// q_sigma = 1e-4       # rad, encoder noise
/// q_counts = 2097152   # encoder counts per revolution (2^21)
/// qd_sigma = 2e-3      # rad/s
/// qd_cutoff = 100      # Hz, first-order low-pass on q̇
/// qd_source = "independent"  # or "encoder": q̇ from the difference of the measured q
/// tau_sigma = 0.2      # N·m, joint-torque sensor noise (tau_msr.source = "ideal")
/// tau_bias = 0.1       # N·m
/// tau_cutoff = 200     # Hz
/// delay = 2            # control steps, on q, q̇ and τ_msr
/// tau_delay = 1        # control steps, on the applied torque
/// ```
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorConfig {
    /// Seed of the noise generators (ChaCha8, one stream per channel and joint:
    /// [`noise_stream`](super::noise_stream)); default 0.
    #[serde(default)]
    pub seed: u64,
    /// White-noise standard deviation on `q` (rad, ≥ 0).
    pub q_sigma: Option<Gain>,
    /// White-noise standard deviation on `q̇` (rad/s, ≥ 0).
    pub qd_sigma: Option<Gain>,
    /// White-noise standard deviation on `τ_msr` (N·m, ≥ 0).
    pub tau_sigma: Option<Gain>,
    /// Bias on `q` (rad).
    pub q_bias: Option<Gain>,
    /// Bias on `q̇` (rad/s).
    pub qd_bias: Option<Gain>,
    /// Bias on `τ_msr` (N·m).
    pub tau_bias: Option<Gain>,
    /// Encoder counts per revolution: `q` is read in steps of `2π / q_counts`; 0: exact.
    #[serde(default)]
    pub q_counts: u64,
    /// Cut-off frequency (Hz) of the first-order low-pass on `q̇` (whatever its source); 0:
    /// none.
    #[serde(default)]
    pub qd_cutoff: f64,
    /// Where `q̇` comes from: its own sensor (default) or the encoder's position readings.
    #[serde(default)]
    pub qd_source: QdSource,
    /// Cut-off frequency (Hz) of the first-order low-pass on `τ_msr`; 0: none.
    #[serde(default)]
    pub tau_cutoff: f64,
    /// Delay (whole control steps) of every measurement: `q`, `q̇`, `τ_msr`.
    #[serde(default)]
    pub delay: usize,
    /// Delay (whole control steps) of the applied torque: the engine applies the controller's
    /// `τ` of `tau_delay` steps before.
    #[serde(default)]
    pub tau_delay: usize,
}

/// A `[sensing]` value that cannot be used, naming its field (below `sensing.`).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{field}: {message}")]
pub struct SensingError {
    /// The field, e.g. `q_sigma[2]`.
    pub field: String,
    /// What is wrong.
    pub message: String,
}

fn error(field: impl Into<String>, message: impl Into<String>) -> SensingError {
    SensingError {
        field: field.into(),
        message: message.into(),
    }
}

/// `g` as `n` entries (zero when absent), validated by [`Gain::diagonal`].
fn per_joint(
    g: &Option<Gain>,
    field: &str,
    n: usize,
    sign: GainSign,
) -> Result<DVector<f64>, SensingError> {
    let Some(g) = g else {
        return Ok(DVector::zeros(n));
    };
    g.diagonal_at(field, n, sign).map_err(|e| {
        let message = match e.error {
            GainError::Length { expected, got } => {
                format!("expected {expected} values (one per joint), got {got}")
            }
            ref e => e.to_string(),
        };
        error(e.field, message)
    })
}

fn cutoff(f: f64, field: &str) -> Result<f64, SensingError> {
    if !f.is_finite() || f < 0.0 {
        return Err(error(field, format!("must be ≥ 0 Hz, got {f}")));
    }
    Ok(f)
}

impl SensorConfig {
    /// Whether the torque-sensor settings (`tau_sigma`, `tau_bias`, `tau_cutoff`) are used.
    pub fn touches_tau(&self) -> bool {
        self.tau_sigma.is_some() || self.tau_bias.is_some() || self.tau_cutoff != 0.0
    }

    /// The channels of `q`, `q̇` and `τ_msr` for `n` joints, validated.
    pub fn channels(&self, n: usize) -> Result<[ChannelSpec; 3], SensingError> {
        let nonneg = GainSign::NonNegative;
        let quantum = match self.q_counts {
            0 => 0.0,
            c => std::f64::consts::TAU / c as f64,
        };
        let q = ChannelSpec {
            bias: per_joint(&self.q_bias, "q_bias", n, GainSign::Any)?,
            sigma: per_joint(&self.q_sigma, "q_sigma", n, nonneg)?,
            quantum,
            cutoff: 0.0,
            delay: self.delay,
        };
        if self.qd_source == QdSource::Encoder {
            for (field, value) in [("qd_sigma", &self.qd_sigma), ("qd_bias", &self.qd_bias)] {
                if value.is_some() {
                    let why = "not with qd_source = \"encoder\" (q̇ is the difference of the \
                               measured q: its errors are q's)";
                    return Err(error(field, why));
                }
            }
        }
        let qd = ChannelSpec {
            bias: per_joint(&self.qd_bias, "qd_bias", n, GainSign::Any)?,
            sigma: per_joint(&self.qd_sigma, "qd_sigma", n, nonneg)?,
            quantum: 0.0,
            cutoff: cutoff(self.qd_cutoff, "qd_cutoff")?,
            delay: self.delay,
        };
        let tau = ChannelSpec {
            bias: per_joint(&self.tau_bias, "tau_bias", n, GainSign::Any)?,
            sigma: per_joint(&self.tau_sigma, "tau_sigma", n, nonneg)?,
            quantum: 0.0,
            cutoff: cutoff(self.tau_cutoff, "tau_cutoff")?,
            delay: self.delay,
        };
        Ok([q, qd, tau])
    }

    /// The sensors of `n` joints at control step `dt` (s), validated, preallocated.
    pub fn build(&self, n: usize, dt: f64) -> Result<Sensors, SensingError> {
        let [q, qd, tau] = self.channels(n)?;
        let channels = [&q, &qd, &tau];
        Ok(Sensors::new(
            self.seed,
            channels,
            self.qd_source,
            self.tau_delay,
            dt,
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> SensorConfig {
        toml::from_str(text).expect("valid [sensing]")
    }

    #[test]
    fn per_joint_values_are_one_number_or_a_list_of_n() {
        let c = parse("q_sigma = 0.1\nqd_bias = [1, -2]\nq_counts = 4");
        let [q, qd, tau] = c.channels(2).unwrap();
        assert_eq!(q.sigma.as_slice(), &[0.1, 0.1]);
        assert_eq!(qd.bias.as_slice(), &[1.0, -2.0]);
        assert_eq!(q.quantum, std::f64::consts::FRAC_PI_2);
        assert_eq!(tau, ChannelSpec::exact(2));
        assert!(!c.touches_tau());
    }

    #[test]
    fn bad_values_name_their_field() {
        let e = parse("qd_sigma = [0.1, -1]").channels(2).unwrap_err();
        assert_eq!(e.field, "qd_sigma[1]");
        let e = parse("tau_bias = [1, 2, 3]").channels(2).unwrap_err();
        assert_eq!(e.field, "tau_bias");
        assert!(e.message.contains("expected 2 values"), "{e}");
        let e = parse("qd_cutoff = -1.0").channels(2).unwrap_err();
        assert_eq!(e.field, "qd_cutoff");
        assert!(toml::from_str::<SensorConfig>("q_noise = 1").is_err());
        let e = parse("qd_source = \"encoder\"\nqd_bias = 0.1")
            .channels(2)
            .unwrap_err();
        assert_eq!(e.field, "qd_bias");
        assert!(toml::from_str::<SensorConfig>("qd_source = \"tacho\"").is_err());
    }
}
