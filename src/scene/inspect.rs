//! `scene inspect`: the geometry of a scene at `t = 0`, as text — every link frame, every
//! robot collider, every obstacle part (shape, sizes, world pose) and each obstacle's
//! distance to each link — so that an obstacle's `path` can be placed without a run.

use std::fmt::Write;

use nalgebra::{Isometry3, Matrix3, Rotation3, UnitQuaternion};

use super::loaded::Scene;
use super::run_error::RunError;
use super::setup::build_engine;
use crate::dynamics::{forward_kinematics, Data};
use crate::model::Geometry;
use crate::sim::{
    collider_distance, ColliderDistance, ObstacleHandle, ObstacleShape, Proximity, SimError,
    SimWorld,
};

/// The report of `scene` at `t = 0` (the start state `q0`, the obstacles at their initial
/// poses, on the engine a run builds); an error is the one a run would stop with before its
/// first step.
///
/// ```
/// # fn main() -> Result<(), Box<dyn std::error::Error>> {
/// use nullspace::scene::{inspect, Scene};
/// let file = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/avoid_forearm.toml");
/// let text = inspect(&Scene::load(std::path::Path::new(file), &[])?)?;
/// assert!(text.contains("link frames") && text.contains("forearm"));
/// # Ok(()) }
/// ```
pub fn inspect(scene: &Scene) -> Result<String, RunError> {
    let sim = build_engine(scene)?;
    let model = &scene.model;
    let mut data = Data::new(model);
    forward_kinematics(model, &mut data, &scene.q0);
    let mut out = String::new();
    let q0: Vec<String> = scene.q0.iter().map(|q| format!("{q:.4}")).collect();
    let _ = writeln!(
        out,
        "{} at t = 0, q0 = [{}]\nworld frame: the robot's root link '{}'; positions in m, \
         rotations as roll pitch yaw (rad, about x, y, z)",
        scene.path.display(),
        q0.join(", "),
        model.bodies[0].name
    );
    link_frames(&mut out, scene, &data);
    robot_colliders(&mut out, scene, &data);
    obstacle_parts(&mut out, &sim);
    distances(&mut out, &sim);
    Ok(out)
}

/// `x y z  roll pitch yaw` of `pose`.
fn pose_text(pose: &Isometry3<f64>) -> String {
    let p = pose.translation.vector;
    let (r, pi, y) = pose.rotation.euler_angles();
    format!(
        "{:8.4} {:8.4} {:8.4}  rpy {:7.4} {:7.4} {:7.4}",
        p.x, p.y, p.z, r, pi, y
    )
}

fn rotation(r: &Matrix3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*r))
}

/// Every frame (each link of the model, fixed links included), with the body it is on.
fn link_frames(out: &mut String, scene: &Scene, data: &Data) {
    let model = &scene.model;
    let w = model.frames.iter().map(|f| f.name.len()).max().unwrap_or(4);
    let _ = writeln!(out, "\nlink frames ({}):", model.frames.len());
    for (f, frame) in model.frames.iter().enumerate() {
        let pose = Isometry3::from_parts(data.of_p[f].into(), rotation(&data.of_r[f]));
        let body = &model.bodies[frame.body].name;
        let on = match body == &frame.name {
            true => String::new(),
            false => format!("  (fixed on {body})"),
        };
        let _ = writeln!(out, "  {:w$}  {}{on}", frame.name, pose_text(&pose));
    }
}

/// A robot geometry's shape and sizes.
fn geometry_text(g: &Geometry) -> String {
    match g {
        Geometry::Box { size } => format!("box {:.4} × {:.4} × {:.4}", size.x, size.y, size.z),
        Geometry::Cylinder { radius, length } => {
            format!("cylinder radius {radius:.4} length {length:.4}")
        }
        Geometry::Capsule { radius, length } => {
            format!("capsule radius {radius:.4} length {length:.4} (cylindrical part)")
        }
        Geometry::Sphere { radius } => format!("sphere radius {radius:.4}"),
        Geometry::Mesh { filename, data, .. } => match data {
            Some(m) => format!("mesh {filename} ({} triangles)", m.triangles.len()),
            None => format!("mesh {filename}"),
        },
    }
}

/// Every collision shape of the robot, in the world at `q0`.
fn robot_colliders(out: &mut String, scene: &Scene, data: &Data) {
    let model = &scene.model;
    let _ = writeln!(out, "\nrobot colliders ({}):", model.collisions.len());
    for s in &model.collisions {
        let pose = data.body_pose(s.body) * s.placement;
        let _ = writeln!(
            out,
            "  {}: {}\n    at {}",
            s.link,
            geometry_text(&s.geometry),
            pose_text(&pose)
        );
    }
}

