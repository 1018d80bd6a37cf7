//! The `scene` command as a user runs it: list, run (CSV, recording read back with Rerun's
//! own reader), compare, and one-line errors with a non-zero exit code.

mod common;

use std::path::Path;

use common::scene;

fn tmp(name: &str) -> std::path::PathBuf {
    common::scratch("scene_cli").join(name)
}

fn read_back(file: &Path) -> serde_json::Value {
    common::read_rrd(file)
}

fn rows(summary: &serde_json::Value, entity: &str) -> u64 {
    summary["entities"][entity]["rows"].as_u64().unwrap_or(0)
}

#[test]
fn list_shows_the_seven_scenes() {
    let out = scene(&["list"]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    for s in [
        "case1_dls",
        "case1_damped",
        "case1_posture",
        "case2_ideal_msr",
        "case2_ideal_nomsr",
        "case2_engine_msr",
        "case2_engine_nomsr",
    ] {
        assert!(text.contains(&format!("{s}.toml")), "{s} missing:\n{text}");
    }
}

#[test]
fn run_writes_csv_recording_and_summary() {
    let (csv, rrd) = (tmp("run.csv"), tmp("run.rrd"));
    let out = scene(&[
        "run",
        "scenes/case1_dls.toml",
        "--duration",
        "0.5",
        "--csv",
        csv.to_str().unwrap(),
        "--save",
        rrd.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}\n{stdout}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains("task \"joint 3\" error max / RMS") && stdout.contains("real-time factor"),
        "{stdout}"
    );
    assert!(
        stdout.contains(&format!("rerun {}", rrd.display())),
        "{stdout}"
    );
    // CSV: the interface's columns, one row per control step.
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let mut expect = vec!["t".to_string()];
    for g in ["q", "qd", "tau", "tau_ext", "tau_msr"] {
        expect.extend((1..=7).map(|i| format!("{g}{i}")));
    }
    expect.extend(
        [
            "ee_x", "ee_y", "ee_z", "ee_xd", "ee_yd", "ee_zd", "ori_eta", "ori_eps1", "ori_eps2",
            "ori_eps3",
        ]
        .map(String::from),
    );
    for w in ["err", "sigma", "lambda"] {
        expect.extend((1..=3).map(|k| format!("task{k}_{w}")));
    }
    expect.extend(["contact_fx", "contact_fy", "contact_fz", "contact_active"].map(String::from));
    assert_eq!(header, expect);
    assert_eq!(lines.count(), 500);
    // The recording, read back.
    let s = read_back(&rrd);
    // At most one row per step (runs of equal rows are left out), to the last step.
    for e in ["/plots/q", "/plots/task_err"] {
        assert!((1..=500).contains(&rows(&s, e)), "{e}: {s}");
        let t_max = s["entities"][e]["t_max"].as_f64().unwrap_or(-1.0);
        assert!((t_max - 0.499).abs() < 1e-9, "{e} ends at {t_max}");
    }
    assert!(
        rows(&s, "/world/contacts") > 0
            || s["entities"]
                .as_object()
                .unwrap()
                .keys()
                .any(|k| k.starts_with("/world/robot"))
    );
    assert!(
        s["entities"].as_object().unwrap().contains_key("/scene"),
        "scene document: {s}"
    );
}

#[test]
fn compare_writes_one_recording_with_a_prefix_per_run() {
    let rrd = tmp("compare.rrd");
    let out = scene(&[
        "compare",
        "scenes/case2_ideal_msr.toml",
        "scenes/case2_engine_msr.toml",
        "--duration",
        "0.3",
        "--save",
        rrd.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains("case2_ideal_msr") && stdout.contains("case2_engine_msr"),
        "{stdout}"
    );
    let s = read_back(&rrd);
    for p in ["case2_ideal_msr", "case2_engine_msr"] {
        let q = format!("/{p}/plots/q");
        assert!((1..=300).contains(&rows(&s, &q)), "{p}: {s}");
        let t_max = s["entities"][&q]["t_max"].as_f64().unwrap_or(-1.0);
        assert!((t_max - 0.299).abs() < 1e-9, "{p} ends at {t_max}");
        assert!(
            s["entities"]
                .as_object()
                .unwrap()
                .keys()
                .any(|k| k.starts_with(&format!("/{p}/world/obstacles"))),
            "{p} obstacles"
        );
    }
}

/// `scene check` on every scene of `scenes/`: each one builds its run (engine, controller,
/// references) without a step, one `ok:` line per file, exit code 0; a missing file among them
/// is one error line and exit code 1, the others still checked. (Each case of bad input is
/// checked against `run` in `tests/bad_input.rs`.)
#[test]
fn check_builds_every_scene_without_running_it() {
    let mut files: Vec<String> = std::fs::read_dir(common::repo("scenes"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .map(|p| format!("scenes/{}", p.file_name().unwrap().to_string_lossy()))
        .collect();
    files.sort();
    let args: Vec<&str> = std::iter::once("check")
        .chain(files.iter().map(String::as_str))
        .collect();
    let out = scene(&args);
    let (stdout, stderr) = (
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
    );
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    assert!(!stderr.contains("error"), "{stderr}");
    let oks: Vec<&str> = stdout.lines().collect();
    let expected: Vec<String> = files.iter().map(|f| format!("ok: {f}")).collect();
    assert_eq!(oks, expected);
    let out = scene(&["check", "scenes/nope.toml", "scenes/case1_dls.toml"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.trim().lines().count() == 1 && err.contains("scenes/nope.toml: cannot read scene"),
        "{err}"
    );
    assert_eq!(
        String::from_utf8_lossy(&out.stdout),
        "ok: scenes/case1_dls.toml\n"
    );
}

#[test]
fn bad_input_is_one_line_and_a_non_zero_exit() {
    let out = scene(&["run", "scenes/nope.toml", "--no-record"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("scenes/nope.toml: cannot read scene") && err.trim().lines().count() == 1,
        "{err}"
    );
    // The I/O cause once, not twice (the error's message does not repeat its source).
    let cause = std::fs::read(common::repo("scenes/nope.toml")).expect_err("no such file");
    assert_eq!(
        err.trim(),
        format!("error: scenes/nope.toml: cannot read scene: {cause}"),
    );
    let out = scene(&[
        "run",
        "scenes/case1_dls.toml",
        "--no-record",
        "--set",
        "tasks.0.kp=-1",
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("tasks[0].kp") && !err.contains("panicked"),
        "{err}"
    );
}

/// `scene SUBCOMMAND | head`: every subcommand whose stdout is closed before it writes ends
/// quietly, with the exit code of its work (0 here), no panic.
#[test]
fn a_closed_stdout_ends_every_subcommand_quietly() {
    let out = tmp("pipe");
    let sweep_dir = out.join("sweep");
    let merged = out.join("merged");
    let sweep_str = sweep_dir.display().to_string();
    let merged_str = merged.display().to_string();
    let run = ["--no-record", "--duration", "0.05"];
    let cases: Vec<Vec<&str>> = vec![
        vec!["list"],
        vec!["check", "scenes/case1_dls.toml"],
        vec!["inspect", "scenes/avoid_forearm.toml"],
        [&["run", "scenes/case1_dls.toml"][..], &run].concat(),
        [
            &[
                "compare",
                "scenes/case1_dls.toml",
                "scenes/case1_posture.toml",
            ][..],
            &run,
        ]
        .concat(),
        vec![
            "sweep",
            "scenes/case1_dls.toml",
            "--vary",
            "tasks.0.kp=50,100",
            "--duration",
            "0.05",
            "--out",
            &sweep_str,
        ],
        vec!["sweep-merge", &sweep_str, "--out", &merged_str],
        vec!["--help"],
    ];
    for args in cases {
        let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_scene"))
            .args(&args)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        drop(child.stdout.take()); // the reader is gone before the first line
        let o = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert_eq!(o.status.code(), Some(0), "{args:?}: {err}");
    }
}

/// `scene inspect`: every link frame, robot collider and obstacle part with its pose, and
/// each obstacle's distance to each link, at t = 0.
#[test]
fn inspect_prints_the_geometry_at_the_start() {
    let out = common::scene_ok(&["inspect", "scenes/avoid_forearm.toml"]);
    let text = String::from_utf8_lossy(&out.stdout);
    for needle in [
        "link frames",
        "robot colliders",
        "obstacles (1)",
        "forearm/",
        "distances at t = 0",
        "capsule radius",
        "link_7",
    ] {
        assert!(text.contains(needle), "{needle}:\n{text}");
    }
    // One distance per link with a collider, numbers, for the forearm.
    let block = text.split("distances at t = 0").nth(1).unwrap();
    let numbers = block
        .lines()
        .filter(|l| l.starts_with("    "))
        .filter_map(|l| l.split_whitespace().nth(1)?.parse::<f64>().ok())
        .count();
    assert!(numbers >= 6, "{block}");
}

/// A comparison labels each task by its name: the avoidance of one scene and the impedance
/// of the other are not on one line because both are task 2.
#[test]
fn compare_labels_tasks_by_name() {
    let out = common::scene_ok(&[
        "compare",
        "scenes/avoid_forearm.toml",
        "scenes/avoid_forearm_noavoid.toml",
        "--no-record",
        "--duration",
        "0.05",
    ]);
    let text = String::from_utf8_lossy(&out.stdout);
    let line = |label: &str| {
        text.lines()
            .find(|l| l.starts_with(label))
            .unwrap_or_else(|| panic!("{label}:\n{text}"))
            .to_string()
    };
    let avoid = line("task \"avoidance\" error max / RMS");
    assert!(
        avoid.contains('—'),
        "the twin has no avoidance task: {avoid}"
    );
    let imp = line("task \"null-space impedance\" error max / RMS");
    assert!(!imp.contains('—'), "{imp}");
    assert!(!text.contains("task 2 error"), "{text}");
}

/// `scene run` prints the setup warnings (here the start outside the margin band of
/// `[controller.limits]`) when it loads the scene, before the run starts — read while the
/// run still goes — and not a second time after it.
#[test]
fn run_prints_setup_warnings_before_the_run() {
    use std::io::{BufRead, BufReader};
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_scene"))
        .args([
            "run",
            "scenes/limits_reach.toml",
            "--set",
            "controller.limits.margin=0.55",
            "--duration",
            "3600",
            "--no-record",
        ])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("scene runs");
    let stderr = child.stderr.take().expect("stderr piped");
    let mut lines = BufReader::new(stderr).lines();
    let first = lines.next().expect("a line").expect("utf-8");
    let running = child.try_wait().expect("status").is_none();
    child.kill().expect("kill");
    let _ = child.wait();
    assert!(
        first.starts_with("warning: ") && first.contains("joint 4"),
        "{first}"
    );
    assert!(running, "the warning came after the run ended: {first}");

    // A short run prints each setup warning once.
    let out = common::scene_ok(&[
        "run",
        "scenes/limits_reach.toml",
        "--set",
        "controller.limits.margin=0.55",
        "--duration",
        "0.01",
        "--no-record",
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    let joint4 = err.lines().filter(|l| l.contains("joint 4")).count();
    assert_eq!(joint4, 1, "{err}");
}

/// `scene inspect` measures the distances to mesh colliders (the Panda's links: convex
/// hulls) as a run does, with the run's `Proximity` (hull cores; no `(mesh: parry)` mark,
/// which is left for shapes only parry measures): a number for every link, and the two
/// closest points printed are that distance apart.
#[test]
fn inspect_measures_mesh_links() {
    let out = common::scene_ok(&["inspect", "scenes/panda_press.toml"]);
    let text = String::from_utf8_lossy(&out.stdout);
    let block = text.split("distances at t = 0").nth(1).unwrap();
    let rows: Vec<&str> = block.lines().filter(|l| l.starts_with("    ")).collect();
    assert!(rows.len() >= 7, "{block}"); // panda_link1 … panda_link7
    for row in &rows {
        assert!(!row.contains('—'), "not measured: {row}");
        let v: Vec<f64> = row
            .replace(',', " ")
            .split_whitespace()
            .filter_map(|w| w.parse().ok())
            .collect();
        assert_eq!(v.len(), 7, "{row}");
        let gap = ((v[1] - v[4]).powi(2) + (v[2] - v[5]).powi(2) + (v[3] - v[6]).powi(2)).sqrt();
        assert!((gap - v[0].abs()).abs() < 2e-4, "{row}: points {gap} apart");
    }
    assert!(rows.iter().all(|r| !r.contains("(mesh: parry)")), "{block}");
}
