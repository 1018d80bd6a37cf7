//! Errors of trajectory configuration (build time) and of the CLIK generator (run time).

/// A trajectory or observer configuration that cannot be used. Each message names the field.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ConfigError {
    #[error("{field}: must be finite, got {value}")]
    NotFinite { field: String, value: f64 },
    #[error("{field}: must be positive, got {value}")]
    NotPositive { field: String, value: f64 },
    #[error("{field}: must not be negative, got {value}")]
    Negative { field: String, value: f64 },
    #[error("{field}: expected {expected} values, got {got}")]
    Length {
        field: String,
        expected: usize,
        got: usize,
    },
    #[error("{field}: not a rotation matrix ({reason})")]
    NotRotation { field: String, reason: String },
    #[error("{field}: {reason}")]
    Invalid { field: String, reason: String },
    /// The CLIK generator refused its configuration.
    #[error("{field}: {source}")]
    Clik {
        field: String,
        #[source]
        source: ClikError,
    },
    /// A gain refused, naming its field.
    #[error(transparent)]
    Gain(#[from] crate::gain::FieldGainError),
    /// The momentum observer refused its initial state.
    #[error("{field}: {source}")]
    Observer {
        field: String,
        #[source]
        source: crate::estimation::ObserverError,
    },
}

/// A run-time failure of the CLIK generator (no panic in the per-step code).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ClikError {
    #[error("CLIK: step dt must be positive and finite, got {dt}")]
    BadStep { dt: f64 },
    #[error("CLIK: time went backwards (generator at t = {now}, asked for t = {asked})")]
    Backwards { now: f64, asked: f64 },
    #[error("CLIK: J Jᵀ + μ²I is not positive definite at t = {t} (NaN in the state?)")]
    Singular { t: f64 },
    #[error("CLIK: the state became non-finite at t = {t}")]
    NotFinite { t: f64 },
    #[error("CLIK: {what} has length {got}, the model has {expected} joints")]
    Length {
        what: &'static str,
        expected: usize,
        got: usize,
    },
}

/// Checks a number is finite.
pub(crate) fn finite(field: &str, value: f64) -> Result<f64, ConfigError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(ConfigError::NotFinite {
            field: field.to_string(),
            value,
        })
    }
}

/// Checks a number is finite and > 0.
pub(crate) fn positive(field: &str, value: f64) -> Result<f64, ConfigError> {
    finite(field, value)?;
    if value > 0.0 {
        Ok(value)
    } else {
        Err(ConfigError::NotPositive {
            field: field.to_string(),
            value,
        })
    }
}

/// Checks a number is finite and ≥ 0.
pub(crate) fn non_negative(field: &str, value: f64) -> Result<f64, ConfigError> {
    finite(field, value)?;
    if value >= 0.0 {
        Ok(value)
    } else {
        Err(ConfigError::Negative {
            field: field.to_string(),
            value,
        })
    }
}

/// Checks a list has `expected` finite values.
pub(crate) fn finite_list(field: &str, values: &[f64], expected: usize) -> Result<(), ConfigError> {
    if values.len() != expected {
        return Err(ConfigError::Length {
            field: field.to_string(),
            expected,
            got: values.len(),
        });
    }
    for (i, v) in values.iter().enumerate() {
        finite(&format!("{field}[{i}]"), *v)?;
    }
    Ok(())
}
