//! The Rapier world against our model: kinematics, dynamics, external forces, contacts.

mod common;

use common::Rng;
use nalgebra::{DMatrix, DVector, Vector3};
use nullspace::dynamics::*;
use nullspace::model::{LinkPoint, RobotModel};
use nullspace::sim::*;

fn world(model: &RobotModel, dt: f64, substeps: usize) -> SimWorld {
    world_with(model, dt, substeps, CoriolisIntegration::default())
}

fn world_with(
    model: &RobotModel,
    dt: f64,
    substeps: usize,
    coriolis: CoriolisIntegration,
) -> SimWorld {
    let cfg = EngineConfig {
        dt,
        substeps,
        coriolis,
        ..EngineConfig::default()
    };
    SimWorld::new(model, &cfg).expect("world builds")
}

/// `M⁻¹ (τ − C q̇ − g)` of our model (n).
fn model_qdd(
    model: &RobotModel,
    data: &mut Data,
    q: &DVector<f64>,
    qd: &DVector<f64>,
    tau: &DVector<f64>,
) -> DVector<f64> {
    nonlinear_effects(model, data, q, qd);
    crba(model, data, q);
    factor_mass_matrix(data).unwrap();
    let mut x = tau - &data.nle;
    solve_mass_matrix(data, &mut x);
    x
}

#[test]
fn link_poses_match_forward_kinematics() {
    let model = common::lwr();
    let mut sim = world(&model, 1e-3, 1);
    let mut data = Data::new(&model);
    let mut rng = Rng(7);
    let (mut q1, mut qd1) = (DVector::zeros(7), DVector::zeros(7));
    for _ in 0..5 {
        let q = rng.config(&model);
        let qd = rng.vector(7, 1.0);
        sim.set_state(&q, &qd).unwrap();
        sim.read_state(&mut q1, &mut qd1).unwrap();
        assert!((&q1 - &q).amax() < 1e-14, "q read back {q1} vs {q}");
        assert!((&qd1 - &qd).amax() < 1e-14);
        forward_kinematics(&model, &mut data, &q);
        for i in 0..=7 {
            let a = sim.link_pose(i).unwrap();
            let b = data.body_pose(i);
            let dp = (a.translation.vector - b.translation.vector).norm();
            let dr = a.rotation.angle_to(&b.rotation);
            assert!(dp < 1e-12 && dr < 1e-12, "body {i}: dp {dp:e}, dr {dr:e}");
        }
    }
}

/// The branched fixture (rotated joint frames, skewed axes, a prismatic joint, side branches
/// frozen): poses and one-step dynamics agree as for the LWR.
#[test]
fn branched_fixture_matches_the_model() {
    let model = common::arm();
    let n = model.nv();
    let mut sim = world(&model, 1e-4, 1);
    let mut data = Data::new(&model);
    let mut rng = Rng(3);
    for _ in 0..5 {
        let q = rng.config(&model);
        sim.set_state(&q, &DVector::zeros(n)).unwrap();
        forward_kinematics(&model, &mut data, &q);
        for i in 0..=n {
            let a = sim.link_pose(i).unwrap();
            let b = data.body_pose(i);
            let dp = (a.translation.vector - b.translation.vector).norm();
            assert!(
                dp < 1e-12 && a.rotation.angle_to(&b.rotation) < 1e-12,
                "body {i}"
            );
        }
    }
    let e = one_step_error(&model, 1e-4, 1, 3);
    let e_explicit = one_step_error_with(&model, 1e-4, 1, CoriolisIntegration::Explicit, 3);
    eprintln!("branched fixture: relative one-step acceleration error at 0.1 ms {e:.2e} (explicit Coriolis {e_explicit:.2e})");
    // Measured: 5.4e-5 (implicit, the default), 1.5e-15 (explicit).
    assert!(e < 1e-4, "{e:e}");
    assert!(e_explicit < 1e-12, "{e_explicit:e}");
}

#[test]
fn bad_input_is_an_error() {
    let model = common::lwr();
    let mut sim = world(&model, 1e-3, 1);
    assert!(matches!(
        sim.set_state(&DVector::zeros(6), &DVector::zeros(7)),
        Err(SimError::WrongLength { .. })
    ));
    assert!(sim.apply_joint_torques(&DVector::zeros(8)).is_err());
    assert!(sim
        .apply_joint_torques(&DVector::from_element(7, f64::NAN))
        .is_err());
    assert!(sim
        .add_link_force(8, &Vector3::zeros(), &Vector3::x())
        .is_err());
    assert!(sim.link_pose(9).is_err());
    let bad = EngineConfig {
        substeps: 0,
        ..EngineConfig::default()
    };
    assert!(SimWorld::new(&model, &bad).is_err());
    let bad = EngineConfig {
        dt: -1.0,
        ..EngineConfig::default()
    };
    assert!(SimWorld::new(&model, &bad).is_err());
}

