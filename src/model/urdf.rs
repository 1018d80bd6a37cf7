//! URDF → [`RobotModel`]: the serial chain from the root link to a tip link.

use std::collections::HashMap;
use std::path::Path;

use nalgebra::{Isometry3, Matrix3, Unit, Vector3};

use super::{
    validate_inertial, Body, Frame, Geometry, Inertia, InertiaDefect, Joint, JointDynamics,
    JointKind, JointLimits, MeshPaths, ModelError, RobotModel, Shape,
};

use super::meshes::pose;

fn pose_finite(p: &urdf_rs::Pose) -> bool {
    p.xyz.iter().chain(p.rpy.iter()).all(|x| x.is_finite())
}

fn geometry(g: &urdf_rs::Geometry) -> Geometry {
    match g {
        urdf_rs::Geometry::Box { size } => Geometry::Box {
            size: Vector3::new(size[0], size[1], size[2]),
        },
        urdf_rs::Geometry::Cylinder { radius, length } => Geometry::Cylinder {
            radius: *radius,
            length: *length,
        },
        urdf_rs::Geometry::Capsule { radius, length } => Geometry::Capsule {
            radius: *radius,
            length: *length,
        },
        urdf_rs::Geometry::Sphere { radius } => Geometry::Sphere { radius: *radius },
        urdf_rs::Geometry::Mesh { filename, scale } => Geometry::Mesh {
            data: None,
            filename: filename.clone(),
            scale: scale
                .map(|s| Vector3::new(s[0], s[1], s[2]))
                .unwrap_or_else(|| Vector3::new(1.0, 1.0, 1.0)),
        },
    }
}

fn geometry_finite(g: &Geometry) -> bool {
    match g {
        Geometry::Box { size } => size.iter().all(|x| x.is_finite() && *x >= 0.0),
        Geometry::Cylinder { radius, length } | Geometry::Capsule { radius, length } => {
            radius.is_finite() && length.is_finite() && *radius >= 0.0 && *length >= 0.0
        }
        Geometry::Sphere { radius } => radius.is_finite() && *radius >= 0.0,
        Geometry::Mesh { scale, .. } => scale.iter().all(|x| x.is_finite()),
    }
}

impl RobotModel {
    /// Loads the chain from the URDF's root link to `tip` from a file.
    pub fn from_urdf_file(path: impl AsRef<Path>, tip: &str) -> Result<Self, ModelError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| ModelError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_urdf_str(&text, tip, &path.display().to_string())
    }

    /// Loads the chain as [`RobotModel::from_urdf_file`] does, then every collision mesh as
    /// `paths` says (stage *meshes*, [`MeshPaths`]): the engine builds colliders from them.
    ///
    /// ```
    /// use nullspace::model::{Geometry, MeshPaths, RobotModel};
    ///
    /// let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/robots/panda");
    /// let urdf = format!("{dir}/example-robot-data/robots/panda_description/urdf/panda.urdf");
    /// let paths = MeshPaths::new(format!("{dir}/example-robot-data/robots/panda_description/urdf"))
    ///     .package_dir(dir);
    /// let panda = RobotModel::from_urdf_file_with_meshes(&urdf, "panda_hand_tcp", &paths)?;
    /// assert_eq!(panda.nv(), 7);
    /// let loaded = |g: &Geometry| matches!(g, Geometry::Mesh { data: Some(_), .. });
    /// // The STL of links 0–7 and the hand (the fingers' collision shapes are boxes).
    /// assert_eq!(panda.collisions.iter().filter(|c| loaded(&c.geometry)).count(), 9);
    /// # Ok::<(), nullspace::model::ModelError>(())
    /// ```
    pub fn from_urdf_file_with_meshes(
        path: impl AsRef<Path>,
        tip: &str,
        paths: &MeshPaths,
    ) -> Result<Self, ModelError> {
        let path = path.as_ref();
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| ModelError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let robot = urdf_rs::read_from_string(&text).map_err(|source| ModelError::Parse {
            file: file.clone(),
            source,
        })?;
        let mut model = build(&robot, tip, &file)?;
        super::meshes::load_collision_meshes(&mut model, &robot, paths, &file)?;
        Ok(model)
    }

    /// Loads the chain from the URDF's root link to `tip` from URDF text; `file` names the
    /// source in error messages.
    pub fn from_urdf_str(text: &str, tip: &str, file: &str) -> Result<Self, ModelError> {
        let robot = urdf_rs::read_from_string(text).map_err(|source| ModelError::Parse {
            file: file.to_string(),
            source,
        })?;
        build(&robot, tip, file)
    }
}

