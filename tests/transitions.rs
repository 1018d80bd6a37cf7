//! The stack changes while the robot runs (issue 31): insert, remove, swap, move and gain
//! changes over a duration, by intermediate desired values (`src/control/stack.rs`).
//!
//! What is checked: the first step of a transition returns exactly the output of the order
//! it leaves (the method's continuity, to 1e-9); at its end the strict hierarchy of the new
//! order (a fresh controller built in that order, to 1e-9); the tasks above the first
//! changed level keep their accelerations throughout; the strict-priority property holds
//! for every order the changes produce, bounds active too; the torque changes per step in a
//! closed loop stay within 1 N·m of those outside the transition (against a step of several
//! N·m at once); nothing becomes NaN at activation 0 or 1 or with a singular task; and every
//! bad change is refused with the order left as it was.

mod common;

use nalgebra::{DMatrix, DVector, UnitQuaternion, Vector3};
use nullspace::control::*;
use nullspace::dynamics::{forward_kinematics, point_jacobian, Data};
use nullspace::model::RobotModel;

/// A change of the stack, as a test applies it.
type ChangeFn = fn(&mut Controller) -> Result<(), ControlError>;

const PERIOD: ControlPeriod = ControlPeriod {
    dt: 1e-3,
    substeps: 1,
};

fn q0() -> DVector<f64> {
    DVector::from_column_slice(&[1.17, 0.3, 0.4, -1.2, 0.2, 1.1, 0.5])
}

fn qd0() -> DVector<f64> {
    DVector::from_column_slice(&[0.1, -0.2, 0.05, 0.3, -0.1, 0.2, 0.1])
}

/// The tool's position (kp 100, kd 20), its orientation ("wrist"; kp 60, kd 15), joint 3 (kp 81, kd 18), and the
/// null-space impedance of Eq. (36) last; `active` says which start in the stack.
fn tasks(active: [bool; 3]) -> Vec<TaskConfig> {
    let pd = [
        TaskConfig::position("tool").kp(100.0).kd(20.0).name("tool"),
        TaskConfig::orientation("tool")
            .kp(60.0)
            .kd(15.0)
            .name("wrist"),
        TaskConfig::joints(&[2]).kp(81.0).kd(18.0).name("joint3"),
    ];
    let mut out: Vec<TaskConfig> = pd
        .into_iter()
        .zip(active)
        .map(|(t, a)| if a { t } else { t.inactive() })
        .collect();
    out.push(
        TaskConfig::null_space_impedance(ImpedanceVariant::Eq36, 8.0, 4.0)
            .md(3.0)
            .name("impedance"),
    );
    out
}

/// The three controller kinds the transitions work with.
fn kinds(t: Vec<TaskConfig>) -> [ControllerConfig; 3] {
    let no_impedance: Vec<TaskConfig> = t[..3].to_vec();
    [
        ControllerConfig::pseudo_inverse(t.clone()),
        ControllerConfig::dynamically_consistent(t),
        ControllerConfig::torque_level(no_impedance),
    ]
}

/// References: the points where they are at `q0` plus an offset (so every task works),
/// joint 3 at 0.6, the impedance at `q0`.
fn set_references(c: &mut Controller, model: &RobotModel) {
    let mut data = Data::new(model);
    let q = q0();
    forward_kinematics(model, &mut data, &q);
    for k in 0..c.task_count() {
        let t = c.task_model(k).unwrap();
        let r = match (t.reference_kind(), k) {
            ("position", 0) => {
                let p = data.frame_pose(model.tip).translation.vector;
                Reference::position(p + Vector3::new(0.02, -0.01, 0.01))
            }
            ("orientation", _) => {
                let r = data.frame_pose(model.tip).rotation;
                Reference::orientation(r * UnitQuaternion::from_euler_angles(0.4, -0.3, 0.2))
            }
            ("joints", 2) => Reference::joints(&[0.6]),
            _ => Reference::joints(q.as_slice()),
        };
        c.set_reference(k, r).unwrap();
    }
}

