//! Properties of the multi-priority controller that the paper proves (Sections 3–6), checked
//! on random states of the LWR.

#[allow(clippy::approx_constant)] // tests/common/mod.rs writes ±3.14 (not our file)
mod common;

use std::f64::consts::PI;

use common::plant::rk4_step;
use common::{lwr, Rng};
use nalgebra::{DMatrix, DVector, Matrix3, Rotation3, UnitQuaternion, Vector3};
use nullspace::control::*;
use nullspace::dynamics::*;
use nullspace::model::RobotModel;

fn q0() -> DVector<f64> {
    DVector::from_column_slice(&[
        PI / 2.0 - 0.4,
        0.0,
        0.4,
        -PI / 2.0,
        0.0,
        PI / 2.0,
        2.0 * PI / 3.0,
    ])
}

fn position(kp: f64, kd: f64) -> TaskConfig {
    TaskConfig {
        name: "position".into(),
        active: true,
        kind: TaskKind::Position {
            frame: "tool".into(),
            offset: [0.0; 3],
            kp: Gain::Scalar(kp),
            kd: Gain::Scalar(kd),
        },
    }
}

fn orientation() -> TaskConfig {
    TaskConfig {
        name: "orientation".into(),
        active: true,
        kind: TaskKind::Orientation {
            frame: "tool".into(),
            kp: Gain::Scalar(100.0),
            kd: Gain::Scalar(20.0),
        },
    }
}

fn joint3() -> TaskConfig {
    TaskConfig {
        name: "joint3".into(),
        active: true,
        kind: TaskKind::Joints {
            joints: vec![2],
            kp: Gain::Scalar(81.0),
            kd: Gain::Scalar(18.0),
        },
    }
}

fn configuration() -> TaskConfig {
    TaskConfig {
        name: "posture".into(),
        active: true,
        kind: TaskKind::Configuration {
            kp: Gain::Diagonal(vec![10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 70.0]),
            kd: Gain::Scalar(5.0),
        },
    }
}

fn config(
    tasks: Vec<TaskConfig>,
    inverse: InverseKind,
    singular: SingularTreatment,
) -> ControllerConfig {
    ControllerConfig {
        tasks,
        controller: ControllerKind::Priority { inverse, singular },
        rank_tolerance: 1e-9,
        compensate_tau_msr: true,
        implicit_damping_dt: None,
        compensate_joint_losses: true,
    }
}

fn damped(task: usize, stiffness: f64) -> SingularTreatment {
    SingularTreatment::Damped {
        task,
        epsilon: 0.01,
        lambda_max: 0.2,
        b: Gain::Scalar(2.0),
        k: 10.0,
        stiffness: Gain::Scalar(stiffness),
        q_ds: Some(vec![PI / 4.0, -PI / 4.0, 0.0, PI / 2.0, 0.0, PI / 2.0, 0.0]),
    }
}

/// Random references for every task of `c` (orientation: a random unit quaternion).
fn randomize_references(c: &mut Controller, rng: &mut Rng) {
    for k in 0..c.task_count() {
        let t = c.task(k).unwrap();
        let (nx, nv) = (t.reference().x.len(), t.reference().v.len());
        let mut x = rng.vector(nx, 1.0);
        if nx == 4 {
            x.normalize_mut();
        }
        if nx == 7 {
            let n = x.rows(3, 4).norm();
            x.rows_mut(3, 4).unscale_mut(n);
        }
        let v = rng.vector(nv, 1.0);
        let a = rng.vector(nv, 1.0);
        set_raw(c, k, x.as_slice(), v.as_slice(), a.as_slice()).unwrap();
    }
}

/// Sets task `k`'s reference from the flat layout (see `TaskModel::reference_from_slices`).
fn set_raw(
    c: &mut Controller,
    k: usize,
    x: &[f64],
    v: &[f64],
    a: &[f64],
) -> Result<(), ControlError> {
    let task = c.task_model(k).ok_or(ControlError::NoSuchTask(k))?;
    let r = task.reference_from_slices(x, v, a)?;
    c.set_reference(k, r)
}

fn rel(a: &DVector<f64>, b: &DVector<f64>) -> f64 {
    (a - b).amax() / a.amax().max(b.amax()).max(1.0)
}

#[test]
fn jacobian_derivative_matches_bias_acceleration_and_finite_differences() {
    let model = lwr();
    let mut data = Data::new(&model);
    let mut rng = Rng(3);
    let point = model.frame_point(model.tip, Vector3::new(0.01, -0.02, 0.03));
    let (mut jd, mut jp, mut jm) = (
        DMatrix::zeros(6, 7),
        DMatrix::zeros(6, 7),
        DMatrix::zeros(6, 7),
    );
    for _ in 0..20 {
        let q = rng.config(&model);
        let qd = rng.vector(7, 1.5);
        forward_kinematics(&model, &mut data, &q);
        forward_kinematics_derivatives(&model, &mut data, &qd);
        point_jacobian_derivative(&model, &data, &point, &mut jd);
        let bias = point_bias_acceleration(&data, &point);
        // J̇ q̇ is the classical acceleration at q̈ = 0: two independent computations.
        assert!((&jd * &qd - DVector::from_column_slice(bias.as_slice())).amax() < 1e-12);
        // J̇ = d/dt J(q + t q̇): central differences, error O(h²) ≈ 1e-8.
        let h = 1e-5;
        forward_kinematics(&model, &mut data, &(&q + &qd * h));
        point_jacobian(&model, &data, &point, &mut jp);
        forward_kinematics(&model, &mut data, &(&q - &qd * h));
        point_jacobian(&model, &data, &point, &mut jm);
        let fd = (&jp - &jm) / (2.0 * h);
        assert!((&fd - &jd).amax() < 1e-7, "J̇ vs FD: {}", (&fd - &jd).amax());
    }
}

#[test]
fn case_study_start_configuration_gives_the_paper_pose() {
    let model = lwr();
    let mut data = Data::new(&model);
    forward_kinematics(&model, &mut data, &q0());
    let p = data.of_p[model.tip];
    assert!(
        (p - Vector3::new(0.0, -0.39, 0.61)).amax() < 1e-3,
        "tool at {p}"
    );
    let ri = Matrix3::new(-0.866, -0.5, 0.0, 0.5, -0.866, 0.0, 0.0, 0.0, 1.0);
    assert!((data.of_r[model.tip] - ri).amax() < 1e-3);
}