/// The URDF → model pipeline, one named stage per call (MuJoCo's `mj_fwdPosition` style):
/// check the link tree, find its root, check the inertials, mark the chain from the root to
/// the tip, fold the tree into bodies (moving chain joints become joints, fixed joints are
/// merged and side branches lumped into their body), then order the frames and check the
/// moving bodies.
fn build(robot: &urdf_rs::Robot, tip: &str, file: &str) -> Result<RobotModel, ModelError> {
    let tree = Tree::parse(robot, file)?;
    let root = tree.root()?;
    tree.check_inertials()?;
    let on_chain = tree.chain_to(tip)?;
    let mut model = tree.fold(root, tip, &on_chain)?;
    tree.order_frames(&mut model, tip)?;
    tree.check_moving_bodies(&model, root, tip)?;
    Ok(model)
}

/// The URDF's links and joints, indexed: what every stage of [`build`] reads.
struct Tree<'a> {
    /// The parsed URDF.
    robot: &'a urdf_rs::Robot,
    /// File name for error messages.
    file: &'a str,
    /// Link index by name (all names unique).
    link_index: HashMap<&'a str, usize>,
    /// The joint whose child is link `l`, per link (`None` for the root).
    parent_joint: Vec<Option<usize>>,
    /// The joints whose parent is link `l`, per link, in URDF order.
    children: Vec<Vec<usize>>,
}

impl<'a> Tree<'a> {
    /// Stage *parse*: links with unique names; joints with unique names, existing links,
    /// one parent per link, finite origins and axes, limits without NaN.
    fn parse(robot: &'a urdf_rs::Robot, file: &'a str) -> Result<Self, ModelError> {
        if robot.links.is_empty() {
            return Err(ModelError::NoLinks { file: file.into() });
        }
        let mut link_index: HashMap<&str, usize> = HashMap::new();
        for (i, l) in robot.links.iter().enumerate() {
            if link_index.insert(l.name.as_str(), i).is_some() {
                return Err(ModelError::DuplicateLink {
                    file: file.into(),
                    link: l.name.clone(),
                });
            }
        }
        let n = robot.links.len();
        let mut tree = Tree {
            robot,
            file,
            link_index,
            parent_joint: vec![None; n],
            children: vec![Vec::new(); n],
        };
        let mut joint_names: HashMap<&str, ()> = HashMap::new();
        for (ji, j) in robot.joints.iter().enumerate() {
            if joint_names.insert(j.name.as_str(), ()).is_some() {
                return Err(ModelError::DuplicateJoint {
                    file: file.into(),
                    joint: j.name.clone(),
                });
            }
            tree.connect(ji)?;
            check_joint_numbers(j, file)?;
        }
        Ok(tree)
    }

    /// Enters joint `ji` as the parent of its child link and a child of its parent link.
    fn connect(&mut self, ji: usize) -> Result<(), ModelError> {
        let j = &self.robot.joints[ji];
        let find = |name: &str| {
            self.link_index
                .get(name)
                .copied()
                .ok_or_else(|| ModelError::MissingLink {
                    file: self.file.into(),
                    joint: j.name.clone(),
                    link: name.to_string(),
                })
        };
        let p = find(&j.parent.link)?;
        let c = find(&j.child.link)?;
        if let Some(first) = self.parent_joint[c] {
            return Err(ModelError::Loop {
                file: self.file.into(),
                link: j.child.link.clone(),
                first: self.robot.joints[first].name.clone(),
                second: j.name.clone(),
            });
        }
        self.parent_joint[c] = Some(ji);
        self.children[p].push(ji);
        Ok(())
    }

