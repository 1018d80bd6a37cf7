//! One engine step of the LWR: `sim/engine_step_arm_1substep`, `sim/engine_step_arm_4substeps`
//! (the arm alone, gravity-compensated), `sim/engine_step_damped_arm_4substeps` (the same on
//! `tests/fixtures/damped_arm.urdf`: URDF damping and friction in the solver), and `sim/engine_step_case2` (default settings, a
//! coupled forearm pressing on link 4 with engine-resolved contact, contacts and τ_ext read
//! back: the Case II engine scene's per-step engine work), and `sim/engine_step_case2_soft`
//! (the same with the forearm and hand as 25 N/mm soft tissue, issue 18).
//!
//! `sim/engine_step_panda_press`: the same engine work on the Panda, its collision meshes
//! as convex hulls, a forearm pressing on its elbow, contact points recomputed after 0.1 mm
//! as in `scenes/panda_press.toml` (issue 17: at most 1.5× the LWR's);
//! `sim/engine_step_panda_press_recycle_5mm` with the default 5 mm.
//!
//! `sim/full_step_case2`: one step of the run loop ([`Runner::step`], what `scene run` loops
//! over) on `scenes/case2_engine_msr.toml` while the forearm presses on link 4: references,
//! controller, engine, contact read-back, trace row, events and the 3-D snapshot every 10th
//! step into a Rerun file recording, as `scene run --save` does (the recording's file write
//! happens once, at the end of a run, and is not part of a step).
//! `sim/full_step_case2_sensing`: the same step on `scenes/case2_engine_msr_real.toml` with a
//! 1-step torque delay and a ±2 % model error (the cost of imperfect sensing and model).

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::{DVector, Isometry3, Translation3, UnitQuaternion, Vector3};
use nullspace::dynamics::*;
use nullspace::model::{LinkPoint, RobotModel};
use nullspace::record::{RecordTarget, Recorder};
use nullspace::scene::{
    recorded_obstacles, run_spec, KeyframePath, RecordSink, RunOptions, Runner, Scene,
};
use nullspace::sim::*;
use std::path::Path;
use std::time::{Duration, Instant};

fn lwr() -> RobotModel {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/robots/lwr4.urdf");
    RobotModel::from_urdf_file(path, "tool").expect("LWR URDF loads")
}

fn arm_world(model: &RobotModel, substeps: usize, q0: &DVector<f64>) -> SimWorld {
    let cfg = EngineConfig {
        substeps,
        ..EngineConfig::default()
    };
    let mut sim = SimWorld::new(model, &cfg).expect("world");
    sim.set_state(q0, &DVector::zeros(q0.len())).expect("state");
    sim
}

/// The joint state and `τ_ext` read back by [`press_step`] (n each).
struct PressState {
    q: DVector<f64>,
    qd: DVector<f64>,
    tau_ext: DVector<f64>,
}

impl PressState {
    fn new(q0: &DVector<f64>) -> Self {
        let n = q0.len();
        Self {
            q: q0.clone(),
            qd: DVector::zeros(n),
            tau_ext: DVector::zeros(n),
        }
    }
}

/// One control and engine step of a press bench: computed torque holding `q0`, the
/// obstacle `o` driven to `pressed`, the step, `τ_ext` from the contacts.
fn press_step(
    model: &RobotModel,
    sim: &mut SimWorld,
    data: &mut Data,
    st: &mut PressState,
    q0: &DVector<f64>,
    o: ObstacleHandle,
    pressed: &Isometry3<f64>,
) {
    sim.read_state(&mut st.q, &mut st.qd).expect("read");
    crba(model, data, &st.q);
    nonlinear_effects(model, data, &st.q, &st.qd);
    let tau = &data.m * ((q0 - &st.q) * 400.0 - &st.qd * 40.0) + &data.nle;
    sim.set_obstacle_driver(o, pressed).expect("driver");
    sim.apply_joint_torques(&tau).expect("tau");
    sim.step().expect("step");
    sim.contact_joint_torque(&mut st.tau_ext).expect("tau_ext");
}

/// Adds a coupled forearm and hand at `touching` (rigid, or soft with `compliance`) to `sim`
/// and runs 1000 [`press_step`]s with its driver at `pressed`: the obstacle's handle and the
/// state, pressing.
fn press_on(
    model: &RobotModel,
    sim: &mut SimWorld,
    data: &mut Data,
    q0: &DVector<f64>,
    (touching, compliance): (Isometry3<f64>, Option<Compliance>),
    pressed: &Isometry3<f64>,
) -> (ObstacleHandle, PressState) {
    let mode = ObstacleMode::Coupled(Coupling::default());
    let mut spec = ObstacleSpec::forearm_and_hand(touching, mode);
    spec.compliance = compliance;
    let o = sim.add_obstacle(spec).expect("obstacle");
    let mut st = PressState::new(q0);
    for _ in 0..1000 {
        press_step(model, sim, data, &mut st, q0, o, pressed);
    }
    (o, st)
}