/// A step whose state comes out non-finite (here: velocities of 1e200 rad/s, whose explicit
/// Coriolis forces overflow; the implicit path's energy guard zeroes such accelerations) is
/// an error naming the state, not a NaN state read back silently.
#[test]
fn a_diverged_step_is_an_error() {
    let model = common::lwr();
    let mut sim = world_with(&model, 1e-3, 4, CoriolisIntegration::Explicit);
    let q = common::Rng(5).config(&model);
    sim.set_state(&q, &DVector::from_element(7, 1e200)).unwrap();
    let err = sim.step().expect_err("a non-finite state");
    assert!(matches!(err, SimError::NotFinite(_)), "{err}");
    assert!(err.to_string().contains("state"), "{err}");
}

#[test]
fn torques_are_clamped_to_the_effort_limits() {
    let model = common::lwr();
    let mut sim = world(&model, 1e-3, 1);
    let tau = DVector::from_vec(vec![200.0, -10.0, 150.0, 0.0, 0.0, -50.0, 1.0]);
    let n = sim.apply_joint_torques(&tau).unwrap();
    assert_eq!(n, 3);
    let applied = sim.applied_torques().clone();
    assert_eq!(applied[0], 176.0);
    assert_eq!(applied[2], 100.0);
    assert_eq!(applied[5], -38.0);
    assert_eq!(applied[1], -10.0);
    sim.step().unwrap();
    sim.step().unwrap();
    assert_eq!(sim.saturated_steps(), 2);
    assert_eq!(sim.saturated_steps_per_joint()[0], 2);
    assert_eq!(sim.saturated_steps_per_joint()[1], 0);
}

/// Mean acceleration of one engine step, `(q̇_{k+1} − q̇_k)/dt`, against `M⁻¹(τ − h)`.
fn one_step_error(model: &RobotModel, dt: f64, substeps: usize, seed: u64) -> f64 {
    one_step_error_with(model, dt, substeps, CoriolisIntegration::default(), seed)
}

/// [`one_step_error`] with the Coriolis forces integrated as `coriolis`.
fn one_step_error_with(
    model: &RobotModel,
    dt: f64,
    substeps: usize,
    coriolis: CoriolisIntegration,
    seed: u64,
) -> f64 {
    let mut sim = world_with(model, dt, substeps, coriolis);
    let mut data = Data::new(model);
    let mut rng = Rng(seed);
    let mut worst: f64 = 0.0;
    let n = model.nv();
    let (mut q1, mut qd1) = (DVector::zeros(n), DVector::zeros(n));
    for _ in 0..20 {
        let q = rng.config(model);
        let qd = rng.vector(n, 1.0);
        let tau = rng.vector(n, 5.0);
        sim.set_state(&q, &qd).unwrap();
        sim.apply_joint_torques(&tau).unwrap();
        sim.step().unwrap();
        sim.read_state(&mut q1, &mut qd1).unwrap();
        let a_engine = (&qd1 - &qd) / dt;
        // The URDF joint damping and friction act in the engine only (none on the LWR).
        let loss = DVector::from_fn(n, |k, _| model.joints[k].dynamics.torque(qd[k]));
        let a_model = model_qdd(model, &mut data, &q, &qd, &(&tau + loss));
        let rel = (&a_engine - &a_model).norm() / a_model.norm();
        worst = worst.max(rel);
    }
    worst
}