    /// The child link of joint `ji`.
    fn child(&self, ji: usize) -> usize {
        self.link_index[self.robot.joints[ji].child.link.as_str()]
    }

    /// Stage *root*: the one link without a parent, from which every link hangs.
    fn root(&self) -> Result<usize, ModelError> {
        let links = &self.robot.links;
        let roots: Vec<usize> = (0..links.len())
            .filter(|&i| self.parent_joint[i].is_none())
            .collect();
        let root = match roots.as_slice() {
            [] => {
                return Err(ModelError::NoRoot {
                    file: self.file.into(),
                })
            }
            [r] => *r,
            many => {
                return Err(ModelError::ManyRoots {
                    file: self.file.into(),
                    roots: many
                        .iter()
                        .map(|&i| format!("'{}'", links[i].name))
                        .collect::<Vec<_>>()
                        .join(", "),
                })
            }
        };
        // A link on a cycle of its own has a parent but is never reached from the root.
        let mut reached = vec![false; links.len()];
        let mut stack = vec![root];
        while let Some(l) = stack.pop() {
            reached[l] = true;
            stack.extend(self.children[l].iter().map(|&ji| self.child(ji)));
        }
        match reached.iter().position(|r| !r) {
            Some(l) => Err(ModelError::Unreachable {
                file: self.file.into(),
                link: links[l].name.clone(),
            }),
            None => Ok(root),
        }
    }

    /// Stage *inertials*: every link's inertial is finite and physical.
    fn check_inertials(&self) -> Result<(), ModelError> {
        for l in &self.robot.links {
            let inr = &l.inertial;
            if !pose_finite(&inr.origin) {
                return Err(ModelError::NotFinite {
                    file: self.file.into(),
                    link: l.name.clone(),
                    field: "inertial origin".into(),
                });
            }
            let i_c = inertia_tensor(&inr.inertia);
            validate_inertial(inr.mass.value, &i_c).map_err(|defect| ModelError::BadInertia {
                file: self.file.into(),
                link: l.name.clone(),
                context: "inertial",
                defect,
            })?;
        }
        Ok(())
    }

    /// Stage *chain*: which links lie on the path from the root to `tip`.
    fn chain_to(&self, tip: &str) -> Result<Vec<bool>, ModelError> {
        let tip_link = *self
            .link_index
            .get(tip)
            .ok_or_else(|| ModelError::UnknownTip {
                file: self.file.into(),
                tip: tip.to_string(),
                known: link_names(self.robot.links.iter().map(|l| l.name.as_str())),
            })?;
        let mut on_chain = vec![false; self.robot.links.len()];
        let mut l = tip_link;
        on_chain[l] = true;
        while let Some(j) = self.parent_joint[l] {
            l = self.link_index[self.robot.joints[j].parent.link.as_str()];
            on_chain[l] = true;
        }
        Ok(on_chain)
    }

