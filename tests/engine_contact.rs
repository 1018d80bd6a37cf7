//! Contacts between the robot and obstacles: engine-resolved forces read back, the
//! compliant coupling of the human-like obstacles, and the ideal spring contact.

mod common;

use common::press::{across_link4, held_step, link4_top, lwr_world, q_horizontal};

use nalgebra::{DMatrix, DVector, Isometry3, Vector3};
use nullspace::dynamics::*;
use nullspace::model::LinkPoint;
use nullspace::sim::*;

/// (e) A box resting on link 4: the engine's contact force on the robot is the box's
/// weight, its centre of pressure lies under the box's centre of mass, and the joint torque
/// the contacts cause, `τ_ext = −Σ J_cᵀ F`, is what the holding controller spends beyond
/// `C q̇ + g` (Eq. 11 at rest).
#[test]
fn resting_box_weighs_on_the_link() {
    for substeps in [4, 1] {
        resting_box(substeps, 0.0);
    }
}

/// On link 4 tilted by 0.2 rad the box is held by friction (μ = 0.5 > tan 0.2): the total
/// force is still its weight, vertical, so the friction read-back (whose basis Rapier does not
/// keep) is right.
#[test]
fn friction_holds_a_box_on_a_tilted_link() {
    resting_box(4, 0.2);
}

fn resting_box(substeps: usize, tilt: f64) {
    let cfg = EngineConfig {
        substeps,
        ..EngineConfig::default()
    };
    let mut q0 = q_horizontal();
    q0[1] -= tilt;
    let (model, mut sim, mut data) = lwr_world(&cfg, &q0);
    forward_kinematics(&model, &mut data, &q0);
    let axis = data.o_r[4] * Vector3::z();
    let centre = point_position(
        &data,
        &LinkPoint {
            body: 4,
            offset: Vector3::new(0.0, 0.0, 0.095),
        },
    );
    // Surface normal at the top of the tilted capsule.
    let up = (Vector3::z() - axis * axis.z).normalize();
    let top = centre + up * 0.065;
    let box_rot = nalgebra::UnitQuaternion::rotation_between(&Vector3::z(), &up).unwrap();
    let half = Vector3::new(0.04, 0.04, 0.02);
    let spec = ObstacleSpec::new("box", ObstacleMode::Free)
        .part(ObstaclePart::new(
            "box",
            ObstacleShape::Box { half_extents: half },
        ))
        .pose(Isometry3::from_parts(
            (top + up * (half.z + 1e-3)).into(),
            box_rot,
        ));
    let b = sim.add_obstacle(spec).unwrap();
    let m = sim.obstacle_mass(b).unwrap();
    assert!(
        (m - 1000.0 * 8.0 * half.x * half.y * half.z).abs() < 1e-9,
        "mass {m}"
    );
    let (mut q, mut qd) = (q0.clone(), DVector::zeros(7));
    for _ in 0..2000 {
        held_step(&mut sim, (&model, &mut data), &q0, &mut q, &mut qd);
    }
    // Average over the last 200 steps.
    let (mut f_sum, mut cop, mut tau_diff, mut tau_ext_sum) = (
        Vector3::zeros(),
        Vector3::zeros(),
        DVector::zeros(7),
        DVector::zeros(7),
    );
    let mut tau_ext = DVector::zeros(7);
    let steps = 200;
    for _ in 0..steps {
        held_step(&mut sim, (&model, &mut data), &q0, &mut q, &mut qd);
        assert!(!sim.contacts().is_empty());
        assert!(sim.contacts().iter().all(|c| c.obstacle == Some(b)));
        let f = sim.total_contact_force();
        f_sum += f;
        let fz: f64 = sim.contacts().iter().map(|c| c.force.z).sum();
        cop += sim
            .contacts()
            .iter()
            .map(|c| c.point * (c.force.z / fz))
            .sum::<Vector3<f64>>();
        sim.contact_joint_torque(&mut tau_ext).unwrap();
        tau_ext_sum += &tau_ext;
        // Eq. (11) at rest: τ_ext = τ − M q̈ − C q̇ − g, with q̈ ≈ 0.
        nonlinear_effects(&model, &mut data, &q, &qd);
        tau_diff += sim.applied_torques() - &data.nle;
    }
    let n = steps as f64;
    let (f, cop, tau_diff, tau_ext) = (f_sum / n, cop / n, tau_diff / n, tau_ext_sum / n);
    let w = m * 9.81;
    let com = sim.obstacle_pose(b).unwrap().translation.vector;
    eprintln!("substeps {substeps}: box weight {w:.4} N, contact force on the robot {f:?}");
    eprintln!("centre of pressure {cop:?}, box centre {com:?}");
    eprintln!("tau_ext from contacts {:?}", tau_ext.as_slice());
    eprintln!("tau - C qd - g        {:?}", tau_diff.as_slice());
    assert!((f.z + w).abs() < 1e-3 * w, "vertical force {} vs −{w}", f.z);
    assert!(f.xy().norm() < 1e-3 * w, "horizontal force {f:?}");
    assert!(
        (cop.xy() - com.xy()).norm() < 1e-3,
        "centre of pressure {cop:?} vs {com:?}"
    );
    // The part of the force along the surface is friction: w sin(tilt).
    let tangential = (f - up * f.dot(&up)).norm();
    eprintln!(
        "friction part {tangential:.4} N, w sin(tilt) = {:.4} N",
        w * tilt.sin()
    );
    assert!((tangential - w * tilt.sin()).abs() < 1e-2 * w);
    let err = (&tau_ext - &tau_diff).norm() / tau_ext.norm();
    eprintln!("relative error of tau_ext: {err:.2e}");
    assert!(err < 1e-2, "τ_ext {tau_ext} vs τ − h {tau_diff}");
}

