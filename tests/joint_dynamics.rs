//! The URDF joint damping and Coulomb friction in the engine (`src/sim/joint_losses.rs`)
//! against their closed forms, and a robot with an industrial arm's `<dynamics>` and a light
//! wrist running a Case II-like scene.
//!
//! - a joint of inertia `I` and damping `d` alone: `q̇(t) = q̇₀ e^(−d t/I)` for `d·dt/I` from
//!   1e-3 to 100 (an explicit damping torque diverges above `d·h/I = 2`, `h` the substep);
//! - one damped joint in the LWR's chain, the others free: `q̇(t) = e^(−M⁻¹ D t) q̇₀`;
//! - Coulomb friction `f_c`: under a constant torque `τ` from rest the joint holds for
//!   `|τ| < f_c` and slides at `q̈ = (τ − f_c)/I` above it (with damping:
//!   `q̇ = (τ − f_c)/d · (1 − e^(−d t/I))`); a sliding joint left alone stops at
//!   `t = I q̇₀/f_c` and stays (to the friction constraint's regularization: Rapier's joint
//!   softness lets a held joint creep at nm/s).
//!
//! And the controller's compensation of those losses (`src/control/joint_losses.rs`): a
//! damped, rubbing joint tracks a trajectory as the same joint without `<dynamics>` does;
//! the damped arm's scene keeps the tool within the issue's 1e-4 m (2.84e-5 m). The friction
//! rows of a chain are coupled through `M⁻¹`: torques below every joint's friction hold the
//! whole arm (the engine sweeps the rows to convergence, vendor patch 0006). The momentum
//! observer's model has the same losses: no external torque reported on the damped arm.

mod common;

use std::sync::atomic::AtomicBool;

use common::{lwr, repo};
use nalgebra::{DVector, Vector3};
use nullspace::control::{ControlPeriod, Controller, ControllerConfig, Reference, TaskConfig};
use nullspace::dynamics::{crba, gravity_torque, Data};
use nullspace::estimation::MomentumObserver;
use nullspace::model::RobotModel;
use nullspace::scene::{run, NoSink, Scene};
use nullspace::sim::{damping_diagonal, EngineConfig, SimWorld, DAMPING_SERIES_BELOW};

/// One revolute joint about the vertical axis (gravity has no moment about it) carrying a
/// body of inertia `inertia` about the axis, centre of mass on the axis, with `<dynamics>`.
fn one_joint(inertia: f64, damping: f64, friction: f64) -> RobotModel {
    let urdf = format!(
        r#"<?xml version="1.0"?>
<robot name="one">
  <link name="base"/>
  <link name="wheel">
    <inertial><origin xyz="0 0 0"/><mass value="1.0"/>
      <inertia ixx="{inertia}" ixy="0" ixz="0" iyy="{inertia}" iyz="0" izz="{inertia}"/>
    </inertial>
  </link>
  <joint name="spin" type="continuous">
    <parent link="base"/><child link="wheel"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
    <limit effort="1000" velocity="1000"/>
    <dynamics damping="{damping}" friction="{friction}"/>
  </joint>
</robot>"#
    );
    RobotModel::from_urdf_str(&urdf, "wheel", "one.urdf").expect("one-joint URDF loads")
}

fn engine(dt: f64) -> EngineConfig {
    EngineConfig {
        dt,
        joint_limits: false,
        ..EngineConfig::default()
    }
}

/// Steps `sim` under the constant torque `tau` and returns `q̇` after each step.
fn velocities(sim: &mut SimWorld, tau: f64, steps: usize) -> Vec<(f64, f64)> {
    let (mut q, mut qd) = (DVector::zeros(1), DVector::zeros(1));
    let tau = DVector::from_element(1, tau);
    (0..steps)
        .map(|_| {
            sim.apply_joint_torques(&tau).unwrap();
            sim.step().unwrap();
            sim.read_state(&mut q, &mut qd).unwrap();
            (q[0], qd[0])
        })
        .collect()
}

/// The exact one-DoF substep `e^(−x) q̇ + (1 − e^(−x)) f/d`, `x = h d/I`.
fn exact_substep(i: f64, d: f64, h: f64, qd: f64, f: f64) -> f64 {
    let e = (-h * d / i).exp();
    e * qd + (1.0 - e) * f / d
}

