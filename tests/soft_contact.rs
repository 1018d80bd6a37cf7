//! Soft-tissue contact (issue 18, items 1 and 3): the force follows the penetration,
//! `F = k δ` quasi-statically and `v √(k μ)` at a lightly damped impact, and the read `τ_ext`
//! is the generalized force the engine applied.

mod common;

use common::press::{
    across_link4, held_step, hold, link4_axis_point, link4_top, lwr_world, q_horizontal,
};

use nalgebra::{DVector, Isometry3, Vector3};
use nullspace::dynamics::*;
use nullspace::model::{LinkPoint, RobotModel};
use nullspace::sim::*;
use rapier3d_f64::parry::query;

/// The deepest penetration between the colliders of obstacle `o` and the robot's colliders,
/// by parry's contact query at the current poses (independent of the manifolds).
fn penetration_by_query(sim: &SimWorld, o: ObstacleHandle) -> f64 {
    let world = sim.physics();
    let mut deepest: f64 = 0.0;
    for &oh in sim.obstacle_colliders(o).unwrap() {
        let oc = &world.colliders[oh];
        for (_, c) in world.colliders.iter() {
            if c.parent() == oc.parent() || sim.obstacle_colliders(o).unwrap().len() > 9 {
                continue;
            }
            if let Ok(Some(k)) =
                query::contact(c.position(), c.shape(), oc.position(), oc.shape(), 0.0)
            {
                deepest = deepest.max(-k.dist);
            }
        }
    }
    deepest
}

/// The held LWR with a forearm (and hand, `hand`) of `soft` lying across link 4, coupled to
/// its driver by 1000 N/m: the model, the world, our data, the held `q0`, the top of link 4
/// and the obstacle's index.
struct Setup(
    RobotModel,
    SimWorld,
    Data,
    DVector<f64>,
    Vector3<f64>,
    ObstacleHandle,
);

fn forearm_on_link4(hand: bool, soft: Option<Compliance>) -> Setup {
    let q0 = q_horizontal();
    let (model, mut sim, mut data) = lwr_world(&EngineConfig::default(), &q0);
    let top = link4_top(&model, &mut data, &q0);
    let (pose, mode) = (
        across_link4(&top, 0.0, 0.0),
        ObstacleMode::Coupled(Coupling::default()),
    );
    let mut spec = if hand {
        ObstacleSpec::forearm_and_hand(pose, mode)
    } else {
        ObstacleSpec::forearm(pose, mode)
    };
    spec.compliance = soft;
    let o = sim.add_obstacle(spec).unwrap();
    Setup(model, sim, data, q0, top, o)
}

/// A forearm of stiffness `k` (no hand) pressed 1 cm into link 4 by its 1000 N/m coupling:
/// at rest the force on the robot is the coupling force on the forearm and `k` times the
/// penetration that parry measures between the two bodies; the read τ_ext is what the
/// holding controller spends beyond `h` (Eq. 11 at rest).
#[test]
fn quasi_static_press_is_k_times_penetration() {
    let k = 40_000.0; // a forearm, 40 N/mm
    let soft = Compliance {
        stiffness: k,
        damping: 2.0 * (k * 1.37_f64).sqrt(),
    };
    let Setup(model, mut sim, mut data, q0, top, o) = forearm_on_link4(false, Some(soft));
    let at = |dz: f64| across_link4(&top, 0.0, dz);
    let (mut q, mut qd) = (q0.clone(), DVector::zeros(7));
    for i in 0..2500 {
        sim.set_obstacle_driver(o, &at((i as f64 / 1000.0).min(1.0) * 0.01))
            .unwrap();
        held_step(&mut sim, (&model, &mut data), &q0, &mut q, &mut qd);
    }
    let f_robot = sim.total_contact_force();
    let (f_spring, _) = sim.obstacle_coupling(o).unwrap();
    let delta = penetration_by_query(&sim, o);
    let patches = sim.soft_contacts();
    eprintln!(
        "force {:.3} N, coupling {:.3} N, k·δ(query) {:.3} N, δ {:.3e} m (patch {:.3e}), {} patch(es)",
        f_robot.norm(),
        f_spring.norm(),
        k * delta,
        delta,
        patches.iter().map(|p| p.penetration).fold(0.0, f64::max),
        patches.len()
    );
    assert!(f_robot.z < -5.0, "no press: {f_robot}");
    assert!(
        (f_robot - f_spring).norm() < 1e-2 * f_robot.norm(),
        "no balance"
    );
    assert!(
        (f_robot.norm() - k * delta).abs() < 0.02 * f_robot.norm(),
        "F ≠ k δ"
    );
    let mut tau_ext = DVector::zeros(7);
    sim.contact_joint_torque(&mut tau_ext).unwrap();
    nonlinear_effects(&model, &mut data, &q, &qd);
    let tau_diff = sim.applied_torques() - &data.nle;
    let err = (&tau_ext - &tau_diff).norm() / tau_ext.norm();
    eprintln!("relative error of τ_ext against τ − h: {err:.2e}");
    assert!(err < 1e-3, "τ_ext {tau_ext} vs τ − h {tau_diff}");
}