fn bench(c: &mut Criterion) {
    let model = lwr();
    let mut data = Data::new(&model);
    let q0 = DVector::from_vec(vec![
        0.0,
        std::f64::consts::FRAC_PI_2,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
    ]);
    gravity_torque(&model, &mut data, &q0);
    let g = data.g.clone();
    let mut g_group = c.benchmark_group("sim");
    for (name, substeps) in [
        ("engine_step_arm_1substep", 1),
        ("engine_step_arm_4substeps", 4),
    ] {
        let mut sim = arm_world(&model, substeps, &q0);
        g_group.bench_function(name, |b| {
            b.iter(|| {
                sim.apply_joint_torques(&g).expect("tau");
                sim.step().expect("step");
            })
        });
    }
    // The same on the damped test arm (URDF damping on every joint, friction on 1-4): the
    // per-step cost of the joints' implicit damping and friction constraints.
    let damped_path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/damped_arm.urdf"
    );
    let damped = RobotModel::from_urdf_file(damped_path, "tool").expect("damped arm loads");
    let mut damped_data = Data::new(&damped);
    gravity_torque(&damped, &mut damped_data, &q0);
    let damped_g = damped_data.g.clone();
    let mut sim = arm_world(&damped, 4, &q0);
    g_group.bench_function("engine_step_damped_arm_4substeps", |b| {
        b.iter(|| {
            sim.apply_joint_torques(&damped_g).expect("tau");
            sim.step().expect("step");
        })
    });

    // Case II, engine contact: the forearm lies across link 4 and its driver is 1 cm lower;
    // rigid (Rapier's contact) and soft (a 25 N/mm penalty force, issue 18) in the same run.
    forward_kinematics(&model, &mut data, &q0);
    let top = point_position(
        &data,
        &LinkPoint {
            body: 4,
            offset: Vector3::new(0.0, 0.0, 0.095),
        },
    ) + Vector3::new(0.0, 0.0, 0.065);
    let rot = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2);
    let touching = Isometry3::from_parts(Translation3::new(top.x, top.y - 0.15, top.z + 0.04), rot);
    let pressed = Isometry3::from_parts(Translation3::new(top.x, top.y - 0.15, top.z + 0.03), rot);
    let soft = Compliance::new(25_000.0, 200.0);
    for (name, compliance) in [
        ("engine_step_case2", None),
        ("engine_step_case2_soft", Some(soft)),
    ] {
        let mut sim = arm_world(&model, EngineConfig::default().substeps, &q0);
        let obstacle = (touching, compliance);
        let (o, mut st) = press_on(&model, &mut sim, &mut data, &q0, obstacle, &pressed);
        assert!(
            !sim.contacts().is_empty(),
            "the forearm does not touch link 4"
        );
        g_group.bench_function(name, |b| {
            b.iter(|| press_step(&model, &mut sim, &mut data, &mut st, &q0, o, &pressed))
        });
    }
    g_group.finish();
}

/// `sim/engine_step_panda_press`: the Panda (collision meshes as convex hulls) at its ready
/// pose, a coupled forearm pressing on its elbow 1 cm below touch, the same per-step engine
/// work as `sim/engine_step_case2` on the LWR's primitive colliders.
fn panda_press(c: &mut Criterion) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/panda");
    let urdf = dir.join("example-robot-data/robots/panda_description/urdf/panda.urdf");
    let paths = nullspace::model::MeshPaths::new(urdf.parent().expect("dir")).package_dir(&dir);
    let model = RobotModel::from_urdf_file_with_meshes(&urdf, "panda_hand_tcp", &paths)
        .expect("Panda loads");
    let mut data = Data::new(&model);
    let q0 = DVector::from_vec(vec![0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]);
    // As in scenes/panda_press.toml: the capsule across the elbow, touching at z = 0.775.
    let rot = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), -std::f64::consts::FRAC_PI_2);
    let touching = Isometry3::from_parts(Translation3::new(-0.165, 0.15, 0.775), rot);
    let pressed = Isometry3::from_parts(Translation3::new(-0.165, 0.15, 0.765), rot);
    let mut g = c.benchmark_group("sim");
    // The scene's contact points recomputed after 0.1 mm (docs/engine.md), and the default.
    for (name, recycle) in [
        ("engine_step_panda_press", 1e-4),
        (
            "engine_step_panda_press_recycle_5mm",
            CONTACT_RECYCLE_DISTANCE,
        ),
    ] {
        let cfg = EngineConfig {
            contact_recycle_distance: recycle,
            ..EngineConfig::default()
        };
        let mut sim = SimWorld::new(&model, &cfg).expect("world");
        sim.set_state(&q0, &DVector::zeros(7)).expect("state");
        let (o, mut st) = press_on(&model, &mut sim, &mut data, &q0, (touching, None), &pressed);
        assert!(
            !sim.contacts().is_empty(),
            "the forearm does not touch the elbow"
        );
        g.bench_function(name, |b| {
            b.iter(|| press_step(&model, &mut sim, &mut data, &mut st, &q0, o, &pressed))
        });
    }
    g.finish();
}

