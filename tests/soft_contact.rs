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
use rapier3d_f64::prelude::ColliderHandle;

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
    let soft = Compliance::new(k, 2.0 * (k * 1.37_f64).sqrt());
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
        .compliance(Compliance::new(k, 2.0 * zeta * (k * mu).sqrt()));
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
/// at 0.25 ms alike (within 3 %: the force follows the substeps); a chest (25 N/mm) and a
/// hand (75 N/mm).
#[test]
fn impact_peak_is_v_sqrt_k_mu_at_any_step() {
    for k in [25_000.0, 75_000.0] {
        let (p1, e) = impact(k, 0.1, 0.5, 1e-3);
        let (p4, _) = impact(k, 0.1, 0.5, 2.5e-4);
        assert!((p1 - e).abs() < 0.25 * e, "k {k}: peak {p1} vs {e}");
        assert!((p4 - e).abs() < 0.25 * e, "k {k}: peak {p4} vs {e}");
        assert!(
            (p1 - p4).abs() < 0.03 * p4,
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
        let soft = Compliance::new(40_000.0, 200.0);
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
    step_cost(Some(Compliance::new(25_000.0, 200.0)));
}

/// Body 7's frame at `q` (its colliders: `link_7`, a cylinder of radius 4 cm over
/// `z ∈ [−0.02, 0]`, and `tool`, radius 2 cm over `z ∈ [0, 0.0225]`).
fn body7_pose(model: &RobotModel, q: &DVector<f64>) -> Isometry3<f64> {
    let mut data = Data::new(model);
    forward_kinematics(model, &mut data, q);
    Isometry3::from_parts(
        nalgebra::Translation3::from(data.o_p[7]),
        nalgebra::UnitQuaternion::from_matrix(&data.o_r[7]),
    )
}

/// A box pressed against body 7 along `n` (body frame, out of the body) whose face touches
/// the tool's rim first and `link_7`'s rim `lag` (m) of pressing later: the obstacle pose of
/// face offset `gap` (m; < 0 pressing in) in the world.
fn box_on_body7(b7: &Isometry3<f64>, gap: f64) -> (Isometry3<f64>, Vector3<f64>) {
    // The plane through the tool's rim point A = (0.02, 0, 0.0225) and link_7's rim point
    // B = (0.04, 0, 0), tilted by 1 mm towards the tool (A ahead of B by `lag`).
    let a = Vector3::new(0.02, 0.0, 0.0225);
    let b = Vector3::new(0.04, 0.0, 0.0);
    let along = (b - a).normalize();
    let normal0: Vector3<f64> = Vector3::new(-along.z, 0.0, along.x); // ⟂ AB in the x–z plane, outwards
    let lag = 1e-3;
    let tilt = lag / (b - a).norm();
    let n: Vector3<f64> = (normal0 - along * tilt).normalize(); // A is now `lag` ahead of B
    let half = Vector3::new(0.04, 0.04, 0.02);
    let centre = (a + b) * 0.5 + n * (n.dot(&(a - (a + b) * 0.5)) + gap + half.z);
    // The box's z axis along n (its −z face against the body).
    let rot = nalgebra::UnitQuaternion::rotation_between(&Vector3::z(), &n).unwrap();
    let local = Isometry3::from_parts(nalgebra::Translation3::from(centre), rot);
    (b7 * local, b7.rotation * n)
}

/// The deepest penetration of obstacle `o` into each of the robot's colliders `cs` by
/// parry's query.
fn penetrations(sim: &SimWorld, o: ObstacleHandle, cs: &[ColliderHandle]) -> Vec<f64> {
    let world = sim.physics();
    let oc = &world.colliders[sim.obstacle_colliders(o).unwrap()[0]];
    cs.iter()
        .map(|h| {
            let c = &world.colliders[*h];
            match query::contact(c.position(), c.shape(), oc.position(), oc.shape(), 0.0) {
                Ok(Some(k)) => -k.dist,
                _ => f64::NEG_INFINITY,
            }
        })
        .collect()
}

/// LWR body 7 (colliders `link_7` and `tool`, the arm held with `K_P` = 1e4) pressed into a
/// soft box at 10 mm/s, the tool
/// first and `link_7` 1 mm later: one force per region, `k δ` of the deepest penetration to
/// 1 % at rest (two manifolds summed would give `k (δ₁ + δ₂)`, 1.5×), and no jump as
/// `link_7` starts touching (a fresh manifold's damping would add `c δ̇` = 1 N at once).
#[test]
fn body7_two_colliders_get_one_force_without_a_jump() {
    let (k, c, v) = (10_000.0, 100.0, 0.01);
    let q0 = DVector::from_vec(vec![0.0, 0.6, 0.0, -1.2, 0.0, 0.8, 0.0]);
    let (model, mut sim, mut data) = lwr_world(&EngineConfig::default(), &q0);
    let b7 = body7_pose(&model, &q0);
    let colliders: Vec<ColliderHandle> = sim
        .robot_colliders()
        .iter()
        .filter(|(_, b)| *b == 7)
        .map(|(h, _)| *h)
        .collect();
    assert_eq!(colliders.len(), 2, "body 7 has link_7 and tool");
    let stiff = Coupling {
        stiffness: 1e5,
        damping_ratio: 1.0,
        gravity: false,
    };
    let (start, n) = box_on_body7(&b7, 1e-3);
    let spec = ObstacleSpec::new("box", ObstacleMode::Coupled(stiff))
        .part(ObstaclePart::cuboid("box", 0.04, 0.04, 0.02))
        .density(10_000.0) // 2.6 kg: the 1e5 N/m coupling at √(k/m) dt = 0.2
        .pose(start)
        .compliance(Compliance::new(k, c));
    let o = sim.add_obstacle(spec).unwrap();
    eprintln!(
        "body 7 at {:?}, box at {:?}, colliders at {:?}",
        b7.translation.vector,
        start.translation.vector,
        colliders
            .iter()
            .map(|h| sim.physics().colliders[*h].position().translation)
            .collect::<Vec<_>>()
    );
    let (mut q, mut qd) = (q0.clone(), DVector::zeros(7));
    let (mut forces, mut second_touch) = (Vec::new(), None);
    let steps = 600;
    for i in 0..steps + 500 {
        let gap = 1e-3 - v * (i.min(steps) as f64 * 1e-3); // 1 mm gap → 5 mm in
        sim.set_obstacle_driver(o, &box_on_body7(&b7, gap).0)
            .unwrap();
        let tau = hold(&model, &mut data, (&q0, 1e4, 200.0), &q, &qd);
        sim.apply_joint_torques(&tau).unwrap();
        sim.step().unwrap();
        sim.read_state(&mut q, &mut qd).unwrap();
        let d = penetrations(&sim, o, &colliders);
        if second_touch.is_none() && d.iter().all(|x| *x > 0.0) {
            second_touch = Some(i);
        }
        forces.push(sim.total_contact_force().norm());
        assert!(sim.contacts().iter().all(|c| c.body == 7));
        assert!(sim.soft_contacts().len() <= 1, "one region, one force");
    }
    let d = penetrations(&sim, o, &colliders);
    let deepest = d.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let f = sim.total_contact_force();
    eprintln!(
        "body 7: penetrations {d:?} m, force {:.4} N (along n {:.4}), k δ {:.4} N",
        f.norm(),
        -f.dot(&n),
        k * deepest
    );
    assert!(d.iter().all(|x| *x > 1e-4), "both colliders in: {d:?}");
    assert!(
        (f.norm() - k * deepest).abs() < 0.01 * k * deepest,
        "F {} vs k δ {}",
        f.norm(),
        k * deepest
    );
    let i2 = second_touch.expect("link_7 touches");
    let jumps: Vec<f64> = (i2 - 20..i2 + 20)
        .map(|i| (forces[i] - forces[i - 1]).abs())
        .collect();
    let ramp = k * v * 1e-3; // the force's growth per step
    let worst = jumps.iter().cloned().fold(0.0, f64::max);
    eprintln!(
        "second collider touches at step {i2}: largest step {worst:.4} N (ramp {ramp:.4} N/step)"
    );
    assert!(worst < 3.0 * ramp, "a jump of {worst} N as link_7 touches");
}

/// A 10 × 10 × 4 cm soft box (0.4 kg, `μ` = 0.5, 10 N/mm) on top of link 4, coupled to its
/// driver by 2000 N/m: pressed 5 mm (about 8.3 N), then pulled 1 mm along x (a 1.5 N
/// tangential load, below `μ F_n`): it sticks, the box moving against the link by no more
/// than the friction spring's deflection `F_t / k_t` and then not at all; then dragged 3 cm
/// along x at 4 cm/s: it slides with `‖F_t‖ = μ F_n`, which the coupling carries. The arm
/// is held stiffly (`K_P` = 1e4), so that the load stays on the contact.
#[test]
fn soft_friction_holds_below_mu_fn_and_slides_at_it() {
    let mu = 0.5;
    let q0 = q_horizontal();
    let (model, mut sim, mut data) = lwr_world(&EngineConfig::default(), &q0);
    let top = link4_top(&model, &mut data, &q0);
    let at = |dx: f64, dz: f64| Isometry3::translation(top.x + dx, top.y, top.z + 0.02 - dz);
    let coupling = Coupling {
        stiffness: 2000.0,
        damping_ratio: 1.0,
        gravity: false,
    };
    let spec = ObstacleSpec::new("box", ObstacleMode::Coupled(coupling))
        .part(ObstaclePart::cuboid("box", 0.05, 0.05, 0.02))
        .pose(at(0.0, -0.002))
        .compliance(Compliance::new(10_000.0, 50.0).friction(mu));
    let o = sim.add_obstacle(spec).unwrap();
    let (mut q, mut qd) = (q0.clone(), DVector::zeros(7));
    // The box centre relative to the link-4 material point under it at the hold's start.
    // The displacement of the box against the link at the contact point of the hold's start.
    let mut anchor: Option<(Vector3<f64>, Vector3<f64>)> = None;
    let rel = |sim: &SimWorld, (on_box, on_link): &(Vector3<f64>, Vector3<f64>)| {
        let b = sim.obstacle_pose(o).unwrap() * nalgebra::Point3::from(*on_box);
        let l = sim.link_pose(4).unwrap() * nalgebra::Point3::from(*on_link);
        let d = b - l;
        Vector3::new(d.x, d.y, 0.0) // tangential (the normal is z)
    };
    let (mut r_hold, mut r_mid, mut f_t_hold) = (Vector3::zeros(), Vector3::zeros(), 0.0);
    let mut f_t_start = 0.0;
    let (mut ratio_sum, mut ratio_n, mut worst_slip) = (0.0, 0, 0.0_f64);
    for i in 0..3000 {
        let t = i as f64 * 1e-3;
        let dz = (-0.002 + 0.007 * (t / 0.5)).min(0.005);
        let dx = match t {
            t if t < 1.0 => 0.0,
            t if t < 2.0 => 0.001 * ((t - 1.0) / 0.3).min(1.0),
            t => 0.001 + (0.04 * (t - 2.0)).min(0.03),
        };
        sim.set_obstacle_driver(o, &at(dx, dz)).unwrap();
        let tau = hold(&model, &mut data, (&q0, 1e4, 200.0), &q, &qd);
        sim.apply_joint_torques(&tau).unwrap();
        sim.step().unwrap();
        sim.read_state(&mut q, &mut qd).unwrap();
        let patches = sim.soft_contacts();
        if i == 999 {
            // The contact point, as a point of the box and of the link.
            let p = nalgebra::Point3::from(patches[0].contact.point);
            let on_box = sim.obstacle_pose(o).unwrap().inverse() * p;
            let on_link = sim.link_pose(4).unwrap().inverse() * p;
            anchor = Some((on_box.coords, on_link.coords));
            f_t_start = patches[0].friction_force.norm();
        }
        if i == 1499 {
            r_mid = rel(&sim, anchor.as_ref().unwrap());
        }
        if i == 1999 {
            r_hold = rel(&sim, anchor.as_ref().unwrap());
            f_t_hold = patches[0].friction_force.norm();
            assert!(!patches[0].slipping, "slipped under a 1.5 N load");
        }
        if (2.3..2.75).contains(&t) {
            assert_eq!(patches.len(), 1);
            let s = &patches[0];
            assert!(s.slipping, "sticks while dragged at {t}");
            worst_slip = worst_slip.max((s.friction_force.norm() - mu * s.normal_force).abs());
            let (f, _) = sim.obstacle_coupling(o).unwrap();
            ratio_sum += f.x.abs() / f.z.abs();
            ratio_n += 1;
        }
    }
    let creep = (f_t_hold + f_t_start) / FRICTION_STIFFNESS;
    let ratio = ratio_sum / ratio_n as f64;
    eprintln!(
        "hold: F_t {f_t_start:.3} → {f_t_hold:.3} N, tangential drift {:.3e} m, in the last 0.5 s {:.3e} m, stated creep ΔF_t/k_t ≤ {creep:.3e} m; slide: |F_t| − μF_n ≤ {worst_slip:.1e} N, coupling F_x/F_z {ratio:.4} (μ {mu})",
        r_hold.norm(),
        (r_hold - r_mid).norm()
    );
    assert!(f_t_hold > 1.0, "the tangential load {f_t_hold}");
    assert!(
        r_hold.x.abs() < 1.1 * creep + 1e-5,
        "drift {} beyond {creep}",
        r_hold.x
    );
    assert!((r_hold - r_mid).x.abs() < 1e-5, "creeps while held");
    assert!(worst_slip < 1e-9);
    assert!(
        (ratio - mu).abs() < 0.03 * mu,
        "the coupling carries F_x/F_z = {ratio}"
    );
}

/// The first contact force of a forearm lowered onto link 4 at 0.1 m/s, with `soft`.
fn first_touch(soft: Compliance) -> (f64, f64) {
    let Setup(model, mut sim, mut data, q0, top, o) = forearm_on_link4(false, Some(soft));
    let (mut q, mut qd) = (q0.clone(), DVector::zeros(7));
    let mut first = None;
    for i in 0..200 {
        let dz = -0.005 + 0.1 * i as f64 * 1e-3;
        sim.set_obstacle_driver(o, &across_link4(&top, 0.0, dz))
            .unwrap();
        held_step(&mut sim, (&model, &mut data), &q0, &mut q, &mut qd);
        let f = sim.total_contact_force().norm();
        if first.is_none() && f > 0.0 {
            first = Some((i, f));
        }
    }
    let (s, f) = first.expect("touches");
    eprintln!("{:?}: first force {f:.3} N at step {s}", soft.law);
    (f, sim.total_contact_force().norm())
}

/// At first touch (0.1 m/s, 1 ms), Kelvin–Voigt steps by about `c v` (here > 1 N) and
/// Hunt–Crossley (the same 40 N/mm at 1 mm) by less than 1 N: its first force, from zero.
#[test]
fn hunt_crossley_has_no_step_at_first_touch() {
    let (kv, _) = first_touch(Compliance::new(40_000.0, 200.0));
    let (hc, f_end) =
        first_touch(Compliance::new(40_000.0 / 1e-3_f64.sqrt(), 1.0).hunt_crossley(1.5));
    assert!(kv > 1.0, "Kelvin–Voigt's step {kv} N");
    assert!(hc < 1.0, "Hunt–Crossley's step {hc} N");
    assert!(f_end > 5.0, "pressed: {f_end} N");
}

/// A 0.1-kg soft ball (Hunt–Crossley, `k` N/m^1.5, `c` = 0.3 s/m) dropped 10 cm onto
/// link 4 under gravity, step `dt`: the relative normal speeds before and after the contact
/// (the ball's against the link's at the contact) and the closed-form restitution.
fn drop_ball(dt: f64, k: f64) -> (f64, f64, f64) {
    let config = EngineConfig {
        dt,
        ..EngineConfig::default()
    };
    let q0 = q_horizontal();
    let (model, mut sim, mut data) = lwr_world(&config, &q0);
    let top = link4_top(&model, &mut data, &q0);
    let (r, m, h) = (0.03, 0.1, 0.1);
    let density = m / (4.0 / 3.0 * std::f64::consts::PI * r * r * r);
    let c = 0.3;
    let spec = ObstacleSpec::new("ball", ObstacleMode::Free)
        .part(ObstaclePart::sphere("ball", r))
        .density(density)
        .pose(Isometry3::translation(top.x, top.y, top.z + r + h))
        .compliance(Compliance::new(k, c).hunt_crossley(1.5));
    let o = sim.add_obstacle(spec).unwrap();
    let link = sim.body_handle(4).unwrap();
    let rel_vz = |sim: &SimWorld| {
        let p = sim.obstacle_pose(o).unwrap().translation.vector - Vector3::new(0.0, 0.0, r);
        let vl = sim.physics().bodies[link]
            .velocity_at_point(rapier3d_f64::math::Vector::new(p.x, p.y, p.z));
        sim.obstacle_velocity(o).unwrap().z - vl.z
    };
    let (mut q, mut qd) = (q0.clone(), DVector::zeros(7));
    let (mut v_in, mut v_out, mut touched) = (0.0, None, false);
    for _ in 0..(0.3 / dt) as usize {
        let before = rel_vz(&sim);
        let tau = hold(&model, &mut data, (&q0, 100.0, 20.0), &q, &qd);
        sim.apply_joint_torques(&tau).unwrap();
        sim.step().unwrap();
        sim.read_state(&mut q, &mut qd).unwrap();
        let touching = !sim.soft_contacts().is_empty();
        if touching && !touched {
            v_in = -before;
        }
        if touched && !touching {
            v_out = Some(rel_vz(&sim));
            break;
        }
        touched |= touching;
    }
    let v_out = v_out.expect("the ball leaves");
    (v_in, v_out, hunt_crossley_restitution(c, v_in))
}

/// The dropped ball rebounds with Hunt–Crossley's closed-form restitution within 5 %, at
/// `k` = 1e5 N/m^1.5 (a contact of about 12 ms) at 1 ms and 0.25 ms; the stiffer 1e6
/// (about 5 ms, 5 steps at 1 ms) is printed.
#[test]
fn hunt_crossley_ball_rebounds_with_the_closed_form_restitution() {
    let mut worst: f64 = 0.0;
    for (k, checked) in [(1e5, true), (1e6, false)] {
        for dt in [1e-3, 2.5e-4] {
            let (v_in, v_out, e) = drop_ball(dt, k);
            let measured = v_out / v_in;
            eprintln!(
                "k {k:e} dt {dt}: in {v_in:.4} m/s, out {v_out:.4} m/s, e {measured:.4} vs closed form {e:.4} ({:+.2} %)",
                100.0 * (measured - e) / e
            );
            if checked {
                worst = worst.max((measured - e).abs() / e);
            }
        }
    }
    assert!(worst < 0.05, "e off by {worst}");
}
