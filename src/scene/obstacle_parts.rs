//! The body of each `[[obstacles]]` entry as the engine's [`ObstacleSpec`]: a preset
//! (`body = "forearm"`, …) or the user's own `parts` (capsules, spheres, boxes and the
//! convex hulls of mesh files), with a `mass` at uniform density. Built once when the scene
//! loads (mesh files are read then); every part error names its field.

use std::path::Path;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use super::file::SceneError;
use super::obstacle_specs::{compliance, obstacle_mode};
use super::schema::{ObstacleBody, ObstacleSection, PartSection, PartShape, SceneFile};
use crate::model::MeshData;
use crate::sim::{
    collider_triangles, BodyRegion, MeshCollision, ObstacleMode, ObstaclePart, ObstacleShape,
    ObstacleSpec,
};

/// The body of every obstacle of `scene` in the order of the file, its frame at the world
/// origin (the run places it at the start of its path); mesh files resolved against `dir`.
pub fn obstacle_bodies(
    scene: &SceneFile,
    dir: &Path,
    file: &str,
) -> Result<Vec<ObstacleSpec>, SceneError> {
    let mode = obstacle_mode(scene);
    let at = |i: usize| Where { i, dir, file };
    (scene.obstacles.iter().enumerate())
        .map(|(i, o)| obstacle_body(o, mode, &at(i)))
        .collect()
}

/// Where an obstacle's fields are: its index, the scene file's folder and name.
struct Where<'a> {
    i: usize,
    dir: &'a Path,
    file: &'a str,
}

impl Where<'_> {
    /// An error in field `f` of the obstacle.
    fn err(&self, f: &str, message: impl Into<String>) -> SceneError {
        SceneError::field(self.file, format!("obstacles[{}].{f}", self.i), message)
    }
}

/// The spec of one obstacle: its preset or parts, mass, name and soft contact.
fn obstacle_body(
    o: &ObstacleSection,
    mode: ObstacleMode,
    at: &Where,
) -> Result<ObstacleSpec, SceneError> {
    let pose = Isometry3::identity();
    let spec = match (&o.body, &o.parts) {
        (Some(body), None) => preset(*body, pose, mode),
        (None, Some(parts)) => {
            let parts: Result<Vec<_>, _> = (parts.iter().enumerate())
                .map(|(j, p)| part(p, j, at))
                .collect();
            let spec = ObstacleSpec::new(o.name.clone(), mode);
            parts?.into_iter().fold(spec, ObstacleSpec::part)
        }
        (Some(_), Some(_)) => return Err(at.err("parts", "give `body` or `parts`, not both")),
        (None, None) => {
            return Err(at.err(
                "body",
                "missing: give a preset (`body = \"forearm\"`, …) or `parts = [...]`",
            ))
        }
    };
    let spec = match o.mass {
        Some(m) if m.is_finite() && m > 0.0 => spec.mass(m),
        Some(m) => return Err(at.err("mass", format!("must be > 0 (kg), got {m}"))),
        None if o.parts.is_some() => return Err(at.err("mass", "needed with `parts` (kg)")),
        None => spec,
    };
    let spec = ObstacleSpec {
        name: o.name.clone(),
        compliance: compliance(o),
        ..spec
    };
    spec.validate()
        .map_err(|e| at.err("parts", e.to_string()))?;
    Ok(spec)
}

/// The spec of preset `body`.
pub fn preset(body: ObstacleBody, pose: Isometry3<f64>, mode: ObstacleMode) -> ObstacleSpec {
    match body {
        ObstacleBody::Forearm => ObstacleSpec::forearm(pose, mode),
        ObstacleBody::ForearmAndHand => ObstacleSpec::forearm_and_hand(pose, mode),
        ObstacleBody::Torso => ObstacleSpec::torso(pose, mode),
        ObstacleBody::Hand => ObstacleSpec::hand(pose, mode),
        ObstacleBody::UpperArm => ObstacleSpec::upper_arm(pose, mode),
        ObstacleBody::Chest => ObstacleSpec::chest(pose, mode),
        ObstacleBody::Head => ObstacleSpec::head(pose, mode),
    }
}