    /// Stage *fold*: depth-first from the root, each link becomes a frame on a body
    /// ([`attach_link`]: its inertia and shapes added to that body); the joint to each child
    /// either starts a new body ([`start_body`], a moving joint on the chain, with
    /// [`path_joint`]'s kind, axis and limits) or folds the child into the current body
    /// ([`merge_fixed`], [`lump_side_branch`]).
    fn fold(&self, root: usize, tip: &str, on_chain: &[bool]) -> Result<RobotModel, ModelError> {
        let mut model = empty_model(&self.robot.name, &self.robot.links[root].name);
        // (link, body, placement of the link frame in the body frame)
        // (link, body, placement, whether the link is beyond the tip)
        let mut stack = vec![(root, 0usize, Isometry3::identity(), false)];
        while let Some((li, body, t, beyond)) = stack.pop() {
            attach_link(&mut model, &self.robot.links[li], body, &t, self.file)?;
            let beyond = beyond || self.robot.links[li].name == tip;
            // Children in reverse so that the first child is visited first.
            for &ji in self.children[li].iter().rev() {
                let j = &self.robot.joints[ji];
                let ci = self.child(ji);
                let origin = t * pose(&j.origin);
                let moving = !matches!(j.joint_type, urdf_rs::JointType::Fixed);
                let next = if moving && on_chain[ci] {
                    start_body(&mut model, j, origin, self.file)?
                } else if moving && !beyond {
                    let chain = (self.robot.links[root].name.as_str(), tip);
                    lump_side_branch(&mut model, j, chain, body, origin)
                } else {
                    // Fixed, or beyond the tip: the links the user cut off by choosing the
                    // tip are held at zero on the tip's body, without a warning.
                    merge_fixed(body, origin)
                };
                stack.push((ci, next.0, next.1, beyond));
            }
        }
        Ok(model)
    }

    /// Stage *frames*: frames in URDF link order (predictable lookups), and the tip's frame.
    fn order_frames(&self, model: &mut RobotModel, tip: &str) -> Result<(), ModelError> {
        model
            .frames
            .sort_by_key(|f| self.link_index[f.name.as_str()]);
        // Every link on the chain has a frame, the tip among them; a missing one is an
        // error, never a panic.
        model.tip = model.frame_id(tip).ok_or_else(|| ModelError::UnknownTip {
            file: self.file.into(),
            tip: tip.to_string(),
            known: link_names(model.frames.iter().map(|f| f.name.as_str())),
        })?;
        Ok(())
    }

    /// Stage *bodies*: at least one moving joint, and every moving body (with the links
    /// lumped into it) physical and with mass.
    fn check_moving_bodies(
        &self,
        model: &RobotModel,
        root: usize,
        tip: &str,
    ) -> Result<(), ModelError> {
        if model.joints.is_empty() {
            return Err(ModelError::NoDof {
                file: self.file.into(),
                root: self.robot.links[root].name.clone(),
                tip: tip.to_string(),
            });
        }
        for b in &model.bodies[1..] {
            let bad = |context, defect| ModelError::BadInertia {
                file: self.file.into(),
                link: b.name.clone(),
                context,
                defect,
            };
            validate_inertial(b.inertia.mass, &b.inertia.inertia_at_com())
                .map_err(|d| bad("moving body (with the links fixed to it)", d))?;
            if b.inertia.mass <= 0.0 {
                return Err(bad(
                    "moving body has no mass",
                    InertiaDefect::Mass(b.inertia.mass),
                ));
            }
        }
        Ok(())
    }
}

/// Where a child link goes, as `(body, placement in the body frame)`.
type Placement = (usize, Isometry3<f64>);

/// A moving joint on the chain: a new joint (kind, axis, limits) and a new body, whose frame
/// is the child link's.
fn start_body(
    model: &mut RobotModel,
    j: &urdf_rs::Joint,
    origin: Isometry3<f64>,
    file: &str,
) -> Result<Placement, ModelError> {
    let joint = path_joint(j, origin, file, &mut model.warnings)?;
    model.joints.push(joint);
    model.bodies.push(Body {
        name: j.child.link.clone(),
        inertia: Inertia::zero(),
    });
    Ok((model.bodies.len() - 1, Isometry3::identity()))
}

/// Stage *merge fixed joints*: the child link is fixed on the current body at `origin`.
fn merge_fixed(body: usize, origin: Isometry3<f64>) -> Placement {
    (body, origin)
}

