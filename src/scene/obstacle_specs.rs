//! The obstacles of a scene: the engine's [`ObstacleSpec`]s (the one definition of their
//! geometry) and, derived from them, what the recording draws.

use super::file::SceneError;
use super::schema::{ContactModel, ObstacleSection, SceneFile, SoftContactModel};
use super::Scene;
use crate::record::Obstacle;
use crate::record::SafetyLimits;
use crate::sim::{Compliance, Coupling, ObstacleMode, ObstacleSpec};

/// Colour of the obstacles in the recording (skin, slightly transparent).
pub const OBSTACLE_COLOR: [u8; 4] = [230, 180, 150, 200];

/// How the obstacles of `file` move and meet the robot: coupled by the contact section's
/// spring for the engine's contact model, virtual (colliding with nothing) otherwise.
pub fn obstacle_mode(file: &SceneFile) -> ObstacleMode {
    match file.contact.model {
        ContactModel::Engine => ObstacleMode::Coupled(Coupling {
            stiffness: file.contact.stiffness,
            damping_ratio: file.contact.damping_ratio,
            gravity: false,
        }),
        ContactModel::Ideal | ContactModel::None => ObstacleMode::Virtual,
    }
}

/// The soft-tissue contact of an `[[obstacles]]` entry, if it sets `contact_stiffness`.
pub fn compliance(section: &ObstacleSection) -> Option<Compliance> {
    section.contact_stiffness.map(|stiffness| {
        let c = Compliance::new(stiffness, section.contact_damping.unwrap_or(0.0))
            .friction(section.friction.unwrap_or(0.0));
        match section.contact_model {
            Some(SoftContactModel::HuntCrossley) => {
                c.hunt_crossley(section.contact_exponent.unwrap_or(1.5))
            }
            Some(SoftContactModel::KelvinVoigt) | None => c,
        }
    })
}

/// The safety limits of an `[[obstacles]]` entry.
pub fn safety_limits(section: &ObstacleSection) -> SafetyLimits {
    SafetyLimits {
        max_force: section.max_force,
        max_pressure: section.max_pressure,
    }
}

/// The engine's specs of the obstacles of `scene` ([`Scene::obstacles`]), in the order of
/// the scene file, each at the start (`t = 0`) of its driver path.
pub fn obstacle_specs(scene: &Scene) -> Vec<ObstacleSpec> {
    (scene.obstacles.iter().zip(&scene.paths))
        .map(|(o, path)| o.clone().pose(path.at(0.0).0))
        .collect()
}

/// The obstacles of `scene` as its recording shows them (in the order of the snapshots):
/// every part of the engine's specs ([`obstacle_specs`]), placed as the engine places it.
pub fn recorded_obstacles(scene: &Scene) -> Vec<Obstacle> {
    obstacle_specs(scene)
        .iter()
        .map(|s| Obstacle::from_spec(s, OBSTACLE_COLOR))
        .collect()
}

/// `contact_model`, `contact_exponent` and `friction` of obstacle `i`: each needs
/// `contact_stiffness`, the exponent also Hunt–Crossley; exponent `> 0`, friction `≥ 0`.
fn check_law(o: &ObstacleSection, i: usize, file: &str) -> Result<(), SceneError> {
    let bad = |f: &str, m: String| Err(SceneError::field(file, format!("obstacles[{i}].{f}"), m));
    let soft = o.contact_stiffness.is_some();
    if o.contact_model.is_some() && !soft {
        return bad("contact_model", "needs contact_stiffness".into());
    }
    if let Some(n) = o.contact_exponent {
        if o.contact_model != Some(SoftContactModel::HuntCrossley) {
            return bad(
                "contact_exponent",
                "needs contact_model = \"hunt_crossley\"".into(),
            );
        }
        if !(n.is_finite() && n > 0.0) {
            return bad("contact_exponent", format!("must be > 0, got {n}"));
        }
    }
    if let Some(mu) = o.friction {
        if !soft {
            return bad(
                "friction",
                "needs contact_stiffness (rigid contact: engine.obstacle_friction)".into(),
            );
        }
        if !(mu.is_finite() && mu >= 0.0) {
            return bad("friction", format!("must be >= 0, got {mu}"));
        }
    }
    Ok(())
}

/// The soft-contact and limit fields of every obstacle: `contact_stiffness > 0` with the
/// engine's contact model, `contact_damping ≥ 0` only with a stiffness, limits `> 0`.
pub fn check_soft_contact(scene: &SceneFile, file: &str) -> Result<(), SceneError> {
    for (i, o) in scene.obstacles.iter().enumerate() {
        let field = |f: &str| format!("obstacles[{i}].{f}");
        let bad = |f: &str, m: String| Err(SceneError::field(file, field(f), m));
        let positive = |x: f64| x.is_finite() && x > 0.0;
        if let Some(k) = o.contact_stiffness {
            if !positive(k) {
                return bad("contact_stiffness", format!("must be > 0 (N/m), got {k}"));
            }
            if scene.contact.model != ContactModel::Engine {
                return bad(
                    "contact_stiffness",
                    "needs contact.model = \"engine\"".into(),
                );
            }
        }
        if let Some(c) = o.contact_damping {
            if o.contact_stiffness.is_none() {
                return bad("contact_damping", "needs contact_stiffness".into());
            }
            if !(c.is_finite() && c >= 0.0) {
                return bad("contact_damping", format!("must be >= 0 (N·s/m), got {c}"));
            }
        }
        check_law(o, i, file)?;
        for (f, v) in [("max_force", o.max_force), ("max_pressure", o.max_pressure)] {
            if let Some(x) = v.filter(|x| !positive(*x)) {
                return bad(f, format!("must be > 0, got {x}"));
            }
        }
    }
    Ok(())
}
