//! Collision avoidance (issue 19) on the LWR with two obstacles (the forearm-and-hand and a
//! torso) and every link with a collider (seven: 14 pairs).
//!
//! - `controller/case2_step_avoidance`: one controller step of Case II (position +
//!   null-space impedance of Eq. 32) with the avoidance task between them, every pair active
//!   (activation distance 1.5 m: the worst case, the whole weighted resolution runs).
//! - `sim/proximity_two_obstacles`: the 14 distance queries of `sim::Proximity` on the
//!   engine's colliders (7 link bodies, 8 colliders, against 3 obstacle parts).

use std::f64::consts::PI;
use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::{DVector, Isometry3, Vector3};
use nullspace::control::*;
use nullspace::model::RobotModel;
use nullspace::sim::{EngineConfig, ObstacleMode, ObstacleSpec, Proximity, SimWorld};

fn lwr() -> RobotModel {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/lwr4.urdf");
    RobotModel::from_urdf_file(path, "tool").expect("LWR URDF loads")
}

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

fn config() -> ControllerConfig {
    ControllerConfig::pseudo_inverse(vec![
        TaskConfig::position("tool").kp(100.0).kd(20.0),
        TaskConfig::avoidance(&["forearm", "torso"], 1.5, 0.05, 100.0, 20.0),
        TaskConfig::null_space_impedance(ImpedanceVariant::Eq32, 8.0, 4.0).md(3.0),
    ])
}

/// The LWR at `q` with the forearm and hand at the side of link 4 and a torso behind it.
fn world(model: &RobotModel, q: &DVector<f64>) -> SimWorld {
    let mut sim = SimWorld::new(model, &EngineConfig::default()).expect("world");
    let arm = Isometry3::translation(0.3, 0.1, 0.6);
    let torso = Isometry3::translation(-0.4, 0.3, 0.6);
    sim.add_obstacle(ObstacleSpec::forearm_and_hand(arm, ObstacleMode::Virtual))
        .expect("forearm");
    sim.add_obstacle(ObstacleSpec::torso(torso, ObstacleMode::Virtual))
        .expect("torso");
    sim.set_state(q, &DVector::zeros(7)).expect("state");
    sim
}

fn bench(c: &mut Criterion) {
    let model = lwr();
    let q = q0();
    let qd = DVector::from_column_slice(&[0.1, -0.2, 0.05, 0.3, -0.1, 0.2, 0.1]);
    let tau_msr = DVector::from_element(7, 0.3);
    let sim = world(&model, &q);
    let mut ctl = Controller::new(&model, config()).expect("config");
    let pairs: Vec<(usize, usize)> = ctl.avoidance_pairs(1).expect("avoidance").collect();
    assert_eq!(pairs.len(), 14);
    let mut prox = Proximity::new(&sim, &pairs).expect("proximity");
    prox.update(&sim).expect("distances");
    for (i, p) in prox.pairs().iter().enumerate() {
        let g = PairGeometry {
            distance: p.distance,
            link_point: p.link_point,
            normal: p.normal,
            obstacle_velocity: p.obstacle_velocity,
        };
        ctl.set_pair_geometry(1, i, g).expect("geometry");
    }
    ctl.set_reference(0, Reference::position(Vector3::new(0.0, -0.39, 0.61)))
        .expect("ref");
    ctl.set_reference(2, Reference::joints(q.as_slice()))
        .expect("ref");
    ctl.step(&model, &q, &qd, &tau_msr).expect("step");
    let active = ctl.task(1).and_then(|t| t.avoidance()).expect("data");
    assert!(
        active.h.iter().all(|&h| h > 0.0),
        "every pair active: {}",
        active.h
    );
    let mut group = c.benchmark_group("controller");
    group.bench_function("case2_step_avoidance", |b| {
        b.iter(|| {
            let out = ctl
                .step(&model, black_box(&q), black_box(&qd), black_box(&tau_msr))
                .expect("step");
            black_box(out.tau[0]);
        })
    });
    group.finish();
    let mut group = c.benchmark_group("sim");
    group.bench_function("proximity_two_obstacles", |b| {
        b.iter(|| {
            prox.update(black_box(&sim)).expect("distances");
            black_box(prox.pairs()[0].distance);
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