/// (a) One engine step realises our model's forward dynamics: to first order in dt with the
/// default implicit Coriolis forces, exactly with one substep and explicit ones.
///
/// With [`CoriolisIntegration::Implicit`] (the default, Rapier's own) the velocity
/// derivative of the Coriolis and gyroscopic terms times dt enters the mass matrix, so the
/// step's mean acceleration differs from `M⁻¹(τ − h)` at the start state by O(dt): the
/// relative error must shrink linearly with dt. With [`CoriolisIntegration::Explicit`] a
/// substep solves `M q̈ = τ − h` at its start state, our model's forward dynamics: one
/// substep's mean acceleration equals `M⁻¹(τ − h)` to rounding at every dt (later substeps
/// start from moved states, so with 4 substeps the mean differs by O(dt)).
#[test]
fn engine_acceleration_matches_model() {
    let model = common::lwr();
    let e3 = one_step_error(&model, 1e-3, 1, 11);
    let e4 = one_step_error(&model, 1e-4, 1, 11);
    let e5 = one_step_error(&model, 1e-5, 1, 11);
    let e3s = one_step_error(&model, 1e-3, 4, 11);
    eprintln!("relative one-step acceleration error: dt=1e-3 {e3:.2e}, 1e-4 {e4:.2e}, 1e-5 {e5:.2e}; dt=1e-3 with 4 substeps {e3s:.2e}");
    // Measured: 9.1e-5 (1 ms), 9.2e-6 (0.1 ms), 9.2e-7 (10 µs), 1.1e-4 (1 ms, 4 substeps).
    assert!(e3 < 5e-4, "dt = 1 ms: {e3:e}");
    assert!(e3s < 5e-4, "dt = 1 ms, 4 substeps: {e3s:e}");
    assert!(e5 < 5e-6, "dt = 10 µs: {e5:e}");
    assert!(
        e4 < 0.2 * e3 && e5 < 0.2 * e4,
        "not first order: {e3:e} {e4:e} {e5:e}"
    );

    let explicit =
        |dt, substeps| one_step_error_with(&model, dt, substeps, CoriolisIntegration::Explicit, 11);
    let (x3, x5, x3s) = (explicit(1e-3, 1), explicit(1e-5, 1), explicit(1e-3, 4));
    eprintln!(
        "explicit Coriolis: dt=1e-3 {x3:.2e}, 1e-5 {x5:.2e}; dt=1e-3 with 4 substeps {x3s:.2e}"
    );
    // Measured: 2.1e-15 (1 ms), 2.4e-15 (10 µs), 7.8e-5 (1 ms, 4 substeps).
    assert!(x3 < 1e-12 && x5 < 1e-12, "one substep: {x3:e} {x5:e}");
    assert!(x3s < 5e-4, "dt = 1 ms, 4 substeps: {x3s:e}");
}

/// The consistency tests of the engine against the model, on the Panda (meshes as convex
/// hulls, joint damping 0.003 acting in the engine): link poses equal the model's forward
/// kinematics, one step realises its forward dynamics to first order in dt, gravity
/// compensation holds it still.
#[test]
fn panda_engine_matches_the_model() {
    let model = common::panda();
    let n = model.nv();
    assert_eq!(n, 7);
    let mut sim = world(&model, 1e-3, 1);
    assert!(sim.warnings().is_empty(), "{:?}", sim.warnings());
    assert!(sim.bodies_without_collider().is_empty());
    let mut data = Data::new(&model);
    let mut rng = Rng(17);
    for _ in 0..5 {
        let q = rng.config(&model);
        sim.set_state(&q, &DVector::zeros(n)).unwrap();
        forward_kinematics(&model, &mut data, &q);
        for i in 0..=n {
            let (a, b) = (sim.link_pose(i).unwrap(), data.body_pose(i));
            let dp = (a.translation.vector - b.translation.vector).norm();
            assert!(
                dp < 1e-12 && a.rotation.angle_to(&b.rotation) < 1e-12,
                "body {i}"
            );
        }
    }
    let e3 = one_step_error(&model, 1e-3, 1, 11);
    let e4 = one_step_error(&model, 1e-4, 1, 11);
    let e3s = one_step_error(&model, 1e-3, 4, 11);
    eprintln!("Panda relative one-step acceleration error: dt=1e-3 {e3:.2e}, 1e-4 {e4:.2e}; 4 substeps {e3s:.2e}");
    // Measured: 2.0e-3 (1 ms), 2.0e-4 (0.1 ms), 1.8e-3 (1 ms, 4 substeps): the light wrist
    // links turn faster than the LWR's, so the O(dt) term is larger. (With explicit Coriolis
    // forces 3.1e-4, 3.1e-5, 1.2e-3: the joint damping, implicit in the engine, is left.)
    assert!(e3 < 5e-3 && e3s < 5e-3, "dt = 1 ms: {e3:e} {e3s:e}");
    assert!(e4 < 0.2 * e3, "not first order: {e3:e} {e4:e}");
    let worst = gravity_hold_drift(&model, &common::panda_ready());
    eprintln!("Panda gravity hold: max |q − q0| over 2 s = {worst:.2e} rad");
    assert!(worst < 1e-8, "drift {worst:e}");
}

/// The case-study start configuration.
fn q_case() -> DVector<f64> {
    use std::f64::consts::{FRAC_PI_2, PI};
    DVector::from_vec(vec![
        FRAC_PI_2 - 0.4,
        0.0,
        0.4,
        -FRAC_PI_2,
        0.0,
        FRAC_PI_2,
        2.0 * PI / 3.0,
    ])
}

