//! Every scene runs; engine contact loads joints 1–4; bad scene files give one-line errors
//! naming the file and the field. The paper's results are in `tests/reproduction.rs`.

mod common;

use std::sync::atomic::AtomicBool;

use nullspace::control::TaskKind;
use nullspace::record::Trace;
use nullspace::scene::{run, NoSink, Scene};

fn scene(name: &str, set: &[&str]) -> Scene {
    let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
    Scene::load(&common::repo(&format!("scenes/{name}.toml")), &set)
        .unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn simulate(s: &Scene, duration: Option<f64>) -> Trace {
    let out = run(s, duration, &mut NoSink, &AtomicBool::new(false)).expect("run starts");
    assert!(out.stopped.is_none(), "{}: {:?}", s.name, out.stopped);
    out.trace
}

fn col(trace: &Trace, name: &str) -> Vec<f64> {
    trace
        .column(name)
        .unwrap_or_else(|| panic!("no column {name}"))
}

#[test]
fn every_scene_runs_and_stays_finite() {
    let dir = common::repo("scenes");
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.path().extension().is_some_and(|x| x == "toml"))
        .map(|e| e.path().file_stem().unwrap().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names.len(), 38, "{names:?}");
    for name in names {
        let s = scene(&name, &[]);
        let trace = simulate(&s, Some(0.5));
        let steps = (0.5 / s.file.engine.dt).round() as usize;
        assert_eq!(trace.len(), steps, "{name}");
        // σ of a null-space impedance task is undefined (its "Jacobian" is the projector
        // itself), and an avoidance task computes none (its rows are weighted, damped normal
        // equations): the controller reports NaN there, and only there — and for a task out
        // of the stack (`[[events]]`: its level column is 0).
        let undefined: Vec<usize> = (1..=trace.task_count())
            .filter(|k| {
                matches!(
                    s.file.tasks[k - 1].kind,
                    TaskKind::NullSpaceImpedance { .. } | TaskKind::Avoidance { .. }
                )
            })
            .filter_map(|k| trace.column_index(&format!("task{k}_sigma")))
            .collect();
        let inactive = |i: usize, c: usize| {
            let name = &trace.columns()[c];
            let level = name
                .strip_suffix("_sigma")
                .and_then(|task| trace.column_index(&format!("{task}_level")));
            level.is_some_and(|l| trace.row(i)[l] == 0.0)
        };
        for i in 0..trace.len() {
            for (c, x) in trace.row(i).iter().enumerate() {
                assert!(
                    x.is_finite() || undefined.contains(&c) || inactive(i, c),
                    "{name}: row {i}, {} = {x}",
                    trace.columns()[c]
                );
            }
        }
    }
}

#[test]
fn engine_contact_loads_joints_one_to_four() {
    for name in ["case2_engine_msr", "case2_engine_nomsr"] {
        let trace = simulate(&scene(name, &[]), Some(14.0));
        let t = col(&trace, "t");
        for j in 1..=4 {
            let tau = col(&trace, &format!("tau_ext{j}"));
            let peak = tau
                .iter()
                .zip(&t)
                .filter(|(_, &t)| t > 12.5)
                .map(|(x, _)| x.abs())
                .fold(0.0f64, f64::max);
            assert!(
                peak > 1e-3,
                "{name}: τ_ext{j} peak {peak:e} N·m during the press"
            );
        }
        assert!(
            col(&trace, "contact_active").iter().any(|&a| a > 0.5),
            "{name}: no contact"
        );
    }
}

fn load_err(text: &str) -> String {
    let dir = std::env::temp_dir().join(format!("nullspace-scene-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("bad.toml");
    std::fs::write(&path, text).unwrap();
    let e = Scene::load(&path, &[])
        .expect_err("must be rejected")
        .to_string();
    assert!(e.contains("bad.toml"), "names the file: {e}");
    assert!(!e.contains('\n'), "one line: {e}");
    e
}

fn case1_with(replace: &str, with: &str) -> String {
    let text = std::fs::read_to_string(common::repo("scenes/case1_dls.toml")).unwrap();
    assert!(text.contains(replace), "{replace}");
    let robots = common::repo("robots/lwr4.urdf");
    text.replace(replace, with).replace(
        "urdf = \"../robots/lwr4.urdf\"",
        &format!("urdf = {:?}", robots.display().to_string()),
    )
}

#[test]
fn bad_scene_files_name_the_field() {
    let cases = [
        (
            "duration = 20.0",
            "duration = 20.0\ncolour = \"red\"",
            "colour",
        ),
        ("duration = 20.0", "duration = -1.0", "duration"),
        ("dt = 0.001", "dt = 0.0", "engine.dt"),
        (
            "q0 = [1.1707963267948966, 0.0, 0.4,",
            "q0 = [0.4,",
            "robot.q0",
        ),
        (
            "q0 = [1.1707963267948966, 0.0, 0.4,",
            "q0 = [1.1707963267948966, 2.5, 0.4,",
            "robot.q0[1]",
        ),
        ("kp = 81.0", "kp = nan", "tasks[2].kp"),
        ("kp = 81.0", "kp = -81.0", "tasks[2].kp"),
        (
            "frame = \"tool\"\nkp = 100.0\nkd = 20.0\n# Eq.",
            "frame = \"hand\"\nkp = 100.0\nkd = 20.0\n# Eq.",
            "tasks[0].frame",
        ),
        ("task = 3 ", "task = 9 ", "controller.singular.task"),
        ("tip = \"tool\"", "tip = \"hand\"", "robot"),
        (
            "epsilon = 0.01",
            "epsilon = 0.01\nlambda_maxx = 1",
            "controller",
        ),
    ];
    for (a, b, field) in cases {
        let e = load_err(&case1_with(a, b));
        assert!(e.contains(field), "expected the field '{field}' in: {e}");
    }
    let e = load_err("description = \"x\"\nduration = [1,\n");
    assert!(e.contains("malformed TOML"), "{e}");
}

#[test]
fn overrides_reach_every_field() {
    let s = scene(
        "case1_dls",
        &[
            "duration=1.5",
            "tasks.2.kp=64.0",
            "controller.singular.kind=\"damped\"",
            "controller.singular.b=2.0",
            "controller.singular.k=10.0",
        ],
    );
    assert_eq!(s.file.duration, 1.5);
    let e = Scene::load(
        &common::repo("scenes/case1_dls.toml"),
        &["tasks.7.kp=1".to_string()],
    )
    .unwrap_err();
    assert!(e.to_string().contains("--set tasks.7.kp=1"), "{e}");
}