/// An obstacle part's shape and sizes.
fn shape_text(s: &ObstacleShape) -> String {
    match s {
        ObstacleShape::Capsule {
            radius,
            half_length,
        } => format!("capsule radius {radius:.4} half_length {half_length:.4} (along z)"),
        ObstacleShape::Sphere { radius } => format!("sphere radius {radius:.4}"),
        ObstacleShape::Box { half_extents: h } => {
            format!("box half extents {:.4} × {:.4} × {:.4}", h.x, h.y, h.z)
        }
        ObstacleShape::Hull {
            vertices,
            triangles,
        } => format!(
            "convex hull of a mesh: {} vertices, {} triangles",
            vertices.len(),
            triangles.len()
        ),
    }
}

/// Every part of every obstacle, in the world at its initial pose.
fn obstacle_parts(out: &mut String, sim: &SimWorld) {
    let _ = writeln!(out, "\nobstacles ({}):", sim.obstacle_handles().count());
    for h in sim.obstacle_handles() {
        let (Ok(spec), Ok(pose)) = (sim.obstacle_spec(h), sim.obstacle_pose(h)) else {
            continue;
        };
        let _ = writeln!(out, "  {}: frame at {}", spec.name, pose_text(&pose));
        for part in &spec.parts {
            let _ = writeln!(
                out,
                "    {}/{}: {}{}\n      at {}",
                spec.name,
                part.name,
                shape_text(&part.shape),
                part.region
                    .map_or(String::new(), |r| format!(", region {}", r.name())),
                pose_text(&(pose * part.placement))
            );
        }
    }
}

/// Each obstacle's distance to each link with a collider (m; negative: penetration), with
/// the closest points.
fn distances(out: &mut String, sim: &SimWorld) {
    let model = sim.model();
    let bodies: Vec<usize> = (1..model.bodies.len())
        .filter(|&b| sim.link_colliders().iter().any(|(_, lb)| *lb == b))
        .collect();
    let _ = writeln!(out, "\ndistances at t = 0 (m; negative: penetration):");
    let w = bodies
        .iter()
        .map(|&b| model.bodies[b].name.len())
        .max()
        .unwrap_or(4);
    for h in sim.obstacle_handles() {
        let name = sim.obstacle_spec(h).map_or("?", |s| s.name.as_str());
        let _ = writeln!(out, "  {name}:");
        for &b in &bodies {
            let link = &model.bodies[b].name;
            let text = match link_obstacle_distance(sim, b, h) {
                Ok((c, how)) => {
                    let (d, l, o) = (c.distance, c.point_a, c.point_b);
                    format!(
                        "{d:8.4}  link point {:.4} {:.4} {:.4}, obstacle point {:.4} {:.4} {:.4}{how}",
                        l.x, l.y, l.z, o.x, o.y, o.z
                    )
                }
                Err(e) => format!("— ({e})"),
            };
            let _ = writeln!(out, "    {link:w$}  {text}");
        }
    }
}

/// The distance of link `body` to obstacle `h` and the closest points: the run's
/// [`Proximity`] for primitive and convex-hull colliders; parry's query on the engine's
/// colliders ([`collider_distance`], the smallest over the link's colliders and the
/// obstacle's parts) for the shapes `Proximity` refuses (a triangle mesh), marked
/// `(mesh: parry)`.
fn link_obstacle_distance(
    sim: &SimWorld,
    body: usize,
    h: ObstacleHandle,
) -> Result<(ColliderDistance, &'static str), SimError> {
    let primitive = Proximity::new(sim, &[(body, h)]).and_then(|mut p| {
        p.update(sim)?;
        Ok(p.pairs()[0])
    });
    if let Ok(d) = primitive {
        let d = ColliderDistance {
            distance: d.distance,
            point_a: d.link_point,
            point_b: d.obstacle_point,
        };
        return Ok((d, ""));
    }
    let mut best: Option<ColliderDistance> = None;
    for &(l, _) in sim.link_colliders().iter().filter(|(_, lb)| *lb == body) {
        for &o in sim.obstacle_colliders(h)? {
            let d = collider_distance(sim, l, o)?;
            if best.is_none_or(|b| d.distance < b.distance) {
                best = Some(d);
            }
        }
    }
    let d = best.ok_or_else(|| SimError::Model("no collider pair".into()))?;
    Ok((d, "  (mesh: parry)"))
}