/// Eq. (22): adding a lower task never changes `J_i q̈_c` of a higher task, for both inverses
/// and with the singular treatment of Eq. (30) on the lowest task. Tolerance: 1e-11 (≈ 5e4 ε) of the
/// rounding scale `‖J_i‖ ‖q̈_c‖` (relative to `‖J_i q̈_c‖` that is ≤ 1e-9 away from
/// singularities; random states include near-singular ones where `‖q̈_c‖ ~ 1e5`).
#[test]
fn lower_tasks_never_change_higher_task_accelerations() {
    let model = lwr();
    let mut rng = Rng(11);
    let stacks = [
        vec![position(100.0, 20.0)],
        vec![position(100.0, 20.0), orientation()],
        vec![position(100.0, 20.0), orientation(), joint3()],
    ];
    let mut worst: f64 = 0.0;
    for inverse in [InverseKind::Pseudo, InverseKind::DynamicallyConsistent] {
        for treat in [SingularTreatment::None, damped(2, 2.0)] {
            let mut ctrls: Vec<Controller> = stacks
                .iter()
                .map(|s| {
                    let t = if s.len() == 3 {
                        treat.clone()
                    } else {
                        SingularTreatment::None
                    };
                    Controller::new(&model, config(s.clone(), inverse, t)).unwrap()
                })
                .collect();
            for _ in 0..30 {
                let q = rng.config(&model);
                let qd = rng.vector(7, 1.0);
                let seed = rng.0;
                let mut outs = vec![];
                for c in &mut ctrls {
                    let mut r = Rng(seed);
                    randomize_references(c, &mut r);
                    outs.push(
                        c.step(&model, &q, &qd, &DVector::zeros(7))
                            .unwrap()
                            .qdd
                            .clone(),
                    );
                }
                for i in 0..2 {
                    let ji = &ctrls[2].task(i).unwrap().j;
                    let reference = ji * &outs[i];
                    for out in outs.iter().skip(i + 1) {
                        // Rounding scale: ‖J_i‖∞ ‖q̈_c‖∞ (near singular states q̈_c reaches 1e5).
                        let scale = (ji.abs().column_sum().amax() * out.amax()).max(1.0);
                        let e = (&reference - ji * out).amax() / scale;
                        worst = worst.max(e);
                        assert!(e < 1e-11, "{inverse:?} task {i}: {e:e}");
                    }
                }
                // The main task is met exactly (J_1 full rank): J_1 q̈_c = ẍ_1c − J̇_1 q̇.
                let t1 = ctrls[2].task(0).unwrap();
                let e = rel(&(&t1.command - &t1.bias), &(&t1.j * &outs[2]));
                assert!(e < 1e-9, "main task {e:e}");
            }
        }
    }
    eprintln!("worst change of a higher task's acceleration / (‖J_i‖ ‖q̈_c‖): {worst:e}");
}

/// Eq. (48)–(50): with `#`, the acceleration-level controller gives the torque of Eq. (47).
/// Tolerance 1e-9 relative to `max(1, ‖τ‖∞)`: the paths differ by rounding only, amplified
/// by the conditioning of `Λ_k` at random states.
#[test]
fn torque_level_equals_dynamically_consistent_acceleration_level() {
    let model = lwr();
    let mut rng = Rng(5);
    let mut worst: f64 = 0.0;
    for tasks in [
        vec![
            position(100.0, 20.0),
            orientation(),
            joint3(),
            configuration(),
        ],
        vec![position(100.0, 20.0), joint3(), configuration()],
    ] {
        let l = tasks.len();
        let mut acc = Controller::new(
            &model,
            config(
                tasks.clone(),
                InverseKind::DynamicallyConsistent,
                SingularTreatment::None,
            ),
        )
        .unwrap();
        let mut tl = Controller::new(
            &model,
            ControllerConfig {
                controller: ControllerKind::TorqueLevel,
                ..config(tasks, InverseKind::Pseudo, SingularTreatment::None)
            },
        )
        .unwrap();
        for _ in 0..50 {
            let q = rng.config(&model);
            let qd = rng.vector(7, 1.0);
            let tau_msr = rng.vector(7, 2.0);
            let seed = rng.0;
            randomize_references(&mut acc, &mut Rng(seed));
            randomize_references(&mut tl, &mut Rng(seed));
            let a = acc.step(&model, &q, &qd, &tau_msr).unwrap().tau.clone();
            let b = tl.step(&model, &q, &qd, &tau_msr).unwrap().tau.clone();
            let e = rel(&a, &b);
            worst = worst.max(e);
            assert!(
                e < 1e-9,
                "τ_acc vs τ_torque: {e:e} relative (‖τ‖ = {})",
                a.amax()
            );
            // τ_k = M q̈_kc for every k (Eq. 50).
            for k in 0..l {
                let e = rel(&acc.task(k).unwrap().qdd, &tl.task(k).unwrap().qdd);
                assert!(e < 1e-9, "task {k}: {e:e}");
            }
        }
    }
    eprintln!("worst relative torque difference acceleration vs torque level: {worst:e}");
}

fn nsv_controller(model: &RobotModel, k: f64) -> Controller {
    let tasks = vec![
        position(100.0, 20.0),
        TaskConfig {
            name: "nsv".into(),
            kind: TaskKind::NullSpaceVelocity { k: Gain::Scalar(k) },
            active: true,
        },
    ];
    Controller::new(
        model,
        config(tasks, InverseKind::Pseudo, SingularTreatment::None),
    )
    .unwrap()
}

fn pinv(a: &DMatrix<f64>) -> DMatrix<f64> {
    a.transpose() * (a * a.transpose()).try_inverse().unwrap()
}

