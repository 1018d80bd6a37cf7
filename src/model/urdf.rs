//! URDF → [`RobotModel`]: the serial chain from the root link to a tip link.

use std::collections::HashMap;
use std::path::Path;

use nalgebra::{Isometry3, Matrix3, Translation3, Unit, UnitQuaternion, Vector3};

use super::{
    validate_inertial, Body, Frame, Geometry, Inertia, Joint, JointKind, JointLimits, ModelError,
    RobotModel, Shape,
};

/// URDF pose → isometry (`rpy` is roll about x, then pitch about y, then yaw about z, fixed axes).
fn pose(p: &urdf_rs::Pose) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(p.xyz[0], p.xyz[1], p.xyz[2]),
        UnitQuaternion::from_euler_angles(p.rpy[0], p.rpy[1], p.rpy[2]),
    )
}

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

    /// Loads the chain from the URDF's root link to `tip` from URDF text; `file` names the
    /// source in error messages.
    pub fn from_urdf_str(text: &str, tip: &str, file: &str) -> Result<Self, ModelError> {
        let robot = urdf_rs::read_from_string(text).map_err(|e| ModelError::Parse {
            file: file.to_string(),
            message: e.to_string().lines().next().unwrap_or("").to_string(),
        })?;
        build(&robot, tip, file)
    }
}