#[test]
fn the_implicit_substep_with_the_damping_diagonal_is_the_exponential_one() {
    let (i, h) = (1.3e-4, 2.5e-4);
    for x in [1e-8, 1e-5, 9.9e-5, 1e-4, 1e-3, 0.1, 1.0, 10.0, 100.0, 700.0] {
        let d = x * i / h;
        let c = damping_diagonal(i, d, h);
        assert!(c >= 0.0, "x = {x}: c = {c}");
        for (qd, f) in [(1.0, 0.0), (-0.3, 0.02), (0.0, -5.0)] {
            // Rapier's substep: (I + c) (q̇⁺ − q̇) = h (f − d q̇).
            let next = qd + h * (f - d * qd) / (i + c);
            let want = exact_substep(i, d, h, qd, f);
            let scale = qd.abs().max((f / d).abs());
            assert!(
                (next - want).abs() <= 1e-9 * scale,
                "x = {x}, qd = {qd}, f = {f}: {next} vs {want}"
            );
        }
    }
    // The series below DAMPING_SERIES_BELOW meets the closed form above it.
    let d = DAMPING_SERIES_BELOW * i / h;
    let (below, at) = (
        damping_diagonal(i, d * (1.0 - 1e-9), h),
        damping_diagonal(i, d, h),
    );
    assert!((below - at).abs() <= 1e-6 * at, "{below} vs {at}");
    assert_eq!(damping_diagonal(i, 0.0, h), 0.0);
}

#[test]
fn a_damped_joint_decays_exponentially_at_any_stiffness() {
    let (inertia, dt, qd0) = (1.3e-4, 1e-3, 1.0);
    for ratio in [1e-3, 1e-2, 0.1, 0.5, 1.0, 2.0, 5.0, 10.0, 100.0] {
        let d = ratio * inertia / dt;
        let model = one_joint(inertia, d, 0.0);
        let mut sim = SimWorld::new(&model, &engine(dt)).unwrap();
        sim.set_state(&DVector::zeros(1), &DVector::from_element(1, qd0))
            .unwrap();
        // Ten time constants, at least 20 steps, at most 20000.
        let steps = ((10.0 / ratio).ceil() as usize).clamp(20, 20_000);
        let run = velocities(&mut sim, 0.0, steps);
        let worst = run
            .iter()
            .enumerate()
            .map(|(k, &(_, qd))| {
                let t = (k + 1) as f64 * dt;
                (qd - qd0 * (-d * t / inertia).exp()).abs() / qd0
            })
            .fold(0.0, f64::max);
        println!("d·dt/I = {ratio:e}: worst |q̇/q̇₀ − e^(−d t/I)| = {worst:.2e} over {steps} steps");
        // The issue asks for 1 %; the substep is the exact exponential (round-off).
        assert!(worst < 1e-9, "d·dt/I = {ratio}: {worst}");
        // The kinetic energy ½ I q̇² decays as e^(−2 d t/I), never grows.
        assert!(run.windows(2).all(|w| w[1].1.abs() <= w[0].1.abs()));
    }
}

#[test]
fn a_damped_joint_under_torque_reaches_its_terminal_speed() {
    // q̇(t) = τ/d (1 − e^(−d t/I)) from rest, for a mild and a stiff damping.
    let (inertia, dt, tau) = (1.3e-4, 1e-3, 0.02);
    for ratio in [0.1, 100.0] {
        let d = ratio * inertia / dt;
        let mut sim = SimWorld::new(&one_joint(inertia, d, 0.0), &engine(dt)).unwrap();
        let run = velocities(&mut sim, tau, 200);
        for (k, &(_, qd)) in run.iter().enumerate() {
            let t = (k + 1) as f64 * dt;
            let want = tau / d * (1.0 - (-d * t / inertia).exp());
            assert!(
                (qd - want).abs() < 1e-3 * tau / d,
                "d·dt/I = {ratio}, t = {t}: {qd} vs {want}"
            );
        }
    }
}