/// The link's effective mass along `n` at the point `p` of body `b`: `1/(nᵀ J M⁻¹ Jᵀ n)`.
fn effective_mass(model: &RobotModel, q: &DVector<f64>, p: &LinkPoint, n: &Vector3<f64>) -> f64 {
    let mut data = Data::new(model);
    forward_kinematics(model, &mut data, q);
    let mut jac = nalgebra::DMatrix::zeros(6, 7);
    point_jacobian(model, &data, p, &mut jac);
    crba(model, &mut data, q);
    let jn = jac.fixed_view::<3, 7>(0, 0).transpose() * n;
    let minv_jn = data.m.clone().cholesky().unwrap().solve(&jn);
    1.0 / jn.dot(&minv_jn)
}

/// The peak contact force of a 1-kg ball (no gravity, no coupling) thrown at `v` straight
/// down onto link 4 held by a computed-torque hold, at stiffness `k`, damping ratio `zeta`
/// with the reduced mass, step `dt`; returns (peak, v √(k μ)).
fn impact(k: f64, zeta: f64, v: f64, dt: f64) -> (f64, f64) {
    let config = EngineConfig {
        dt,
        ..EngineConfig::default()
    };
    let q0 = q_horizontal();
    let (model, mut sim, mut data) = lwr_world(&config, &q0);
    let top = link4_top(&model, &mut data, &q0);
    let r = 0.05;
    let m_ball = 1.0;
    let density = m_ball / (4.0 / 3.0 * std::f64::consts::PI * r * r * r);
    let m_link = effective_mass(&model, &q0, &link4_axis_point(), &Vector3::z());
    let mu = m_ball * m_link / (m_ball + m_link);
    let free = Coupling {
        stiffness: 0.0,
        damping_ratio: 0.0,
        gravity: false,
    };
    let spec = ObstacleSpec::new("ball", ObstacleMode::Coupled(free))
        .part(ObstaclePart::sphere("ball", r))
        .density(density)
        .pose(Isometry3::translation(top.x, top.y, top.z + r + 0.005))
        .compliance(Compliance {
            stiffness: k,
            damping: 2.0 * zeta * (k * mu).sqrt(),
        });
    let o = sim.add_obstacle(spec).unwrap();
    sim.set_obstacle_velocity(o, &Vector3::new(0.0, 0.0, -v))
        .unwrap();
    let (mut q, mut qd) = (q0.clone(), DVector::zeros(7));
    let mut peak: f64 = 0.0;
    let steps = (0.1 / dt) as usize;
    for _ in 0..steps {
        let tau = hold(&model, &mut data, (&q0, 100.0, 20.0), &q, &qd);
        sim.apply_joint_torques(&tau).unwrap();
        sim.step().unwrap();
        sim.read_state(&mut q, &mut qd).unwrap();
        peak = peak.max(sim.total_contact_force().norm());
    }
    let expect = v * (k * mu).sqrt();
    eprintln!(
        "impact k {k} ζ {zeta} v {v} dt {dt}: peak {peak:.2} N, v√(kμ) {expect:.2} N (μ {mu:.3} kg, link {m_link:.3} kg), ball leaves at {:.3} m/s",
        sim.obstacle_velocity(o).unwrap().z
    );
    (peak, expect)
}

