//! The Rapier world against our model: kinematics, dynamics, external forces, contacts.

mod common;

use common::Rng;
use nalgebra::{DMatrix, DVector, Isometry3, Vector3};
use nullspace::dynamics::*;
use nullspace::model::{LinkPoint, RobotModel};
use nullspace::sim::*;

fn world(model: &RobotModel, dt: f64, substeps: usize) -> SimWorld {
    let cfg = EngineConfig {
        dt,
        substeps,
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
    let mut sim = world(model, dt, substeps);
    let mut data = Data::new(model);
    let mut rng = Rng(seed);
    let mut worst: f64 = 0.0;
    let (mut q1, mut qd1) = (DVector::zeros(7), DVector::zeros(7));
    for _ in 0..20 {
        let q = rng.config(model);
        let qd = rng.vector(7, 1.0);
        let tau = rng.vector(7, 10.0);
        sim.set_state(&q, &qd).unwrap();
        sim.apply_joint_torques(&tau).unwrap();
        sim.step().unwrap();
        sim.read_state(&mut q1, &mut qd1).unwrap();
        let a_engine = (&qd1 - &qd) / dt;
        let a_model = model_qdd(model, &mut data, &q, &qd, &tau);
        let rel = (&a_engine - &a_model).norm() / a_model.norm();
        worst = worst.max(rel);
    }
    worst
}

/// (a) One engine step realises our model's forward dynamics to first order in dt.
///
/// Rapier integrates each substep with semi-implicit Euler and treats the Coriolis and
/// gyroscopic terms semi-implicitly (their velocity derivative times dt enters the mass
/// matrix), so the step's mean acceleration differs from `M⁻¹(τ − h)` at the start state by
/// O(dt): the relative error must shrink linearly with dt.
#[test]
fn engine_acceleration_matches_model() {
    let model = common::lwr();
    let e3 = one_step_error(&model, 1e-3, 1, 11);
    let e4 = one_step_error(&model, 1e-4, 1, 11);
    let e5 = one_step_error(&model, 1e-5, 1, 11);
    let e3s = one_step_error(&model, 1e-3, 4, 11);
    eprintln!("relative one-step acceleration error: dt=1e-3 {e3:.2e}, 1e-4 {e4:.2e}, 1e-5 {e5:.2e}; dt=1e-3 with 4 substeps {e3s:.2e}");
    // Measured: 9.1e-5 (1 ms), 9.2e-6 (0.1 ms), 9.2e-7 (10 µs), 1.2e-4 (1 ms, 4 substeps).
    assert!(e3 < 5e-4, "dt = 1 ms: {e3:e}");
    assert!(e3s < 5e-4, "dt = 1 ms, 4 substeps: {e3s:e}");
    assert!(e5 < 5e-6, "dt = 10 µs: {e5:e}");
    assert!(
        e4 < 0.2 * e3 && e5 < 0.2 * e4,
        "not first order: {e3:e} {e4:e} {e5:e}"
    );
}