/// Part `j` of an obstacle: its shape, placement and region.
fn part(p: &PartSection, j: usize, at: &Where) -> Result<ObstaclePart, SceneError> {
    let field = |f: &str| format!("parts[{j}].{f}");
    let shape = shape(p, j, at)?;
    let name = p.name.clone().unwrap_or_else(|| format!("part{j}"));
    let [x, y, z] = p.position;
    let [r, pi, ya] = p.rpy;
    let placement = Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(r, pi, ya),
    );
    let part = ObstaclePart::new(name, shape).at(placement);
    match &p.region {
        None => Ok(part),
        Some(name) => match BodyRegion::from_name(name) {
            Some(region) => Ok(part.region(region)),
            None => Err(at.err(
                &field("region"),
                format!(
                    "unknown region {name:?}; one of {}",
                    BodyRegion::NAMES.join(", ")
                ),
            )),
        },
    }
}

/// The shape of part `j`: its sizes present, positive, and only those of its shape.
fn shape(p: &PartSection, j: usize, at: &Where) -> Result<ObstacleShape, SceneError> {
    let field = |f: &str| format!("parts[{j}].{f}");
    let kind = format!("{:?}", p.shape).to_lowercase();
    let given = [
        ("radius", p.radius.is_some()),
        ("length", p.length.is_some()),
        ("size", p.size.is_some()),
        ("file", p.file.is_some()),
        ("scale", p.scale.is_some()),
    ];
    let used: &[&str] = match p.shape {
        PartShape::Capsule => &["radius", "length"],
        PartShape::Sphere => &["radius"],
        PartShape::Box => &["size"],
        PartShape::Mesh => &["file", "scale"],
    };
    if let Some((f, _)) = given.iter().find(|(f, g)| *g && !used.contains(f)) {
        return Err(at.err(&field(f), format!("not used by shape = {kind:?}")));
    }
    let need = |f: &str, v: Option<f64>, min_zero: bool| {
        let v = v.ok_or_else(|| at.err(&field(f), format!("missing for shape = {kind:?}")))?;
        let ok = v.is_finite() && (v > 0.0 || (min_zero && v == 0.0));
        let bound = if min_zero { ">= 0" } else { "> 0" };
        match ok {
            true => Ok(v),
            false => Err(at.err(&field(f), format!("must be {bound} (m), got {v}"))),
        }
    };
    Ok(match p.shape {
        PartShape::Capsule => ObstacleShape::Capsule {
            radius: need("radius", p.radius, false)?,
            half_length: 0.5 * need("length", p.length, true)?,
        },
        PartShape::Sphere => ObstacleShape::Sphere {
            radius: need("radius", p.radius, false)?,
        },
        PartShape::Box => {
            let s = p.size.unwrap_or([f64::NAN; 3]);
            let s = s.map(|x| need("size", p.size.map(|_| x), false));
            let [a, b, c] = s;
            ObstacleShape::Box {
                half_extents: 0.5 * Vector3::new(a?, b?, c?),
            }
        }
        PartShape::Mesh => hull(p, j, at)?,
    })
}

/// The convex hull of part `j`'s mesh file, scaled.
fn hull(p: &PartSection, j: usize, at: &Where) -> Result<ObstacleShape, SceneError> {
    let field = |f: &str| format!("parts[{j}].{f}");
    let Some(name) = &p.file else {
        return Err(at.err(&field("file"), "missing for shape = \"mesh\""));
    };
    let scale = p.scale.unwrap_or(1.0);
    if !(scale.is_finite() && scale > 0.0) {
        return Err(at.err(&field("scale"), format!("must be > 0, got {scale}")));
    }
    let path = at.dir.join(name);
    let bad = |e: String| at.err(&field("file"), format!("{}: {e}", path.display()));
    let mesh = MeshData::load(&path, &Vector3::repeat(scale)).map_err(bad)?;
    let (vertices, triangles) =
        collider_triangles(&mesh, MeshCollision::ConvexHull).map_err(bad)?;
    Ok(ObstacleShape::Hull {
        vertices: vertices.into(),
        triangles: triangles.into(),
    })
}