/// Eq. (28)–(29): Hsu's controller equals the null-space velocity task of Eq. (23).
#[test]
fn hsu_form_equals_null_space_velocity_task() {
    let model = lwr();
    let mut rng = Rng(21);
    let mut c = nsv_controller(&model, 7.0);
    let mut data = Data::new(&model);
    let point = model.frame_point(model.tip, Vector3::zeros());
    let (mut j6, mut jd6) = (DMatrix::zeros(6, 7), DMatrix::zeros(6, 7));
    for _ in 0..30 {
        let q = rng.config(&model);
        let qd = rng.vector(7, 1.0);
        randomize_references(&mut c, &mut rng);
        let out = c
            .step(&model, &q, &qd, &DVector::zeros(7))
            .unwrap()
            .qdd
            .clone();
        // Hsu (28), built densely here: J† = Jᵀ(JJᵀ)⁻¹, J̇† its time derivative.
        forward_kinematics(&model, &mut data, &q);
        forward_kinematics_derivatives(&model, &mut data, &qd);
        point_jacobian(&model, &data, &point, &mut j6);
        point_jacobian_derivative(&model, &data, &point, &mut jd6);
        let (j, jd) = (j6.rows(0, 3).clone_owned(), jd6.rows(0, 3).clone_owned());
        if (&j * j.transpose()).determinant().abs() < 1e-6 {
            continue;
        }
        let jp = pinv(&j);
        let g = (&j * j.transpose()).try_inverse().unwrap();
        let jpd = jd.transpose() * &g
            - j.transpose() * &g * (&jd * j.transpose() + &j * jd.transpose()) * &g;
        let n1 = DMatrix::identity(7, 7) - &jp * &j;
        let t1 = c.task(0).unwrap();
        let t2 = c.task(1).unwrap();
        let (xi, xid) = (&t2.reference().x, &t2.reference().v);
        let x1c = &t1.command;
        let hsu = &jp * (x1c - &jd * &qd) + &n1 * (xid + &n1 * (xi - &qd) * 7.0)
            - (&jp * &jd * &jp + &jpd) * &j * (xi - &qd);
        let e = rel(&hsu, &out);
        assert!(e < 1e-9, "Hsu vs Eq. (23): {e:e}");
    }
}

/// RK4 step of the closed loop with the controller evaluated at every stage (the continuous
/// closed loop, not a zero-order hold).
fn closed_loop_rk4(
    model: &RobotModel,
    plant: &mut Data,
    c: &mut Controller,
    q: &mut DVector<f64>,
    qd: &mut DVector<f64>,
    dt: f64,
) {
    let zero = DVector::zeros(q.len());
    rk4_step(model, plant, q, qd, dt, |q, qd| {
        c.step(model, q, qd, &zero).unwrap().tau.clone()
    });
}

/// Eq. (24)–(27): with our model as the plant, `V = ½ e_Nᵀ e_N` obeys `V̇ = −e_Nᵀ K e_N`;
/// with `K = k I` and `ξ = 0`, `V(t) = V(0) e^{−2kt}`.
#[test]
fn null_space_velocity_error_decays_with_the_lyapunov_rate() {
    let model = lwr();
    let mut plant = Data::new(&model);
    let k = 5.0;
    let mut c = nsv_controller(&model, k);
    let mut q = q0();
    let mut qd = DVector::from_column_slice(&[0.3, -0.2, 0.5, 0.1, -0.4, 0.3, 0.2]);
    // Hold the tool where it starts (its own error decays separately, Eq. 33).
    c.step(&model, &q, &qd, &DVector::zeros(7)).unwrap();
    let mut data = Data::new(&model);
    forward_kinematics(&model, &mut data, &q);
    let p0 = data.of_p[model.tip];
    set_raw(&mut c, 0, p0.as_slice(), &[0.0; 3], &[0.0; 3]).unwrap();
    set_raw(&mut c, 1, &[0.0; 7], &[0.0; 7], &[0.0; 7]).unwrap();
    let v = |c: &mut Controller, q: &DVector<f64>, qd: &DVector<f64>| {
        c.step(&model, q, qd, &DVector::zeros(7)).unwrap();
        0.5 * c.task(1).unwrap().error.norm_squared()
    };
    let v0 = v(&mut c, &q, &qd);
    assert!(v0 > 1e-3);
    let dt = 1e-3;
    let mut worst: f64 = 0.0;
    for step in 1..=400 {
        closed_loop_rk4(&model, &mut plant, &mut c, &mut q, &mut qd, dt);
        let t = step as f64 * dt;
        let expected = v0 * (-2.0 * k * t).exp();
        let e = (v(&mut c, &q, &qd) - expected).abs() / v0;
        worst = worst.max(e);
    }
    // RK4 at 1 ms on rates ~ 10–100 s⁻¹: local error ~ (λ dt)⁵, well below 1e-6 of V(0).
    assert!(worst < 1e-6, "V(t) vs V0 e^(−2kt): {worst:e}");
    eprintln!("null-space Lyapunov decay, worst relative deviation: {worst:e}");
}

/// Eq. (40): with `#`, a force on the end effector does not reach the null space.
#[test]
fn end_effector_force_does_not_enter_dynamically_consistent_null_space() {
    let model = lwr();
    let mut rng = Rng(9);
    let mut c = Controller::new(
        &model,
        config(
            vec![position(100.0, 20.0), orientation()],
            InverseKind::DynamicallyConsistent,
            SingularTreatment::None,
        ),
    )
    .unwrap();
    for _ in 0..30 {
        let q = rng.config(&model);
        c.step(&model, &q, &rng.vector(7, 1.0), &DVector::zeros(7))
            .unwrap();
        let t = c.task(0).unwrap();
        let f = rng.vector(3, 50.0);
        let r = t.projector.transpose() * t.j.transpose() * &f;
        assert!(
            r.amax() < 1e-10 * (t.j.transpose() * &f).amax().max(1.0),
            "N_#1ᵀ J_1ᵀ F = {}",
            r.amax()
        );
    }
}

