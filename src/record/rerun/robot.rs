//! The robot in a recording: link geometry from Rerun's URDF importer, animated by one
//! `Transform3D` per URDF joint (parent link frame → child link frame) computed from the body
//! placements of our model.

use std::path::Path;

use ::rerun::external::re_importer::UrdfTree;
use ::rerun::log::TimeColumn;
use ::rerun::{EntityPath, RecordingStream, TimePoint};
use nalgebra::{Isometry3, UnitQuaternion, Vector3};

use super::constant_runs::ConstantRuns;
use super::joint_pose::{joint_rows, JointPose, Revolute};
use super::{entity, RecordError, TIMELINE};
use crate::model::{MissingMeshes, RobotModel};

/// One animated transform: `parent` frame → `child` frame.
#[derive(Clone, Debug)]
struct Link {
    /// URDF joint name (`base` for the root link in the world).
    name: String,
    /// Entity that carries the transform.
    path: String,
    /// Named parent frame.
    parent: String,
    /// Named child frame.
    child: String,
    /// Body and placement in it of the parent link frame (`None`: the world).
    parent_on: Option<(usize, Isometry3<f64>)>,
    /// Body and placement in it of the child link frame.
    child_on: (usize, Isometry3<f64>),
    /// A revolute joint's axis and origin rotation (its rows then hold its angle).
    revolute: Option<Revolute>,
}

/// How our model's bodies map onto the named transform frames of the imported URDF.
pub struct RobotFrames {
    tree: UrdfTree,
    root_path: String,
    links: Vec<Link>,
}

impl RobotFrames {
    /// Reads `urdf` and matches its links to the frames of `model`. The transform frames are
    /// named `prefix/link` (just `link` without a prefix).
    pub fn new(model: &RobotModel, urdf: &Path, prefix: &str) -> Result<Self, RecordError> {
        let urdf_err = |message: String| RecordError::Urdf {
            path: urdf.to_path_buf(),
            message,
        };
        let tree = imported_tree(model, urdf, prefix).map_err(urdf_err)?;
        let links = animated_links(&tree, model, prefix).map_err(urdf_err)?;
        let root_path = entity(prefix, "world/robot");
        Ok(Self {
            tree,
            root_path,
            links,
        })
    }

    /// The transform frame of URDF link `link` in the recording.
    pub fn frame_of(&self, link: &str) -> String {
        self.tree.apply_frame_prefix(link)
    }

    /// Number of animated transforms per snapshot (the base and every moving joint).
    pub fn len(&self) -> usize {
        self.links.len()
    }

    /// The animated joints in the order of [`RobotFrames::joint_transforms`]: `base` (the
    /// root link in the world), then the URDF's moving joints.
    pub fn joint_names(&self) -> impl Iterator<Item = &str> {
        self.links.iter().map(|l| l.name.as_str())
    }

    /// Whether there is nothing to animate (never: the base is always there).
    pub fn is_empty(&self) -> bool {
        self.links.is_empty()
    }

    /// Logs the visual link geometry and the URDF's rest transforms (static); `tint`: every
    /// visual in that colour (a run of a comparison), instead of the URDF's materials.
    pub fn log_static(
        &self,
        stream: &RecordingStream,
        tint: Option<[u8; 4]>,
    ) -> Result<(), RecordError> {
        let mut chunks = Vec::new();
        self.tree
            .emit(&mut |c| chunks.push(c), &TimePoint::default(), true)
            .map_err(|e| RecordError::Urdf {
                path: self.root_path.clone().into(),
                message: format!("{e:#}"),
            })?;
        // The collision shapes duplicate the visuals (and clutter meshes): visuals only.
        chunks.retain(|c| {
            !c.entity_path()
                .iter()
                .any(|part| part.unescaped_str() == "collision_geometries")
        });
        let tinted: Vec<(EntityPath, Vec<String>)> = match tint {
            None => Vec::new(),
            Some(_) => chunks
                .iter()
                .filter(|c| {
                    c.entity_path()
                        .iter()
                        .any(|part| part.unescaped_str() == "visual_geometries")
                })
                .map(|c| {
                    let comps = c.components_identifiers().map(|i| i.to_string()).collect();
                    (c.entity_path().clone(), comps)
                })
                .collect(),
        };
        stream.send_chunks(chunks);
        if let Some(color) = tint {
            for (path, comps) in &tinted {
                tint_visual(stream, path, comps, color)?;
            }
        }
        Ok(())
    }

