//! The contact tests' setup: the LWR held stretched out horizontally by computed torque, and
//! the poses of a forearm lying across the top of link 4.

use nalgebra::{DVector, Isometry3, Translation3, UnitQuaternion, Vector3};
use nullspace::dynamics::{crba, forward_kinematics, nonlinear_effects, point_position, Data};
use nullspace::model::{LinkPoint, RobotModel};

/// Arm stretched horizontally along −x from the shoulder (q2 = π/2 about −y).
pub fn q_horizontal() -> DVector<f64> {
    let mut q = DVector::zeros(7);
    q[1] = std::f64::consts::FRAC_PI_2;
    q
}

/// Computed torque about `q_d`: `τ = M(K_P (q_d − q) − K_D q̇) + h`.
pub fn hold(
    model: &RobotModel,
    data: &mut Data,
    (q_d, kp, kd): (&DVector<f64>, f64, f64),
    q: &DVector<f64>,
    qd: &DVector<f64>,
) -> DVector<f64> {
    crba(model, data, q);
    nonlinear_effects(model, data, q, qd);
    &data.m * ((q_d - q) * kp - qd * kd) + &data.nle
}

/// The centre of the top of link 4's capsule (radius 0.065, centre 0.095 along the link's z),
/// on the link's axis.
pub fn link4_axis_point() -> LinkPoint {
    LinkPoint {
        body: 4,
        offset: Vector3::new(0.0, 0.0, 0.095),
    }
}

/// Top of link 4's capsule at `q` (world frame; the arm horizontal, so 0.065 above its axis).
pub fn link4_top(model: &RobotModel, data: &mut Data, q: &DVector<f64>) -> Vector3<f64> {
    forward_kinematics(model, data, q);
    point_position(data, &link4_axis_point()) + Vector3::new(0.0, 0.0, 0.065)
}

/// Pose of a forearm obstacle frame (its capsule along the frame's z, radius 4 cm, ending
/// 0.15 m along it) lying across link 4 on top `top`, moved by `dx` along the link and
/// `dz` down into it.
pub fn across_link4(top: &Vector3<f64>, dx: f64, dz: f64) -> Isometry3<f64> {
    let rot = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2);
    Isometry3::from_parts(
        Translation3::new(top.x + dx, top.y - 0.15, top.z + 0.04 - dz),
        rot,
    )
}

/// One step of the arm held about `q0` (`K_P = 400`, `K_D = 40`): the torque from `q`, `q̇`,
/// the engine step, the new `q`, `q̇` read back.
pub fn held_step(
    sim: &mut nullspace::sim::SimWorld,
    (model, data): (&RobotModel, &mut Data),
    q0: &DVector<f64>,
    q: &mut DVector<f64>,
    qd: &mut DVector<f64>,
) {
    let tau = hold(model, data, (q0, 400.0, 40.0), q, qd);
    sim.apply_joint_torques(&tau).unwrap();
    sim.step().unwrap();
    sim.read_state(q, qd).unwrap();
}

/// The LWR in a world of `config`, at rest at `q0`, with our data of it.
pub fn lwr_world(
    config: &nullspace::sim::EngineConfig,
    q0: &DVector<f64>,
) -> (RobotModel, nullspace::sim::SimWorld, Data) {
    let model = super::lwr();
    let mut sim = nullspace::sim::SimWorld::new(&model, config).unwrap();
    sim.set_state(q0, &DVector::zeros(q0.len())).unwrap();
    let data = Data::new(&model);
    (model, sim, data)
}