/// A forearm driven 1 cm into link 4 by its 1000 N/m coupling: at equilibrium the engine's
/// contact force on the robot equals the coupling force on the forearm (Newton's third law
/// through the read-back), the forearm sinks by the link's yield plus a sub-millimetre
/// contact penetration, and the force is k · (δ − sink).
#[test]
fn coupled_forearm_presses_with_its_spring() {
    let model = common::lwr();
    let mut sim = SimWorld::new(&model, &EngineConfig::default()).unwrap();
    let mut data = Data::new(&model);
    let q0 = q_horizontal();
    sim.set_state(&q0, &DVector::zeros(7)).unwrap();
    let top = link4_top(&model, &mut data, &q0);
    // Forearm capsule across the link (its axis along y), lying on the link's top.
    let touching = across_link4(&top, 0.0, 0.0);
    let spec = ObstacleSpec::forearm_and_hand(touching, ObstacleMode::Coupled(Coupling::default()));
    let o = sim.add_obstacle(spec).unwrap();
    let delta = 0.01;
    let pressed = across_link4(&top, 0.0, delta);
    let (mut q, mut qd) = (q0.clone(), DVector::zeros(7));
    let steps = 2500;
    let mut tau_ext = DVector::zeros(7);
    for k in 0..steps {
        // Ramp the driver down over the first second, then hold.
        let s = (k as f64 / 1000.0).min(1.0);
        let pose = touching.lerp_slerp(&pressed, s);
        sim.set_obstacle_driver(o, &pose).unwrap();
        held_step(&mut sim, (&model, &mut data), &q0, &mut q, &mut qd);
    }
    let f_robot = sim.total_contact_force();
    let (f_spring, _) = sim.obstacle_coupling(o).unwrap();
    sim.contact_joint_torque(&mut tau_ext).unwrap();
    // Sink of the forearm's axis point above the contact.
    let axis_point = nalgebra::Point3::new(0.0, 0.0, -0.15);
    let pose = sim.obstacle_pose(o).unwrap();
    let sink = (touching * axis_point).z - (pose * axis_point).z;
    eprintln!("contact force on robot {f_robot:?}, coupling force on forearm {f_spring:?}");
    eprintln!(
        "forearm sank {sink:.4} m of the driver's {delta} m; tau_ext {:?}",
        tau_ext.as_slice()
    );
    let link_drop = top.z - link4_top(&model, &mut data, &q).z;
    eprintln!("link 4 top dropped {link_drop:.4} m");
    assert!(f_robot.z < 0.0);
    assert!(
        (f_robot - f_spring).norm() < 1e-3 * f_robot.norm(),
        "no balance"
    );
    let penetration = sink - link_drop;
    assert!(
        penetration.abs() < 1e-3,
        "contact penetration {penetration}"
    );
    let expect = 1000.0 * (delta - sink);
    // The spring acts at the centre of mass (2 cm from the contact along the forearm), whose
    // sink differs a little from the contact point's: 10 %.
    assert!(
        (f_robot.norm() - expect).abs() < 0.1 * expect,
        "force {} vs {expect}",
        f_robot.norm()
    );
    // Eq. (11): the holding controller spends τ_ext beyond C q̇ + g at rest.
    nonlinear_effects(&model, &mut data, &q, &qd);
    let tau_diff = sim.applied_torques() - &data.nle;
    let err = (&tau_ext - &tau_diff).norm() / tau_ext.norm();
    eprintln!("relative error of tau_ext: {err:.2e}");
    assert!(err < 2e-2, "τ_ext {tau_ext} vs τ − h {tau_diff}");
}

