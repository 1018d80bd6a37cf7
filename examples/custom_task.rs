//! A task stack of one's own, built in code: the tool draws a circle (a typed position
//! reference with its velocity and acceleration), keeps its orientation, and holds joint 3
//! with the damped singular treatment of Eq. (30)–(31); integrated on our own model at 1 kHz.
//!
//! `cargo run --release --example custom_task`

use std::f64::consts::PI;

use nalgebra::{DVector, Vector3};
use nullspace::control::{Controller, ControllerConfig, Reference, SingularTreatment, TaskConfig};
use nullspace::dynamics::{crba, factor_mass_matrix, forward_kinematics, nonlinear_effects};
use nullspace::dynamics::{solve_mass_matrix, Data};
use nullspace::model::RobotModel;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let urdf = concat!(env!("CARGO_MANIFEST_DIR"), "/robots/lwr4.urdf");
    let model = RobotModel::from_urdf_file(urdf, "tool")?;
    // Tasks and joints count from 0: task 2 is the joint task, joint 2 is the paper's joint 3.
    let config = ControllerConfig::pseudo_inverse(vec![
        TaskConfig::position("tool").kp(100.0).kd(20.0),
        TaskConfig::orientation("tool").kp(100.0).kd(20.0),
        TaskConfig::joints(&[2]).kp(81.0).kd(18.0),
    ])
    .singular(SingularTreatment::damped(2, 0.01, 0.2, 2.0, 10.0));
    let mut controller = Controller::new(&model, config)?;

    let (dt, n) = (1e-3, model.nv());
    let mut q = DVector::from_column_slice(&[1.17, 0.3, 0.4, -1.2, 0.2, 1.1, 0.5]);
    let mut qd = DVector::zeros(n);
    let mut plant = Data::new(&model);
    forward_kinematics(&model, &mut plant, &q);
    let start = plant.frame_pose(model.tip);
    let (center, r_d) = (start.translation.vector, start.rotation);
    controller.set_reference(1, Reference::orientation(r_d))?;
    controller.set_reference(2, Reference::joints(&[0.4]))?;

    // A circle of radius 5 cm in the base's x–y plane, one turn in 4 s (starting at rest
    // would need a time law; the PD gains absorb the initial velocity step).
    let (radius, w) = (0.05, 2.0 * PI / 4.0);
    println!("   t (s)  tool error (mm)  joint 3 (rad)  σ of joint-3 task  λ");
    for step in 0..=4000 {
        let t = step as f64 * dt;
        let (s, c) = (w * t).sin_cos();
        let p = center + Vector3::new(radius * (c - 1.0), radius * s, 0.0);
        let v = Vector3::new(-radius * w * s, radius * w * c, 0.0);
        let a = Vector3::new(-radius * w * w * c, -radius * w * w * s, 0.0);
        controller.set_reference(0, Reference::Position { p, v, a })?;
        let out = controller.step(&model, &q, &qd, &DVector::zeros(n))?;
        let tau = out.tau.clone();
        if step % 500 == 0 {
            let e = out.reports[0].error_norm * 1e3;
            let (sigma, lambda) = (out.reports[2].sigma, out.reports[2].lambda);
            println!(
                "{t:8.2}  {e:15.4}  {:13.4}  {sigma:17.4}  {lambda:.4}",
                q[2]
            );
        }
        crba(&model, &mut plant, &q);
        factor_mass_matrix(&mut plant)?;
        nonlinear_effects(&model, &mut plant, &q, &qd);
        let mut qdd = tau - &plant.nle;
        solve_mass_matrix(&plant, &mut qdd);
        qd += qdd * dt;
        q += &qd * dt;
    }
    Ok(())
}