/// Simulated length of the bench's run (s): the forearm stays pressed after 12.5 s.
const FULL_DURATION: f64 = 120.0;
/// Where the timed steps start (s): the forearm presses on link 4.
const FULL_START: f64 = 13.0;

/// The Case II engine scene, with the forearm held pressed from its key at 12.5 s on.
fn case2_pressed() -> Scene {
    pressed("case2_engine_msr", &[])
}

/// Scene `name` with `overrides`, the forearm held pressed from its key at 12.5 s on.
fn pressed(name: &str, overrides: &[String]) -> Scene {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("scenes/{name}.toml"));
    let mut scene = Scene::load(&path, overrides).expect("scene loads");
    let keys: Vec<_> = scene.file.obstacles[0]
        .path
        .iter()
        .take_while(|k| k.t <= 12.5)
        .cloned()
        .collect();
    scene.paths[0] = KeyframePath::new(&keys, "bench", "path").expect("path");
    scene
}

/// A run of `scene` recorded to a file, advanced to [`FULL_START`].
fn pressed_run<'s>(
    scene: &'s Scene,
    recorder: &Recorder,
    prefix: &str,
) -> (Runner<'s>, RecordSink) {
    let obstacles = recorded_obstacles(scene);
    let spec = run_spec(scene, prefix, &obstacles, FULL_DURATION);
    // As `scene run --save` does: the rows streamed to the recording, no trace kept.
    let steps = (FULL_DURATION / scene.file.engine.dt).round() as usize;
    let mut sink = RecordSink::new(recorder.run(&spec).expect("recording").streaming(steps));
    let options = RunOptions { keep_trace: false };
    let mut runner = Runner::with_options(scene, Some(FULL_DURATION), options).expect("runner");
    while runner.time() < FULL_START {
        runner.step(&mut sink).expect("step");
    }
    assert!(
        !runner.sim().contacts().is_empty(),
        "the forearm does not touch the arm at {FULL_START} s"
    );
    (runner, sink)
}

fn full_step(c: &mut Criterion) {
    let mut g = c.benchmark_group("sim");
    full_step_of(&mut g, "full_step_case2", &case2_pressed());
    // The same step with every imperfection of issue 21 on: `[sensing]` of
    // case2_engine_msr_real.toml (noise, quantization, low-pass, 2-step delay) plus a torque
    // delay and a model error (±2 %: with ±10 % and the ideal sensor the null space drifts
    // and the forearm never touches the arm, docs/robustness.md; the step's cost does not
    // depend on the size of the error).
    let overrides = [
        "sensing.tau_delay=1".to_string(),
        "robot.model_error={ percent = 2.0, seed = 1 }".to_string(),
    ];
    let real = pressed("case2_engine_msr_real", &overrides);
    full_step_of(&mut g, "full_step_case2_sensing", &real);
    g.finish();
}

/// Times [`Runner::step`] of `scene` (pressed, recorded to a file) as bench `name`.
fn full_step_of(
    g: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    name: &str,
    scene: &Scene,
) {
    let rrd = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("{name}.rrd"));
    let recorder = Recorder::new(RecordTarget::File(rrd), "nullspace/bench").expect("recorder");
    let mut runs = 0;
    // Set up on the first timing (untimed): a bench the filter leaves out runs no step.
    let mut run: Option<(Runner<'_>, RecordSink)> = None;
    g.bench_function(name, |b| {
        b.iter_custom(|iters| {
            // A fresh run (untimed) when this one would run out of steps.
            let spent = run
                .as_ref()
                .is_none_or(|(r, _)| r.total_steps() - r.steps_taken() < iters as usize);
            if spent {
                run = Some(pressed_run(scene, &recorder, &format!("run{runs}")));
                runs += 1;
            }
            let Some((runner, sink)) = run.as_mut() else {
                return Duration::ZERO;
            };
            let t0 = Instant::now();
            for _ in 0..iters {
                runner.step(sink).expect("step");
            }
            let dt: Duration = t0.elapsed();
            dt
        })
    });
}

criterion_group!(benches, bench, panda_press, full_step);
criterion_main!(benches);
