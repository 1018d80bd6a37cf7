//! Building a run: the engine of a scene with its obstacles, the sensors, the observer, the
//! safety monitor, and the check of the state a step reads.

use nalgebra::{DVector, Vector3};

use super::loaded::{positive, Scene};
use super::obstacle_specs::{obstacle_specs, safety_limits};
use super::run_error::{setup_cause, setup_error, RunError};
use super::schema::{ContactModel, MsrSource, ObstacleBody, ObstacleSection};
use crate::control::{Controller, ControllerKind, SingularTreatment};
use crate::dynamics::Data;
use crate::estimation::{MomentumObserver, ObserverConfig};
use crate::record::SafetyMonitor;
use crate::sensing::Sensors;
use crate::sim::{EngineConfig, IdealContact, SimWorld};

/// Control steps of a run of `duration` seconds (the scene's own when `None`).
pub(super) fn run_steps(scene: &Scene, duration: Option<f64>) -> Result<usize, RunError> {
    let duration = duration.unwrap_or(scene.file.duration);
    if !positive(duration) {
        let message = format!("--duration must be > 0, got {duration}");
        return Err(setup_error(scene, message));
    }
    Ok((duration / scene.file.engine.dt).round() as usize)
}

/// The engine of `scene` at `t = 0`: the world, its obstacles ([`obstacle_specs`]), the
/// ideal contact (when the scene's contact model is ideal) and the initial state.
pub(super) fn build_engine(scene: &Scene) -> Result<SimWorld, RunError> {
    let (model, file) = (&scene.model, &scene.file);
    let config = EngineConfig {
        gravity: model.gravity,
        ..file.engine.clone()
    };
    let mut sim = SimWorld::new(model, &config).map_err(|e| setup_cause(scene, "", e))?;
    for spec in obstacle_specs(scene) {
        let name = spec.name.clone();
        sim.add_obstacle(spec)
            .map_err(|e| setup_cause(scene, &format!("obstacle '{name}'"), e))?;
    }
    if file.contact.model == ContactModel::Ideal {
        sim.set_ideal_contact(Some(ideal_contact(scene, &sim)?))
            .map_err(|e| setup_cause(scene, "contact", e))?;
    }
    sim.set_state(&scene.q0, &scene.qd0)
        .map_err(|e| setup_cause(scene, "", e))?;
    super::engine_check::check_colliders(scene, &sim).map_err(|m| setup_error(scene, m))?;
    Ok(sim)
}

/// The engine `scene` runs on (as [`Runner::new`] builds it), e.g. to inspect its colliders
/// or its warnings ([`super::setup_warnings`]) without a run (a run logs them as warning
/// events, which `scene` prints).
pub fn scene_engine(scene: &Scene) -> Result<SimWorld, RunError> {
    build_engine(scene)
}

/// The ideal contact of `scene` in `sim`: its `contact.obstacle` (the first when unnamed)
/// against `contact.point`, at the contact stiffness.
pub(super) fn ideal_contact(scene: &Scene, sim: &SimWorld) -> Result<IdealContact, RunError> {
    let (model, file) = (&scene.model, &scene.file);
    let obstacle = match &file.contact.obstacle {
        Some(o) => sim.obstacle_named(o),
        None => sim.obstacle_handles().next(),
    }
    .ok_or_else(|| setup_error(scene, "contact.obstacle: no such obstacle".into()))?;
    let frame = model
        .frame_id(&file.contact.point.frame)
        .ok_or_else(|| setup_error(scene, "contact.point.frame: unknown frame".into()))?;
    Ok(IdealContact {
        obstacle,
        point: model.frame_point(frame, Vector3::from(file.contact.point.offset)),
        stiffness: file.contact.stiffness,
    })
}

/// The sensors of `scene`'s `[sensing]` and a workspace for the true state's kinematics.
pub(super) fn build_sensing(scene: &Scene) -> Result<Option<(Sensors, Data)>, RunError> {
    let Some(config) = &scene.file.sensing else {
        return Ok(None);
    };
    let (n, dt) = (scene.model.nv(), scene.file.engine.dt);
    let sensors = config
        .build(n, dt)
        .map_err(|e| setup_error(scene, format!("sensing.{e}")))?;
    Ok(Some((sensors, Data::new(&scene.model))))
}

/// The momentum observer of `scene`, when `τ_msr` comes from one.
pub(super) fn build_observer(scene: &Scene) -> Result<Option<MomentumObserver>, RunError> {
    if scene.file.tau_msr.source != MsrSource::Observer {
        return Ok(None);
    }
    let cfg: ObserverConfig = scene
        .file
        .tau_msr
        .observer_gain
        .clone()
        .try_into()
        .map(|gain| ObserverConfig { gain })
        .map_err(|e| setup_cause(scene, "tau_msr.observer_gain", e))?;
    let obs = cfg
        .build("tau_msr", scene.control_model(), &scene.q0, &scene.qd0)
        .map_err(|e| setup_cause(scene, "", e))?;
    Ok(Some(obs))
}

/// The treated task and `ε` of the singular region whose entering and leaving are events.
pub(super) fn singular_region(scene: &Scene) -> Option<(usize, f64)> {
    match &scene.controller.controller {
        ControllerKind::Priority { singular, .. } => match singular {
            SingularTreatment::Dls { task, epsilon, .. }
            | SingularTreatment::Damped { task, epsilon, .. } => Some((*task, *epsilon)),
            SingularTreatment::None => None,
        },
        ControllerKind::TorqueLevel => None,
    }
}