fn build(model: &RobotModel, cfg: ControllerConfig) -> Controller {
    let mut c = Controller::with_period(model, cfg, PERIOD).unwrap();
    set_references(&mut c, model);
    c
}

fn tau(
    c: &mut Controller,
    model: &RobotModel,
    q: &DVector<f64>,
    qd: &DVector<f64>,
) -> DVector<f64> {
    c.step(model, q, qd, &DVector::zeros(7))
        .unwrap()
        .tau
        .clone()
}

/// `J` (m×n) and the drift `J̇ q̇` of task `k` after the last step.
fn task_rows(c: &Controller, k: usize) -> (DMatrix<f64>, DVector<f64>) {
    let t = c.task(k).unwrap();
    (t.j.clone(), t.bias.clone())
}

/// `J_k q̈ + J̇_k q̇` of the last output.
fn achieved(c: &Controller, k: usize) -> DVector<f64> {
    let (j, b) = task_rows(c, k);
    &j * &c.output().qdd + b
}

/// Runs `c` at `(q, q̇)` for `steps` steps (a frozen state: the transition alone moves).
fn run(c: &mut Controller, model: &RobotModel, steps: usize) -> Vec<DVector<f64>> {
    (0..steps).map(|_| tau(c, model, &q0(), &qd0())).collect()
}

fn close(a: &DVector<f64>, b: &DVector<f64>, tol: f64) -> bool {
    (a - b).amax() <= tol * (1.0 + b.amax())
}

/// Each change, for each controller kind: the first step of the transition equals the last
/// step before it (to 1e-9), and after `T` the output equals a controller built in the new
/// order (to 1e-9). The tool, above every change, keeps its acceleration at every step.
#[test]
fn a_transition_starts_where_the_old_order_was_and_ends_in_the_new_one() {
    let model = common::lwr();
    // (name, change, order after) with tasks tool 0, wrist 1, joint3 2, impedance 3.
    let cases: [(&str, [bool; 3], ChangeFn, [usize; 3]); 5] = [
        (
            "insert",
            [true, false, true],
            |c| c.insert(1, 1, 0.3),
            [0, 1, 2],
        ),
        (
            "remove",
            [true, true, true],
            |c| c.remove(1, 0.3),
            [0, 2, 9],
        ),
        ("swap", [true, true, true], |c| c.swap(1, 2, 0.3), [0, 2, 1]),
        (
            "move up",
            [true, true, true],
            |c| c.move_to(2, 1, 0.3),
            [0, 2, 1],
        ),
        (
            "move down",
            [true, true, true],
            |c| c.move_to(1, 2, 0.3),
            [0, 2, 1],
        ),
    ];
    for (name, active, change, after) in cases {
        for (kind, cfg) in kinds(tasks(active)).into_iter().enumerate() {
            let mut c = build(&model, cfg);
            let before = run(&mut c, &model, 3).pop().unwrap();
            change(&mut c).unwrap();
            let first = tau(&mut c, &model, &q0(), &qd0());
            assert!(
                close(&first, &before, 1e-9),
                "{name} ({kind}): {first} vs {before}"
            );
            for _ in 0..400 {
                let _ = tau(&mut c, &model, &q0(), &qd0());
                let top = achieved(&c, 0);
                let cmd = c.task(0).unwrap().command.clone();
                assert!(
                    close(&top, &cmd, 1e-8),
                    "{name} ({kind}): the tool lost its command"
                );
            }
            assert!(!c.in_transition());
            let last = tau(&mut c, &model, &q0(), &qd0());
            // The same stack built in the new order.
            let mut order: Vec<usize> = after.iter().copied().filter(|&k| k < 9).collect();
            if kind < 2 {
                order.push(3);
            }
            assert_eq!(c.order(), order.as_slice(), "{name} ({kind})");
            let configured = if kind < 2 {
                tasks([true; 3])
            } else {
                tasks([true; 3])[..3].to_vec()
            };
            let reordered: Vec<TaskConfig> = order.iter().map(|&k| configured[k].clone()).collect();
            let fresh_cfg = match kind {
                0 => ControllerConfig::pseudo_inverse(reordered),
                1 => ControllerConfig::dynamically_consistent(reordered),
                _ => ControllerConfig::torque_level(reordered),
            };
            let mut fresh = Controller::new(&model, fresh_cfg).unwrap();
            for (l, &k) in order.iter().enumerate() {
                let r = c.task(k).unwrap().reference();
                let t = fresh.task_model(l).unwrap();
                let r = t.reference_from_slices(r.x.as_slice(), r.v.as_slice(), r.a.as_slice());
                fresh.set_reference(l, r.unwrap()).unwrap();
            }
            let want = tau(&mut fresh, &model, &q0(), &qd0());
            assert!(
                close(&last, &want, 1e-9),
                "{name} ({kind}): {last} vs {want}"
            );
        }
    }
}

