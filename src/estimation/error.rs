//! The observer's run-time errors.

/// A run-time failure of the observer (no panic in the per-step code).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ObserverError {
    #[error("observer: {what} has length {got}, the model has {expected} joints")]
    Length {
        what: &'static str,
        expected: usize,
        got: usize,
    },
    #[error("observer: step dt must be positive and finite, got {dt}")]
    BadStep { dt: f64 },
    #[error("observer: {what} is not finite")]
    NotFinite { what: &'static str },
}
