//! A controller from the scene file's vocabulary without a scene: the `[controller]` and
//! `[[tasks]]` tables (and `[engine]`'s `dt`, `substeps` for the control period), checked as
//! [`Scene::load`](super::Scene::load) checks them. What the Python package's
//! `Controller(model, config)` builds.

use std::path::Path;

use toml::Value;

use super::file::deserialize;
use super::load::{check_numbers, controller_config, controller_error, task_configs};
use super::loaded::build_controller;
use super::schema::SceneFile;
use super::SceneError;
use crate::control::{Controller, ControllerConfig};
use crate::model::RobotModel;

/// The top-level tables a standalone controller configuration may have.
pub const CONTROLLER_TABLES: [&str; 3] = ["controller", "tasks", "engine"];

/// The controller of `value` (a table with `[controller]`, `[[tasks]]` and optionally
/// `[engine]`, as in a scene file) on `model`, and its configuration; `file` names the
/// configuration in error messages. Every check of a scene's controller applies, and an
/// error names the field: `config: tasks[0].kp: must not be negative, got -1`. Task
/// references (`reference` in a task) are not read: set them on the controller.
///
/// ```
/// use nullspace::model::RobotModel;
/// use nullspace::scene::controller_from_toml;
///
/// let urdf = concat!(env!("CARGO_MANIFEST_DIR"), "/robots/lwr4.urdf");
/// let model = RobotModel::from_urdf_file(urdf, "tool")?;
/// let text = r#"
///     [controller]
///     kind = "priority"
///     inverse = "pseudo"
///     [[tasks]]
///     kind = "position"
///     frame = "tool"
///     kp = 100.0
///     kd = 20.0
/// "#;
/// let value: toml::Value = toml::from_str(text)?;
/// let (controller, config) = controller_from_toml(&model, value, "config")?;
/// assert_eq!(controller.task_count(), 1);
/// assert_eq!(config.tasks.len(), 1);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn controller_from_toml(
    model: &RobotModel,
    value: Value,
    file: &str,
) -> Result<(Controller, ControllerConfig), SceneError> {
    let Value::Table(mut table) = value else {
        return Err(SceneError::field(file, "(top level)", "expected a table"));
    };
    if let Some(key) = table
        .keys()
        .find(|k| !CONTROLLER_TABLES.contains(&k.as_str()))
    {
        let message = "expected only [controller], [[tasks]] and [engine]";
        return Err(SceneError::field(file, key.clone(), message));
    }
    for key in ["controller", "tasks"] {
        if !table.contains_key(key) {
            return Err(SceneError::field(file, key, "missing"));
        }
    }
    let value = Value::Table(table.clone());
    check_numbers(&value, "", "", file)?;
    // The rest of a scene file, empty: no robot section is read, no obstacle exists.
    let robot = toml::toml! { urdf = "" tip = "" q0 = [] };
    table.insert("robot".into(), Value::Table(robot));
    table.insert("duration".into(), Value::Float(1.0));
    table.insert("description".into(), Value::String(String::new()));
    let scene: SceneFile = deserialize(Value::Table(table), file)?;
    let (tasks, _references) = task_configs(&scene, model, Path::new(&model.name), file)?;
    let config = controller_config(&scene, tasks, file)?;
    let limits = scene.controller.limits.as_ref();
    let controller = build_controller(model, &config, limits, &scene.engine)
        .map_err(|e| controller_error(file, e))?;
    Ok((controller, config))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lwr() -> RobotModel {
        let urdf = concat!(env!("CARGO_MANIFEST_DIR"), "/robots/lwr4.urdf");
        RobotModel::from_urdf_file(urdf, "tool").expect("LWR loads")
    }

    fn parse(text: &str) -> Value {
        toml::from_str(text).expect("TOML")
    }

    #[test]
    fn a_bad_gain_names_its_field() {
        let v = parse(
            "[controller]\nkind = \"priority\"\n[[tasks]]\nkind = \"position\"\nframe = \"tool\"\nkp = -1.0\nkd = 2.0\n",
        );
        let e = controller_from_toml(&lwr(), v, "cfg").expect_err("fails");
        assert_eq!(
            e.to_string(),
            "cfg: tasks[0].kp: must not be negative, got -1"
        );
    }

    #[test]
    fn an_unknown_table_is_an_error() {
        let v = parse("[controller]\nkind = \"priority\"\ntasks = []\n[robot]\n");
        let e = controller_from_toml(&lwr(), v, "cfg").expect_err("fails");
        assert!(
            e.to_string().starts_with("cfg: robot: expected only"),
            "{e}"
        );
    }

    #[test]
    fn the_scene_vocabulary_builds_the_scene_controller() {
        let v = parse(
            "[controller]\nkind = \"priority\"\ninverse = \"pseudo\"\n[[tasks]]\nkind = \"position\"\nframe = \"tool\"\nkp = 100.0\nkd = 20.0\n[[tasks]]\nkind = \"configuration\"\nkp = 10.0\nkd = 5.0\n",
        );
        let (c, config) = controller_from_toml(&lwr(), v, "cfg").expect("builds");
        assert_eq!(c.task_count(), 2);
        assert_eq!(config.tasks.len(), 2);
    }
}