/// The safety monitor of `scene`'s obstacles, when one has soft contact or a limit.
pub(super) fn safety_monitor(scene: &Scene) -> Option<SafetyMonitor> {
    let obstacles = &scene.file.obstacles;
    let any = obstacles.iter().any(|o| {
        o.contact_stiffness.is_some()
            || o.max_force.is_some()
            || o.max_pressure.is_some()
            || new_style_body(o)
    });
    let regions = (scene.obstacles.iter().enumerate())
        .flat_map(|(i, s)| s.regions().into_iter().map(move |r| (i, s.name.clone(), r)));
    any.then(|| {
        SafetyMonitor::new(obstacles.iter().map(|o| (o.name.clone(), safety_limits(o))))
            .with_regions(regions)
    })
}

/// Whether obstacle `o` is of the user's own parts or a body-region preset (`hand`,
/// `upper_arm`, `chest`, `head`): its safety figures are always given. The older presets'
/// scenes keep their summaries (figures only with soft contact or a limit).
fn new_style_body(o: &ObstacleSection) -> bool {
    use ObstacleBody::{Chest, Hand, Head, UpperArm};
    o.parts.is_some() || matches!(o.body, Some(Hand | UpperArm | Chest | Head))
}

/// A joint is "running away" above this multiple of its URDF velocity limit.
pub const RUNAWAY_FACTOR: f64 = 10.0;

/// The speed (rad/s or m/s) above which a joint with no velocity limit is running away.
pub const RUNAWAY_SPEED_UNLIMITED: f64 = 100.0;

/// A non-finite or runaway state: the first offending joint, as a message (joints counted
/// from 1, as in the scene file). A joint runs away above [`RUNAWAY_FACTOR`] × its URDF
/// velocity limit, or above [`RUNAWAY_SPEED_UNLIMITED`] when it has none.
pub(super) fn runaway(
    model: &crate::model::RobotModel,
    q: &DVector<f64>,
    qd: &DVector<f64>,
) -> Option<String> {
    for (i, j) in model.joints.iter().enumerate() {
        if !q[i].is_finite() || !qd[i].is_finite() {
            return Some(format!(
                "joint {} state is not finite (q = {}, q̇ = {})",
                i + 1,
                q[i],
                qd[i]
            ));
        }
        let v = j.limits.velocity;
        let limit = if v.is_finite() {
            RUNAWAY_FACTOR * v
        } else {
            RUNAWAY_SPEED_UNLIMITED
        };
        if qd[i].abs() > limit {
            // The message only for the step that stops the run (no allocation otherwise).
            let bound = if v.is_finite() {
                format!("{RUNAWAY_FACTOR}× its limit {v:.2} rad/s")
            } else {
                format!("{RUNAWAY_SPEED_UNLIMITED} rad/s (it has no velocity limit)")
            };
            return Some(format!(
                "joint {} speed {:.1} rad/s exceeds {bound}",
                i + 1,
                qd[i]
            ));
        }
    }
    None
}

/// `q_k, q̇_k` as the controller sees them: the sensors' measurement with `[sensing]`, else
/// the true `q`, `q̇`.
pub(super) fn measured<'a>(
    sensing: &'a Option<(Sensors, Data)>,
    q: &'a DVector<f64>,
    qd: &'a DVector<f64>,
) -> (&'a DVector<f64>, &'a DVector<f64>) {
    match sensing {
        Some((sensors, _)) => (sensors.q(), sensors.qd()),
        None => (q, qd),
    }
}

/// The kinematics of the true state `q_k`: the sensing stage's with `[sensing]`, else the
/// controller's own (its model has the plant's kinematics; a model error changes inertia
/// only).
pub(super) fn true_kinematics<'a>(
    sensing: &'a Option<(Sensors, Data)>,
    controller: &'a Controller,
) -> &'a Data {
    match sensing {
        Some((_, truth)) => truth,
        None => controller.data(),
    }
}

/// The torque sent to the engine this step, before its clamp: the controller's `τ_k`, or
/// `τ_{k−d}` through the torque delay of `[sensing]`.
pub(super) fn commanded_torque<'a>(
    sensing: &'a Option<(Sensors, Data)>,
    controller: &'a Controller,
) -> &'a DVector<f64> {
    match sensing {
        Some((sensors, _)) => sensors.torque(),
        None => &controller.output().tau,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::RobotModel;

    fn lwr() -> RobotModel {
        let urdf = concat!(env!("CARGO_MANIFEST_DIR"), "/robots/lwr4.urdf");
        RobotModel::from_urdf_file(urdf, "tool").expect("LWR URDF loads")
    }

    /// A runaway message names the joint's limit, or says it has none (never "limit inf").
    #[test]
    fn runaway_message_names_the_limit_or_its_absence() {
        let mut model = lwr();
        let (q, mut qd) = (DVector::zeros(7), DVector::zeros(7));
        assert_eq!(runaway(&model, &q, &qd), None);
        qd[2] = 30.0;
        let msg = runaway(&model, &q, &qd).expect("22.3 rad/s exceeded");
        assert_eq!(
            msg,
            "joint 3 speed 30.0 rad/s exceeds 10× its limit 2.23 rad/s"
        );
        model.joints[2].limits.velocity = f64::INFINITY;
        assert_eq!(
            runaway(&model, &q, &qd),
            None,
            "30 rad/s is fine without a limit"
        );
        qd[2] = -150.0;
        let msg = runaway(&model, &q, &qd).expect("100 rad/s exceeded");
        assert_eq!(
            msg,
            "joint 3 speed -150.0 rad/s exceeds 100 rad/s (it has no velocity limit)"
        );
        assert!(!msg.contains("inf"));
    }
}
