//! How the cost of the rigid-body algorithms grows with the number of joints:
//! `scaling/rnea/{n}`, `scaling/crba/{n}`, `scaling/full_cycle/{n}` for synthetic serial
//! chains of 7, 14, 28 and 56 joints.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use nalgebra::{DMatrix, DVector, Vector3};
use nullspace::dynamics::*;
use nullspace::model::{synthetic::serial_chain_urdf, RobotModel};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("scaling");
    for n in [7usize, 14, 28, 56] {
        let model =
            RobotModel::from_urdf_str(&serial_chain_urdf(n), "tool", "chain").expect("chain loads");
        let mut data = Data::new(&model);
        let q = DVector::from_fn(n, |i, _| 0.3 * ((i as f64) * 0.7).sin());
        let qd = DVector::from_fn(n, |i, _| 0.2 * ((i as f64) * 1.3).cos());
        let qdd = DVector::from_fn(n, |i, _| 0.5 * ((i as f64) * 0.4).sin());
        let mut j = DMatrix::zeros(6, n);
        let tool = model.frame_point(model.tip, Vector3::zeros());
        g.bench_with_input(BenchmarkId::new("rnea", n), &n, |b, _| {
            b.iter(|| {
                rnea(
                    &model,
                    &mut data,
                    black_box(&q),
                    black_box(&qd),
                    black_box(&qdd),
                );
            })
        });
        g.bench_with_input(BenchmarkId::new("crba", n), &n, |b, _| {
            b.iter(|| {
                crba(&model, &mut data, black_box(&q));
            })
        });
        g.bench_with_input(BenchmarkId::new("full_cycle", n), &n, |b, _| {
            b.iter(|| {
                forward_kinematics(&model, &mut data, black_box(&q));
                forward_kinematics_derivatives(&model, &mut data, black_box(&qd));
                point_jacobian(&model, &data, &tool, &mut j);
                black_box(point_bias_acceleration(&data, &tool));
                crba(&model, &mut data, &q);
                nonlinear_effects(&model, &mut data, &q, &qd);
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
