//! One controller step allocates nothing, for every task kind and controller kind: counted by
//! a global allocator (its own test binary).

#[allow(clippy::approx_constant)] // tests/common/mod.rs writes ±3.14 (not our file)
mod common;

use common::alloc::allocations;
use nalgebra::DVector;
use nullspace::control::*;

/// The engine's period: 1 ms in 4 substeps (the scenes' default).
const PERIOD: ControlPeriod = ControlPeriod {
    dt: 1e-3,
    substeps: 4,
};

fn pd(kind: &str) -> TaskConfig {
    let (kp, kd) = (Gain::Scalar(100.0), Gain::Scalar(20.0));
    let kind = match kind {
        "position" => TaskKind::Position {
            frame: "tool".into(),
            offset: [0.0; 3],
            kp,
            kd,
        },
        "orientation" => TaskKind::Orientation {
            frame: "tool".into(),
            kp,
            kd,
        },
        "pose" => TaskKind::Pose {
            frame: "link_5".into(),
            offset: [0.0, 0.0, 0.1],
            kp,
            kd,
        },
        "joint3" => TaskKind::Joints {
            joints: vec![2],
            kp,
            kd,
        },
        "configuration" => TaskKind::Configuration { kp, kd },
        "nsv" => TaskKind::NullSpaceVelocity {
            k: Gain::Scalar(5.0),
        },
        other => {
            let variant = match other {
                "eq32" => ImpedanceVariant::Eq32,
                "eq36" => ImpedanceVariant::Eq36,
                "eq39" => ImpedanceVariant::Eq39,
                _ => ImpedanceVariant::Eq41,
            };
            TaskKind::NullSpaceImpedance {
                variant,
                md: DesiredInertia::Diagonal(Gain::Scalar(3.0)),
                bd: Gain::Scalar(8.0),
                kd: Gain::Scalar(4.0),
                pivot: None,
            }
        }
    };
    TaskConfig {
        name: String::new(),
        kind,
        active: true,
    }
}

#[test]
fn controller_step_allocates_nothing() {
    let model = common::lwr();
    let damped = SingularTreatment::Damped {
        task: 2,
        epsilon: 0.01,
        lambda_max: 0.2,
        b: Gain::Scalar(2.0),
        k: 10.0,
        stiffness: Gain::Scalar(2.0),
        q_ds: Some(vec![0.5; 7]),
    };
    let pseudo = ControllerKind::Priority {
        inverse: InverseKind::Pseudo,
        singular: damped.clone(),
    };
    let dc = ControllerKind::Priority {
        inverse: InverseKind::DynamicallyConsistent,
        singular: damped,
    };
    let plain = |inverse| ControllerKind::Priority {
        inverse,
        singular: SingularTreatment::None,
    };
    let cases: Vec<(Vec<&str>, ControllerKind, Option<f64>)> = vec![
        (
            vec!["position", "orientation", "joint3"],
            pseudo.clone(),
            None,
        ),
        (
            vec!["position", "orientation", "joint3", "configuration"],
            dc.clone(),
            None,
        ),
        (
            vec!["position", "orientation", "joint3", "configuration"],
            pseudo.clone(),
            None,
        ),
        (vec!["position", "orientation", "joint3"], dc.clone(), None),
        (vec!["pose", "joint3"], ControllerKind::TorqueLevel, None),
        (
            vec!["position", "orientation", "joint3", "configuration"],
            ControllerKind::TorqueLevel,
            None,
        ),
        (vec!["position", "nsv"], plain(InverseKind::Pseudo), None),
        (
            vec!["position", "eq32"],
            plain(InverseKind::Pseudo),
            Some(1e-3),
        ),
        (
            vec!["position", "eq36"],
            plain(InverseKind::DynamicallyConsistent),
            None,
        ),
        (
            vec!["position", "eq39"],
            plain(InverseKind::DynamicallyConsistent),
            Some(1e-3),
        ),
        (
            vec!["position", "eq41"],
            plain(InverseKind::DynamicallyConsistent),
            None,
        ),
    ];
    let q = DVector::from_column_slice(&[1.17, 0.1, 0.4, -1.57, 0.05, 1.57, 2.09]);
    let qd = DVector::from_element(7, 0.2);
    let tau_msr = DVector::from_element(7, 0.5);
    for (tasks, kind, dt) in cases {
        let cfg = ControllerConfig {
            tasks: tasks.iter().map(|t| pd(t)).collect(),
            controller: kind,
            rank_tolerance: 1e-9,
            compensate_tau_msr: true,
            implicit_damping_dt: dt,
            compensate_joint_losses: true,
        };
        let mut c = Controller::new(&model, cfg).unwrap();
        // The first step chooses the pivot of Eq. (41); count from the second.
        c.step(&model, &q, &qd, &tau_msr).unwrap();
        // Setting every reference (typed, from slices the caller owns) allocates nothing either.
        let refs: Vec<[Vec<f64>; 3]> = (0..c.task_count())
            .map(|k| {
                let r = c.task(k).unwrap().reference();
                [
                    r.x.as_slice().to_vec(),
                    r.v.as_slice().to_vec(),
                    r.a.as_slice().to_vec(),
                ]
            })
            .collect();
        let n = allocations(|| {
            for _ in 0..3 {
                for (k, [x, v, a]) in refs.iter().enumerate() {
                    let r = c.task_model(k).unwrap().reference_from_slices(x, v, a);
                    c.set_reference(k, r.unwrap()).unwrap();
                }
                let out = c.step(&model, &q, &qd, &tau_msr).unwrap();
                std::hint::black_box(out);
            }
        });
        assert_eq!(n, 0, "{tasks:?}: {n} allocations");
    }
}

