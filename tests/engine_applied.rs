//! The `τ_ext` read from the engine's contact impulses is the generalized force the engine
//! applied (issue 18, item 2).
//!
//! The applied force is recovered from the engine's realized motion with our exact model,
//! Eq. (11) at the step's mid-point: `τ_ext = τ − M(q̄) q̈ − h(q̄, q̄̇)`, `q̈ = (q̇_{k+1} − q̇_k)/dt`,
//! `q̄ = (q_k + q_{k+1})/2`. Without contact this recovers zero to 2e-5 N·m at rest and 4e-4
//! N·m moving (Rapier's semi-implicit integration against our model); with contact, the read
//! `τ_ext` must match it to 1e-4 relative at rest and 1e-3 while the arm yields.

mod common;

use common::press::{across_link4, hold, link4_top, q_horizontal};

use nalgebra::DVector;
use nullspace::dynamics::*;
use nullspace::model::{LinkPoint, RobotModel};
use nullspace::sim::*;

/// The generalized force the engine applied in the step `(q0, qd0) → (q1, qd1)` under the
/// joint torque `tau`, from its realized motion (Eq. 11 at the mid-point).
fn applied_tau_ext(
    model: &RobotModel,
    data: &mut Data,
    tau: &DVector<f64>,
    (q0, qd0): (&DVector<f64>, &DVector<f64>),
    (q1, qd1): (&DVector<f64>, &DVector<f64>),
    dt: f64,
) -> DVector<f64> {
    let q_mid = (q0 + q1) * 0.5;
    let qd_mid = (qd0 + qd1) * 0.5;
    crba(model, data, &q_mid);
    nonlinear_effects(model, data, &q_mid, &qd_mid);
    tau - &data.m * ((qd1 - qd0) / dt) - &data.nle
}

/// The read-back of before this fix, for the report: `−Σ J_c(p)ᵀ F` at the end-of-step `q`
/// and the contact points of the end-of-step geometry.
fn midpoint_tau_ext(
    model: &RobotModel,
    data: &mut Data,
    sim: &SimWorld,
    q: &DVector<f64>,
) -> DVector<f64> {
    forward_kinematics(model, data, q);
    let mut jac = nalgebra::DMatrix::zeros(6, 7);
    let mut tau = DVector::zeros(7);
    for c in sim.contacts() {
        let offset = data.o_r[c.body].transpose() * (c.point - data.o_p[c.body]);
        point_jacobian(
            model,
            data,
            &LinkPoint {
                body: c.body,
                offset,
            },
            &mut jac,
        );
        tau -= jac.fixed_view::<3, 7>(0, 0).transpose() * c.force;
    }
    tau
}

/// Worst relative error of the read `τ_ext` against the applied one over a window.
#[derive(Default, Debug)]
struct Agreement {
    read: f64,
    midpoint: f64,
    steps: usize,
    norm: f64,
}

/// A forearm (1000 N/m coupling) pressed `depth` into link 4 over 0.5 s, then held (or,
/// with `slide`, moving 4 cm along the link from 1 s to 2 s), while the arm is held about
/// `q_horizontal` by computed torque of gain `kp` (`kd = 2√kp`); the agreement of the read
/// and the applied `τ_ext` over 1.2 s–2 s.
fn press(depth: f64, kp: f64, slide: f64) -> Agreement {
    let model = common::lwr();
    let config = EngineConfig::default();
    let dt = config.dt;
    let mut sim = SimWorld::new(&model, &config).unwrap();
    let mut data = Data::new(&model);
    let q_d = q_horizontal();
    sim.set_state(&q_d, &DVector::zeros(7)).unwrap();
    let top = link4_top(&model, &mut data, &q_d);
    let at = |dx: f64, dz: f64| across_link4(&top, dx, dz);
    let spec =
        ObstacleSpec::forearm_and_hand(at(0.0, 0.0), ObstacleMode::Coupled(Coupling::default()));
    let o = sim.add_obstacle(spec).unwrap();
    let (mut q, mut qd) = (q_d.clone(), DVector::zeros(7));
    let (mut q1, mut qd1) = (q.clone(), qd.clone());
    let mut tau_ext = DVector::zeros(7);
    let mut out = Agreement::default();
    for k in 0..2000 {
        let s = (k as f64 / 500.0).min(1.0);
        let x = ((k as f64 - 1000.0) / 1000.0).clamp(0.0, 1.0) * slide;
        sim.set_obstacle_driver(o, &at(x, s * depth)).unwrap();
        let tau = hold(&model, &mut data, (&q_d, kp, 2.0 * kp.sqrt()), &q, &qd);
        sim.apply_joint_torques(&tau).unwrap();
        sim.step().unwrap();
        sim.read_state(&mut q1, &mut qd1).unwrap();
        if k >= 1200 {
            sim.contact_joint_torque(&mut tau_ext).unwrap();
            let applied = applied_tau_ext(&model, &mut data, &tau, (&q, &qd), (&q1, &qd1), dt);
            let old = midpoint_tau_ext(&model, &mut data, &sim, &q1);
            let n = applied.norm();
            out.read = out.read.max((&tau_ext - &applied).norm() / n);
            out.midpoint = out.midpoint.max((&old - &applied).norm() / n);
            out.norm = n;
            out.steps += 1;
        }
        q.copy_from(&q1);
        qd.copy_from(&qd1);
    }
    eprintln!("press {depth} m, kp {kp}, slide {slide} m: {out:?}");
    out
}

/// A steady press with the arm at rest: read and applied agree to 1e-4 relative.
#[test]
fn read_tau_ext_is_the_applied_one_at_rest() {
    let a = press(0.01, 400.0, 0.0);
    assert!(a.norm > 0.5, "no press: |τ_ext| = {}", a.norm);
    assert!(a.read < 1e-4, "{a:?}");
}

/// The arm yields under a soft hold while the forearm slides along the link: read and
/// applied agree to 1e-3 relative.
#[test]
fn read_tau_ext_is_the_applied_one_while_yielding() {
    let a = press(0.02, 25.0, 0.04);
    assert!(a.norm > 0.5, "no press: |τ_ext| = {}", a.norm);
    assert!(a.read < 1e-3, "{a:?}");
}