/// Stage *lump side branches*: a moving joint off the chain `(root, tip)` is held at zero and
/// its child lumped into the current body, with a warning.
fn lump_side_branch(
    model: &mut RobotModel,
    j: &urdf_rs::Joint,
    (root, tip): (&str, &str),
    body: usize,
    origin: Isometry3<f64>,
) -> Placement {
    let into = &model.bodies[body].name;
    model.warnings.push(format!(
        "joint '{}' is off the chain from '{root}' to '{tip}': held fixed at zero, link '{}' lumped into '{into}'",
        j.name, j.child.link
    ));
    (body, origin)
}

/// A joint's origin and axis are finite and its limits have no NaN.
fn check_joint_numbers(j: &urdf_rs::Joint, file: &str) -> Result<(), ModelError> {
    let bad = |message: &str| ModelError::BadJoint {
        file: file.into(),
        joint: j.name.clone(),
        message: message.into(),
    };
    if !pose_finite(&j.origin) || j.axis.xyz.iter().any(|x| !x.is_finite()) {
        return Err(bad("origin or axis has a non-finite number"));
    }
    let l = &j.limit;
    if [l.lower, l.upper, l.effort, l.velocity]
        .iter()
        .any(|x| x.is_nan())
    {
        return Err(bad("limit has a NaN"));
    }
    Ok(())
}

/// Names for an error message: `a, b, c`.
fn link_names<'n>(names: impl Iterator<Item = &'n str>) -> String {
    names.collect::<Vec<_>>().join(", ")
}

/// A model with the fixed root body only, gravity `[0, 0, −9.81]`.
fn empty_model(name: &str, root: &str) -> RobotModel {
    RobotModel {
        name: name.to_string(),
        joints: Vec::new(),
        bodies: vec![Body {
            name: root.to_string(),
            inertia: Inertia::zero(),
        }],
        frames: Vec::new(),
        collisions: Vec::new(),
        visuals: Vec::new(),
        mesh_paths: None,
        tip: 0,
        gravity: Vector3::new(0.0, 0.0, -9.81),
        warnings: Vec::new(),
    }
}

/// Fixes `link` on `body` at placement `t`: its frame, its inertia added to the body's, its
/// collision and visual shapes.
fn attach_link(
    model: &mut RobotModel,
    link: &urdf_rs::Link,
    body: usize,
    t: &Isometry3<f64>,
    file: &str,
) -> Result<(), ModelError> {
    model.frames.push(Frame {
        name: link.name.clone(),
        body,
        placement: *t,
    });
    let inr = &link.inertial;
    let x_in = pose(&inr.origin);
    let r = x_in.rotation.to_rotation_matrix();
    let i_link = Inertia::from_com(
        inr.mass.value,
        x_in.translation.vector,
        r.matrix() * inertia_tensor(&inr.inertia) * r.matrix().transpose(),
    );
    model.bodies[body].inertia.add(&i_link.transformed(t));
    let collisions = link.collision.iter().map(|c| (&c.origin, &c.geometry));
    push_shapes(&mut model.collisions, &link.name, body, t, collisions, file)?;
    let visuals = link.visual.iter().map(|v| (&v.origin, &v.geometry));
    push_shapes(&mut model.visuals, &link.name, body, t, visuals, file)
}

/// Appends the shapes `(origin, geometry)` of link `link` fixed on `body` at `t` to `out`.
fn push_shapes<'g>(
    out: &mut Vec<Shape>,
    link: &str,
    body: usize,
    t: &Isometry3<f64>,
    shapes: impl Iterator<Item = (&'g urdf_rs::Pose, &'g urdf_rs::Geometry)>,
    file: &str,
) -> Result<(), ModelError> {
    for (origin, g) in shapes {
        push_shape(out, link, body, t * pose(origin), g, file)?;
    }
    Ok(())
}

