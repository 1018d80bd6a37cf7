//! Speed and separation monitoring (issue 34, `[speed_separation]`): on
//! `scenes/ssm_approach.toml` and on random approaches (speeds up to `v_h`, directions
//! around the robot) the separation is at least `S_p` at every step where the references
//! move (`ssm_scale > 0`); the references keep their path (only its timing changes); the tool
//! tracks it about as well as without the scaling; the scaling adds no torque step above 1 N·m; no
//! allocation in the step; bad input gives one-line errors naming the file and field.

#[allow(clippy::approx_constant)] // tests/common/mod.rs writes ±3.14 (not our file)
mod common;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::atomic::AtomicBool;

use common::alloc::allocations;
use common::{repo, Rng};
use nalgebra::{DVector, Isometry3, UnitQuaternion, Vector3};
use nullspace::model::RobotModel;
use nullspace::record::{EventKind, Trace};
use nullspace::scene::{run, NoSink, RunOptions, RunOutcome, Runner, Scene};
use nullspace::sim::{
    EngineConfig, ObstacleApproach, ObstacleMode, ObstaclePart, ObstacleSpec, Proximity,
    Separation, SimWorld,
};

fn load(path: &Path, overrides: &[&str]) -> Scene {
    let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    Scene::load(path, &o).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn run_scene(scene: &Scene) -> RunOutcome {
    let out = run(scene, None, &mut NoSink, &AtomicBool::new(false)).expect("runs");
    assert!(out.stopped.is_none(), "{:?}", out.stopped);
    out
}

fn col(trace: &Trace, name: &str) -> Vec<f64> {
    trace
        .column(name)
        .unwrap_or_else(|| panic!("no column {name}"))
}

/// The steps where the references move and the separation is below `S_p` (t, margin).
fn violations(trace: &Trace) -> Vec<(f64, f64)> {
    let (t, d, p, s) = (
        col(trace, "t"),
        col(trace, "ssm_separation"),
        col(trace, "ssm_protective"),
        col(trace, "ssm_scale"),
    );
    (0..t.len())
        .filter(|&i| s[i] > 0.0 && d[i] < p[i])
        .map(|i| (t[i], d[i] - p[i]))
        .collect()
}

/// The largest change of an applied torque between two steps (N·m).
fn torque_step(trace: &Trace) -> f64 {
    let mut worst = 0.0_f64;
    for j in 1..=7 {
        let tau = col(trace, &format!("tau{j}"));
        for w in tau.windows(2) {
            worst = worst.max((w[1] - w[0]).abs());
        }
    }
    worst
}

fn scene_path(name: &str) -> PathBuf {
    repo(&format!("scenes/{name}.toml"))
}

/// The scene: separation ≥ S_p whenever the references move; the references slow down
/// (full speed at first, some step below 1), stop (an event, time stopped), resume when the
/// person leaves (an event, full speed at the end); the summary's lines.
#[test]
fn the_approach_stops_before_the_protective_distance_and_resumes() {
    let scene = load(&scene_path("ssm_approach"), &[]);
    let out = run_scene(&scene);
    let trace = &out.trace;
    assert_eq!(violations(trace), vec![], "moving inside S_p");
    let s = col(trace, "ssm_scale");
    let d = col(trace, "ssm_separation");
    assert_eq!(s[0], 1.0, "full speed with the person 2.5 m away");
    assert_eq!(
        *s.last().unwrap(),
        1.0,
        "full speed once the person has left"
    );
    assert!(
        s.iter().any(|&x| x > 0.0 && x < 0.9),
        "it never slowed down"
    );
    let min_d = d.iter().cloned().fold(f64::INFINITY, f64::min);
    // The twin that keeps its speed comes within 0.3 m of the person; this one stops farther.
    let free = run_scene(&load(
        &scene_path("ssm_approach_nossm"),
        &["recording.clearance=0.66"],
    ));
    let free_d = col(&free.trace, "dist_person");
    let free_min = free_d.iter().cloned().fold(f64::INFINITY, f64::min);
    assert!(
        (free_min - 0.3).abs() < 0.01,
        "the person stands {free_min} m away"
    );
    assert!(min_d > free_min + 0.1, "{min_d} vs {free_min}");
    let kinds = |text: &str| {
        trace
            .events
            .iter()
            .filter(|e| e.kind == EventKind::SpeedSeparation && e.text.starts_with(text))
            .count()
    };
    assert!(kinds("ssm: stopped") >= 1 && kinds("ssm: resumed") >= 1);
    assert_eq!(kinds("ssm: stopped"), kinds("ssm: resumed"));
    let f = out.summary.speed_separation.clone().expect("figures");
    assert!(f.time_stopped > 2.0, "stopped {} s", f.time_stopped);
    assert!(f.min_margin_moving >= 0.0, "{f:?}");
    assert_eq!(f.stops, kinds("ssm: stopped"));
    let table = nullspace::record::summary_table(std::slice::from_ref(&out.summary));
    assert!(table.contains("ssm time stopped") && table.contains("ssm smallest margin"));
}

/// The tool's reference stays on its line (to 1e-9 m) and covers the same stretch; before
/// the person comes near, it is the unscaled reference.
#[test]
fn the_reference_keeps_its_path() {
    let (from, to) = (
        Vector3::new(0.0, -0.39, 0.61),
        Vector3::new(0.085, -0.085, 0.597),
    );
    let ssm = run_scene(&load(&scene_path("ssm_approach"), &[])).trace;
    let free = run_scene(&load(&scene_path("ssm_approach_nossm"), &[])).trace;
    let (u, len) = ((to - from).normalize(), (to - from).norm());
    let along = |tr: &Trace| {
        let (x, y, z) = (col(tr, "ee_xd"), col(tr, "ee_yd"), col(tr, "ee_zd"));
        let mut worst = 0.0_f64;
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for i in 0..x.len() {
            let p = Vector3::new(x[i], y[i], z[i]) - from;
            let s = p.dot(&u);
            worst = worst.max((p - u * s).norm());
            (lo, hi) = (lo.min(s), hi.max(s));
        }
        (worst, lo, hi)
    };
    let (off, lo, hi) = along(&ssm);
    assert!(off < 1e-9, "the reference leaves its line by {off} m");
    assert!(
        lo > -1e-9 && hi < len + 1e-9 && hi > len - 1e-6,
        "{lo}..{hi} of {len}"
    );
    let (off_free, ..) = along(&free);
    assert!(off_free < 1e-9);
    let (t, xs, xf) = (col(&ssm, "t"), col(&ssm, "ee_xd"), col(&free, "ee_xd"));
    let s = col(&ssm, "ssm_scale");
    let first_slow = s.iter().position(|&v| v < 1.0).unwrap();
    assert!(t[first_slow] > 3.0, "slowed at {} s", t[first_slow]);
    for i in 0..first_slow {
        assert!((xs[i] - xf[i]).abs() < 1e-9, "t = {}", t[i]);
    }
}

/// The tool tracks its reference about as well as without the scaling (max error within
/// 20 %),
/// and the scaling adds no torque step above 1 N·m.
#[test]
fn tracking_and_torque_steps_are_those_of_the_unscaled_run() {
    let ssm = run_scene(&load(&scene_path("ssm_approach"), &[]));
    let free = run_scene(&load(&scene_path("ssm_approach_nossm"), &[]));
    let (e_ssm, e_free) = (ssm.summary.ee_err_max, free.summary.ee_err_max);
    eprintln!("tool error max: {e_ssm:.3e} m with, {e_free:.3e} m without");
    assert!(e_ssm <= 1.2 * e_free, "{e_ssm} vs {e_free}");
    let (j_ssm, j_free) = (torque_step(&ssm.trace), torque_step(&free.trace));
    eprintln!("largest torque step: {j_ssm:.4} N·m with, {j_free:.4} N·m without");
    assert!(j_ssm <= 1.0, "a torque step of {j_ssm} N·m");
}

/// Random approaches: a person (torso or forearm) walks from 3 m away towards a random
/// point near the robot from a random direction, at a random peak speed up to v_h = 1.6 m/s,
/// stands, leaves; the separation is at least S_p whenever the references move.
#[test]
fn random_approaches_never_move_inside_the_protective_distance() {
    let mut rng = Rng(34);
    let base = std::fs::read_to_string(scene_path("ssm_approach")).unwrap();
    let dir = common::scratch("speed_separation");
    let mut stops = 0;
    for k in 0..8 {
        let heading = rng.range(-0.6, 3.8); // from the robot's front, sides and back (not its base)
        let speed = rng.range(0.3, 1.6);
        let (start_t, stand) = (rng.range(0.5, 2.5), rng.range(0.5, 2.0));
        let target = Vector3::new(
            rng.range(-0.2, 0.2),
            rng.range(-0.5, 0.2),
            rng.range(0.3, 0.9),
        );
        let reach = rng.range(0.35, 0.6);
        let u = Vector3::new(heading.cos(), heading.sin(), 0.0);
        let (near, far) = (target + u * reach, target + u * 3.0);
        let walk = std::f64::consts::PI * (far - near).norm() / (2.0 * speed);
        let (t1, t2) = (start_t + walk, start_t + walk + stand);
        let body = if k % 2 == 0 { "torso" } else { "forearm" };
        let key = |t: f64, p: Vector3<f64>| {
            format!(
                "  {{ t = {t:.4}, position = [{:.4}, {:.4}, {:.4}] }},\n",
                p.x, p.y, p.z
            )
        };
        let path = format!(
            "path = [\n{}{}{}{}{}]",
            key(0.0, far),
            key(start_t, far),
            key(t1, near),
            key(t2, near),
            key(t2 + walk, far)
        );
        let start = base.find("path = [").unwrap();
        let end = start + base[start..].find("]\n\n").unwrap() + 1;
        let mut text = base.clone();
        text.replace_range(start..end, &path);
        let text = text
            .replace("body = \"torso\"", &format!("body = \"{body}\""))
            .replace(
                "duration = 16.0",
                &format!("duration = {:.3}", t2 + walk + 1.0),
            )
            .replace(
                "urdf = \"../robots/lwr4.urdf\"",
                &format!(
                    "urdf = {:?}",
                    repo("robots/lwr4.urdf").display().to_string()
                ),
            );
        let file = dir.join(format!("approach_{k}.toml"));
        std::fs::write(&file, text).unwrap();
        let out = run_scene(&load(&file, &[]));
        let bad = violations(&out.trace);
        assert!(
            bad.is_empty(),
            "approach {k} ({body}, heading {heading:.2} rad, {speed:.2} m/s): {} steps inside S_p, first {:?}",
            bad.len(),
            bad.first()
        );
        stops += out.summary.speed_separation.unwrap().stops;
    }
    assert!(stops > 0, "no approach came close enough to stop the robot");
}

/// The scaling allocates nothing: 400 steps of the approach (3.9 s to 4.3 s, the references
/// slowing) allocate as many times with `[speed_separation]` as without; and the run's own
/// stages allocate nothing either: what is left are Rapier's 6 a step inside
/// `SimWorld::step` (3 in its island solver's set-up, 3 growing the list of modified bodies
/// it takes each step; `callgrind --tree=caller`, docs/safety.md).
#[test]
fn the_scaling_allocates_nothing() {
    let mut counts = Vec::new();
    for name in ["ssm_approach_nossm", "ssm_approach"] {
        let scene = load(&scene_path(name), &[]);
        let options = RunOptions { keep_trace: false };
        let mut runner = Runner::with_options(&scene, None, options).unwrap();
        while runner.time() < 3.9 {
            runner.step(&mut NoSink).unwrap();
        }
        let mut allocs = 0;
        for _ in 0..400 {
            allocs += allocations(|| runner.step(&mut NoSink).unwrap());
        }
        counts.push(allocs);
    }
    eprintln!(
        "allocations in 400 steps: {} without, {} with",
        counts[0], counts[1]
    );
    assert_eq!(counts[1], counts[0], "the scaling allocates");
    assert!(
        counts[0] <= 6 * 400,
        "{} allocations in 400 steps",
        counts[0]
    );
}

/// `scene check FILE` exit code and stderr.
fn check(file: &Path) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_scene"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .arg("check")
        .arg(file)
        .output()
        .expect("scene runs");
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    (out.status.code().unwrap_or(-1), err)
}