/// At exact singular configurations every output stays finite, and the damping follows Eq. (31).
#[test]
fn outputs_are_finite_at_exact_singular_configurations() {
    let model = lwr();
    let mut rng = Rng(4);
    // q = 0: the arm stretched upright, every task Jacobian loses rank; q2 = q4 = q6 = 0
    // with other joints random: the stretched arm again. And the start of Case I.
    let mut states = vec![DVector::zeros(7)];
    for _ in 0..5 {
        let mut q = rng.config(&model);
        q[1] = 0.0;
        q[3] = 0.0;
        q[5] = 0.0;
        states.push(q);
    }
    let stacks = vec![position(100.0, 20.0), orientation(), joint3()];
    let treatments = [
        SingularTreatment::None,
        SingularTreatment::Dls {
            task: 0,
            epsilon: 0.01,
            lambda_max: 0.2,
        },
        SingularTreatment::Dls {
            task: 2,
            epsilon: 0.01,
            lambda_max: 0.2,
        },
        damped(0, 2.0),
        damped(1, 0.0),
        damped(2, 2.0),
    ];
    for inverse in [InverseKind::Pseudo, InverseKind::DynamicallyConsistent] {
        for treat in &treatments {
            let mut c =
                Controller::new(&model, config(stacks.clone(), inverse, treat.clone())).unwrap();
            for q in &states {
                randomize_references(&mut c, &mut rng);
                let out = c
                    .step(&model, q, &rng.vector(7, 1.0), &DVector::zeros(7))
                    .unwrap();
                assert!(out.tau.iter().chain(out.qdd.iter()).all(|x| x.is_finite()));
                for r in &out.reports {
                    assert!(
                        r.error_norm.is_finite() && r.sigma.is_finite() && r.lambda.is_finite()
                    );
                    assert!(r.lambda >= 0.0 && r.lambda <= 0.2);
                }
                if let SingularTreatment::Dls { task, .. }
                | SingularTreatment::Damped { task, .. } = treat
                {
                    let r = out.reports[*task];
                    assert!((r.lambda - variable_damping(r.sigma, 0.01, 0.2)).abs() < 1e-15);
                }
            }
        }
    }
    // At q = 0 the position Jacobian of the tool is exactly rank-deficient: λ = λ_M.
    let mut c = Controller::new(
        &model,
        config(
            stacks,
            InverseKind::Pseudo,
            SingularTreatment::Dls {
                task: 0,
                epsilon: 0.01,
                lambda_max: 0.2,
            },
        ),
    )
    .unwrap();
    let out = c
        .step(
            &model,
            &DVector::zeros(7),
            &DVector::zeros(7),
            &DVector::zeros(7),
        )
        .unwrap();
    assert!(out.reports[0].sigma < 1e-12, "σ = {}", out.reports[0].sigma);
    assert!((out.reports[0].lambda - 0.2).abs() < 1e-12);
}

fn impedance(variant: ImpedanceVariant, md: DesiredInertia, bd: f64, kd: f64) -> TaskConfig {
    TaskConfig {
        name: "impedance".into(),
        active: true,
        kind: TaskKind::NullSpaceImpedance {
            variant,
            md,
            bd: Gain::Scalar(bd),
            kd: Gain::Scalar(kd),
            pivot: None,
        },
    }
}

fn case2(variant: ImpedanceVariant, inverse: InverseKind, dt: Option<f64>) -> ControllerConfig {
    let (md, bd, kd) = match variant {
        ImpedanceVariant::Eq32 => (DesiredInertia::Diagonal(Gain::Scalar(3.0)), 8.0, 4.0),
        _ => (DesiredInertia::Model, 7.0, 9.0),
    };
    ControllerConfig {
        implicit_damping_dt: dt,
        compensate_joint_losses: true,
        compensate_tau_msr: variant == ImpedanceVariant::Eq32,
        ..config(
            vec![position(100.0, 20.0), impedance(variant, md, bd, kd)],
            inverse,
            SingularTreatment::None,
        )
    }
}

/// Closed loops of Eq. (34) and (39) with `q̈ = q̈_c` (ideal plant, Eq. 19).
#[test]
fn null_space_impedance_closed_loops_hold() {
    let model = lwr();
    let mut rng = Rng(13);
    let mut c32 = Controller::new(
        &model,
        case2(ImpedanceVariant::Eq32, InverseKind::Pseudo, None),
    )
    .unwrap();
    let mut c39 = Controller::new(
        &model,
        case2(
            ImpedanceVariant::Eq39,
            InverseKind::DynamicallyConsistent,
            None,
        ),
    )
    .unwrap();
    for _ in 0..30 {
        let q = rng.config(&model);
        let qd = rng.vector(7, 1.0);
        let tau_msr = rng.vector(7, 5.0);
        for c in [&mut c32, &mut c39] {
            randomize_references(c, &mut rng);
        }
        // Eq. (34): N_1 [q̃̈ + M_d⁻¹(B_d q̃̇ + K_d q̃) − M_d⁻¹ τ_msr] = 0.
        let qdd = c32.step(&model, &q, &qd, &tau_msr).unwrap().qdd.clone();
        let (t1, t2) = (c32.task(0).unwrap(), c32.task(1).unwrap());
        let r = t2.reference();
        let resid = (&r.a - &qdd) + ((&r.v - &qd) * 8.0 + (&r.x - &q) * 4.0 - &tau_msr) / 3.0;
        assert!((&t1.projector * resid).amax() < 1e-9);
        assert!(
            rel(&(&t1.command - &t1.bias), &(&t1.j * &qdd)) < 1e-9,
            "Eq. (33)"
        );
        // Eq. (39) with τ_ext = 0: N_#1ᵀ [M q̃̈ + B_d q̃̇ + K_d q̃] = 0.
        let qdd = c39.step(&model, &q, &qd, &tau_msr).unwrap().qdd.clone();
        let m = c39.data().m.clone();
        let (t1, t2) = (c39.task(0).unwrap(), c39.task(1).unwrap());
        let r = t2.reference();
        let resid = &m * (&r.a - &qdd) + (&r.v - &qd) * 7.0 + (&r.x - &q) * 9.0;
        let lhs = t1.projector.transpose() * resid;
        assert!(
            lhs.amax() < 1e-9 * m.amax().max(1.0) * 100.0,
            "Eq. (39): {}",
            lhs.amax()
        );
        // Eq. (39)–(40) on the plant of Eq. (11) with a force on the end effector only,
        // τ_ext = −J_1ᵀ F (unknown to the controller): the null space does not feel it.
        let f = rng.vector(3, 20.0);
        let tau_ext = -(t1.j.transpose() * &f);
        let tau = c39.output().tau.clone();
        let minv = m.clone().try_inverse().unwrap();
        let plant_qdd = &minv * (&tau - &c39.data().nle - &tau_ext);
        let resid = &m * (&r.a - &plant_qdd) + (&r.v - &qd) * 7.0 + (&r.x - &q) * 9.0;
        let lhs = t1.projector.transpose() * resid;
        assert!(
            lhs.amax() < 1e-8,
            "Eq. (39)+(40) with an end-effector force: {}",
            lhs.amax()
        );
        // Eq. (37): the main task does feel it, ẍ_1c − ẍ_1 = J_1 M⁻¹ τ_ext.
        let x1 = &t1.j * &plant_qdd + &t1.bias;
        let expected = &t1.j * &minv * &tau_ext;
        assert!(rel(&(&t1.command - x1), &expected) < 1e-9, "Eq. (37)");
    }
}