#[test]
fn one_damped_joint_of_a_chain_follows_the_matrix_exponential() {
    // Joint 7 of the LWR (I ≈ 7e-5 about its axis) with damping 2, every other joint free,
    // no gravity, a small start speed (Coriolis terms ∝ q̇² negligible, M(q) constant):
    // q̇(t) = e^(−A t) q̇₀, A = M⁻¹ D rank one: e^(−A t) = 1 − (1 − e^(−λt))/λ · A, λ = d (M⁻¹)₇₇.
    let mut model = lwr();
    let (k, d) = (6, 2.0);
    model.joints[k].dynamics.damping = d;
    let n = model.nv();
    let q0 = DVector::from_vec(vec![0.3, 0.5, -0.2, -1.2, 0.4, 0.8, 0.1]);
    let mut qd0 = DVector::zeros(n);
    qd0[k] = 1e-3;
    qd0[3] = -5e-4;
    let config = EngineConfig {
        gravity: Vector3::zeros(),
        ..engine(1e-3)
    };
    let mut sim = SimWorld::new(&model, &config).unwrap();
    sim.set_state(&q0, &qd0).unwrap();
    let mut data = Data::new(&model);
    let m_inv = crba(&model, &mut data, &q0).clone().try_inverse().unwrap();
    let lambda = d * m_inv[(k, k)];
    let a_qd0 = m_inv.column(k) * (d * qd0[k]);
    let (mut q, mut qd) = (DVector::zeros(n), DVector::zeros(n));
    let zero = DVector::zeros(n);
    let mut worst: f64 = 0.0;
    for step in 1..=20 {
        sim.apply_joint_torques(&zero).unwrap();
        sim.step().unwrap();
        sim.read_state(&mut q, &mut qd).unwrap();
        let t = step as f64 * 1e-3;
        let want = &qd0 - &a_qd0 * ((1.0 - (-lambda * t).exp()) / lambda);
        worst = worst.max((&qd - &want).amax() / qd0.amax());
    }
    println!(
        "λ·dt = {:.1}: worst |q̇ − e^(−At) q̇₀| / |q̇₀| = {worst:.2e}",
        lambda * 1e-3
    );
    assert!(
        lambda * 1e-3 > 10.0,
        "a stiff damping: λ dt = {}",
        lambda * 1e-3
    );
    assert!(worst < 0.01, "{worst}");
}

#[test]
fn a_joint_with_friction_holds_below_it_and_slides_above_it() {
    let (inertia, dt, fc) = (0.01, 1e-3, 1.0);
    let model = one_joint(inertia, 0.0, fc);
    for tau in [0.0, 0.5, -0.99, 0.999] {
        let mut sim = SimWorld::new(&model, &engine(dt)).unwrap();
        let run = velocities(&mut sim, tau, 1000);
        let (q, qd) = run[999];
        println!("τ = {tau}: after 1 s q = {q:.1e} rad, q̇ = {qd:.1e} rad/s");
        // The constraint's regularization (Rapier's joint softness, 1 MHz) lets it creep at
        // a few nm/s: 5e-9 rad/s at τ = f_c/2.
        assert!(
            q.abs() < 1e-7 && qd.abs() < 1e-7,
            "τ = {tau}: q {q}, q̇ {qd}"
        );
    }
    // Above f_c: q̈ = (τ − f_c)/I against exactly f_c.
    for tau in [1.5, -3.0, 1.01] {
        let mut sim = SimWorld::new(&model, &engine(dt)).unwrap();
        let run = velocities(&mut sim, tau, 1000);
        let acc = (tau - fc * f64::signum(tau)) / inertia;
        for (k, &(_, qd)) in run.iter().enumerate() {
            let t = (k + 1) as f64 * dt;
            assert!(
                (qd - acc * t).abs() <= 1e-9 * acc.abs().max(1.0),
                "τ = {tau}, t = {t}: q̇ {qd} vs {}",
                acc * t
            );
        }
        println!("τ = {tau}: q̈ = {:.6} rad/s² (expected {acc})", run[999].1);
    }
}

#[test]
fn friction_and_damping_together_slide_to_their_terminal_speed() {
    // I q̈ = τ − f_c − d q̇: q̇ = (τ − f_c)/d (1 − e^(−d t/I)), stiff damping included.
    let (inertia, dt, fc, tau) = (1.3e-4, 1e-3, 0.5, 0.8);
    for ratio in [0.2, 50.0] {
        let d = ratio * inertia / dt;
        let mut sim = SimWorld::new(&one_joint(inertia, d, fc), &engine(dt)).unwrap();
        let run = velocities(&mut sim, tau, 300);
        for (k, &(_, qd)) in run.iter().enumerate() {
            let t = (k + 1) as f64 * dt;
            let want = (tau - fc) / d * (1.0 - (-d * t / inertia).exp());
            assert!(
                (qd - want).abs() < 1e-3 * (tau - fc) / d,
                "d·dt/I = {ratio}, t = {t}: {qd} vs {want}"
            );
        }
    }
}

