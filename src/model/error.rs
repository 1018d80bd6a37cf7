//! Errors of loading and validating a robot model.

use std::path::PathBuf;

use super::InertiaDefect;

/// Everything that can be wrong with a robot description. Each message names the file,
/// link or joint at fault.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    #[error("{path}: cannot read URDF: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{file}: malformed URDF: {message}")]
    Parse { file: String, message: String },
    #[error("{file}: the URDF has no links")]
    NoLinks { file: String },
    #[error("{file}: no root link (every link is the child of a joint: the joints form a loop)")]
    NoRoot { file: String },
    #[error("{file}: more than one root link: {roots}")]
    ManyRoots { file: String, roots: String },
    #[error("{file}: two links are named '{link}'")]
    DuplicateLink { file: String, link: String },
    #[error("{file}: two joints are named '{joint}'")]
    DuplicateJoint { file: String, joint: String },
    #[error("{file}: joint '{joint}' names link '{link}', which does not exist")]
    MissingLink {
        file: String,
        joint: String,
        link: String,
    },
    #[error("{file}: link '{link}' is the child of joints '{first}' and '{second}' (a loop)")]
    Loop {
        file: String,
        link: String,
        first: String,
        second: String,
    },
    #[error("{file}: link '{link}' is not connected to the root (its joints form a loop)")]
    Unreachable { file: String, link: String },
    #[error("{file}: joint '{joint}' has type '{kind}', which a serial chain cannot hold")]
    UnsupportedJoint {
        file: String,
        joint: String,
        kind: String,
    },
    #[error("{file}: joint '{joint}': {message}")]
    BadJoint {
        file: String,
        joint: String,
        message: String,
    },
    /// An inertial (or a moving body, with the links lumped into it) is not physical:
    /// `context` says which, `defect` how.
    #[error("{file}: link '{link}': {context}")]
    BadInertia {
        file: String,
        link: String,
        context: &'static str,
        #[source]
        defect: InertiaDefect,
    },
    #[error("{file}: link '{link}': {field} has a non-finite number")]
    NotFinite {
        file: String,
        link: String,
        field: String,
    },
    #[error("{file}: unknown tip link '{tip}' (links: {known})")]
    UnknownTip {
        file: String,
        tip: String,
        known: String,
    },
    #[error("{file}: the chain from '{root}' to '{tip}' has no moving joint")]
    NoDof {
        file: String,
        root: String,
        tip: String,
    },
}