    /// The transforms of one snapshot, appended to `out`, from the body placements (`n + 1`,
    /// world frame).
    pub fn joint_transforms(
        &self,
        bodies: &[Isometry3<f64>],
        out: &mut Vec<JointPose>,
    ) -> Result<(), String> {
        let place = |(b, x): (usize, Isometry3<f64>)| bodies.get(b).map(|xb| xb * x);
        for l in &self.links {
            let child = place(l.child_on);
            let parent = match l.parent_on {
                None => Some(Isometry3::identity()),
                Some(p) => place(p),
            };
            let (Some(c), Some(p)) = (child, parent) else {
                return Err(format!(
                    "{} body placements, model needs more",
                    bodies.len()
                ));
            };
            let mut pose = JointPose::of(&(p.inverse() * c), l.revolute.as_ref());
            for x in &mut pose.translation {
                *x = without_round_off(*x);
            }
            out.push(pose);
        }
        Ok(())
    }

    /// Sends the buffered snapshots' transforms, one `send_columns` per joint
    /// (`P/world/robot/joints/<joint>`); `transforms` holds `len()` entries per time in `t`;
    /// `runs`, one per joint, leaves out the snapshots inside runs of equal transforms.
    pub(super) fn send_joint_columns(
        &self,
        stream: &RecordingStream,
        t: &[f64],
        transforms: &[JointPose],
        runs: &mut [ConstantRuns],
    ) -> Result<(), RecordError> {
        let n = self.links.len();
        for ((k, l), runs) in self.links.iter().enumerate().zip(runs) {
            let poses: Vec<_> = transforms.iter().skip(k).step_by(n).copied().collect();
            let keep = runs.kept(&poses, |p, v| p.values(v));
            let time = TimeColumn::new_duration_secs(TIMELINE, keep.iter().map(|i| t[*i]));
            let frames = (l.parent.as_str(), l.child.as_str());
            let rows = joint_rows(frames, l.revolute.as_ref(), &poses, &keep);
            stream.send_columns(l.path.as_str(), [time], rows.columns_of_unit_batches()?)?;
        }
        Ok(())
    }
}

/// The [`Revolute`] split of a revolute or continuous URDF joint.
fn revolute_of(j: &urdf_rs::Joint) -> Option<Revolute> {
    use urdf_rs::JointType::{Continuous, Revolute as Rev};
    if !matches!(j.joint_type, Rev | Continuous) {
        return None;
    }
    let [r, p, y] = *j.origin.rpy;
    let [ax, ay, az] = *j.axis.xyz;
    let axis = Vector3::new(ax, ay, az);
    (axis.norm() > 0.0).then(|| Revolute::new(UnitQuaternion::from_euler_angles(r, p, y), axis))
}

/// `x`, or 0 where it is the round-off of `p⁻¹ · c` in a component the URDF's joint
/// origin has 0: such components come out as ±1.4e-17 … 5.6e-17 m from snapshot to snapshot
/// (the LWR's joints 3 to 7), which an `f32` keeps, so the constant translation of a joint
/// would change at every snapshot in the recording. 1e-12 m is far below any joint offset.
fn without_round_off(x: f32) -> f32 {
    if x.abs() < 1e-12 {
        0.0
    } else {
        x
    }
}

/// The URDF as the importer gets it: the visuals' mesh URIs resolved as the model resolved
/// its collision meshes (`model.mesh_paths`: `package://` in the scene's package
/// directories, ...) into `file://` paths; a visual mesh that cannot be found is an error
/// naming the link and the URI, or left out with `missing_meshes = "warn"` (the model's
/// loader has warned of it: the run prints it and logs it as an event). The collision
/// geometry is dropped (the recording shows the engine's colliders instead, [`super::hulls`]).
fn visual_robot(model: &RobotModel, urdf: &Path) -> Result<urdf_rs::Robot, String> {
    let mut robot = urdf_rs::read_file(urdf).map_err(|e| e.to_string())?;
    let Some(paths) = &model.mesh_paths else {
        return Ok(robot); // The importer's own resolution (ROS_PACKAGE_PATH).
    };
    for link in &mut robot.links {
        link.collision.clear();
        let mut kept = Vec::with_capacity(link.visual.len());
        for mut visual in std::mem::take(&mut link.visual) {
            if let urdf_rs::Geometry::Mesh { filename, .. } = &mut visual.geometry {
                match (paths.find(filename), paths.missing) {
                    (Ok(p), _) => *filename = format!("file://{}", p.display()),
                    (Err(_), MissingMeshes::Warn) => continue,
                    (Err(e), MissingMeshes::Error) => {
                        return Err(format!("link '{}': visual mesh {filename}: {e}", link.name))
                    }
                }
            }
            kept.push(visual);
        }
        link.visual = kept;
    }
    Ok(robot)
}