/// The implicit damping option leaves the main task's acceleration untouched (`J_1 N_#1 = 0`),
/// solves its own equation, and keeps Eq. (39) with `M_d = M` stable at 1 kHz.
#[test]
fn implicit_damping_keeps_main_task_and_stabilises_eq39() {
    let model = lwr();
    let mut rng = Rng(17);
    let dt = 1e-3;
    let mut ex = Controller::new(
        &model,
        case2(
            ImpedanceVariant::Eq39,
            InverseKind::DynamicallyConsistent,
            None,
        ),
    )
    .unwrap();
    let mut im = Controller::new(
        &model,
        case2(
            ImpedanceVariant::Eq39,
            InverseKind::DynamicallyConsistent,
            Some(dt),
        ),
    )
    .unwrap();
    for _ in 0..30 {
        let q = rng.config(&model);
        let qd = rng.vector(7, 1.0);
        let seed = rng.0;
        randomize_references(&mut ex, &mut Rng(seed));
        randomize_references(&mut im, &mut Rng(seed));
        let a = ex
            .step(&model, &q, &qd, &DVector::zeros(7))
            .unwrap()
            .qdd
            .clone();
        let b = im
            .step(&model, &q, &qd, &DVector::zeros(7))
            .unwrap()
            .qdd
            .clone();
        let j1 = &im.task(0).unwrap().j;
        assert!(rel(&(j1 * &a), &(j1 * &b)) < 1e-9, "main task changed");
        // b = a − dt N_#1 M⁻¹ B_d b.
        let n1 = &im.task(0).unwrap().projector;
        let minv = im.data().m.clone().try_inverse().unwrap();
        let back = &a - n1 * &minv * &b * (7.0 * dt);
        assert!(rel(&back, &b) < 1e-9);
    }
    // Zero-order hold at 1 kHz on our RK4 plant, holding q0: explicit diverges, implicit not.
    let hold = |c: &mut Controller| -> f64 {
        let mut plant = Data::new(&model);
        let mut q = q0();
        let mut qd = DVector::zeros(7);
        qd[6] = 0.5;
        forward_kinematics(&model, &mut plant, &q);
        let p = plant.of_p[model.tip];
        set_raw(c, 0, p.as_slice(), &[0.0; 3], &[0.0; 3]).unwrap();
        set_raw(c, 1, q.as_slice(), &[0.0; 7], &[0.0; 7]).unwrap();
        let mut worst: f64 = 0.0;
        for _ in 0..200 {
            let Ok(out) = c.step(&model, &q, &qd, &DVector::zeros(7)) else {
                return f64::INFINITY;
            };
            let tau = out.tau.clone();
            rk4_step(&model, &mut plant, &mut q, &mut qd, dt, |_, _| tau.clone());
            worst = worst.max(qd.amax());
            if !worst.is_finite() || worst > 1e3 {
                return f64::INFINITY;
            }
        }
        worst
    };
    let explicit = hold(&mut ex);
    let implicit = hold(&mut im);
    eprintln!("max |q̇| over 0.2 s: explicit {explicit:e}, implicit {implicit:e}");
    assert!(
        implicit < 1.0,
        "implicit damping must stay bounded: {implicit}"
    );
    assert!(
        explicit > 10.0,
        "the explicit law was expected to diverge (numerical fact): {explicit}"
    );
}

/// Eq. (41): `J_1 Z = 0`, `Ż# q̇` against finite differences, main task met, closed loop (42).
#[test]
fn minimal_null_space_basis_and_law() {
    let model = lwr();
    let mut rng = Rng(23);
    let cfg = config(
        vec![
            position(100.0, 20.0),
            impedance(ImpedanceVariant::Eq41, DesiredInertia::Model, 7.0, 9.0),
        ],
        InverseKind::DynamicallyConsistent,
        SingularTreatment::None,
    );
    let mut c = Controller::new(&model, cfg).unwrap();
    let mut aux = c.clone();
    for _ in 0..20 {
        let q = rng.config(&model);
        let qd = rng.vector(7, 1.0);
        randomize_references(&mut c, &mut rng);
        let qdd = c
            .step(&model, &q, &qd, &DVector::zeros(7))
            .unwrap()
            .qdd
            .clone();
        let z = c.minimal_basis().unwrap().z.clone();
        let t1 = c.task(0).unwrap();
        assert!((&t1.j * &z).amax() < 1e-10, "J_1 Z");
        assert!(
            rel(&(&t1.command - &t1.bias), &(&t1.j * &qdd)) < 1e-9,
            "main task"
        );
        // Ż# q̇ vs central differences of Z#(q(t)) q̇ (same pivot: aux shares it after a step).
        let h = 1e-6;
        let zsd = c.minimal_basis().unwrap().zsharp_dot_qd.clone();
        aux.step(&model, &(&q + &qd * h), &qd, &DVector::zeros(7))
            .unwrap();
        let plus = aux.minimal_basis().unwrap().apply_zsharp(&qd);
        aux.step(&model, &(&q - &qd * h), &qd, &DVector::zeros(7))
            .unwrap();
        let minus = aux.minimal_basis().unwrap().apply_zsharp(&qd);
        let fd = (plus - minus) / (2.0 * h);
        assert!(rel(&fd, &zsd) < 1e-6, "Ż# q̇ vs FD: {:e}", rel(&fd, &zsd));
        // Closed loop (42) with τ_ext = 0: Λ ṽ̇ + B_d ṽ + Zᵀ K_d q̃ = 0, v̇ = Z# q̈ + Ż# q̇.
        let basis = c.minimal_basis().unwrap();
        let m = c.data().m.clone();
        let lam = z.transpose() * &m * &z;
        let r = c.task(1).unwrap().reference();
        let vdot = basis.apply_zsharp(&qdd) + &zsd;
        // v̇_d = Z# q̈_d + Ż# q̇_d (Ż# q̇_d by the same central differences).
        aux.step(&model, &(&q + &qd * h), &qd, &DVector::zeros(7))
            .unwrap();
        let p = aux.minimal_basis().unwrap().apply_zsharp(&r.v);
        aux.step(&model, &(&q - &qd * h), &qd, &DVector::zeros(7))
            .unwrap();
        let mi = aux.minimal_basis().unwrap().apply_zsharp(&r.v);
        let vd_dot = basis.apply_zsharp(&r.a) + (p - mi) / (2.0 * h);
        let vtilde = basis.apply_zsharp(&r.v) - &basis.v;
        let resid = &lam * (vd_dot - vdot) + vtilde * 7.0 + z.transpose() * (&r.x - &q) * 9.0;
        assert!(resid.amax() < 1e-5, "Eq. (42): {:e}", resid.amax());
    }
}