#[test]
fn a_sliding_joint_with_friction_stops_and_stays() {
    // Left alone at q̇₀ = 2 rad/s: q̈ = −f_c/I until t = I q̇₀/f_c = 20 ms, then rest.
    let (inertia, dt, fc, qd0) = (0.01, 1e-3, 1.0, 2.0);
    let mut sim = SimWorld::new(&one_joint(inertia, 0.0, fc), &engine(dt)).unwrap();
    sim.set_state(&DVector::zeros(1), &DVector::from_element(1, qd0))
        .unwrap();
    let run = velocities(&mut sim, 0.0, 500);
    for (k, &(_, qd)) in run.iter().enumerate() {
        let t = (k + 1) as f64 * dt;
        let want = (qd0 - fc / inertia * t).max(0.0);
        assert!((qd - want).abs() < 1e-7, "t = {t}: q̇ {qd} vs {want}");
    }
    let stop = run[499].0;
    assert!(
        (stop - qd0 * qd0 * inertia / (2.0 * fc)).abs() < qd0 * dt,
        "{stop}"
    );
    let creep = (run[499].0 - run[30].0).abs();
    println!("stopped at {stop} rad, then moved {creep:.1e} rad in 0.47 s");
    assert!(creep < 1e-8, "no creep after the stop: {creep}");
}

/// The damped arm's scene start (`tests/fixtures/damped_arm_avoid.toml`): `q₂ = 0`, so the
/// axes of joints 1 and 3 are collinear and their friction rows nearly dependent.
fn damped_arm_start() -> (RobotModel, DVector<f64>) {
    let model = RobotModel::from_urdf_file(repo("tests/fixtures/damped_arm.urdf"), "tool")
        .expect("damped arm loads");
    let half_pi = std::f64::consts::FRAC_PI_2;
    let q0 = DVector::from_vec(vec![
        1.1707963267948966,
        0.0,
        0.4,
        -half_pi,
        0.0,
        half_pi,
        2.0943951023931953,
    ]);
    (model, q0)
}

/// The largest `|q − q0|` (rad) and `|q̇|` (rad/s) of the damped arm over `steps` steps from
/// rest at `q0` under `g(q) + extra` (the gravity torque at each step's start).
fn held_drift(
    model: &RobotModel,
    q0: &DVector<f64>,
    extra: &DVector<f64>,
    steps: usize,
) -> (f64, f64) {
    let mut sim = SimWorld::new(model, &EngineConfig::default()).unwrap();
    let n = model.nv();
    sim.set_state(q0, &DVector::zeros(n)).unwrap();
    let (mut q, mut qd) = (q0.clone(), DVector::zeros(n));
    let mut data = Data::new(model);
    let (mut dq, mut dqd): (f64, f64) = (0.0, 0.0);
    for _ in 0..steps {
        gravity_torque(model, &mut data, &q);
        sim.apply_joint_torques(&(&data.g + extra)).unwrap();
        sim.step().unwrap();
        sim.read_state(&mut q, &mut qd).unwrap();
        dq = dq.max((&q - q0).amax());
        dqd = dqd.max(qd.amax());
    }
    (dq, dqd)
}

