//! Errors of the simulation layer.

/// What can go wrong when building or driving a [`SimWorld`](super::SimWorld).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SimError {
    /// A joint-space vector had the wrong length.
    #[error("{what} has length {got}, the robot has {expected} joints")]
    WrongLength {
        /// Which argument.
        what: &'static str,
        /// Its length.
        got: usize,
        /// The number of joints `n`.
        expected: usize,
    },
    /// A body index outside `0..=n`.
    #[error("body {body} does not exist (the robot has bodies 0..={last})")]
    NoSuchBody {
        /// The index given.
        body: usize,
        /// The last valid index `n`.
        last: usize,
    },
    /// An obstacle index that does not exist.
    #[error("obstacle {0} does not exist")]
    NoSuchObstacle(usize),
    /// A number that must be finite was NaN or infinite.
    #[error("{0} is not finite")]
    NotFinite(&'static str),
    /// An engine parameter is out of range.
    #[error("invalid engine configuration: {0}")]
    Config(String),
    /// The URDF model cannot be represented in the engine.
    #[error("model not supported by the engine: {0}")]
    Model(String),
    /// The Rapier state is not what this world built (an internal error).
    #[error("engine state inconsistent: {0}")]
    Engine(&'static str),
    /// A parameter of an obstacle is out of range.
    #[error("invalid obstacle: {0}")]
    Obstacle(String),
}
