//! Our side of `scripts/bench_vs_peers.sh`, the twin of `tsid.cpp` and `mujoco.c`: times our
//! controller step on the states TSID's harness reads, and our engine step and whole step
//! on the scene MuJoCo's harness steps, call by call (wall-clock ns, `Instant`, as the C++
//! and C twins read `steady_clock` / `CLOCK_MONOTONIC`). Public library API only.
//!
//! Usage (the script builds and runs it):
//! - `vs_peers controller URDF TOOL_FRAME STATES PASSES`: kernels `free` (pose task on the
//!   tool, kp 100, kd 20, then the configuration task, kp 10, kd 2√10, as a strict second
//!   level, pseudo-inverse) on the `free` states, `position` (the same with a position task
//!   instead of the pose task) on the `free` states, `bounds` (the same with every bound of
//!   `[controller.limits]`: position with the 0.05-rad margin, velocity, torque, dt 1 ms) on
//!   the `free` states and `bounds_binding` on the `near` states; the references before each
//!   call (not timed): the tool pose at the state's target `t` and `t`. Prints per pass
//!   `<kernel> <ns> …`, once `active <kernel> <calls with a bound active> <calls>`,
//!   `mask <kernel> <0|1 per call>` (the same, call by call, in the order of the timed
//!   samples), `infeasible <kernel> <calls>` and `check gravity_<i> <g…>` (RNEA at q̇ = q̈ = 0, the
//!   first five `free` states, for the script's comparison with TSID's τ at rest). Fails if
//!   a τ is not finite or if our τ at rest (references at the state) is not gravity (1e-9).
//! - `vs_peers engine URDF TOOL_FRAME STEPS PASSES`: the arm at q0 = (0, π/2, 0, …) held by a
//!   computed-torque PD, the capsule of `ObstacleSpec::forearm` on a 1000 N/m coupling
//!   pressing 1 cm into the top of link 4 (as `benches/engine.rs`), 1000 steps to settle,
//!   then per pass STEPS steps: kernel `engine` (`apply_joint_torques` + `step`: 4 substeps
//!   of 0.25 ms) and kernel `whole` (`read_state`, the controller step of `free` with the
//!   pose and posture held at q0, `apply_joint_torques`, `step`, `contact_joint_torque` —
//!   read back, not fed to the controller: fed back one step late, it makes the contact
//!   chatter, a fifth of the steps without contact; the driver follows link 4, which
//!   yields, 1 cm below touch); `contacts <kernel> <min> <max>` (contacts after each step;
//!   fails if a step has none).

use std::f64::consts::FRAC_PI_2;
use std::hint::black_box;
use std::time::Instant;

use nalgebra::{DVector, Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use nullspace::control::*;
use nullspace::dynamics::*;
use nullspace::model::{LinkPoint, RobotModel};
use nullspace::sim::{EngineConfig, ObstacleMode, ObstacleSpec, SimWorld};

type Res<T> = Result<T, Box<dyn std::error::Error>>;

const USAGE: &str = "usage: vs_peers controller URDF TOOL_FRAME STATES PASSES | vs_peers engine URDF TOOL_FRAME STEPS PASSES";

/// One line of the states file: set, `q`, `q̇`, target `t`.
struct State {
    set: String,
    q: DVector<f64>,
    qd: DVector<f64>,
    t: DVector<f64>,
}

fn read_states(path: &str, n: usize) -> Res<Vec<State>> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{path}: {e}"))?;
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let mut w = line.split_whitespace();
        let Some(set) = w.next() else { continue };
        let x: Vec<f64> = w.map(str::parse).collect::<Result<_, _>>()?;
        if x.len() != 3 * n {
            return Err(format!(
                "{path}:{}: {} numbers, expected 3n = {}",
                i + 1,
                x.len(),
                3 * n
            )
            .into());
        }
        out.push(State {
            set: set.to_string(),
            q: DVector::from_column_slice(&x[..n]),
            qd: DVector::from_column_slice(&x[n..2 * n]),
            t: DVector::from_column_slice(&x[2 * n..]),
        });
    }
    Ok(out)
}

