//! The diagonal gains of the trajectory generators, with errors naming the config field.

use nalgebra::DVector;

use crate::gain::GainError;
pub use crate::gain::{Gain, GainSign};

use super::error::ConfigError;

/// The diagonal of `g` as `n` validated entries; errors name `field` (`field[i]` for an entry).
pub(crate) fn diagonal(
    g: &Gain,
    field: &str,
    n: usize,
    sign: GainSign,
) -> Result<DVector<f64>, ConfigError> {
    g.diagonal(n, sign).map_err(|e| {
        let field = e.field(field);
        match e {
            GainError::Length { expected, got } => ConfigError::Length {
                field,
                expected,
                got,
            },
            GainError::NotFinite { value, .. } => ConfigError::NotFinite { field, value },
            GainError::NotPositive { value, .. } => ConfigError::NotPositive { field, value },
            GainError::Negative { value, .. } => ConfigError::Negative { field, value },
        }
    })
}