/// Negative times or speeds, a zero stopping time, an unknown obstacle, an empty list:
/// exit code 1 and one line naming the file and the field.
#[test]
fn bad_sections_are_one_line_errors() {
    let base = std::fs::read_to_string(scene_path("ssm_approach"))
        .unwrap()
        .replace(
            "urdf = \"../robots/lwr4.urdf\"",
            &format!(
                "urdf = {:?}",
                repo("robots/lwr4.urdf").display().to_string()
            ),
        );
    let dir = common::scratch("speed_separation_bad");
    let cases = [
        (
            "human_speed = 1.6 ",
            "human_speed = -1.6 ",
            "speed_separation.human_speed",
        ),
        (
            "reaction_time = 0.1 ",
            "reaction_time = -0.1 ",
            "speed_separation.reaction_time",
        ),
        (
            "stopping_time = 0.3 ",
            "stopping_time = -0.3 ",
            "speed_separation.stopping_time",
        ),
        (
            "stopping_time = 0.3 ",
            "stopping_time = 0.0 ",
            "speed_separation.stopping_time",
        ),
        (
            "intrusion = 0.0 ",
            "intrusion = -0.01 ",
            "speed_separation.intrusion",
        ),
        (
            "uncertainty = 0.02 ",
            "uncertainty = -0.02 ",
            "speed_separation.uncertainty",
        ),
        (
            "obstacles = [\"person\"]",
            "obstacles = [\"persn\"]",
            "speed_separation.obstacles[0]",
        ),
        (
            "obstacles = [\"person\"]",
            "obstacles = []",
            "speed_separation.obstacles",
        ),
        ("intrusion = 0.0 ", "intrusoin = 0.0 ", "speed_separation"),
    ];
    for (i, (from, to, field)) in cases.iter().enumerate() {
        assert!(base.contains(from), "{from}");
        let file = dir.join(format!("bad_{i}.toml"));
        std::fs::write(&file, base.replacen(from, to, 1)).unwrap();
        let (code, err) = check(&file);
        assert_eq!(code, 1, "{to}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{to}: {err}");
        assert!(!err.contains("panicked"), "{err}");
        assert!(
            err.contains(&file.display().to_string()) && err.contains(field),
            "{to}: {err}"
        );
    }
}

