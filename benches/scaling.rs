//! How the cost of the rigid-body algorithms and of the controller grows with the number of
//! joints `n` and of tasks `L`: `scaling/rnea/{n}`, `scaling/crba/{n}`,
//! `scaling/full_cycle/{n}`, and one controller step (dynamics update included) with two
//! tasks, `scaling/controller_2tasks/{n}` (tool pose + null-space impedance, Eq. 32), and with
//! four, `scaling/controller_4tasks/{n}` (tool position, tool orientation, joint 3, the whole
//! posture), for synthetic serial chains of 7, 14, 28 and 56 joints.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use nalgebra::{DMatrix, DVector, UnitQuaternion, Vector3};
use nullspace::control::*;
use nullspace::dynamics::*;
use nullspace::model::{synthetic::serial_chain_urdf, RobotModel};
use std::hint::black_box;

fn task(kind: TaskKind) -> TaskConfig {
    TaskConfig {
        active: true,
        name: String::new(),
        kind,
    }
}

fn priority(tasks: Vec<TaskConfig>) -> ControllerConfig {
    ControllerConfig {
        tasks,
        controller: ControllerKind::Priority {
            inverse: InverseKind::Pseudo,
            singular: SingularTreatment::None,
        },
        rank_tolerance: 1e-9,
        compensate_tau_msr: true,
        implicit_damping_dt: None,
        compensate_joint_losses: true,
    }
}

/// Tool pose + null-space impedance (Eq. 32), references at the current pose and `q`.
fn two_tasks(model: &RobotModel, q: &DVector<f64>) -> Controller {
    let cfg = priority(vec![
        task(TaskKind::Pose {
            frame: "tool".into(),
            offset: [0.0; 3],
            kp: Gain::Scalar(100.0),
            kd: Gain::Scalar(20.0),
        }),
        task(TaskKind::NullSpaceImpedance {
            variant: ImpedanceVariant::Eq32,
            md: DesiredInertia::Diagonal(Gain::Scalar(3.0)),
            bd: Gain::Scalar(8.0),
            kd: Gain::Scalar(4.0),
            pivot: None,
        }),
    ]);
    let mut c = Controller::new(model, cfg).expect("2-task controller");
    let (p, r) = tool_pose(model, q);
    let p_d = Vector3::new(p[0] + 0.01, p[1], p[2]);
    c.set_reference(0, Reference::pose(p_d, r)).expect("ref");
    c.set_reference(1, Reference::joints(q.as_slice()))
        .expect("ref");
    c
}

/// Tool position, tool orientation, joint 3 and the whole posture.
fn four_tasks(model: &RobotModel, q: &DVector<f64>) -> Controller {
    let pd = |kp: f64, kd: f64| (Gain::Scalar(kp), Gain::Scalar(kd));
    let (kp, kd) = pd(100.0, 20.0);
    let cfg = priority(vec![
        task(TaskKind::Position {
            frame: "tool".into(),
            offset: [0.0; 3],
            kp: kp.clone(),
            kd: kd.clone(),
        }),
        task(TaskKind::Orientation {
            frame: "tool".into(),
            kp,
            kd,
        }),
        task(TaskKind::Joints {
            joints: vec![2],
            kp: Gain::Scalar(81.0),
            kd: Gain::Scalar(18.0),
        }),
        task(TaskKind::Configuration {
            kp: Gain::Scalar(16.0),
            kd: Gain::Scalar(8.0),
        }),
    ]);
    let mut c = Controller::new(model, cfg).expect("4-task controller");
    let (p, r) = tool_pose(model, q);
    let p_d = Vector3::new(p[0] + 0.01, p[1], p[2]);
    c.set_reference(0, Reference::position(p_d)).expect("ref");
    c.set_reference(1, Reference::orientation(r)).expect("ref");
    c.set_reference(2, Reference::joints(&[q[2] + 0.1]))
        .expect("ref");
    c.set_reference(3, Reference::joints(q.as_slice()))
        .expect("ref");
    c
}

/// The tool's position and orientation at `q`.
fn tool_pose(model: &RobotModel, q: &DVector<f64>) -> (Vector3<f64>, UnitQuaternion<f64>) {
    let mut data = Data::new(model);
    forward_kinematics(model, &mut data, q);
    let pose = data.frame_pose(model.tip);
    (pose.translation.vector, pose.rotation)
}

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
        // Consecutive iterations alternate between q and q + 0.01 (`k` flips): `Data` skips
        // the joint transforms of the `q` it has just seen, and a control loop never repeats one.
        let qs = [q.add_scalar(0.01), q.clone()];
        let mut k = 0;
        g.bench_with_input(BenchmarkId::new("rnea", n), &n, |b, _| {
            b.iter(|| {
                k ^= 1;
                let q = black_box(&qs[k]);
                rnea(&model, &mut data, q, black_box(&qd), black_box(&qdd));
            })
        });
        g.bench_with_input(BenchmarkId::new("crba", n), &n, |b, _| {
            b.iter(|| {
                k ^= 1;
                crba(&model, &mut data, black_box(&qs[k]));
            })
        });
        g.bench_with_input(BenchmarkId::new("full_cycle", n), &n, |b, _| {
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
        let tau_msr = DVector::from_element(n, 0.1);
        for (id, mut ctrl) in [
            ("controller_2tasks", two_tasks(&model, &q)),
            ("controller_4tasks", four_tasks(&model, &q)),
        ] {
            g.bench_with_input(BenchmarkId::new(id, n), &n, |b, _| {
                b.iter(|| {
                    k ^= 1;
                    let out = ctrl
                        .step(
                            &model,
                            black_box(&qs[k]),
                            black_box(&qd),
                            black_box(&tau_msr),
                        )
                        .expect("step");
                    black_box(out.tau[0]);
                })
            });
        }
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