/// The largest `|q − q0|` over 2 s of gravity compensation `τ = g(q)` from rest at `q0`
/// (1 ms, 4 substeps).
fn gravity_hold_drift(model: &RobotModel, q0: &DVector<f64>) -> f64 {
    let n = model.nv();
    let mut sim = world(model, 1e-3, 4);
    let mut data = Data::new(model);
    sim.set_state(q0, &DVector::zeros(n)).unwrap();
    let (mut q, mut qd) = (q0.clone(), DVector::zeros(n));
    let mut worst: f64 = 0.0;
    for _ in 0..2000 {
        gravity_torque(model, &mut data, &q);
        sim.apply_joint_torques(&data.g).unwrap();
        sim.step().unwrap();
        sim.read_state(&mut q, &mut qd).unwrap();
        worst = worst.max((&q - q0).amax());
    }
    worst
}

/// (b) Gravity compensation `τ = g(q)` holds the arm still: the engine's gravity torque is
/// our model's to rounding, and the unstable equilibrium amplifies that by e^{λt} only.
#[test]
fn gravity_compensation_holds_still() {
    let worst = gravity_hold_drift(&common::lwr(), &q_case());
    eprintln!("gravity hold: max |q − q0| over 2 s = {worst:.2e} rad");
    assert!(worst < 1e-8, "drift {worst:e}");
}

/// (c) Computed-torque tracking of a smooth joint trajectory with K_P = 100, K_D = 20: the
/// closed loop sees only the integrator's O(dt) acceleration error, divided by K_P.
fn tracking_error(q0: &DVector<f64>, dt: f64, substeps: usize) -> f64 {
    let model = common::lwr();
    let mut sim = world(&model, dt, substeps);
    let mut data = Data::new(&model);
    let amp = [0.3, 0.25, 0.3, 0.2, 0.4, 0.3, 0.5];
    let om = [1.0, 1.3, 0.8, 1.5, 1.1, 1.7, 2.0];
    let desired = |t: f64| {
        let mut q = q0.clone();
        let mut qd = DVector::zeros(7);
        let mut qdd = DVector::zeros(7);
        for i in 0..7 {
            let (s, c) = (om[i] * t).sin_cos();
            q[i] += amp[i] * s;
            qd[i] = amp[i] * om[i] * c;
            qdd[i] = -amp[i] * om[i] * om[i] * s;
        }
        (q, qd, qdd)
    };
    let (qd0_q, qd0_v, _) = desired(0.0);
    sim.set_state(&qd0_q, &qd0_v).unwrap();
    let (mut q, mut qd) = (qd0_q.clone(), qd0_v.clone());
    let mut worst: f64 = 0.0;
    let steps = (5.0 / dt).round() as usize;
    for k in 0..steps {
        let t = k as f64 * dt;
        let (q_d, v_d, a_d) = desired(t);
        worst = worst.max((&q - &q_d).amax());
        let cmd = a_d + (&v_d - &qd) * 20.0 + (&q_d - &q) * 100.0;
        crba(&model, &mut data, &q);
        nonlinear_effects(&model, &mut data, &q, &qd);
        let tau = &data.m * cmd + &data.nle;
        sim.apply_joint_torques(&tau).unwrap();
        sim.step().unwrap();
        sim.read_state(&mut q, &mut qd).unwrap();
    }
    assert_eq!(sim.saturated_steps(), 0);
    worst
}

/// (c) Computed torque with K_P = 100, K_D = 20 on a smooth trajectory (every joint a
/// sinusoid, amplitudes 0.2–0.5 rad, 0.8–2 rad/s, about a posture away from the
/// joint-1/joint-3 alignment). The torque is held over each control step (zero-order hold);
/// the error is that hold's and the integrator's O(dt) acceleration error over K_P.
/// Measured: 1.04e-4 rad at dt = 1 ms (4 substeps), 1.94e-4 (1 ms, 1 substep),
/// 1.94e-5 (0.1 ms, 1 substep). About the case-study q0 (q2 = 0, joints 1 and 3 aligned)
/// the hold error of the light link-1/2 mode reaches 6.8e-4 rad at 1 ms, 4 substeps.
#[test]
fn computed_torque_tracks_a_trajectory() {
    use std::f64::consts::FRAC_PI_4;
    let posture = DVector::from_vec(vec![FRAC_PI_4, -FRAC_PI_4, 0.0, 1.3, 0.0, 1.3, 0.0]);
    let e_default = tracking_error(&posture, 1e-3, 4);
    let e_fast = tracking_error(&posture, 2.5e-4, 4);
    eprintln!("computed torque: max error over 5 s {e_default:.2e} rad (1 ms), {e_fast:.2e} rad (0.25 ms)");
    assert!(e_default < 2e-4, "1 ms: {e_default:e}");
    assert!(
        e_fast < 1e-4 && e_fast < 0.5 * e_default,
        "0.25 ms: {e_fast:e}"
    );
}