#[test]
fn torques_below_every_joints_friction_hold_the_whole_arm() {
    // Coulomb friction is a coupled problem on a chain: the rows of joints 1 and 3 (collinear
    // axes at q₂ = 0) act on each other through M⁻¹. Under g(q) plus torques below f_c on the
    // rubbing joints (none on the wrist, which has no friction) the exact solution is rest:
    // every friction impulse cancels its joint's torque. One projected Gauss–Seidel sweep per
    // pass (Rapier's release) leaves the coupled rows unconverged (`(M⁻¹)₁₃/√((M⁻¹)₁₁(M⁻¹)₃₃)`
    // = −0.98 here: a sweep reduces the error by only ≈ 0.97) and the arm drifts, 1.4e-3 rad
    // and 1.4e-3 rad/s within 1 s; with the rows swept to convergence (vendor patch 0006) it
    // holds to the rows' softness (6e-9 rad, 6e-9 rad/s; g alone: 5e-16).
    let (model, q0) = damped_arm_start();
    let mut data = Data::new(&model);
    let m_inv = crba(&model, &mut data, &q0).clone().try_inverse().unwrap();
    let coupling = m_inv[(0, 2)] / (m_inv[(0, 0)] * m_inv[(2, 2)]).sqrt();
    println!("rows 1 and 3: (M⁻¹)₁₃ / √((M⁻¹)₁₁ (M⁻¹)₃₃) = {coupling:.4}");
    let (base_q, base_qd) = held_drift(&model, &q0, &DVector::zeros(7), 1000);
    let extra = DVector::from_vec(vec![0.9, 0.0, -0.9, 0.5, 0.0, 0.0, 0.0]);
    let (dq, dqd) = held_drift(&model, &q0, &extra, 1000);
    println!(
        "held 1 s: g only |Δq| {base_q:.2e} rad, |q̇| {base_qd:.2e} rad/s; g + sub-friction \
         torques |Δq| {dq:.2e} rad, |q̇| {dqd:.2e} rad/s"
    );
    assert!(dq < 1e-6 && dqd < 1e-6, "drift {dq} rad, {dqd} rad/s");
}

/// The largest `|r|` (N·m) of a momentum observer (gain 50/s) on `model` after the first
/// 0.1 s, the damped arm run in the engine from rest at `q0` for 2 s under `g(q) + extra(t)`.
fn observed_residual(
    engine_model: &RobotModel,
    observer_model: &RobotModel,
    q0: &DVector<f64>,
    extra: &dyn Fn(f64) -> DVector<f64>,
) -> f64 {
    let n = engine_model.nv();
    let mut sim = SimWorld::new(engine_model, &EngineConfig::default()).unwrap();
    sim.set_state(q0, &DVector::zeros(n)).unwrap();
    let mut obs = MomentumObserver::new(observer_model, DVector::from_element(n, 50.0));
    let (mut q, mut qd) = (q0.clone(), DVector::zeros(n));
    obs.reset(observer_model, &q, &qd).unwrap();
    let mut data = Data::new(engine_model);
    let mut worst: f64 = 0.0;
    for step in 0..2000 {
        let t = step as f64 * 1e-3;
        gravity_torque(engine_model, &mut data, &q);
        let tau = &data.g + extra(t);
        sim.apply_joint_torques(&tau).unwrap();
        sim.step().unwrap();
        sim.read_state(&mut q, &mut qd).unwrap();
        let r = obs.update(observer_model, &q, &qd, &tau, 1e-3).unwrap();
        if t >= 0.1 {
            worst = worst.max(r.amax());
        }
    }
    worst
}

#[test]
fn the_observer_reports_no_external_torque_on_the_damped_arm() {
    // The momentum observer's model has the URDF's damping and friction: on the damped arm
    // without contact its estimate stays near 0, held (sub-friction torques) and moving
    // (torques above the friction, reversing: the joints slide, stop and turn). Without
    // the losses in its model it reports them (about f_c = 1 N·m) as external torque.
    let (model, q0) = damped_arm_start();
    let mut lossless = model.clone();
    for j in &mut lossless.joints {
        j.dynamics = Default::default();
    }
    let held = |_: f64| DVector::from_vec(vec![0.9, 0.0, -0.9, 0.5, 0.0, 0.0, 0.0]);
    let moving = |t: f64| {
        let s = (std::f64::consts::TAU * t).sin();
        let c = (std::f64::consts::TAU * 1.5 * t).cos();
        DVector::from_vec(vec![
            3.0 * s,
            4.0 * c,
            -2.0 * s,
            2.5 * c,
            0.02 * s,
            0.02 * c,
            0.01 * s,
        ])
    };
    for (name, extra) in [
        ("held", &held as &dyn Fn(f64) -> DVector<f64>),
        ("moving", &moving),
    ] {
        let with = observed_residual(&model, &model, &q0, extra);
        let without = observed_residual(&model, &lossless, &q0, extra);
        println!("{name}: max |r| {with:.3e} N·m (losses in the model), {without:.3e} (without)");
        assert!(with < 0.05, "{name}: |r| {with}");
        assert!(
            without > 0.5,
            "{name}: the losses are visible without them: {without}"
        );
    }
}