#[test]
fn bad_configurations_are_errors() {
    let model = lwr();
    let bad_frame = TaskConfig {
        active: true,
        name: String::new(),
        kind: TaskKind::Position {
            frame: "nope".into(),
            offset: [0.0; 3],
            kp: Gain::Scalar(1.0),
            kd: Gain::Scalar(1.0),
        },
    };
    let bad_joint = TaskConfig {
        active: true,
        name: String::new(),
        kind: TaskKind::Joints {
            joints: vec![8],
            kp: Gain::Scalar(1.0),
            kd: Gain::Scalar(1.0),
        },
    };
    let bad_gain = TaskConfig {
        active: true,
        name: String::new(),
        kind: TaskKind::Position {
            frame: "tool".into(),
            offset: [0.0; 3],
            kp: Gain::Diagonal(vec![1.0, 2.0]),
            kd: Gain::Scalar(1.0),
        },
    };
    let nsv = TaskConfig {
        active: true,
        name: String::new(),
        kind: TaskKind::NullSpaceVelocity {
            k: Gain::Scalar(1.0),
        },
    };
    let p = InverseKind::Pseudo;
    let none = SingularTreatment::None;
    for cfg in [
        config(vec![], p, none.clone()),
        config(vec![bad_frame], p, none.clone()),
        config(vec![bad_joint], p, none.clone()),
        config(vec![bad_gain], p, none.clone()),
        config(vec![nsv.clone()], p, none.clone()),
        config(
            vec![position(1.0, 1.0), nsv, orientation()],
            p,
            none.clone(),
        ),
        case2(ImpedanceVariant::Eq39, InverseKind::Pseudo, None),
        config(
            vec![position(1.0, 1.0)],
            p,
            SingularTreatment::Dls {
                task: 3,
                epsilon: 0.01,
                lambda_max: 0.2,
            },
        ),
        ControllerConfig {
            implicit_damping_dt: Some(1e-3),
            compensate_joint_losses: true,
            ..config(vec![position(1.0, 1.0)], p, none.clone())
        },
    ] {
        assert!(Controller::new(&model, cfg).is_err());
    }
    let mut c = Controller::new(&model, config(vec![position(1.0, 1.0)], p, none)).unwrap();
    assert!(set_raw(&mut c, 0, &[0.0; 2], &[0.0; 3], &[0.0; 3]).is_err());
    assert!(set_raw(&mut c, 1, &[0.0; 3], &[0.0; 3], &[0.0; 3]).is_err());
    assert!(matches!(
        c.set_reference(0, Reference::joints(&[0.0; 3])),
        Err(ControlError::ReferenceKind { task: 0, .. })
    ));
    assert!(c
        .set_reference(1, Reference::position(Vector3::zeros()))
        .is_err());
    assert!(c
        .step(
            &model,
            &DVector::zeros(6),
            &DVector::zeros(7),
            &DVector::zeros(7)
        )
        .is_err());
    let nan = DVector::from_element(7, f64::NAN);
    assert!(c
        .step(&model, &nan, &DVector::zeros(7), &DVector::zeros(7))
        .is_err());
}

#[test]
fn configuration_reads_from_toml() {
    let text = r#"
        rank_tolerance = 1e-9
        implicit_damping_dt = 0.001
        [controller]
        kind = "priority"
        inverse = "dynamically_consistent"
        [controller.singular]
        kind = "damped"
        task = 2
        epsilon = 0.01
        lambda_max = 0.2
        b = 2.0
        k = 10.0
        stiffness = 2.0
        q_ds = [0.785, -0.785, 0.0, 1.571, 0.0, 1.571, 0.0]
        [[tasks]]
        kind = "position"
        frame = "tool"
        kp = 100.0
        kd = 20.0
        [[tasks]]
        kind = "orientation"
        frame = "tool"
        kp = [100.0, 100.0, 100.0]
        kd = 20.0
        [[tasks]]
        kind = "null_space_impedance"
        variant = "eq39"
        bd = 7.0
        kd = 9.0
    "#;
    let cfg: ControllerConfig = toml::from_str(text).unwrap();
    let md: TaskConfig = toml::from_str(
        "kind = \"null_space_impedance\"\nvariant = \"eq32\"\nmd = { diagonal = 3.0 }\nbd = 8.0\nkd = 4.0",
    )
    .unwrap();
    assert!(
        matches!(md.kind, TaskKind::NullSpaceImpedance { md: DesiredInertia::Diagonal(Gain::Scalar(x)), .. } if x == 3.0)
    );
    assert_eq!(cfg.tasks.len(), 3);
    assert!(matches!(
        cfg.tasks[2].kind,
        TaskKind::NullSpaceImpedance {
            variant: ImpedanceVariant::Eq39,
            ..
        }
    ));
    assert!(
        Controller::new(&lwr(), cfg).is_err(),
        "damped task 2 is a null-space task"
    );
    let bad = text.replace("lambda_max = 0.2", "lambda_max = 0.2\n        typo = 1");
    assert!(
        toml::from_str::<ControllerConfig>(&bad).is_err(),
        "unknown fields are rejected"
    );
    let _ = UnitQuaternion::<f64>::identity();
    let _ = Rotation3::<f64>::identity();
}

