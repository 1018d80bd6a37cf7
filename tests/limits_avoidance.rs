//! The avoidance task under `[controller.limits]` (issues 16, 19): the bounded resolution
//! resolves an avoidance level by the same activation-weighted damped inverse as the
//! unbounded hierarchy. Scene-free: the pair geometry is set by hand.

mod common;

use common::alloc::allocations;
use nalgebra::{DVector, Vector3};
use nullspace::control::*;

/// The engine's period: 1 ms in 4 substeps (the scenes' default).
const PERIOD: ControlPeriod = ControlPeriod {
    dt: 1e-3,
    substeps: 4,
};
use nullspace::dynamics::{forward_kinematics, Data};
use nullspace::model::RobotModel;

/// Position task, avoidance of the forearm (`d_a` 0.15 m, `d_s` 0.05 m), Eq. (36) below.
fn avoidance_config() -> ControllerConfig {
    ControllerConfig::pseudo_inverse(vec![
        TaskConfig::position("tool").kp(100.0).kd(20.0),
        TaskConfig::avoidance(&["forearm"], 0.15, 0.05, 100.0, 20.0),
        TaskConfig::null_space_impedance(ImpedanceVariant::Eq36, 8.0, 4.0).md(3.0),
    ])
}

/// The position task alone (what the levels above the avoidance task ask).
fn first_only() -> ControllerConfig {
    ControllerConfig::pseudo_inverse(vec![TaskConfig::position("tool").kp(100.0).kd(20.0)])
}

/// A state: `q` near a middle posture, `q̇` small; the pair of body 4 at distance `d`,
/// approaching at 0.3 m/s; the tool 2 cm from its reference.
struct Case {
    q: DVector<f64>,
    qd: DVector<f64>,
    d: f64,
    target: Vector3<f64>,
    normal: Vector3<f64>,
}

fn case(rng: &mut common::Rng, model: &RobotModel) -> Case {
    let base = [1.37, -0.82, 0.30, -2.06, 0.22, 1.87, 2.17];
    let q = DVector::from_fn(7, |i, _| base[i] + rng.range(-0.2, 0.2));
    let qd = rng.vector(7, 0.3);
    let mut data = Data::new(model);
    forward_kinematics(model, &mut data, &q);
    let target = data.o_p[7] + Vector3::new(rng.range(-0.02, 0.02), 0.01, -0.01);
    let normal = Vector3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), 1.0).normalize();
    Case {
        q,
        qd,
        d: rng.range(0.0, 0.14),
        target,
        normal,
    }
}

/// Sets the references and body 4's pair (the others far) of `c` for `x`.
fn prepare(c: &mut Controller, model: &RobotModel, x: &Case) {
    c.set_reference(0, Reference::position(x.target)).unwrap();
    if c.task_count() < 2 {
        return;
    }
    c.set_reference(2, Reference::joints(&[0.0; 7])).unwrap();
    let mut data = Data::new(model);
    forward_kinematics(model, &mut data, &x.q);
    let rows: Vec<(usize, usize)> = c.avoidance_pairs(1).unwrap().collect();
    let ids: Vec<PairId> = c.pair_ids(1).unwrap().collect();
    for (&id, (body, _)) in ids.iter().zip(&rows) {
        let g = if *body == 4 {
            PairGeometry {
                distance: x.d,
                link_point: data.o_p[4] + data.o_r[4] * Vector3::new(0.0, 0.0, 0.1),
                normal: x.normal,
                couple: Vector3::zeros(),
                obstacle_velocity: 0.3 * x.normal,
                ..PairGeometry::FAR
            }
        } else {
            PairGeometry::FAR
        };
        c.set_pair_geometry(1, id, g).unwrap();
    }
}

fn step(c: &mut Controller, model: &RobotModel, x: &Case) -> ControlOutput {
    prepare(c, model, x);
    c.step(model, &x.q, &x.qd, &DVector::zeros(7))
        .unwrap()
        .clone()
}