/// The ideal contact: a virtual sphere whose surface passes 1 cm beyond the joint-4 origin
/// pushes it with k · 1 cm along the sphere's normal, through no engine contact; its τ_ext
/// is `−J_cᵀ F` and vanishes on joints 3–7 (their axes pass through the point or lie beyond).
#[test]
fn ideal_contact_is_a_spring_at_the_point() {
    let model = common::lwr();
    let mut sim = SimWorld::new(&model, &EngineConfig::default()).unwrap();
    let mut data = Data::new(&model);
    let q0 = q_horizontal();
    sim.set_state(&q0, &DVector::zeros(7)).unwrap();
    forward_kinematics(&model, &mut data, &q0);
    let point = LinkPoint {
        body: 4,
        offset: Vector3::zeros(),
    };
    let p = point_position(&data, &point);
    let r = 0.1;
    let dir = Vector3::new(0.3, -0.4, 1.0).normalize();
    let centre = p + dir * (r - 0.01);
    let spec = ObstacleSpec::new("virtual", ObstacleMode::Virtual)
        .part(ObstaclePart::sphere("ball", r))
        .pose(Isometry3::translation(centre.x, centre.y, centre.z));
    let o = sim.add_obstacle(spec).unwrap();
    sim.set_ideal_contact(Some(IdealContact {
        obstacle: o,
        point,
        stiffness: 1000.0,
    }))
    .unwrap();
    let mut tau = DVector::zeros(7);
    gravity_torque(&model, &mut data, &q0);
    sim.apply_joint_torques(&data.g).unwrap();
    sim.step().unwrap();
    let st = sim.ideal_contact().unwrap();
    assert!((st.penetration - 0.01).abs() < 1e-12);
    assert!(
        (st.force + dir * 10.0).norm() < 1e-9,
        "force {:?}",
        st.force
    );
    assert!(sim.contacts().is_empty(), "the virtual obstacle collided");
    sim.ideal_joint_torque(&mut tau).unwrap();
    let mut jac = DMatrix::zeros(6, 7);
    point_jacobian(&model, &data, &point, &mut jac);
    let expect = -(jac.rows(0, 3).transpose() * st.force);
    assert!((&tau - &expect).amax() < 1e-12, "{tau} vs {expect}");
    assert!(tau.rows(2, 5).amax() < 1e-12, "joints 3–7 loaded: {tau}");
    assert!(tau.rows(0, 2).amax() > 1.0);
    // The engine felt it: compare with a world without the contact.
    let mut free = SimWorld::new(&model, &EngineConfig::default()).unwrap();
    free.set_state(&q0, &DVector::zeros(7)).unwrap();
    free.apply_joint_torques(&data.g).unwrap();
    free.step().unwrap();
    let (mut q1, mut v1, mut q2, mut v2) = (
        DVector::zeros(7),
        DVector::zeros(7),
        DVector::zeros(7),
        DVector::zeros(7),
    );
    sim.read_state(&mut q1, &mut v1).unwrap();
    free.read_state(&mut q2, &mut v2).unwrap();
    crba(&model, &mut data, &q0);
    factor_mass_matrix(&mut data).unwrap();
    let mut response = -&expect;
    solve_mass_matrix(&data, &mut response);
    let got = (&v1 - &v2) / 1e-3;
    let rel = (&got - &response).norm() / response.norm();
    eprintln!("ideal contact response relative error {rel:.2e}");
    assert!(rel < 1e-3, "{got} vs {response}");
    // Moving the virtual obstacle away ends the contact.
    sim.set_obstacle_driver(
        o,
        &Isometry3::translation(centre.x, centre.y, centre.z + 0.1),
    )
    .unwrap();
    sim.step().unwrap();
    assert_eq!(sim.ideal_contact().unwrap().force, Vector3::zeros());
    let moved = sim.obstacle_pose(o).unwrap().translation.vector;
    assert!(
        (moved.z - centre.z - 0.1).abs() < 1e-12,
        "virtual obstacle at {moved:?}"
    );
}

/// Wrong obstacle input is an error.
#[test]
fn obstacle_input_is_checked() {
    let model = common::lwr();
    let mut sim = SimWorld::new(&model, &EngineConfig::default()).unwrap();
    assert_eq!(sim.obstacle_handle(0), None, "no obstacle yet");
    // The handle of another world's obstacle names none here (handles are not tied to
    // their world, as Rapier's are not; an index past the obstacles is an error).
    let mut other = SimWorld::new(&model, &EngineConfig::default()).unwrap();
    let at = Isometry3::translation(1.0, 0.0, 0.0);
    let foreign = other
        .add_obstacle(ObstacleSpec::forearm(at, ObstacleMode::Virtual))
        .unwrap();
    assert!(sim
        .set_obstacle_driver(foreign, &Isometry3::identity())
        .is_err());
    assert!(sim.obstacle_pose(foreign).is_err());
    let o = sim
        .add_obstacle(ObstacleSpec::forearm_and_hand(
            Isometry3::translation(1.0, 0.0, 0.0),
            ObstacleMode::Virtual,
        ))
        .unwrap();
    // The hand is a box: not usable by the ideal model.
    let ideal = IdealContact {
        obstacle: o,
        point: LinkPoint {
            body: 4,
            offset: Vector3::zeros(),
        },
        stiffness: 1000.0,
    };
    assert!(sim.set_ideal_contact(Some(ideal)).is_err());
    let mut empty = ObstacleSpec::torso(Isometry3::identity(), ObstacleMode::Free);
    empty.parts.clear();
    assert!(sim.add_obstacle(empty).is_err());
}