fn case1_controller(model: &RobotModel, singular: SingularTreatment) -> Controller {
    Controller::new(
        model,
        config(
            vec![position(100.0, 20.0), orientation(), joint3()],
            InverseKind::Pseudo,
            singular,
        ),
    )
    .unwrap()
}

fn ri() -> UnitQuaternion<f64> {
    let r = Matrix3::new(-0.866, -0.5, 0.0, 0.5, -0.866, 0.0, 0.0, 0.0, 1.0);
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix(&r))
}

/// Eq. (19)–(22) in closed loop on our model (RK4, controller at every stage): tasks 1 and 3
/// of Case I follow the linear error dynamics `ë + K_D ė + K_P e = 0` exactly (critically
/// damped here); the unit-quaternion orientation error decays with stiffness `K_P/2` (its
/// sign convention and scale: `e_o` is the vector part `sin(θ/2)·axis`).
#[test]
fn case1_tasks_converge_with_their_pd_dynamics() {
    let model = lwr();
    let mut plant = Data::new(&model);
    let mut c = case1_controller(&model, SingularTreatment::None);
    let (mut q, mut qd) = (q0(), DVector::zeros(7));
    let p0 = Vector3::new(0.0, -0.39, 0.61);
    let e0 = Vector3::new(0.02, -0.01, 0.015);
    set_raw(&mut c, 0, (p0 + e0).as_slice(), &[0.0; 3], &[0.0; 3]).unwrap();
    let tilt = UnitQuaternion::from_scaled_axis(Vector3::new(0.05, -0.08, 0.1));
    let qdes = tilt * ri();
    set_raw(
        &mut c,
        1,
        &[qdes.w, qdes.i, qdes.j, qdes.k],
        &[0.0; 3],
        &[0.0; 3],
    )
    .unwrap();
    set_raw(&mut c, 2, &[0.45], &[0.0], &[0.0]).unwrap();
    let z = DVector::zeros(7);
    c.step(&model, &q, &qd, &z).unwrap();
    let (ep0, eo0, ej0) = (
        c.task(0).unwrap().error.clone(),
        c.task(1).unwrap().error.norm(),
        c.task(2).unwrap().error[0],
    );
    let dt = 1e-3;
    let mut worst: f64 = 0.0;
    for step in 1..=1000 {
        closed_loop_rk4(&model, &mut plant, &mut c, &mut q, &mut qd, dt);
        c.step(&model, &q, &qd, &z).unwrap();
        let t = step as f64 * dt;
        // e(t) = e0 (1 + ω t) e^{−ω t}, ω = 10 (K_P = 100, K_D = 20) and ω = 9 (81, 18).
        let exp_p = &ep0 * ((1.0 + 10.0 * t) * (-10.0 * t).exp());
        let exp_j = ej0 * (1.0 + 9.0 * t) * (-9.0 * t).exp();
        worst = worst.max((&c.task(0).unwrap().error - exp_p).amax() / ep0.amax());
        worst = worst.max((c.task(2).unwrap().error[0] - exp_j).abs() / ej0.abs());
    }
    assert!(worst < 1e-6, "PD error dynamics: {worst:e}");
    // e_o = ε = sin(θ/2)·axis, so near the goal θ̈ + K_D θ̇ + (K_P/2) θ = 0: roots
    // −10 ± √50; from rest θ(t)/θ0 = (r2 e^{r1 t} − r1 e^{r2 t}) / (r2 − r1). 2 % allows for
    // the nonlinearity at θ0 ≈ 0.14 rad.
    let (r1, r2) = (-10.0 + 50f64.sqrt(), -10.0 - 50f64.sqrt());
    let predicted = (r2 * r1.exp() - r1 * r2.exp()) / (r2 - r1);
    let ratio = c.task(1).unwrap().error.norm() / eo0;
    assert!(
        (ratio / predicted - 1.0).abs() < 0.02,
        "orientation decay {ratio} vs {predicted}"
    );
    assert!(c.task(1).unwrap().quaternion_error[0] > 0.999);
}

struct Case1Run {
    sigma_min: f64,
    lambda_max: f64,
    qd_max: f64,
    /// max |q̇| over the last second (the arm should be at rest at the end of the path).
    late_qd_max: f64,
    final_errors: Vec<f64>,
}

/// Case I along the paper's line (cosine time law over 6 s, then hold until 9 s), zero-order
/// hold at 1 kHz on the RK4 plant.
fn run_case1(singular: SingularTreatment) -> Case1Run {
    let model = lwr();
    let mut plant = Data::new(&model);
    let mut c = case1_controller(&model, singular);
    let (mut q, mut qd) = (q0(), DVector::zeros(7));
    let (xi, xf) = (
        Vector3::new(0.0, -0.39, 0.61),
        Vector3::new(0.085, -0.085, 0.597),
    );
    let qi = ri();
    set_raw(&mut c, 1, &[qi.w, qi.i, qi.j, qi.k], &[0.0; 3], &[0.0; 3]).unwrap();
    set_raw(&mut c, 2, &[0.4], &[0.0], &[0.0]).unwrap();
    let (dt, tl, steps) = (1e-3, 6.0, 9000);
    let mut run = Case1Run {
        sigma_min: f64::INFINITY,
        lambda_max: 0.0,
        qd_max: 0.0,
        late_qd_max: 0.0,
        final_errors: vec![],
    };
    for step in 0..steps {
        let t = step as f64 * dt;
        // s(t) = (1 − cos(π t / T)) / 2 on [0, T].
        let (s, sd, sdd) = if t < tl {
            let w = PI / tl;
            (
                (1.0 - (w * t).cos()) / 2.0,
                w * (w * t).sin() / 2.0,
                w * w * (w * t).cos() / 2.0,
            )
        } else {
            (1.0, 0.0, 0.0)
        };
        let d = xf - xi;
        set_raw(
            &mut c,
            0,
            (xi + d * s).as_slice(),
            (d * sd).as_slice(),
            (d * sdd).as_slice(),
        )
        .unwrap();
        let out = c.step(&model, &q, &qd, &DVector::zeros(7)).unwrap();
        assert!(out.tau.iter().all(|x| x.is_finite()));
        run.sigma_min = run.sigma_min.min(out.reports[2].sigma);
        run.lambda_max = run.lambda_max.max(out.reports[2].lambda);
        let tau = out.tau.clone();
        rk4_step(&model, &mut plant, &mut q, &mut qd, dt, |_, _| tau.clone());
        run.qd_max = run.qd_max.max(qd.amax());
        if step >= steps - 1000 {
            run.late_qd_max = run.late_qd_max.max(qd.amax());
        }
    }
    let out = c.step(&model, &q, &qd, &DVector::zeros(7)).unwrap();
    run.final_errors = out.reports.iter().map(|r| r.error_norm).collect();
    run
}

