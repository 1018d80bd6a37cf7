//! Hold the LWR's tool pose while a push on the elbow moves the arm in the null space
//! (Eq. 32 with an ideal `τ_msr`), without a scene file: the controller on our own model,
//! integrated by a semi-implicit Euler plant at 1 kHz.
//!
//! `cargo run --release --example hold_pose`

use nalgebra::{DVector, UnitQuaternion};
use nullspace::control::{Controller, ControllerConfig, ImpedanceVariant, Reference, TaskConfig};
use nullspace::dynamics::{crba, factor_mass_matrix, forward_kinematics, nonlinear_effects};
use nullspace::dynamics::{solve_mass_matrix, Data};
use nullspace::model::RobotModel;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let urdf = concat!(env!("CARGO_MANIFEST_DIR"), "/robots/lwr4.urdf");
    let model = RobotModel::from_urdf_file(urdf, "tool")?;
    let config = ControllerConfig::pseudo_inverse(vec![
        TaskConfig::pose("tool")
            .kp(400.0)
            .kd(40.0)
            .name("tool pose"),
        // Case II's impedance: M_d = 3 I, B_d = 8 I, K_d = 4 I.
        TaskConfig::null_space_impedance(ImpedanceVariant::Eq32, 8.0, 4.0)
            .md(3.0)
            .name("null-space impedance"),
    ]);
    let mut controller = Controller::new(&model, config)?;

    let (dt, n) = (1e-3, model.nv());
    let mut q = DVector::from_column_slice(&[1.17, 0.3, 0.4, -1.2, 0.2, 1.1, 0.5]);
    let mut qd = DVector::zeros(n);
    let q_d = q.clone();
    let mut plant = Data::new(&model);
    forward_kinematics(&model, &mut plant, &q);
    let pose = plant.frame_pose(model.tip);
    let (p_d, r_d) = (pose.translation.vector, pose.rotation);
    controller.set_reference(0, Reference::pose(p_d, r_d))?;
    controller.set_reference(1, Reference::joints(q_d.as_slice()))?;

    println!("   t (s)  push (N·m)  tool error (mm)  orientation error (mrad)  ‖q_d − q‖ (rad)");
    for step in 0..=3000 {
        let t = step as f64 * dt;
        // A push of 2 N·m on joint 3 between 0.5 s and 1.5 s, measured ideally. `τ_ext`
        // sits on the robot's side of Eq. (11): M q̈ + h + τ_ext = τ, so a push is −τ_ext.
        let push = if (0.5..1.5).contains(&t) { 2.0 } else { 0.0 };
        let mut tau_ext = DVector::zeros(n);
        tau_ext[2] = -push;
        let tau = controller.step(&model, &q, &qd, &tau_ext)?.tau.clone();
        if step % 250 == 0 {
            forward_kinematics(&model, &mut plant, &q);
            let pose = plant.frame_pose(model.tip);
            let e_p = (pose.translation.vector - p_d).norm() * 1e3;
            let e_o = UnitQuaternion::angle(&(r_d * pose.rotation.inverse())) * 1e3;
            let e_q = (&q_d - &q).norm();
            println!("{t:8.2}  {push:10.1}  {e_p:15.4}  {e_o:24.4}  {e_q:15.4}");
        }
        // The plant, Eq. (11): M q̈ = τ − τ_ext − h, semi-implicit Euler.
        crba(&model, &mut plant, &q);
        factor_mass_matrix(&mut plant)?;
        nonlinear_effects(&model, &mut plant, &q, &qd);
        let mut qdd = tau - tau_ext - &plant.nle;
        solve_mass_matrix(&plant, &mut qdd);
        qd += qdd * dt;
        q += &qd * dt;
    }
    Ok(())
}