/// (a) Limits that never bind (wide acceleration box, no position/velocity/torque bound):
/// the bounded controller's output equals the unbounded one to 1e-12 (0 found), with the
/// avoidance row active. (That the bounded resolution's own avoidance level equals the
/// hierarchy's is the unit test `bounded::tests::avoidance_level_replays_the_hierarchy`.)
#[test]
fn with_avoidance_the_output_is_the_hierarchys_when_nothing_binds() {
    let model = common::lwr();
    let mut rng = common::Rng(5);
    let cfg = LimitsConfig {
        position: false,
        velocity: false,
        torque: false,
        acceleration: Some(vec![1e6; 7]),
        ..LimitsConfig::all()
    };
    let mut bounded = Controller::with_limits(&model, avoidance_config(), &cfg, PERIOD).unwrap();
    let mut plain = Controller::new(&model, avoidance_config()).unwrap();
    let mut active = 0;
    for _ in 0..200 {
        let x = case(&mut rng, &model);
        let a = step(&mut plain, &model, &x);
        let b = step(&mut bounded, &model, &x);
        assert!((&a.tau - &b.tau).amax() <= 1e-12, "{} vs {}", a.tau, b.tau);
        let r = bounded.limit_report().unwrap();
        assert!(r.active == 0 && r.scales.iter().all(|s| *s == 1.0), "{r:?}");
        active += usize::from(plain.task(1).unwrap().avoidance().unwrap().any_active());
    }
    eprintln!("200 states, the avoidance row active in {active}");
    assert!(
        active > 150,
        "the avoidance row is active in {active} of 200"
    );
}

/// (b) An acceleration box that holds `0` and the position task's own `q̈_1` but not the
/// hierarchy's `q̈_c` (the avoidance and the impedance below ask for more): every bound
/// holds (1e-9), the position task's acceleration `J_1 q̈` is unchanged (1e-9) and never
/// scaled, and the lower levels give way.
#[test]
fn with_avoidance_binding_bounds_hold_and_the_task_above_keeps_its_acceleration() {
    let model = common::lwr();
    let mut rng = common::Rng(23);
    let (mut checked, mut avoidance_scaled) = (0, 0);
    for trial in 0..300 {
        let x = case(&mut rng, &model);
        let mut first = Controller::new(&model, first_only()).unwrap();
        let qdd1 = step(&mut first, &model, &x).qdd;
        let mut plain = Controller::new(&model, avoidance_config()).unwrap();
        let qdd = step(&mut plain, &model, &x).qdd;
        let a: Vec<f64> = (0..7).map(|i| qdd1[i].abs() * 1.05 + 1e-3).collect();
        if (0..7).all(|i| qdd[i].abs() <= a[i]) {
            continue;
        }
        let cfg = LimitsConfig {
            position: false,
            velocity: false,
            torque: false,
            margin: 0.0,
            acceleration: Some(a.clone()),
        };
        let mut bounded =
            Controller::with_limits(&model, avoidance_config(), &cfg, PERIOD).unwrap();
        let out = step(&mut bounded, &model, &x).qdd;
        for i in 0..7 {
            assert!(
                out[i].abs() <= a[i] * (1.0 + 1e-9),
                "trial {trial}: q̈{} = {} beyond ±{}",
                i + 1,
                out[i],
                a[i]
            );
        }
        let j1 = &bounded.task(0).unwrap().j;
        let moved = (j1 * (&out - &qdd)).amax();
        assert!(moved < 1e-9, "trial {trial}: J₁ q̈ moved by {moved}");
        let r = bounded.limit_report().unwrap();
        assert!(r.feasible, "trial {trial}: {r:?}");
        assert_eq!(
            r.scales[0], 1.0,
            "trial {trial}: the position task was scaled"
        );
        avoidance_scaled += usize::from((&out - &qdd).amax() > 1e-9);
        checked += 1;
    }
    eprintln!("{checked} binding cases, the levels below gave way in {avoidance_scaled}");
    assert!(checked > 100, "only {checked} binding cases");
    assert!(
        avoidance_scaled > 0,
        "the levels below never gave way ({checked} cases)"
    );
}

/// (c) A bounded step with an active avoidance row and binding bounds allocates nothing.
#[test]
fn a_bounded_step_with_avoidance_allocates_nothing() {
    let model = common::lwr();
    let mut rng = common::Rng(3);
    let x = case(&mut rng, &model);
    let x = Case { d: 0.02, ..x };
    let cfg = LimitsConfig {
        acceleration: Some(vec![0.5; 7]),
        ..LimitsConfig::all()
    };
    let mut c = Controller::with_limits(&model, avoidance_config(), &cfg, PERIOD).unwrap();
    prepare(&mut c, &model, &x);
    let zero = DVector::zeros(7);
    c.step(&model, &x.q, &x.qd, &zero).unwrap();
    let count = allocations(|| {
        for _ in 0..10 {
            std::hint::black_box(c.step(&model, &x.q, &x.qd, &zero).unwrap());
        }
    });
    let r = c.limit_report().unwrap();
    assert!(r.active > 0 || r.scales.iter().any(|s| *s < 1.0), "{r:?}");
    assert!(c.task(1).unwrap().avoidance().unwrap().any_active());
    assert_eq!(count, 0, "{count} allocations in 10 bounded steps");
}