#[test]
fn the_damped_arm_runs_the_avoidance_scene_with_its_losses_compensated() {
    // With the damping as an explicit torque (main 32bfbf0) this scene diverged at 7 ms;
    // with the losses in the engine but not in the controller the tool was 4.85e-2 m off.
    let scene = Scene::load(&repo("tests/fixtures/damped_arm_avoid.toml"), &[]).unwrap();
    let joints = &scene.model.joints;
    assert_eq!(joints[0].dynamics.damping, 10.0);
    assert_eq!(joints[0].dynamics.friction, 1.0);
    assert_eq!(joints[6].dynamics.damping, 2.0);
    let out = run(&scene, None, &mut NoSink, &AtomicBool::new(false)).unwrap();
    assert!(out.stopped.is_none(), "{:?}", out.stopped);
    let s = &out.summary;
    println!(
        "damped_arm_avoid: {} s, tool error max {:.3e} m, task errors max {:?}",
        s.sim_time, s.ee_err_max, s.task_err_max
    );
    assert!(s.sim_time > 9.99, "10 s run: {}", s.sim_time);
    // The issue's 1e-4 m: 2.84e-5 m (1.84e-4 m with Rapier's unconverged friction rows,
    // `torques_below_every_joints_friction_hold_the_whole_arm`; the arm without `<dynamics>`:
    // 1.58e-5 m).
    assert!(s.ee_err_max <= 1e-4, "tool error {}", s.ee_err_max);
    let last = out.trace.row(out.trace.len() - 1);
    for j in 1..=7 {
        for c in [format!("q{j}"), format!("qd{j}")] {
            let i = out.trace.column_index(&c).unwrap();
            assert!(last[i].is_finite(), "{c} = {}", last[i]);
        }
    }
}

#[test]
fn the_damped_arm_without_compensation_is_centimetres_off() {
    // The switch: `compensate_joint_losses = false` leaves the losses to the tool task's PD.
    let off = ["controller.compensate_joint_losses=false".to_string()];
    let scene = Scene::load(&repo("tests/fixtures/damped_arm_avoid.toml"), &off).unwrap();
    let out = run(&scene, Some(5.0), &mut NoSink, &AtomicBool::new(false)).unwrap();
    assert!(out.stopped.is_none(), "{:?}", out.stopped);
    println!(
        "without compensation: tool error max {:.3e} m",
        out.summary.ee_err_max
    );
    assert!(out.summary.ee_err_max > 1e-2, "{}", out.summary.ee_err_max);
}

/// The joint of [`one_joint`] driven by a controller (a `configuration` PD task, `kp`, `kd`)
/// along `q_d = A sin(ω t)`, `q̇_d`, `q̈_d` for `steps` steps of `dt` (4 substeps); `(q, q̇)`
/// after each step.
fn tracked(
    model: &RobotModel,
    compensate: bool,
    (kp, kd): (f64, f64),
    steps: usize,
) -> Vec<(f64, f64)> {
    let (dt, amplitude, omega) = (1e-3, 0.5, 3.0);
    let config = ControllerConfig::pseudo_inverse(vec![TaskConfig::configuration().kp(kp).kd(kd)])
        .compensate_joint_losses(compensate);
    let period = ControlPeriod::new(dt, 4).unwrap();
    let mut c = Controller::with_period(model, config, period).unwrap();
    let mut sim = SimWorld::new(model, &engine(dt)).unwrap();
    let (mut q, mut qd) = (
        DVector::zeros(1),
        DVector::from_element(1, amplitude * omega),
    );
    sim.set_state(&q, &qd).unwrap();
    let zero = DVector::zeros(1);
    (0..steps)
        .map(|k| {
            let t = k as f64 * dt;
            let (s, co) = (omega * t).sin_cos();
            let (qd_, vd, ad) = (
                [amplitude * s],
                [amplitude * omega * co],
                [-amplitude * omega * omega * s],
            );
            let r = Reference::Joints {
                q: &qd_,
                v: Some(&vd),
                a: Some(&ad),
            };
            c.set_reference(0, r).unwrap();
            let tau = c.step(model, &q, &qd, &zero).unwrap().tau.clone();
            sim.apply_joint_torques(&tau).unwrap();
            sim.step().unwrap();
            sim.read_state(&mut q, &mut qd).unwrap();
            (q[0], qd[0])
        })
        .collect()
}