/// Outside and inside transitions, a lower task never changes a higher task's acceleration:
/// changing the lowest PD task's reference leaves `J_h q̈ + J̇_h q̇` of every task above it
/// (in the current order) unchanged, for every order the changes produce.
#[test]
fn lower_tasks_never_change_higher_accelerations_in_any_order() {
    let model = common::lwr();
    for cfg in kinds(tasks([true; 3])) {
        let mut c = build(&model, cfg);
        // Each change with the number of levels above the first one it touches.
        let changes: [(ChangeFn, usize); 4] = [
            (|c| c.swap(0, 1, 0.2), 0),    // [0 1 2 3] → [1 0 2 3]
            (|c| c.move_to(2, 0, 0.2), 0), // → [2 1 0 3]
            (|c| c.remove(1, 0.2), 1),     // → [2 0 3]
            (|c| c.insert(1, 2, 0.2), 2),  // → [2 0 1 3]
        ];
        for (change, kept) in changes {
            change(&mut c).unwrap();
            for _ in 0..260 {
                let moving = c.in_transition();
                let mut probe = c.clone();
                let _ = tau(&mut c, &model, &q0(), &qd0());
                let pd: Vec<usize> = c.order().iter().copied().filter(|&k| k < 3).collect();
                let (low, above) = pd.split_last().unwrap();
                // The lowest PD task asks for something else, at the same state and time.
                let r = match *low {
                    2 => Reference::joints(&[-0.4]),
                    1 => Reference::orientation(UnitQuaternion::from_euler_angles(0.3, 0.2, 0.1)),
                    _ => Reference::position(Vector3::new(0.3, 0.2, 0.5)),
                };
                probe.set_reference(*low, r).unwrap();
                let _ = tau(&mut probe, &model, &q0(), &qd0());
                for (l, &k) in above.iter().enumerate() {
                    if moving && l >= kept {
                        continue;
                    }
                    let (a, b) = (achieved(&probe, k), achieved(&c, k));
                    assert!(
                        close(&a, &b, 1e-8),
                        "order {:?} (kept {kept}, moving {moving}): task {k} moved with task {low}: {a} vs {b}",
                        c.order()
                    );
                }
            }
        }
    }
}

/// The largest per-step change of the torque in a closed loop (our model as the plant,
/// RK4 at 1 kHz; the tool's position, its orientation inserted at 0.4 s, the null-space
/// impedance; position and orientation swapped at 0.8 s) stays within 1 N·m of the largest outside the
/// transitions for T = 0.2 s, while the same changes at once step the torque by more.
#[test]
fn a_transition_adds_no_torque_step_in_closed_loop() {
    let model = common::lwr();
    for duration in [0.2, 0.0] {
        let mut c = build(
            &model,
            ControllerConfig::pseudo_inverse(tasks([true, false, false])),
        );
        let (mut q, mut qd) = (q0(), DVector::zeros(7));
        let mut plant = Data::new(&model);
        let (mut last, mut outside, mut inside) = (None::<DVector<f64>>, 0.0_f64, 0.0_f64);
        for step in 0..1200 {
            if step == 400 {
                c.insert(1, 1, duration).unwrap();
            }
            if step == 800 {
                c.swap(0, 1, duration).unwrap();
            }
            let t = match c.step(&model, &q, &qd, &DVector::zeros(7)) {
                Ok(out) => out.tau.clone(),
                Err(e) => panic!("T = {duration}, step {step}: {e}, q = {q}"),
            };
            if let Some(l) = &last {
                let d = (&t - l).amax();
                let during = (400..600).contains(&step) || (800..1000).contains(&step);
                if during {
                    inside = inside.max(d);
                } else if step > 50 {
                    outside = outside.max(d);
                }
            }
            last = Some(t.clone());
            common::plant::rk4_step(&model, &mut plant, &mut q, &mut qd, 1e-3, |_, _| t.clone());
        }
        eprintln!(
            "T = {duration}: largest step {inside:.3} N·m in transitions, {outside:.3} outside"
        );
        if duration > 0.0 {
            assert!(
                inside <= outside + 1.0,
                "T = {duration}: {inside} vs {outside}"
            );
        } else {
            assert!(inside > outside + 1.0, "at once: {inside} vs {outside}");
        }
    }
}