/// The bounded resolution (`[controller.limits]`) allocates nothing either, on a state
/// where the bounds bind (joint 6 past its margin, moving towards its stop).
#[test]
fn bounded_step_allocates_nothing() {
    let model = common::lwr();
    let cfg = ControllerConfig::pseudo_inverse(vec![
        TaskConfig::position("tool").kp(100.0).kd(20.0),
        TaskConfig::joints(&[5]).kp(81.0).kd(18.0),
    ]);
    let mut c = Controller::with_limits(&model, cfg, &LimitsConfig::all(), PERIOD).unwrap();
    let q = DVector::from_column_slice(&[1.17, 0.0, 0.4, -1.57, 0.0, 2.08, 2.09]);
    let qd = DVector::from_column_slice(&[0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0]);
    let tau_msr = DVector::zeros(7);
    c.set_reference(
        0,
        Reference::position(nalgebra::Vector3::new(0.0, -0.39, 0.61)),
    )
    .unwrap();
    c.set_reference(1, Reference::joints(&[2.6])).unwrap();
    c.step(&model, &q, &qd, &tau_msr).unwrap();
    let n = allocations(|| {
        for _ in 0..10 {
            c.step(&model, &q, &qd, &tau_msr).unwrap();
        }
    });
    let r = c.limit_report().unwrap();
    assert!(
        r.active > 0 || r.scales.iter().any(|s| *s < 1.0),
        "the bounds bind: {r:?}"
    );
    assert_eq!(n, 0, "{n} allocations in 10 bounded steps");
}

/// The compensation of the joints' losses allocates nothing: the damped test arm (URDF
/// damping and friction), bounded, some joints sliding, one at rest.
#[test]
fn joint_losses_step_allocates_nothing() {
    let urdf = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/damped_arm.urdf"
    );
    let model = nullspace::model::RobotModel::from_urdf_file(urdf, "tool").unwrap();
    let cfg = ControllerConfig::pseudo_inverse(vec![
        TaskConfig::position("tool").kp(100.0).kd(20.0),
        TaskConfig::configuration().kp(10.0).kd(5.0),
    ]);
    let mut c = Controller::with_limits(&model, cfg, &LimitsConfig::all(), PERIOD).unwrap();
    let q = DVector::from_column_slice(&[1.17, 0.0, 0.4, -1.57, 0.0, 1.57, 2.09]);
    let qd = DVector::from_column_slice(&[0.1, -0.05, 0.0, 0.02, 0.0, 0.1, -0.1]);
    let tau_msr = DVector::zeros(7);
    c.set_reference(
        0,
        Reference::position(nalgebra::Vector3::new(0.0, -0.39, 0.61)),
    )
    .unwrap();
    c.set_reference(1, Reference::joints(q.as_slice())).unwrap();
    c.step(&model, &q, &qd, &tau_msr).unwrap();
    let n = allocations(|| {
        for _ in 0..10 {
            c.step(&model, &q, &qd, &tau_msr).unwrap();
        }
    });
    assert_eq!(n, 0, "{n} allocations in 10 steps with joint losses");
}