/// Pose task on `tool` (first level) and the whole configuration (second level).
fn pose_posture(tool: &str) -> ControllerConfig {
    let first = TaskKind::Pose {
        frame: tool.into(),
        offset: [0.0; 3],
        kp: Gain::Scalar(100.0),
        kd: Gain::Scalar(20.0),
    };
    above_posture(first)
}

/// Position task on `tool` (first level) and the whole configuration (second level).
fn position_posture(tool: &str) -> ControllerConfig {
    let first = TaskKind::Position {
        frame: tool.into(),
        offset: [0.0; 3],
        kp: Gain::Scalar(100.0),
        kd: Gain::Scalar(20.0),
    };
    above_posture(first)
}

/// `first`, then the configuration task (kp 10, kd 2√10) as a strict second level.
fn above_posture(first: TaskKind) -> ControllerConfig {
    let task = |kind| TaskConfig {
        active: true,
        name: String::new(),
        kind,
    };
    ControllerConfig {
        tasks: vec![
            task(first),
            task(TaskKind::Configuration {
                kp: Gain::Scalar(10.0),
                kd: Gain::Scalar(2.0 * 10f64.sqrt()),
            }),
        ],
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

/// The tool pose at `q` (the tip frame).
fn tool_pose(
    model: &RobotModel,
    data: &mut Data,
    q: &DVector<f64>,
) -> (Vector3<f64>, UnitQuaternion<f64>) {
    forward_kinematics(model, data, q);
    let r = nalgebra::Rotation3::from_matrix_unchecked(data.of_r[model.tip]);
    (
        data.of_p[model.tip],
        UnitQuaternion::from_rotation_matrix(&r),
    )
}

/// Sets the references of [`pose_posture`] (or [`position_posture`]) to the tool pose `pose`
/// (its position) and the posture `t`.
fn set_targets(
    c: &mut Controller,
    pose: &(Vector3<f64>, UnitQuaternion<f64>),
    t: &DVector<f64>,
) -> Res<()> {
    let first = match c.task_model(0).map(|m| m.m) {
        Some(3) => Reference::position(pose.0),
        _ => Reference::pose(pose.0, pose.1),
    };
    c.set_reference(0, first)?;
    c.set_reference(1, Reference::joints(t.as_slice()))?;
    Ok(())
}

fn controller(urdf: &str, tool: &str, states: &str, passes: usize) -> Res<()> {
    let model = RobotModel::from_urdf_file(urdf, tool)?;
    let n = model.nv();
    let states = read_states(states, n)?;
    let mut data = Data::new(&model);
    let poses: Vec<_> = states
        .iter()
        .map(|s| tool_pose(&model, &mut data, &s.t))
        .collect();
    let zero = DVector::zeros(n);

    // Checks: gravity for TSID's τ at rest, and ours at rest equals it.
    let mut check = Controller::new(&model, pose_posture(tool))?;
    for (k, s) in states
        .iter()
        .filter(|s| s.set == "free")
        .take(5)
        .enumerate()
    {
        let g = gravity_torque(&model, &mut data, &s.q).clone();
        let at = tool_pose(&model, &mut data, &s.q);
        set_targets(&mut check, &at, &s.q)?;
        let err = (&check.step(&model, &s.q, &zero, &zero)?.tau - &g).amax();
        if err.is_nan() || err > 1e-9 * g.amax().max(1.0) {
            return Err(format!("our τ at rest differs from gravity by {err:e}").into());
        }
        let values: Vec<String> = g.iter().map(|v| format!("{v:e}")).collect();
        println!("check gravity_{k} {}", values.join(" "));
    }

    let limits = LimitsConfig::all();
    let period = ControlPeriod::new(1e-3, 4)?;
    let mut kernels = [
        ("free", "free", Controller::new(&model, pose_posture(tool))?),
        (
            "position",
            "free",
            Controller::new(&model, position_posture(tool))?,
        ),
        (
            "bounds",
            "free",
            Controller::with_limits(&model, pose_posture(tool), &limits, period)?,
        ),
        (
            "bounds_binding",
            "near",
            Controller::with_limits(&model, pose_posture(tool), &limits, period)?,
        ),
    ];
    // Pass 0 is the warm-up; the activity counts are taken in it.
    for pass in 0..=passes {
        for (name, set, c) in kernels.iter_mut() {
            let mut line = String::from(*name);
            let (mut active, mut infeasible, mut calls) = (0, 0, 0);
            let mut mask = String::new();
            for (s, pose) in states.iter().zip(&poses).filter(|(s, _)| s.set == *set) {
                set_targets(c, pose, &s.t)?;
                let t0 = Instant::now();
                let out = c.step(&model, black_box(&s.q), black_box(&s.qd), &zero)?;
                let ns = t0.elapsed().as_nanos();
                black_box(out.tau[0]);
                if pass == 0 {
                    if !out.tau.iter().all(|x| x.is_finite()) {
                        return Err(format!("{name}: a non-finite τ").into());
                    }
                    calls += 1;
                    if let Some(r) = c.limit_report() {
                        let bound = r.active > 0 || r.scales.iter().any(|s| *s < 1.0);
                        active += usize::from(bound);
                        mask.push(if bound { '1' } else { '0' });
                        infeasible += usize::from(!r.feasible);
                    }
                } else {
                    line.push_str(&format!(" {ns}"));
                }
            }
            if pass == 0 {
                println!("active {name} {active} {calls}\ninfeasible {name} {infeasible}");
                if !mask.is_empty() {
                    println!("mask {name} {mask}");
                }
            } else {
                println!("{line}");
            }
        }
    }
    Ok(())
}

/// The engine's defaults, with `PEERS_CORIOLIS` (`implicit` | `explicit`, the scene files'
/// `[engine] coriolis`) when set.
fn engine_config() -> Res<EngineConfig> {
    let mut config = EngineConfig::default();
    if let Ok(v) = std::env::var("PEERS_CORIOLIS") {
        config.coriolis = toml::Value::String(v.clone())
            .try_into()
            .map_err(|_| format!("PEERS_CORIOLIS={v}: expected implicit or explicit"))?;
    }
    Ok(config)
}

/// The arm at `q0` with the forearm capsule pressing on link 4; returns the world and the
/// obstacle's driver pose 1 cm below touch.
fn press_world(
    model: &RobotModel,
    data: &mut Data,
    q0: &DVector<f64>,
    depth: f64,
) -> Res<(SimWorld, Isometry3<f64>)> {
    let mut sim = SimWorld::new(model, &engine_config()?)?;
    sim.set_state(q0, &DVector::zeros(q0.len()))?;
    forward_kinematics(model, data, q0);
    let top = point_position(
        data,
        &LinkPoint {
            body: 4,
            offset: Vector3::new(0.0, 0.0, 0.095),
        },
    ) + Vector3::new(0.0, 0.0, 0.065);
    let rot = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), FRAC_PI_2);
    let at = |dz| Isometry3::from_parts(Translation3::new(top.x, top.y - 0.15, top.z + dz), rot);
    let mode = ObstacleMode::Coupled(Default::default());
    sim.add_obstacle(ObstacleSpec::forearm(at(0.04), mode))?;
    Ok((sim, at(0.04 - depth)))
}