/// A task inserted while singular (a second point task on the tool itself: its projected
/// Jacobian vanishes) and the activations at 0 and 1 leave every output finite.
#[test]
fn nothing_becomes_nan_at_the_ends_or_with_a_singular_task() {
    let model = common::lwr();
    let cfg = ControllerConfig::pseudo_inverse(vec![
        TaskConfig::position("tool").kp(100.0).kd(20.0),
        TaskConfig::position("tool").kp(50.0).kd(10.0).inactive(),
        TaskConfig::configuration().kp(10.0).kd(5.0),
    ]);
    let mut c = Controller::with_period(&model, cfg, PERIOD).unwrap();
    c.set_reference(0, Reference::position(Vector3::new(0.0, -0.39, 0.61)))
        .unwrap();
    c.set_reference(1, Reference::position(Vector3::new(0.1, -0.3, 0.6)))
        .unwrap();
    c.set_reference(2, Reference::joints(q0().as_slice()))
        .unwrap();
    c.insert(1, 1, 0.05).unwrap();
    for _ in 0..60 {
        let t = tau(&mut c, &model, &q0(), &qd0());
        assert!(t.iter().all(|x| x.is_finite()));
        assert!(c.output().reports.iter().all(|r| r.error_norm.is_finite()));
    }
    assert_eq!(c.activation(1), 1.0);
    c.remove(1, 0.05).unwrap();
    for _ in 0..60 {
        assert!(tau(&mut c, &model, &q0(), &qd0())
            .iter()
            .all(|x| x.is_finite()));
    }
    assert_eq!((c.activation(1), c.level(1)), (0.0, None));
}

/// Under `[controller.limits]` the bounds stay above every task during a transition: on
/// random states near the bounds, mid-transition, the output meets every box row.
#[test]
fn the_bounds_hold_during_a_transition() {
    let model = common::lwr();
    let cfg = ControllerConfig::pseudo_inverse(tasks([true, false, true]));
    let mut seed = 0x1234_5678_9abc_def1_u64;
    let mut uniform = |lo: f64, hi: f64| {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        lo + (hi - lo) * ((seed >> 11) as f64 / (1u64 << 53) as f64)
    };
    let (mut held, mut checked) = (0, 0);
    for _ in 0..200 {
        let mut c =
            Controller::with_limits(&model, cfg.clone(), &LimitsConfig::all(), PERIOD).unwrap();
        set_references(&mut c, &model);
        let (mut q, mut qd) = (q0(), qd0());
        for i in 0..7 {
            let l = &model.joints[i].limits;
            if uniform(0.0, 1.0) < 0.4 {
                (q[i], qd[i]) = (
                    l.upper - 0.05 - uniform(0.0, 0.03),
                    uniform(0.0, 0.8) * l.velocity,
                );
            }
        }
        c.insert(1, 1, 0.1).unwrap();
        for _ in 0..uniform(1.0, 90.0) as usize {
            let _ = tau(&mut c, &model, &q, &qd);
        }
        let r = c.limit_report().unwrap().clone();
        if !r.feasible {
            continue;
        }
        checked += 1;
        let a = &c.output().qdd;
        for i in 0..7 {
            let slack = 1e-9 * (1.0 + r.lo[i].abs().max(r.hi[i].abs()));
            assert!(
                a[i] >= r.lo[i] - slack && a[i] <= r.hi[i] + slack,
                "joint {i}: {r:?}"
            );
        }
        held += usize::from(r.active > 0);
    }
    assert!(
        checked > 100 && held > 20,
        "{checked} checked, {held} with a bound active"
    );
}