/// Logs `color` over the colour (or albedo) of the visual at `path`: its shape archetype is
/// the first known prefix of its component names (`Capsules3D:colors`, `Mesh3D:…`, …).
fn tint_visual(
    stream: &RecordingStream,
    path: &EntityPath,
    components: &[String],
    color: [u8; 4],
) -> Result<(), RecordError> {
    use ::rerun::{Asset3D, Boxes3D, Capsules3D, Cylinders3D, Ellipsoids3D, Mesh3D};
    for c in components {
        let path = path.clone();
        match c
            .split_once(':')
            .map_or(c.as_str(), |(archetype, _)| archetype)
        {
            "Capsules3D" => {
                stream.log_static(path, &Capsules3D::update_fields().with_colors([color]))
            }
            "Cylinders3D" => {
                stream.log_static(path, &Cylinders3D::update_fields().with_colors([color]))
            }
            "Ellipsoids3D" => {
                stream.log_static(path, &Ellipsoids3D::update_fields().with_colors([color]))
            }
            "Boxes3D" => stream.log_static(path, &Boxes3D::update_fields().with_colors([color])),
            "Mesh3D" => stream.log_static(path, &Mesh3D::update_fields().with_albedo_factor(color)),
            "Asset3D" => {
                stream.log_static(path, &Asset3D::update_fields().with_albedo_factor(color))
            }
            _ => continue,
        }?;
        return Ok(());
    }
    Ok(())
}

/// Rerun's URDF importer on the visual robot of `urdf`, its frames named `prefix/link`
/// and its entities under `prefix/world/robot`.
fn imported_tree(model: &RobotModel, urdf: &Path, prefix: &str) -> Result<UrdfTree, String> {
    let robot_path = entity(prefix, "world/robot");
    let frame_prefix = if prefix.is_empty() {
        String::new()
    } else {
        format!("{prefix}/")
    };
    let robot = visual_robot(model, urdf)?;
    let urdf_dir = urdf.parent().map(Path::to_path_buf);
    let tree = UrdfTree::new(robot, urdf_dir, Some(EntityPath::from(robot_path.as_str())))
        .map_err(|e| format!("{e:#}"))?
        .with_frame_prefix(frame_prefix)
        .with_static_transform_entity(EntityPath::from(entity(prefix, "world/robot/tf_static")));
    Ok(tree)
}

/// The animated transforms of `tree`: the root link in the world, then every moving joint
/// whose links the model kept, each with the bodies and placements of its frames in `model`.
fn animated_links(tree: &UrdfTree, model: &RobotModel, prefix: &str) -> Result<Vec<Link>, String> {
    let frame_of = |name: &str| {
        model
            .frames
            .iter()
            .find(|f| f.name == name)
            .map(|f| (f.body, f.placement))
    };
    let root = tree.root().name.clone();
    let root_on = frame_of(&root).ok_or_else(|| format!("root link {root} not in the model"))?;
    let world = format!("tf#/{}", entity(prefix, "world"));
    let mut links = vec![Link {
        name: "base".into(),
        path: entity(prefix, "world/robot/joints/base"),
        parent: world,
        child: tree.apply_frame_prefix(&root),
        parent_on: None,
        child_on: root_on,
        revolute: None,
    }];
    for j in tree.joints() {
        if j.joint_type == urdf_rs::JointType::Fixed {
            continue; // The importer's static transform is exact.
        }
        let (Some(p), Some(c)) = (frame_of(&j.parent.link), frame_of(&j.child.link)) else {
            continue; // A link the model dropped: left at the URDF's rest pose.
        };
        links.push(Link {
            name: j.name.clone(),
            path: entity(prefix, &format!("world/robot/joints/{}", j.name)),
            parent: tree.apply_frame_prefix(&j.parent.link),
            child: tree.apply_frame_prefix(&j.child.link),
            parent_on: Some(p),
            child_on: c,
            revolute: revolute_of(j),
        });
    }
    Ok(links)
}