#[test]
fn a_compensated_joint_tracks_as_the_same_joint_without_losses() {
    // A light joint with strong damping (Δt d/I = 15 per period: the velocity forgets itself
    // within a period), a heavier one with damping and Coulomb friction, one with friction
    // only, along a sine through reversals. Feed-forward only (q̈_c = q̈_d, the same in every
    // run): the compensation gives each period's end velocity of the lossless joint, to
    // round-off (one torque per period cannot also give its position: inside the period the
    // damped velocity is an exponential, not the lossless ramp, so q drifts by O(Δt² q̈) per
    // period). With the PD: q follows the lossless joint's.
    let steps = 2000;
    for (inertia, d, fc) in [(1.3e-4, 2.0, 0.0), (0.05, 10.0, 1.0), (0.05, 0.0, 1.0)] {
        let lossy = one_joint(inertia, d, fc);
        let lossless = one_joint(inertia, 0.0, 0.0);
        let gap = |a: &[(f64, f64)], b: &[(f64, f64)], pick: fn(&(f64, f64)) -> f64| {
            a.iter()
                .zip(b)
                .map(|(x, y)| (pick(x) - pick(y)).abs())
                .fold(0.0, f64::max)
        };
        let ff = (0.0, 0.0);
        let free = tracked(&lossless, true, ff, steps);
        let (on, off) = (
            tracked(&lossy, true, ff, steps),
            tracked(&lossy, false, ff, steps),
        );
        let (v_on, v_off) = (gap(&on, &free, |x| x.1), gap(&off, &free, |x| x.1));
        let q_ff = gap(&on, &free, |x| x.0);
        let pd = (100.0, 20.0);
        let free = tracked(&lossless, true, pd, steps);
        let (on, off) = (
            tracked(&lossy, true, pd, steps),
            tracked(&lossy, false, pd, steps),
        );
        let (q_on, q_off) = (gap(&on, &free, |x| x.0), gap(&off, &free, |x| x.0));
        println!(
            "I = {inertia}, d = {d}, f_c = {fc}: feed-forward max |q̇ − q̇_lossless| {v_on:.2e} \
             rad/s compensated, {v_off:.2e} not (|q − q_lossless| {q_ff:.2e} rad); with the PD \
             max |q − q_lossless| {q_on:.2e} rad compensated, {q_off:.2e} not"
        );
        assert!(v_on < 1e-6, "feed-forward velocity: {v_on}");
        assert!(v_off > 1e-2, "without: {v_off}");
        assert!(
            q_on < 1e-3 && q_on < 0.1 * q_off,
            "with the PD: {q_on} vs {q_off}"
        );
    }
}

#[test]
fn the_damping_update_adds_no_allocation_to_the_step() {
    // Rapier's step allocates internally (its constraint buffers, docs/engine.md); the
    // damped arm's step, with the per-step update of its damping diagonals, no more than the
    // same arm's without <dynamics>, both held against gravity.
    let damped = RobotModel::from_urdf_file(repo("tests/fixtures/damped_arm.urdf"), "tool")
        .expect("damped arm loads");
    let mut plain_arm = damped.clone();
    for j in &mut plain_arm.joints {
        j.dynamics = Default::default();
    }
    let count = |model: &RobotModel| {
        let mut sim = SimWorld::new(model, &EngineConfig::default()).unwrap();
        let q = DVector::from_element(7, 0.3);
        sim.set_state(&q, &DVector::from_element(7, 0.01)).unwrap();
        let mut data = Data::new(model);
        gravity_torque(model, &mut data, &q);
        sim.apply_joint_torques(&data.g).unwrap();
        for _ in 0..3 {
            sim.step().unwrap();
        }
        common::alloc::allocations(|| sim.step().unwrap())
    };
    let (plain, with_losses) = (count(&plain_arm), count(&damped));
    println!(
        "one step allocated {plain} (without <dynamics>) and {with_losses} (damped arm) times"
    );
    assert!(with_losses <= plain, "{with_losses} > {plain}");
}