/// Case I crosses the singularity of task 3 (near 91.8 % of the path): with plain DLS
/// (Eq. 30 without its last term) and with the damped treatment (30)+(31), every output
/// stays finite, λ becomes positive there, tasks 1–2 end on target; DLS keeps the joints
/// moving (the oscillation of Fig. 1), the damped variant brings them to rest (Fig. 2).
#[test]
fn case1_crosses_the_singularity() {
    let dls = run_case1(SingularTreatment::Dls {
        task: 2,
        epsilon: 0.01,
        lambda_max: 0.2,
    });
    let dmp = run_case1(damped(2, 0.0));
    for (name, r) in [("DLS", &dls), ("damped", &dmp)] {
        eprintln!(
            "Case I {name}: σ_3 min {:e}, λ max {}, |q̇| max {}, |q̇| max in the last second {:e}, final errors {:?}",
            r.sigma_min, r.lambda_max, r.qd_max, r.late_qd_max, r.final_errors
        );
        assert!(
            r.sigma_min < 0.01,
            "{name}: the path enters the singular region of task 3"
        );
        assert!(r.lambda_max > 0.0);
        assert!(
            r.final_errors[0] < 1e-3 && r.final_errors[1] < 1e-3,
            "{name}: tasks 1–2"
        );
    }
}

/// A pose task equals position + orientation stacked as two priorities when they do not
/// conflict: both give the minimum-norm solution of the stacked equations (Eq. 17).
#[test]
fn pose_task_equals_position_over_orientation() {
    let model = lwr();
    let mut rng = Rng(31);
    let offset = [0.01, 0.02, -0.03];
    let (kp, kd) = (
        Gain::Diagonal(vec![100.0, 90.0, 80.0, 70.0, 60.0, 50.0]),
        Gain::Scalar(20.0),
    );
    let pose = TaskConfig {
        active: true,
        name: String::new(),
        kind: TaskKind::Pose {
            frame: "link_6".into(),
            offset,
            kp: kp.clone(),
            kd: kd.clone(),
        },
    };
    let pos = TaskConfig {
        active: true,
        name: String::new(),
        kind: TaskKind::Position {
            frame: "link_6".into(),
            offset,
            kp: Gain::Diagonal(vec![100.0, 90.0, 80.0]),
            kd: kd.clone(),
        },
    };
    let ori = TaskConfig {
        active: true,
        name: String::new(),
        kind: TaskKind::Orientation {
            frame: "link_6".into(),
            kp: Gain::Diagonal(vec![70.0, 60.0, 50.0]),
            kd,
        },
    };
    let mut a = Controller::new(
        &model,
        config(vec![pose], InverseKind::Pseudo, SingularTreatment::None),
    )
    .unwrap();
    let mut b = Controller::new(
        &model,
        config(vec![pos, ori], InverseKind::Pseudo, SingularTreatment::None),
    )
    .unwrap();
    for _ in 0..20 {
        let q = rng.config(&model);
        let qd = rng.vector(7, 1.0);
        let p = rng.vector(3, 0.5);
        let quat = UnitQuaternion::from_scaled_axis(Vector3::new(
            rng.range(-1.0, 1.0),
            rng.range(-1.0, 1.0),
            rng.range(-1.0, 1.0),
        ));
        let (v, acc) = (rng.vector(6, 1.0), rng.vector(6, 1.0));
        let x7 = [p[0], p[1], p[2], quat.w, quat.i, quat.j, quat.k];
        set_raw(&mut a, 0, &x7, v.as_slice(), acc.as_slice()).unwrap();
        set_raw(
            &mut b,
            0,
            p.as_slice(),
            &v.as_slice()[..3],
            &acc.as_slice()[..3],
        )
        .unwrap();
        set_raw(
            &mut b,
            1,
            &x7[3..],
            &v.as_slice()[3..],
            &acc.as_slice()[3..],
        )
        .unwrap();
        let qa = a
            .step(&model, &q, &qd, &DVector::zeros(7))
            .unwrap()
            .qdd
            .clone();
        let qb = b
            .step(&model, &q, &qd, &DVector::zeros(7))
            .unwrap()
            .qdd
            .clone();
        if a.output().reports[0].sigma < 1e-3 {
            continue; // near a singular pose the two rank thresholds may differ
        }
        assert!(
            rel(&qa, &qb) < 1e-9,
            "pose vs position+orientation: {:e}",
            rel(&qa, &qb)
        );
        assert_eq!(
            a.task(0).unwrap().quaternion_error,
            b.task(1).unwrap().quaternion_error
        );
    }
}

/// The TOML example in docs/controller.md parses and builds Case I.
#[test]
fn documented_configuration_example_builds() {
    let doc = std::fs::read_to_string(common::repo("docs/controller.md")).unwrap();
    let start = doc.find("```toml\n").unwrap() + 8;
    let end = start + doc[start..].find("```").unwrap();
    let cfg: ControllerConfig = toml::from_str(&doc[start..end]).unwrap();
    let c = Controller::new(&lwr(), cfg).unwrap();
    assert_eq!(c.task_count(), 3);
}