fn engine(urdf: &str, tool: &str, steps: usize, passes: usize) -> Res<()> {
    let model = RobotModel::from_urdf_file(urdf, tool)?;
    let n = model.nv();
    let mut data = Data::new(&model);
    let mut q0 = DVector::zeros(n);
    q0[1] = FRAC_PI_2;
    let (mut q, mut qd, mut tau_ext) = (q0.clone(), DVector::zeros(n), DVector::zeros(n));
    let zero = DVector::zeros(n);

    // Kernel `engine`: a computed-torque PD holds q0 (not timed), the engine step is.
    let (mut sim, pressed) = press_world(&model, &mut data, &q0, 0.01)?;
    let forearm = sim.obstacle_handle(0).ok_or("no forearm")?;
    let mut pd_step = |sim: &mut SimWorld, data: &mut Data, timed: bool| -> Res<u128> {
        sim.read_state(&mut q, &mut qd)?;
        crba(&model, data, &q);
        nonlinear_effects(&model, data, &q, &qd);
        let tau = &data.m * ((&q0 - &q) * 400.0 - &qd * 40.0) + &data.nle;
        sim.set_obstacle_driver(forearm, &pressed)?;
        let t0 = Instant::now();
        sim.apply_joint_torques(&tau)?;
        sim.step()?;
        let ns = t0.elapsed().as_nanos();
        Ok(if timed { ns } else { 0 })
    };
    for _ in 0..1000 {
        pd_step(&mut sim, &mut data, false)?;
    }
    let mut contacts = (usize::MAX, 0);
    for pass in 0..=passes {
        let mut line = String::from("engine");
        for _ in 0..steps {
            let ns = pd_step(&mut sim, &mut data, true)?;
            let k = sim.contacts().len();
            if k == 0 {
                return Err("engine: a step without contact on link 4".into());
            }
            contacts = (contacts.0.min(k), contacts.1.max(k));
            line.push_str(&format!(" {ns}"));
        }
        if pass > 0 {
            println!("{line}");
        }
    }
    println!("contacts engine {} {}", contacts.0, contacts.1);

    // Kernel `whole`: the Case II controller and the engine, τ_msr from the contacts.
    // Link 4 yields to the press (the posture is a PD in the pose task's null space), and
    // the driver follows it 1 cm below touch (not timed), so that the contact lasts.
    let (mut sim, _) = press_world(&model, &mut data, &q0, 0.01)?;
    let forearm = sim.obstacle_handle(0).ok_or("no forearm")?;
    let mut c = Controller::new(&model, pose_posture(tool))?;
    let pose = tool_pose(&model, &mut data, &q0);
    set_targets(&mut c, &pose, &q0)?;
    let rot = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), FRAC_PI_2);
    let mut whole = |sim: &mut SimWorld| -> Res<u128> {
        let top = sim.link_pose(4)? * Point3::new(0.0, 0.0, 0.095);
        let driver = Translation3::new(top.x, top.y - 0.15, top.z + 0.065 + 0.03);
        sim.set_obstacle_driver(forearm, &Isometry3::from_parts(driver, rot))?;
        let t0 = Instant::now();
        sim.read_state(&mut q, &mut qd)?;
        let out = c.step(&model, &q, &qd, &zero)?;
        sim.apply_joint_torques(&out.tau)?;
        sim.step()?;
        sim.contact_joint_torque(&mut tau_ext)?;
        Ok(t0.elapsed().as_nanos())
    };
    for _ in 0..1000 {
        whole(&mut sim)?;
    }
    let mut contacts = (usize::MAX, 0);
    for pass in 0..=passes {
        let mut line = String::from("whole");
        for _ in 0..steps {
            let ns = whole(&mut sim)?;
            let k = sim.contacts().len();
            if k == 0 {
                return Err("whole: a step without contact on link 4".into());
            }
            contacts = (contacts.0.min(k), contacts.1.max(k));
            line.push_str(&format!(" {ns}"));
        }
        if pass > 0 {
            println!("{line}");
        }
    }
    println!("contacts whole {} {}", contacts.0, contacts.1);
    Ok(())
}

fn main() -> Res<()> {
    // `cargo bench` appends `--bench`.
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| a != "--bench")
        .collect();
    match args.as_slice() {
        [m, u, t, s, p] if m == "controller" => controller(u, t, s, p.parse()?),
        [m, u, t, s, p] if m == "engine" => engine(u, t, s.parse()?, p.parse()?),
        // A plain `cargo bench` runs every bench without arguments: say how, fail nothing.
        [] => {
            eprintln!("{USAGE} (scripts/bench_vs_peers.sh runs it)");
            Ok(())
        }
        _ => Err(USAGE.into()),
    }
}