fn build(robot: &urdf_rs::Robot, tip: &str, file: &str) -> Result<RobotModel, ModelError> {
    let file_s = || file.to_string();
    if robot.links.is_empty() {
        return Err(ModelError::NoLinks { file: file_s() });
    }
    // Links by name, unique.
    let mut link_index: HashMap<&str, usize> = HashMap::new();
    for (i, l) in robot.links.iter().enumerate() {
        if link_index.insert(l.name.as_str(), i).is_some() {
            return Err(ModelError::DuplicateLink {
                file: file_s(),
                link: l.name.clone(),
            });
        }
    }
    // Joints: unique names, existing links, one parent per link.
    let mut joint_names: HashMap<&str, ()> = HashMap::new();
    let mut parent_joint: Vec<Option<usize>> = vec![None; robot.links.len()];
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); robot.links.len()];
    for (ji, j) in robot.joints.iter().enumerate() {
        if joint_names.insert(j.name.as_str(), ()).is_some() {
            return Err(ModelError::DuplicateJoint {
                file: file_s(),
                joint: j.name.clone(),
            });
        }
        let find = |name: &str| {
            link_index
                .get(name)
                .copied()
                .ok_or_else(|| ModelError::MissingLink {
                    file: file_s(),
                    joint: j.name.clone(),
                    link: name.to_string(),
                })
        };
        let p = find(&j.parent.link)?;
        let c = find(&j.child.link)?;
        if let Some(first) = parent_joint[c] {
            return Err(ModelError::Loop {
                file: file_s(),
                link: j.child.link.clone(),
                first: robot.joints[first].name.clone(),
                second: j.name.clone(),
            });
        }
        parent_joint[c] = Some(ji);
        children[p].push(ji);
        if !pose_finite(&j.origin) || j.axis.xyz.iter().any(|x| !x.is_finite()) {
            return Err(ModelError::BadJoint {
                file: file_s(),
                joint: j.name.clone(),
                message: "origin or axis has a non-finite number".into(),
            });
        }
        let l = &j.limit;
        if [l.lower, l.upper, l.effort, l.velocity]
            .iter()
            .any(|x| x.is_nan())
        {
            return Err(ModelError::BadJoint {
                file: file_s(),
                joint: j.name.clone(),
                message: "limit has a NaN".into(),
            });
        }
    }
    let roots: Vec<usize> = (0..robot.links.len())
        .filter(|&i| parent_joint[i].is_none())
        .collect();
    let root = match roots.as_slice() {
        [] => return Err(ModelError::NoRoot { file: file_s() }),
        [r] => *r,
        many => {
            return Err(ModelError::ManyRoots {
                file: file_s(),
                roots: many
                    .iter()
                    .map(|&i| format!("'{}'", robot.links[i].name))
                    .collect::<Vec<_>>()
                    .join(", "),
            })
        }
    };
    // Every link must hang from the root (a link on a cycle of its own has a parent but is
    // never reached from the root).
    let mut reached = vec![false; robot.links.len()];
    let mut stack = vec![root];
    while let Some(l) = stack.pop() {
        reached[l] = true;
        for &ji in &children[l] {
            stack.push(link_index[robot.joints[ji].child.link.as_str()]);
        }
    }
    if let Some(l) = reached.iter().position(|r| !r) {
        return Err(ModelError::Unreachable {
            file: file_s(),
            link: robot.links[l].name.clone(),
        });
    }
    // Inertials.
    for l in &robot.links {
        let inr = &l.inertial;
        if !pose_finite(&inr.origin) {
            return Err(ModelError::NotFinite {
                file: file_s(),
                link: l.name.clone(),
                field: "inertial origin".into(),
            });
        }
        let i_c = inertia_tensor(&inr.inertia);
        validate_inertial(inr.mass.value, &i_c).map_err(|d| ModelError::BadInertia {
            file: file_s(),
            link: l.name.clone(),
            message: d.to_string(),
        })?;
    }
    // The path root → tip.
    let tip_link = *link_index.get(tip).ok_or_else(|| ModelError::UnknownTip {
        file: file_s(),
        tip: tip.to_string(),
        known: robot
            .links
            .iter()
            .map(|l| l.name.as_str())
            .collect::<Vec<_>>()
            .join(", "),
    })?;
    let mut on_path = vec![false; robot.links.len()];
    let mut l = tip_link;
    on_path[l] = true;
    while let Some(j) = parent_joint[l] {
        l = link_index[robot.joints[j].parent.link.as_str()];
        on_path[l] = true;
    }

    let mut model = RobotModel {
        name: robot.name.clone(),
        joints: Vec::new(),
        bodies: vec![Body {
            name: robot.links[root].name.clone(),
            inertia: Inertia::zero(),
        }],
        frames: Vec::new(),
        collisions: Vec::new(),
        visuals: Vec::new(),
        tip: 0,
        gravity: Vector3::new(0.0, 0.0, -9.81),
        warnings: Vec::new(),
    };
    // Depth-first from the root: each link gets (body, placement in the body frame).
    let mut stack = vec![(root, 0usize, Isometry3::identity())];
    while let Some((li, body, t)) = stack.pop() {
        let link = &robot.links[li];
        model.frames.push(Frame {
            name: link.name.clone(),
            body,
            placement: t,
        });
        let inr = &link.inertial;
        let x_in = pose(&inr.origin);
        let r = x_in.rotation.to_rotation_matrix();
        let i_link = Inertia::from_com(
            inr.mass.value,
            x_in.translation.vector,
            r.matrix() * inertia_tensor(&inr.inertia) * r.matrix().transpose(),
        );
        model.bodies[body].inertia.add(&i_link.transformed(&t));
        for c in &link.collision {
            push_shape(
                &mut model.collisions,
                &link.name,
                body,
                t * pose(&c.origin),
                &c.geometry,
                file,
            )?;
        }
        for v in &link.visual {
            push_shape(
                &mut model.visuals,
                &link.name,
                body,
                t * pose(&v.origin),
                &v.geometry,
                file,
            )?;
        }
        // Children in reverse so that the first child is visited first.
        for &ji in children[li].iter().rev() {
            let j = &robot.joints[ji];
            let ci = link_index[j.child.link.as_str()];
            let origin = t * pose(&j.origin);
            let moving = !matches!(j.joint_type, urdf_rs::JointType::Fixed);
            if moving && on_path[ci] {
                let joint = path_joint(j, origin, file, &mut model.warnings)?;
                model.joints.push(joint);
                model.bodies.push(Body {
                    name: j.child.link.clone(),
                    inertia: Inertia::zero(),
                });
                stack.push((ci, model.bodies.len() - 1, Isometry3::identity()));
            } else {
                if moving {
                    model.warnings.push(format!(
                        "joint '{}' is off the chain from '{}' to '{}': held fixed at zero, link '{}' lumped into '{}'",
                        j.name, robot.links[root].name, tip, j.child.link, model.bodies[body].name
                    ));
                }
                stack.push((ci, body, origin));
            }
        }
    }
    // Frames in URDF link order make lookups predictable.
    model.frames.sort_by_key(|f| link_index[f.name.as_str()]);
    // Every link on the chain has a frame, the tip among them; a missing one is an error,
    // never a panic.
    model.tip = model.frame_id(tip).ok_or_else(|| ModelError::UnknownTip {
        file: file_s(),
        tip: tip.to_string(),
        known: model
            .frames
            .iter()
            .map(|f| f.name.as_str())
            .collect::<Vec<_>>()
            .join(", "),
    })?;
    if model.joints.is_empty() {
        return Err(ModelError::NoDof {
            file: file_s(),
            root: robot.links[root].name.clone(),
            tip: tip.to_string(),
        });
    }
    for b in &model.bodies[1..] {
        validate_inertial(b.inertia.mass, &b.inertia.inertia_at_com()).map_err(|d| {
            ModelError::BadInertia {
                file: file_s(),
                link: b.name.clone(),
                message: format!("moving body (with the links fixed to it): {d}"),
            }
        })?;
        if b.inertia.mass <= 0.0 {
            return Err(ModelError::BadInertia {
                file: file_s(),
                link: b.name.clone(),
                message: "moving body has no mass (mass must be > 0)".into(),
            });
        }
    }
    Ok(model)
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
        return Err(bad(format!(
            "lower limit {lower} is above upper limit {upper}"
        )));
    }
    if l.velocity < 0.0 || l.effort < 0.0 {
        return Err(bad("velocity and effort limits must be ≥ 0".into()));
    }
    let unlimited = |x: f64| if x > 0.0 { x } else { f64::INFINITY };
    Ok(Joint {
        name: j.name.clone(),
        kind,
        placement,
        axis,
        limits: JointLimits {
            lower,
            upper,
            velocity: unlimited(l.velocity),
            effort: unlimited(l.effort),
        },
    })
}