/// No binding step allocates, whatever path the bounded resolution takes: 2000 random states
/// near the bounds and moving towards them (boxes that exclude 0, torque rows at their effort,
/// infeasible boxes that must be relaxed, tasks scaled and given up), for `†` with Eq. (23)
/// below, `#` with the impedance of Eq. (36), and the torque level (Eq. 47). Each kind of
/// path is asserted to occur, so the count covers them.
#[test]
fn no_binding_step_allocates() {
    let model = common::lwr();
    let stacks = [
        ControllerConfig::pseudo_inverse(vec![pd("position"), pd("joint3"), pd("nsv")]),
        ControllerConfig::dynamically_consistent(vec![
            pd("position"),
            pd("orientation"),
            pd("eq36"),
        ]),
        ControllerConfig::torque_level(vec![pd("position"), pd("joint3")]),
    ];
    let mut seed = 0x2545_f491_4f6c_dd1d_u64;
    let mut uniform = |lo: f64, hi: f64| {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        lo + (hi - lo) * ((seed >> 11) as f64 / (1u64 << 53) as f64)
    };
    let n = model.nv();
    let (mut q, mut qd, tau_msr) = (DVector::zeros(n), DVector::zeros(n), DVector::zeros(n));
    for cfg in stacks {
        let mut c = Controller::with_limits(&model, cfg, &LimitsConfig::all(), PERIOD).unwrap();
        let (mut scaled, mut infeasible, mut total) = (0, 0, 0);
        for s in 0..2000 {
            for i in 0..n {
                let l = &model.joints[i].limits;
                let (lo, hi) = (l.lower + 0.05, l.upper - 0.05);
                let (d, v) = (uniform(-0.02, 0.03), uniform(0.0, 1.3) * l.velocity);
                (q[i], qd[i]) = match uniform(0.0, 1.0) {
                    u if u < 0.25 => (hi - d, v),
                    u if u < 0.5 => (lo + d, -v),
                    _ => (uniform(lo, hi), uniform(-0.3, 0.3) * l.velocity),
                };
            }
            let target = nalgebra::Vector3::new(uniform(-0.5, 0.5), uniform(-0.5, 0.5), 0.6);
            for k in 0..c.task_count() {
                let t = c.task_model(k).unwrap();
                let x: Vec<f64> = match t.reference_len() {
                    3 if k == 0 => target.iter().copied().collect(),
                    4 => vec![1.0, 0.0, 0.0, 0.0],
                    len => (0..len).map(|_| uniform(-1.0, 1.0)).collect(),
                };
                let zero = vec![0.0; t.m];
                let r = t.reference_from_slices(&x, &zero, &zero).unwrap();
                c.set_reference(k, r).unwrap();
            }
            if s == 0 {
                c.step(&model, &q, &qd, &tau_msr).unwrap();
            }
            let count = allocations(|| {
                c.step(&model, &q, &qd, &tau_msr).unwrap();
            });
            assert_eq!(count, 0, "{count} allocations at state {s}");
            let r = c.limit_report().unwrap();
            total += usize::from(r.active > 0);
            scaled += usize::from(r.scales.iter().any(|s| *s < 1.0));
            infeasible += usize::from(!r.feasible);
        }
        eprintln!("binding {total}, scaled {scaled}, infeasible {infeasible} of 2000");
        assert!(
            total > 1000 && scaled > 100 && infeasible > 20,
            "binding {total}, scaled {scaled}, infeasible {infeasible} of 2000"
        );
    }
}

/// No step allocates during or after a change of the stack: insert, swap, move, remove and
/// a gain change, each over 50 steps, with the bounds on, for `†` with the impedance of
/// Eq. (36) below and for the torque level.
#[test]
fn no_step_allocates_during_a_transition() {
    let model = common::lwr();
    let stacks = [
        ControllerConfig::pseudo_inverse(vec![
            pd("position"),
            pd("joint3").inactive(),
            pd("orientation"),
            pd("eq36"),
        ]),
        ControllerConfig::torque_level(vec![
            pd("position"),
            pd("joint3").inactive(),
            pd("orientation"),
        ]),
    ];
    let q = DVector::from_column_slice(&[1.17, 0.3, 0.4, -1.2, 0.2, 1.1, 0.5]);
    let qd = DVector::from_column_slice(&[0.1, -0.2, 0.05, 0.3, -0.1, 0.2, 0.1]);
    let tau_msr = DVector::zeros(7);
    for cfg in stacks {
        let mut c = Controller::with_limits(&model, cfg, &LimitsConfig::all(), PERIOD).unwrap();
        c.step(&model, &q, &qd, &tau_msr).unwrap();
        let steps = |c: &mut Controller| {
            allocations(|| {
                for _ in 0..60 {
                    c.step(&model, &q, &qd, &tau_msr).unwrap();
                }
            })
        };
        let mut count = 0;
        c.insert(1, 1, 0.05).unwrap();
        count += steps(&mut c);
        c.swap(0, 1, 0.05).unwrap();
        count += steps(&mut c);
        c.move_to(0, 2, 0.05).unwrap();
        count += steps(&mut c);
        c.set_gains(0, &Gain::Scalar(50.0), &Gain::Scalar(14.0), 0.05)
            .unwrap();
        c.remove(1, 0.05).unwrap();
        count += steps(&mut c);
        assert!(!c.in_transition());
        assert_eq!(count, 0, "{count} allocations in the transitions' steps");
    }
}
