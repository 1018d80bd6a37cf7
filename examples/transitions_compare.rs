//! Three ways to change a strict hierarchy while the robot runs, side by side (issue 31,
//! docs/transitions.md): intermediate desired values (the controller's method), blending
//! the two orders' outputs (equivalently their torques), and switching at once.
//!
//! The LWR on our own model (semi-implicit Euler at 1 kHz, no contact): the tool's pose
//! (6 rows) leads, a point of link 4 asked 1 cm above where it starts (3 rows: nine rows on
//! seven joints, so the order decides who gives way) is inserted below it at 0.5 s, swapped
//! above it at 1.5 s, swapped back at 3 s and removed at 4 s, each over `T` = 0.3 s; the
//! null-space impedance of Eq. (36) is last. Printed per method: the largest per-step torque
//! change in the transitions and outside them, and during the transitions the largest error
//! of each task and the largest residual of the second level (the new order's) against its
//! command, `‖J q̈ + J̇ q̇ − ẍ_c‖` (what it is denied).
//!
//! `cargo run --release --example transitions_compare`

use nalgebra::{DVector, Vector3};
use nullspace::control::*;
use nullspace::dynamics::{crba, factor_mass_matrix, forward_kinematics, nonlinear_effects};
use nullspace::dynamics::{point_position, solve_mass_matrix, Data};
use nullspace::model::RobotModel;

const DT: f64 = 1e-3;

struct Figures {
    step_in: f64,
    step_out: f64,
    tool_err: f64,
    elbow_err: f64,
    lead_residual: f64,
}

fn run(
    model: &RobotModel,
    method: TransitionMethod,
    duration: f64,
) -> Result<Figures, Box<dyn std::error::Error>> {
    let config = ControllerConfig::pseudo_inverse(vec![
        TaskConfig::pose("tool").kp(100.0).kd(20.0).name("tool"),
        TaskConfig::position("link_4")
            .offset([0.0, 0.0, 0.1])
            .kp(100.0)
            .kd(20.0)
            .name("elbow")
            .inactive(),
        TaskConfig::null_space_impedance(ImpedanceVariant::Eq36, 8.0, 4.0).md(3.0),
    ]);
    let period = ControlPeriod::new(DT, 1)?;
    let mut c = Controller::with_period(model, config, period)?;
    c.set_transition_method(method);
    let n = model.nv();
    let mut q = DVector::from_column_slice(&[1.17, 0.3, 0.4, -1.2, 0.2, 1.1, 0.5]);
    let mut qd = DVector::zeros(n);
    let mut plant = Data::new(model);
    forward_kinematics(model, &mut plant, &q);
    let pose = plant.frame_pose(model.tip);
    let elbow = model.frame_point(
        model.frame_id("link_4").ok_or("link_4")?,
        Vector3::new(0.0, 0.0, 0.1),
    );
    let elbow_d = point_position(&plant, &elbow) + Vector3::new(0.0, 0.0, 0.01);
    c.set_reference(0, Reference::pose(pose.translation.vector, pose.rotation))?;
    c.set_reference(1, Reference::position(elbow_d))?;
    c.set_reference(2, Reference::joints(q.as_slice()))?;
    let tau_msr = DVector::zeros(n);
    let mut f = Figures {
        step_in: 0.0,
        step_out: 0.0,
        tool_err: 0.0,
        elbow_err: 0.0,
        lead_residual: 0.0,
    };
    let mut last: Option<DVector<f64>> = None;
    let changes = [0.5, 1.5, 3.0, 4.0];
    for k in 0..5000 {
        let t = k as f64 * DT;
        match changes.iter().position(|&s| (t - s).abs() < 0.5 * DT) {
            Some(0) => c.insert(1, 1, duration)?,
            Some(1) | Some(2) => c.swap(0, 1, duration)?,
            Some(3) => c.remove(1, duration)?,
            _ => {}
        }
        let during = changes.iter().any(|&s| t >= s && t < s + duration.max(DT));
        let tau = c.step(model, &q, &qd, &tau_msr)?.tau.clone();
        if let Some(l) = &last {
            let d = (&tau - l).amax();
            if during {
                f.step_in = f.step_in.max(d)
            } else if k > 50 {
                f.step_out = f.step_out.max(d)
            }
        }
        if during {
            let out = c.output();
            f.tool_err = f.tool_err.max(out.reports[0].error_norm);
            f.elbow_err = f.elbow_err.max(out.reports[1].error_norm);
            // The second level of the new order: how far its acceleration is from its own
            // command (the hierarchy gives it the best it can below the leader).
            if let Some(&second) = c.order().get(1).filter(|&&k| k < 2) {
                let td = c.task(second).ok_or("task")?;
                let achieved = &td.j * &out.qdd + &td.bias;
                f.lead_residual = f.lead_residual.max((achieved - &td.command).norm());
            }
        }
        last = Some(tau.clone());
        // The plant: M q̈ = τ − h, semi-implicit Euler.
        let mut a = &tau - nonlinear_effects(model, &mut plant, &q, &qd);
        crba(model, &mut plant, &q);
        factor_mass_matrix(&mut plant)?;
        solve_mass_matrix(&plant, &mut a);
        qd += &a * DT;
        q += &qd * DT;
    }
    Ok(f)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let urdf = concat!(env!("CARGO_MANIFEST_DIR"), "/robots/lwr4.urdf");
    let model = RobotModel::from_urdf_file(urdf, "tool")?;
    println!("| method | largest torque step in transitions (N·m) | outside (N·m) | tool pose error max (m) | link-4 error max (m) | second level's residual max (m/s²) |");
    println!("|---|---|---|---|---|---|");
    for (name, method, duration) in [
        (
            "intermediate desired values, T = 0.3 s",
            TransitionMethod::IntermediateValues,
            0.3,
        ),
        (
            "blend of the two orders, T = 0.3 s",
            TransitionMethod::Blend,
            0.3,
        ),
        ("at once", TransitionMethod::IntermediateValues, 0.0),
    ] {
        let f = run(&model, method, duration)?;
        println!(
            "| {name} | {:.4} | {:.4} | {:.4} | {:.4} | {:.2e} |",
            f.step_in, f.step_out, f.tool_err, f.elbow_err, f.lead_residual
        );
    }
    Ok(())
}