fn push_shape(
    out: &mut Vec<Shape>,
    link: &str,
    body: usize,
    placement: Isometry3<f64>,
    g: &urdf_rs::Geometry,
    file: &str,
) -> Result<(), ModelError> {
    let geometry = geometry(g);
    if !geometry_finite(&geometry) || !placement.translation.vector.iter().all(|x| x.is_finite()) {
        return Err(ModelError::NotFinite {
            file: file.to_string(),
            link: link.to_string(),
            field: "geometry".into(),
        });
    }
    out.push(Shape {
        link: link.to_string(),
        body,
        placement,
        geometry,
    });
    Ok(())
}

fn inertia_tensor(i: &urdf_rs::Inertia) -> Matrix3<f64> {
    Matrix3::new(
        i.ixx, i.ixy, i.ixz, //
        i.ixy, i.iyy, i.iyz, //
        i.ixz, i.iyz, i.izz,
    )
}

/// The joint of the chain from URDF joint `j`, placed at `placement` in its parent body:
/// its kind, unit axis and limits.
fn path_joint(
    j: &urdf_rs::Joint,
    placement: Isometry3<f64>,
    file: &str,
    warnings: &mut Vec<String>,
) -> Result<Joint, ModelError> {
    let bad = |message: String| ModelError::BadJoint {
        file: file.to_string(),
        joint: j.name.clone(),
        message,
    };
    let kind = match j.joint_type {
        urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => JointKind::Revolute,
        urdf_rs::JointType::Prismatic => JointKind::Prismatic,
        ref other => {
            return Err(ModelError::UnsupportedJoint {
                file: file.to_string(),
                joint: j.name.clone(),
                kind: format!("{other:?}").to_lowercase(),
            })
        }
    };
    let a = Vector3::new(j.axis.xyz[0], j.axis.xyz[1], j.axis.xyz[2]);
    let axis = Unit::try_new(a, 1e-9).ok_or_else(|| bad("axis has zero length".into()))?;
    Ok(Joint {
        name: j.name.clone(),
        kind,
        placement,
        axis,
        limits: joint_limits(j, warnings).map_err(bad)?,
        dynamics: joint_dynamics(j).map_err(bad)?,
    })
}

/// Stage *dynamics*: a joint's URDF `<dynamics damping friction>` (both finite, ≥ 0).
fn joint_dynamics(j: &urdf_rs::Joint) -> Result<JointDynamics, String> {
    let Some(d) = &j.dynamics else {
        return Ok(JointDynamics::default());
    };
    let ok = |x: f64| x.is_finite() && x >= 0.0;
    if !ok(d.damping) || !ok(d.friction) {
        return Err("dynamics damping and friction must be finite and ≥ 0".into());
    }
    Ok(JointDynamics {
        damping: d.damping,
        friction: d.friction,
    })
}

/// Stage *limits*: a joint's position, velocity and effort limits. A continuous joint, or
/// one with `lower = upper = 0`, has no position limits (the latter with a warning); a
/// velocity or effort limit of 0 means none.
fn joint_limits(j: &urdf_rs::Joint, warnings: &mut Vec<String>) -> Result<JointLimits, String> {
    let l = &j.limit;
    let continuous = matches!(j.joint_type, urdf_rs::JointType::Continuous);
    let (lower, upper) = if continuous || (l.lower == 0.0 && l.upper == 0.0) {
        if !continuous {
            warnings.push(format!(
                "joint '{}' has no position limits: treated as unlimited",
                j.name
            ));
        }
        (f64::NEG_INFINITY, f64::INFINITY)
    } else {
        (l.lower, l.upper)
    };
    if lower > upper {
        return Err(format!("lower limit {lower} is above upper limit {upper}"));
    }
    if l.velocity < 0.0 || l.effort < 0.0 {
        return Err("velocity and effort limits must be ≥ 0".into());
    }
    let unlimited = |x: f64| if x > 0.0 { x } else { f64::INFINITY };
    Ok(JointLimits {
        lower,
        upper,
        velocity: unlimited(l.velocity),
        effort: unlimited(l.effort),
    })
}
