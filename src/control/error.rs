//! Errors of the controller: bad configuration (at [`Controller::new`](super::Controller::new))
//! or a numerical failure in a step.

/// Task `k` (0-based index) as the messages name it: its number from 1, as a scene file and
/// the summaries count, with its index, `task 2 (tasks[1])`.
pub(crate) fn task_label(k: usize) -> String {
    format!("task {} (tasks[{k}])", k + 1)
}

/// What went wrong building or stepping a controller.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ControlError {
    /// The configuration lists no task.
    #[error("the controller has no task")]
    NoTasks,
    /// A task names a frame the model does not have.
    #[error("tasks[{task}]: unknown frame `{frame}`")]
    UnknownFrame { task: usize, frame: String },
    /// A joint number outside `0..n` (the library counts joints from 0; a scene file
    /// counts from 1 and converts).
    #[error("tasks[{task}]: joint {joint} is not in 0..{n}")]
    BadJoint { task: usize, joint: usize, n: usize },
    /// A joint-subset task lists no joint.
    #[error("tasks[{task}]: lists no joint")]
    NoJoints { task: usize },
    /// A gain, inertia or reference vector has the wrong length.
    #[error("{what}: expected {expected} values, got {got}")]
    BadLength {
        what: String,
        expected: usize,
        got: usize,
    },
    /// A gain or parameter is negative, not finite or otherwise invalid.
    #[error("invalid parameter: {0}")]
    BadParameter(String),
    /// A field of the configuration is invalid; `field` is its path in the config as a file
    /// gives it (`tasks[0].kp`, `singular.b`; tasks counted from 0).
    #[error("{field}: {message}")]
    Field { field: String, message: String },
    /// A gain of the configuration is refused; `field` is its path (`tasks[0].kp[2]`).
    #[error("{field}: {source}")]
    Gain {
        field: String,
        #[source]
        source: crate::gain::GainError,
    },
    /// The singular treatment names a task that is not a PD task of the list (0-based).
    #[error("singular treatment task {task} must be a PD task of the list (0..{tasks})")]
    SingularTask { task: usize, tasks: usize },
    /// A reference of the wrong variant for its task.
    #[error("tasks[{task}]: a {expected} task takes a {expected} reference, got {got}")]
    ReferenceKind {
        task: usize,
        expected: &'static str,
        got: &'static str,
    },
    /// A reference slice of the wrong length.
    #[error("tasks[{task}] reference {what}: expected {expected} values, got {got}")]
    ReferenceLength {
        task: usize,
        what: &'static str,
        expected: usize,
        got: usize,
    },
    /// A task kind that must come last (null-space velocity, null-space impedance) is not last,
    /// or has no task above it.
    #[error("tasks[{task}]: {reason}")]
    BadTaskOrder { task: usize, reason: String },
    /// The chosen controller kind cannot run this task list.
    #[error("unsupported combination: {0}")]
    Unsupported(String),
    /// No task with this index (tasks are numbered from 0).
    #[error("no task tasks[{0}]")]
    NoSuchTask(usize),
    /// An input vector has the wrong length.
    #[error("{what}: expected length {expected}, got {got}")]
    Dimension {
        what: &'static str,
        expected: usize,
        got: usize,
    },
    /// An input or intermediate was NaN or infinite.
    #[error("non-finite value in {0}")]
    NonFinite(&'static str),
    /// Jacobi SVD did not converge.
    #[error("SVD did not converge")]
    SvdNoConvergence,
    /// A matrix that must be positive definite was not.
    #[error("{0} is not positive definite")]
    NotPositiveDefinite(&'static str),
    /// A matrix that must be invertible was singular.
    #[error("{0} is singular")]
    Singular(&'static str),
    /// The mass matrix failed its Cholesky factorisation.
    #[error(transparent)]
    MassMatrix(#[from] crate::dynamics::NotPositiveDefinite),
}