/// The brute force of [`Separation`]: every pair's exact query ([`Proximity`]), per obstacle
/// the smallest distance and the largest speed towards it, and the largest closest-point
/// speed.
fn every_pair(sim: &SimWorld, prox: &Proximity) -> (ObstacleApproach, f64) {
    let mut a = ObstacleApproach {
        distance: f64::INFINITY,
        towards: 0.0,
    };
    let mut fastest: f64 = 0.0;
    for p in prox.pairs() {
        let h = sim.body_handle(p.body).unwrap();
        let at = rapier3d_f64::math::Vector::new(p.link_point.x, p.link_point.y, p.link_point.z);
        let v = sim.physics().bodies[h].velocity_at_point(at);
        let v = Vector3::new(v.x, v.y, v.z);
        a.distance = a.distance.min(p.distance);
        a.towards = a.towards.max((-p.normal.dot(&v)).max(0.0));
        fastest = fastest.max(v.norm());
    }
    (a, fastest)
}

/// [`Separation`] skips the exact query of a pair with a box or cylinder whose bounds show it
/// cannot change the figures, and finds a segment's closest point to a cylinder by the root
/// of the distance's slope (`slope_search.rs`): its figures are within 1e-12 m and 1e-6 m/s
/// of querying every pair with [`Proximity`]'s golden-section search (an independent method),
/// and bit for bit those when it takes the avoidance's shared queries, over random states
/// and velocities of the LWR (its wrist's cylinders; random, then braking) against a torso,
/// a box and a ball at random places; and it does skip.
#[test]
fn the_separation_figures_are_those_of_querying_every_pair() {
    let model = RobotModel::from_urdf_file(repo("robots/lwr4.urdf"), "tool").unwrap();
    let mut rng = Rng(3434);
    let links: Vec<usize> = (1..=7).collect();
    let (mut queried, mut moving) = (0, 0);
    let mut worst = [0.0_f64; 2];
    for k in 0..60 {
        let mut sim = SimWorld::new(&model, &EngineConfig::default()).unwrap();
        let part = match k % 3 {
            0 => ObstaclePart::capsule("torso", 0.15, 0.2),
            1 => ObstaclePart::cuboid("box", 0.1, 0.2, 0.05),
            _ => ObstaclePart::sphere("ball", 0.1),
        };
        let at = Vector3::new(
            rng.range(-1.0, 1.0),
            rng.range(-1.0, 1.0),
            rng.range(0.0, 1.2),
        );
        let rot =
            UnitQuaternion::from_euler_angles(rng.range(-3.0, 3.0), rng.range(-1.5, 1.5), 0.0);
        let spec = ObstacleSpec::new("obstacle", ObstacleMode::Virtual)
            .part(part)
            .pose(Isometry3::from_parts(at.into(), rot));
        let h = sim.add_obstacle(spec).unwrap();
        let pairs: Vec<_> = links.iter().map(|&b| (b, h)).collect();
        let mut prox = Proximity::new(&sim, &pairs).unwrap();
        let mut own = Separation::new(&sim, &links, &[h]).unwrap();
        let mut shared = Separation::new(&sim, &links, &[h]).unwrap();
        shared.share(&prox);
        let mut fastest: f64 = 0.0;
        let mut q = DVector::from_fn(7, |_, _| rng.range(-2.0, 2.0));
        let qd0 = DVector::from_fn(7, |_, _| rng.range(-1.5, 1.5));
        for j in 0..30 {
            // Random velocities, then a motion braking to rest (as the scale stops it).
            let qd = if j < 10 {
                DVector::from_fn(7, |_, _| rng.range(-1.5, 1.5))
            } else {
                &qd0 * (1.0 - j as f64 / 30.0)
            };
            q += &qd * 0.02;
            sim.set_state(&q, &qd).unwrap();
            // One engine step: the link bodies take the velocities of the state.
            sim.apply_joint_torques(&DVector::zeros(7)).unwrap();
            sim.step().unwrap();
            prox.update(&sim).unwrap();
            own.update(&sim, None).unwrap();
            shared.update(&sim, Some(&prox)).unwrap();
            let (want, v) = every_pair(&sim, &prox);
            fastest = fastest.max(v);
            assert_eq!(shared.approach()[0], want, "case {k}");
            assert_eq!(shared.speed_bound(), fastest, "case {k}");
            let got = own.approach()[0];
            // The golden-section search compares distances, flat at the minimum: it finds the
            // closest point only to about √(ε d / d″) of the segment (1e-8, and far less
            // where the segment runs nearly along a cylinder's side, d″ small), the speeds
            // to 1e-9 and beyond; the slope's root to about ε / d″.
            for (what, a, b, tol, w) in [
                ("distance", got.distance, want.distance, 1e-12, 0),
                ("towards", got.towards, want.towards, 1e-6, 1),
                ("v̄", own.speed_bound(), fastest, 1e-6, 1),
            ] {
                assert!((a - b).abs() <= tol, "case {k} step {j}: {what} {a} vs {b}");
                worst[w] = worst[w].max((a - b).abs());
            }
            assert_eq!(shared.queried(), 0);
            queried += own.queried();
            moving += usize::from(v > 0.0);
        }
    }
    // Link 7's pair (its two cylinders) against the torso and the ball, every link's
    // against the box: some are settled by their bounds (receding and slower than before).
    assert!(queried < 7 * 60 * 30, "nothing skipped");
    assert!(moving > 0, "the links never moved");
    eprintln!(
        "queried {queried} of {} pairs; largest difference from the brute force: \
         distance {:e} m, speeds {:e} m/s",
        7 * 60 * 30,
        worst[0],
        worst[1]
    );
}
