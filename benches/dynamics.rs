//! Rigid-body algorithms on the LWR: `dynamics/rnea_lwr`, `dynamics/crba_lwr`,
//! `dynamics/full_cycle_lwr` (FK + tool Jacobian + J̇q̇ + M + C q̇ + g), consecutive
//! iterations at two alternating configurations.

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::{DMatrix, DVector, Vector3};
use nullspace::dynamics::*;
use nullspace::model::RobotModel;
use std::hint::black_box;

fn lwr() -> RobotModel {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/robots/lwr4.urdf");
    RobotModel::from_urdf_file(path, "tool").expect("LWR URDF loads")
}

fn bench(c: &mut Criterion) {
    let model = lwr();
    let mut data = Data::new(&model);
    let q = DVector::from_vec(vec![1.17, 0.1, 0.4, -1.57, 0.2, 1.57, 2.09]);
    let qd = DVector::from_vec(vec![0.3, -0.2, 0.1, 0.4, -0.5, 0.2, 0.1]);
    let qdd = DVector::from_vec(vec![1.0, -0.5, 0.3, 0.2, 0.1, -0.4, 0.6]);
    let mut j = DMatrix::zeros(6, 7);
    let tool = model.frame_point(model.tip, Vector3::zeros());
    // Consecutive iterations alternate between q and q + 0.01 (`k` flips): `Data` skips the
    // joint transforms of the `q` it has just seen, and a control loop never repeats one.
    let qs = [q.add_scalar(0.01), q];
    let mut g = c.benchmark_group("dynamics");
    let mut k = 0;
    g.bench_function("rnea_lwr", |b| {
        b.iter(|| {
            k ^= 1;
            let q = black_box(&qs[k]);
            rnea(&model, &mut data, q, black_box(&qd), black_box(&qdd));
        })
    });
    g.bench_function("crba_lwr", |b| {
        b.iter(|| {
            k ^= 1;
            crba(&model, &mut data, black_box(&qs[k]));
        })
    });
    g.bench_function("full_cycle_lwr", |b| {
        b.iter(|| {
            k ^= 1;
            let q = black_box(&qs[k]);
            forward_kinematics(&model, &mut data, q);
            forward_kinematics_derivatives(&model, &mut data, black_box(&qd));
            point_jacobian(&model, &data, &tool, &mut j);
            black_box(point_bias_acceleration(&data, &tool));
            crba(&model, &mut data, q);
            nonlinear_effects(&model, &mut data, q, &qd);
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