/// (d) A force F at a point of link 4 changes the engine's acceleration by
/// `−M⁻¹ τ_ext = M⁻¹ J_cᵀ F` (Eq. 11 with `τ_ext = −J_cᵀ F`).
fn force_response_error(dt: f64) -> f64 {
    let model = common::lwr();
    let mut data = Data::new(&model);
    let mut rng = Rng(5);
    let mut jac = DMatrix::zeros(6, 7);
    let (mut q1, mut qd1, mut q2, mut qd2) = (
        DVector::zeros(7),
        DVector::zeros(7),
        DVector::zeros(7),
        DVector::zeros(7),
    );
    let mut worst: f64 = 0.0;
    for _ in 0..10 {
        let q = rng.config(&model);
        let qd = rng.vector(7, 0.5);
        let tau = rng.vector(7, 5.0);
        let f = Vector3::new(
            rng.range(-20.0, 20.0),
            rng.range(-20.0, 20.0),
            rng.range(-20.0, 20.0),
        );
        let point = LinkPoint {
            body: 4,
            offset: Vector3::new(0.03, -0.05, 0.1),
        };
        forward_kinematics(&model, &mut data, &q);
        let p = point_position(&data, &point);
        point_jacobian(&model, &data, &point, &mut jac);
        let tau_ext = -(jac.rows(0, 3).transpose() * f);
        crba(&model, &mut data, &q);
        factor_mass_matrix(&mut data).unwrap();
        let mut expect = -tau_ext;
        solve_mass_matrix(&data, &mut expect);

        let mut a = world(&model, dt, 1);
        let mut b = world(&model, dt, 1);
        for (s, push) in [(&mut a, false), (&mut b, true)] {
            s.set_state(&q, &qd).unwrap();
            s.apply_joint_torques(&tau).unwrap();
            if push {
                s.add_link_force(4, &p, &f).unwrap();
            }
            s.step().unwrap();
        }
        a.read_state(&mut q1, &mut qd1).unwrap();
        b.read_state(&mut q2, &mut qd2).unwrap();
        let response = (&qd2 - &qd1) / dt;
        worst = worst.max((&response - &expect).norm() / expect.norm());
    }
    worst
}

#[test]
fn external_force_response_matches_eq_11() {
    let e4 = force_response_error(1e-4);
    let e5 = force_response_error(1e-5);
    eprintln!("external force response: relative error {e4:.2e} (dt 0.1 ms), {e5:.2e} (10 µs)");
    // Measured 1.2e-4 and 1.2e-5: the semi-implicit Coriolis term, O(dt).
    assert!(e4 < 5e-4 && e5 < 5e-5, "{e4:e} {e5:e}");
}

/// Forces last one step only.
#[test]
fn link_forces_are_cleared_after_the_step() {
    let model = common::lwr();
    let mut a = world(&model, 1e-3, 1);
    let mut b = world(&model, 1e-3, 1);
    let q = q_case();
    for s in [&mut a, &mut b] {
        s.set_state(&q, &DVector::zeros(7)).unwrap();
    }
    let p = b.link_pose(4).unwrap().translation.vector;
    b.add_link_force(4, &p, &Vector3::new(30.0, 0.0, 0.0))
        .unwrap();
    a.step().unwrap();
    b.step().unwrap();
    // Same state after step 1 differs; the accelerations of step 2 must then agree to
    // first order, i.e. no force left on b.
    let (mut q1, mut v1, mut q2, mut v2) = (
        DVector::zeros(7),
        DVector::zeros(7),
        DVector::zeros(7),
        DVector::zeros(7),
    );
    a.read_state(&mut q1, &mut v1).unwrap();
    b.read_state(&mut q2, &mut v2).unwrap();
    let (v1s, v2s) = (v1.clone(), v2.clone());
    a.step().unwrap();
    b.step().unwrap();
    a.read_state(&mut q1, &mut v1).unwrap();
    b.read_state(&mut q2, &mut v2).unwrap();
    let acc_diff = ((&v2 - &v2s) - (&v1 - &v1s)).norm() / 1e-3;
    let first = (&v2s - &v1s).norm() / 1e-3;
    assert!(first > 1.0, "the force had no effect: {first}");
    assert!(
        acc_diff < 1e-2 * first,
        "force persisted: {acc_diff} vs {first}"
    );
}
