//! Errors of loading and validating a robot model.

use std::path::PathBuf;

use super::InertiaDefect;

/// Everything that can be wrong with a robot description. Each message names the file,
/// link or joint at fault.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    /// The file cannot be read; the I/O error is the source.
    #[error("{path}: cannot read URDF")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The text is not a URDF `urdf_rs` can read; its error is the source.
    #[error("{file}: malformed URDF")]
    Parse {
        file: String,
        #[source]
        source: urdf_rs::UrdfError,
    },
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
    /// A collision mesh cannot be found or read (`message` says why, with the path tried).
    #[error("{file}: link '{link}': collision mesh {uri}: {message}")]
    Mesh {
        file: String,
        link: String,
        uri: String,
        message: String,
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

impl ModelError {
    /// The message followed by its sources (the [`InertiaDefect`] of a bad inertial, the I/O
    /// error of an unreadable file, the XML error of a malformed one), `": "`-separated, as
    /// `anyhow`'s `{:#}` prints it but always on one line (the first line of each source):
    /// for callers that keep an error as a string.
    ///
    /// ```
    /// use nullspace::model::RobotModel;
    ///
    /// let urdf = r#"<robot name="r"><link name="a"/><link name="b">
    ///   <inertial><mass value="-1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
    ///   <joint name="j" type="continuous"><parent link="a"/><child link="b"/></joint></robot>"#;
    /// let e = RobotModel::from_urdf_str(urdf, "b", "r.urdf").unwrap_err();
    /// assert_eq!(e.to_string(), "r.urdf: link 'b': inertial");
    /// assert_eq!(e.with_sources(), "r.urdf: link 'b': inertial: mass must be > 0, got -1");
    /// ```
    pub fn with_sources(&self) -> String {
        crate::error_chain(self)
    }
}