/// In free space a coupled forearm follows its driver: along a 0.1 m/s line with a lag of a
/// fraction of a millimetre, and onto a held pose (position and orientation) within 0.01 mm.
#[test]
fn coupled_obstacle_follows_its_driver() {
    let model = common::lwr();
    let mut sim = SimWorld::new(&model, &EngineConfig::default()).unwrap();
    let start = Isometry3::translation(0.8, 0.8, 0.5);
    let o = sim
        .add_obstacle(ObstacleSpec::forearm_and_hand(
            start,
            ObstacleMode::Coupled(Coupling::default()),
        ))
        .unwrap();
    let turn = nalgebra::UnitQuaternion::from_euler_angles(0.3, -0.2, 0.5);
    let end = Isometry3::from_parts(nalgebra::Translation3::new(0.8, 0.7, 0.5), turn);
    let mut lag: f64 = 0.0;
    for k in 0..3000 {
        let s = (k as f64 / 1000.0).min(1.0);
        let driver = start.lerp_slerp(&end, s);
        sim.set_obstacle_driver(o, &driver).unwrap();
        sim.step().unwrap();
        if (200..1000).contains(&k) {
            let p = sim.obstacle_pose(o).unwrap();
            lag = lag.max((p.translation.vector - driver.translation.vector).norm());
        }
    }
    let p = sim.obstacle_pose(o).unwrap();
    let dp = (p.translation.vector - end.translation.vector).norm();
    let dr = p.rotation.angle_to(&end.rotation);
    eprintln!("following: lag while moving {lag:.2e} m; final error {dp:.2e} m, {dr:.2e} rad");
    assert!(lag < 1e-3, "lag {lag}");
    assert!(dp < 1e-5 && dr < 1e-4, "{dp} {dr}");
    assert!(sim.contacts().is_empty());
}

/// A forearm pressing on link 4 slides 4 cm along it: the contact point moves with the
/// forearm (within the 5 mm contact recycling distance), not left where it started.
#[test]
fn contact_point_follows_a_sliding_forearm() {
    let model = common::lwr();
    let mut sim = SimWorld::new(&model, &EngineConfig::default()).unwrap();
    let mut data = Data::new(&model);
    let q0 = q_horizontal();
    sim.set_state(&q0, &DVector::zeros(7)).unwrap();
    let top = link4_top(&model, &mut data, &q0);
    let at = |dx: f64, dz: f64| across_link4(&top, dx, dz);
    let o = sim
        .add_obstacle(ObstacleSpec::forearm_and_hand(
            at(0.0, 0.0),
            ObstacleMode::Coupled(Coupling::default()),
        ))
        .unwrap();
    let axis_point = nalgebra::Point3::new(0.0, 0.0, -0.15);
    let (mut q, mut qd) = (q0.clone(), DVector::zeros(7));
    let mut worst: f64 = 0.0;
    for k in 0..3000 {
        let press = (k as f64 / 500.0).min(1.0) * 0.01;
        let slide = ((k as f64 - 1000.0) / 1000.0).clamp(0.0, 1.0) * 0.04;
        sim.set_obstacle_driver(o, &at(slide, press)).unwrap();
        held_step(&mut sim, (&model, &mut data), &q0, &mut q, &mut qd);
        if k > 800 && !sim.contacts().is_empty() {
            let fz: f64 = sim.contacts().iter().map(|c| c.force.z).sum();
            let x: f64 = sim
                .contacts()
                .iter()
                .map(|c| c.point.x * c.force.z / fz)
                .sum();
            let forearm_x = (sim.obstacle_pose(o).unwrap() * axis_point).x;
            worst = worst.max((x - forearm_x).abs());
        }
    }
    let moved = (sim.obstacle_pose(o).unwrap() * axis_point).x - (at(0.0, 0.0) * axis_point).x;
    eprintln!(
        "forearm slid {moved:.4} m; contact point off the forearm axis by at most {worst:.2e} m"
    );
    assert!(moved > 0.03, "the forearm did not slide: {moved}");
    assert!(worst < 6e-3, "contact point lagged by {worst}");
}
