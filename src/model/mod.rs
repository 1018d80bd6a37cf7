//! The robot model: an immutable description of a serial kinematic chain.
//!
//! Built once from a URDF ([`RobotModel::from_urdf_file`]); the algorithms in
//! [`crate::dynamics`] read it and write their results into a [`crate::dynamics::Data`].
//! Body `0` is the fixed root; body `i` (1..=n) is the link moved by joint `i`, and its frame
//! is the frame of joint `i`.

mod error;
mod inertia;
mod joint;
mod mesh;
mod mesh_path;
mod meshes;
mod perturb;
mod segment;
mod small;
pub mod synthetic;
mod urdf;

pub use error::ModelError;
pub use inertia::{validate_inertial, Inertia, InertiaDefect};
pub use joint::{BodyRates, Joint, JointDynamics, JointKind, JointLimits};
pub use mesh::MeshData;
pub use mesh_path::{MeshPaths, MissingMeshes};
pub use meshes::bounding_capsule;
pub use perturb::{perturb_inertia, BodyFactors, InertialPerturbation, PerturbationError};
pub(crate) use segment::segment_segment;
pub(crate) use small::{mul3, skew};

use nalgebra::{Isometry3, Vector3};

/// A rigid body of the chain: the URDF link that a joint moves, with every link fixed to it.
#[derive(Clone, Debug)]
pub struct Body {
    /// Name of the URDF link whose frame is this body's frame.
    pub name: String,
    /// Lumped inertia in the body frame (the moving link and everything fixed to it).
    pub inertia: Inertia,
}

/// A named frame fixed on a body: every URDF link has one.
#[derive(Clone, Debug)]
pub struct Frame {
    /// Link name.
    pub name: String,
    /// Index of the body it is fixed on (0 = root).
    pub body: usize,
    /// Placement in the body frame.
    pub placement: Isometry3<f64>,
}

/// Primitive or mesh geometry from a URDF `<visual>` or `<collision>`.
#[derive(Clone, Debug, PartialEq)]
pub enum Geometry {
    /// Box with full side lengths (m).
    Box { size: Vector3<f64> },
    /// Cylinder along its local z axis.
    Cylinder { radius: f64, length: f64 },
    /// Capsule along its local z axis; `length` is the cylindrical part.
    Capsule { radius: f64, length: f64 },
    /// Sphere.
    Sphere { radius: f64 },
    /// Mesh file: `filename` is the URDF's URI, `scale` its per-axis scale.
    Mesh {
        filename: String,
        scale: Vector3<f64>,
        /// The triangles, scaled, once loaded: collision meshes of a model from
        /// [`RobotModel::from_urdf_file_with_meshes`]; `None` otherwise (visual meshes, and
        /// every mesh of [`RobotModel::from_urdf_file`], where a missing file is no error).
        data: Option<std::sync::Arc<MeshData>>,
    },
}

/// A piece of geometry fixed on a body.
#[derive(Clone, Debug)]
pub struct Shape {
    /// URDF link it came from.
    pub link: String,
    /// Index of the body it is fixed on.
    pub body: usize,
    /// Placement in the body frame.
    pub placement: Isometry3<f64>,
    /// The geometry.
    pub geometry: Geometry,
}

/// Index of a frame in [`RobotModel::frames`].
pub type FrameId = usize;

/// A point fixed on a body, given in that body's frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinkPoint {
    /// Body index (0 = root).
    pub body: usize,
    /// Position in the body frame (m).
    pub offset: Vector3<f64>,
}

/// The immutable model of a serial chain from a root link to a tip link.
///
/// # Examples
///
/// Load the LWR and look up its parts by name:
///
/// ```
/// use nullspace::model::{JointKind, RobotModel};
///
/// let path = concat!(env!("CARGO_MANIFEST_DIR"), "/robots/lwr4.urdf");
/// let model = RobotModel::from_urdf_file(path, "tool")?;
/// assert_eq!(model.nv(), 7);
/// assert_eq!(model.bodies.len(), 8); // the fixed root and the 7 moving bodies
/// assert_eq!(model.frames[model.tip].name, "tool");
/// let elbow = model.joint_id("joint_4").expect("the LWR has a joint 4");
/// assert_eq!(model.joints[elbow].kind, JointKind::Revolute);
/// # Ok::<(), nullspace::model::ModelError>(())
/// ```
///
/// Or build one from URDF text (here a synthetic 3-joint arm):
///
/// ```
/// use nullspace::model::{synthetic::serial_chain_urdf, RobotModel};
///
/// let model = RobotModel::from_urdf_str(&serial_chain_urdf(3), "tool", "chain3.urdf")?;
/// assert_eq!(model.nv(), 3);
/// assert!(model.moving_mass() > 0.0);
/// # Ok::<(), nullspace::model::ModelError>(())
/// ```
#[derive(Clone, Debug)]
pub struct RobotModel {
    /// URDF robot name.
    pub name: String,
    /// The moving joints from root to tip, `n` of them (`joints[i-1]` moves body `i`).
    pub joints: Vec<Joint>,
    /// The bodies, `n + 1` of them: `bodies[0]` is the fixed root.
    pub bodies: Vec<Body>,
    /// Every link of the URDF as a named frame.
    pub frames: Vec<Frame>,
    /// Collision geometry of every link, attached to its body.
    pub collisions: Vec<Shape>,
    /// Visual geometry of every link, attached to its body.
    pub visuals: Vec<Shape>,
    /// How the mesh URIs were resolved, when the collision meshes were loaded
    /// ([`RobotModel::from_urdf_file_with_meshes`]): the recording resolves the visual
    /// meshes the same way.
    pub mesh_paths: Option<MeshPaths>,
    /// Frame of the tip link.
    pub tip: FrameId,
    /// Gravity in the root frame (m/s²), `[0, 0, −9.81]` by default.
    pub gravity: Vector3<f64>,
    /// What the loader simplified (side branches frozen, ...): for the user to see.
    pub warnings: Vec<String>,
}

impl RobotModel {
    /// Number of degrees of freedom `n`.
    pub fn nv(&self) -> usize {
        self.joints.len()
    }

    /// The frame of a link by name.
    pub fn frame_id(&self, name: &str) -> Option<FrameId> {
        self.frames.iter().position(|f| f.name == name)
    }

    /// The point at `offset` (in the frame's axes) from the origin of frame `frame`.
    pub fn frame_point(&self, frame: FrameId, offset: Vector3<f64>) -> LinkPoint {
        let f = &self.frames[frame];
        LinkPoint {
            body: f.body,
            offset: (f.placement * nalgebra::Point3::from(offset)).coords,
        }
    }

    /// Index of a joint by name.
    pub fn joint_id(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// Total mass of the moving bodies (kg).
    pub fn moving_mass(&self) -> f64 {
        self.bodies[1..].iter().map(|b| b.inertia.mass).sum()
    }
}
