//! A gain given as one number or one number per axis/joint in a config file.

use nalgebra::DVector;
use serde::Deserialize;

use super::error::{finite, non_negative, positive, ConfigError};

/// A diagonal gain: `kp = 100` (every axis) or `kp = [100, 100, 50]` (per axis).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(untagged)]
pub enum Gain {
    /// The same value on every axis.
    Scalar(f64),
    /// One value per axis.
    PerAxis(Vec<f64>),
}

/// What a gain must satisfy.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GainSign {
    /// Every entry > 0.
    Positive,
    /// Every entry ≥ 0.
    NonNegative,
}

impl Gain {
    /// The diagonal as a vector of `n` entries, validated; `field` names the gain in errors.
    pub fn diagonal(
        &self,
        field: &str,
        n: usize,
        sign: GainSign,
    ) -> Result<DVector<f64>, ConfigError> {
        let check = |name: &str, v: f64| -> Result<f64, ConfigError> {
            finite(name, v)?;
            match sign {
                GainSign::Positive => positive(name, v),
                GainSign::NonNegative => non_negative(name, v),
            }
        };
        match self {
            Gain::Scalar(v) => Ok(DVector::from_element(n, check(field, *v)?)),
            Gain::PerAxis(values) => {
                if values.len() != n {
                    return Err(ConfigError::Length {
                        field: field.to_string(),
                        expected: n,
                        got: values.len(),
                    });
                }
                let mut d = DVector::zeros(n);
                for (i, v) in values.iter().enumerate() {
                    d[i] = check(&format!("{field}[{i}]"), *v)?;
                }
                Ok(d)
            }
        }
    }
}