/// A head-on impact at low damping (ζ = 0.1) peaks at `v √(k μ)` within 25 %, at 1 ms and
/// at 0.25 ms alike (within 10 %); a chest (25 N/mm) and a hand (75 N/mm).
#[test]
fn impact_peak_is_v_sqrt_k_mu_at_any_step() {
    for k in [25_000.0, 75_000.0] {
        let (p1, e) = impact(k, 0.1, 0.5, 1e-3);
        let (p4, _) = impact(k, 0.1, 0.5, 2.5e-4);
        assert!((p1 - e).abs() < 0.25 * e, "k {k}: peak {p1} vs {e}");
        assert!((p4 - e).abs() < 0.25 * e, "k {k}: peak {p4} vs {e}");
        assert!(
            (p1 - p4).abs() < 0.1 * p4,
            "k {k}: dt changes the peak: {p1} vs {p4}"
        );
    }
}

/// The read τ_ext of a soft press is the generalized force the engine applied, from its
/// realized motion (Eq. 11 at the step's mid-point; see `tests/engine_applied.rs`): 1e-4
/// relative with the arm at rest, 1e-3 while it yields under a soft hold.
#[test]
fn soft_tau_ext_is_the_applied_one() {
    for (kp, tol) in [(400.0, 1e-4), (25.0, 1e-3)] {
        let soft = Compliance {
            stiffness: 40_000.0,
            damping: 200.0,
        };
        let Setup(model, mut sim, mut data, q_d, top, o) = forearm_on_link4(false, Some(soft));
        let config = EngineConfig::default();
        let at = |dz: f64| across_link4(&top, 0.0, dz);
        let (mut q, mut qd) = (q_d.clone(), DVector::zeros(7));
        let (mut q1, mut qd1) = (q.clone(), qd.clone());
        let mut tau_ext = DVector::zeros(7);
        let mut worst: f64 = 0.0;
        let mut norm = 0.0;
        for i in 0..2000 {
            sim.set_obstacle_driver(o, &at((i as f64 / 500.0).min(1.0) * 0.015))
                .unwrap();
            let tau = hold(&model, &mut data, (&q_d, kp, 2.0 * f64::sqrt(kp)), &q, &qd);
            sim.apply_joint_torques(&tau).unwrap();
            sim.step().unwrap();
            sim.read_state(&mut q1, &mut qd1).unwrap();
            if i >= 1200 {
                sim.contact_joint_torque(&mut tau_ext).unwrap();
                let q_mid = (&q + &q1) * 0.5;
                let qd_mid = (&qd + &qd1) * 0.5;
                crba(&model, &mut data, &q_mid);
                nonlinear_effects(&model, &mut data, &q_mid, &qd_mid);
                let applied = &tau - &data.m * ((&qd1 - &qd) / config.dt) - &data.nle;
                norm = applied.norm();
                worst = worst.max((&tau_ext - &applied).norm() / norm);
            }
            q.copy_from(&q1);
            qd.copy_from(&qd1);
        }
        eprintln!("soft press, kp {kp}: |τ_ext| {norm:.3} N·m, worst relative error {worst:.2e}");
        assert!(norm > 0.5, "no press");
        assert!(worst < tol, "kp {kp}: {worst}");
    }
}

/// 2000 engine steps of a forearm pressed on the held arm, rigid or soft (25 N/mm): for
/// counting the instructions of `SimWorld::step` under callgrind (`docs/contact.md`).
fn step_cost(soft: Option<Compliance>) {
    let Setup(model, mut sim, mut data, q0, top, o) = forearm_on_link4(true, soft);
    sim.set_obstacle_driver(o, &across_link4(&top, 0.0, 0.01))
        .unwrap();
    let (mut q, mut qd, mut tau_ext) = (q0.clone(), DVector::zeros(7), DVector::zeros(7));
    for _ in 0..2000 {
        held_step(&mut sim, (&model, &mut data), &q0, &mut q, &mut qd);
        sim.contact_joint_torque(&mut tau_ext).unwrap();
    }
    assert!(!sim.contacts().is_empty());
}

#[test]
#[ignore = "a measurement: run under callgrind"]
fn step_cost_rigid() {
    step_cost(None);
}

#[test]
#[ignore = "a measurement: run under callgrind"]
fn step_cost_soft() {
    step_cost(Some(Compliance {
        stiffness: 25_000.0,
        damping: 200.0,
    }));
}