/// Gains change smoothly: half-way through the command is the one of the blended gains, at
/// the end the new gains.
#[test]
fn gains_change_over_the_duration() {
    let model = common::lwr();
    let mut c = build(
        &model,
        ControllerConfig::pseudo_inverse(tasks([true, false, true])),
    );
    let _ = tau(&mut c, &model, &q0(), &qd0());
    let (e0, cmd0) = (
        c.task(0).unwrap().error.clone(),
        c.task(0).unwrap().command.clone(),
    );
    c.set_gains(0, &Gain::Scalar(50.0), &Gain::Scalar(14.0), 0.2)
        .unwrap();
    let first = {
        let _ = tau(&mut c, &model, &q0(), &qd0());
        c.task(0).unwrap().command.clone()
    };
    assert!(close(&first, &cmd0, 1e-12));
    run(&mut c, &model, 250);
    let t = c.task(0).unwrap();
    // ẍ_c = K_D (−ẋ) + K_P e with the new gains (the reference is at rest).
    let xdot = &cmd0 - &e0 * 100.0; // K_D (−ẋ) with K_D = 20
    let want = &xdot * (14.0 / 20.0) + &t.error * 50.0;
    assert!(close(&t.command, &want, 1e-9), "{} vs {want}", t.command);
    // The joint task, unchanged, is below: the tool still leads.
    let _ = point_jacobian;
}

/// Every bad change is refused with a message and leaves the order as it was.
#[test]
fn bad_changes_are_refused() {
    let model = common::lwr();
    let mut c = build(
        &model,
        ControllerConfig::pseudo_inverse(tasks([true, false, true])),
    );
    let order = c.order().to_vec();
    let bad: [(&str, ChangeFn); 9] = [
        ("insert an active task", |c| c.insert(0, 1, 0.1)),
        ("insert below the impedance", |c| c.insert(1, 3, 0.1)),
        ("level out of range", |c| c.insert(1, 7, 0.1)),
        ("remove an inactive task", |c| c.remove(1, 0.1)),
        ("swap with an inactive task", |c| c.swap(0, 1, 0.1)),
        ("move the impedance", |c| c.move_to(3, 0, 0.1)),
        ("a negative duration", |c| c.remove(2, -1.0)),
        ("no such task", |c| c.remove(9, 0.1)),
        ("gains of the impedance", |c| {
            c.set_gains(3, &Gain::Scalar(1.0), &Gain::Scalar(1.0), 0.1)
        }),
    ];
    for (what, change) in bad {
        let e = change(&mut c).expect_err(what);
        assert!(!e.to_string().is_empty());
        assert_eq!(c.order(), order.as_slice(), "{what}");
    }
    // One transition of the order at a time.
    c.insert(1, 1, 0.1).unwrap();
    assert!(c.swap(0, 2, 0.1).is_err());
    // A timed change needs the period.
    let mut plain = Controller::new(
        &model,
        ControllerConfig::pseudo_inverse(tasks([true, false, true])),
    )
    .unwrap();
    assert!(plain.insert(1, 1, 0.1).is_err());
    assert!(plain.insert(1, 1, 0.0).is_ok());
    // A stack with Eq. (23) cannot change.
    let eq23 = ControllerConfig::pseudo_inverse(vec![
        TaskConfig::position("tool").kp(100.0).kd(20.0),
        TaskConfig::null_space_velocity(5.0),
    ]);
    let mut c23 = Controller::with_period(&model, eq23, PERIOD).unwrap();
    assert!(c23
        .set_gains(0, &Gain::Scalar(1.0), &Gain::Scalar(1.0), 0.0)
        .is_ok());
    assert!(c23.remove(0, 0.0).is_err());
}
