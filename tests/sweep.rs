//! `scene sweep`, `sweep-merge`, parallel `compare` and `--expect` as a user runs them: a
//! sweep's runs are the single runs with the same `--set` (byte-identical CSVs), shards merge
//! to the unsharded table, failed runs are rows, expectations pass and fail as written.

mod common;

use std::path::{Path, PathBuf};
use std::process::Output;

use common::scene;
use nullspace::sweep::SummaryTable;

/// `scene sweep SCENE ARGS... --out DIR`, `args` separated by spaces.
fn sweep(dir: &Path, args: &str) -> Output {
    let mut a = vec!["sweep", SCENE];
    a.extend(args.split_whitespace());
    a.extend(["--out", s(dir)]);
    scene(&a)
}

fn tmp(name: &str) -> PathBuf {
    let d = common::scratch("sweep").join(name);
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

fn text(out: &Output) -> String {
    format!(
        "status {:?}\nstdout:\n{}\nstderr:\n{}",
        out.status.code(),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

const SCENE: &str = "scenes/case1_dls.toml";
const SHORT: &str = "0.3";

#[test]
fn sweep_rows_are_the_single_runs_with_the_same_set() {
    let dir = tmp("rows");
    let out = sweep(
        &dir,
        "--vary tasks.0.kp=[60,60,60],[100,100,100] --vary tasks.2.kp=40:81:2 --duration 0.3 --csv --jobs 2",
    );
    assert!(out.status.success(), "{}", text(&out));
    let table = SummaryTable::read(&dir.join("summary.csv")).unwrap();
    assert_eq!(table.rows.len(), 4);
    let kp0 = table.column("tasks.0.kp").unwrap();
    let kp2 = table.column("tasks.2.kp").unwrap();
    for row in &table.rows {
        let run = &row[0];
        let single = dir.join(format!("single_{run}.csv"));
        let o = scene(&[
            "run",
            SCENE,
            "--no-record",
            "--duration",
            SHORT,
            "--set",
            &format!("tasks.0.kp={}", row[kp0]),
            "--set",
            &format!("tasks.2.kp={}", row[kp2]),
            "--csv",
            s(&single),
        ]);
        assert!(o.status.success(), "{}", text(&o));
        let swept =
            std::fs::read(dir.join(format!("runs/run_{:04}.csv", run.parse::<usize>().unwrap())))
                .unwrap();
        assert!(
            swept == std::fs::read(&single).unwrap(),
            "run {run} differs from the single run"
        );
    }
    // The grid varies the last axis fastest and the values are the ones given.
    assert_eq!(table.rows[0][kp0], "[60,60,60]");
    assert_eq!(table.rows[1][kp2], "81.0");
}

#[test]
fn three_shards_merged_are_the_unsharded_table() {
    let run = |out: &Path, shard: &str| {
        let o = sweep(
            out,
            &format!("--vary tasks.2.kp=log:20:200:5 --duration 0.2 {shard}"),
        );
        assert!(o.status.success(), "{}", text(&o));
    };
    let whole = tmp("whole");
    run(&whole, "");
    let mut dirs = Vec::new();
    for i in 1..=3 {
        let d = tmp(&format!("shard{i}"));
        run(&d, &format!("--shard {i}/3"));
        dirs.push(d);
    }
    let merged = tmp("merged");
    let mut a = vec!["sweep-merge"];
    a.extend(dirs.iter().map(|d| s(d)));
    a.extend(["--out", s(&merged)]);
    let o = scene(&a);
    assert!(o.status.success(), "{}", text(&o));
    let read = |d: &Path| {
        SummaryTable::read(&d.join("summary.csv"))
            .unwrap()
            .without_wall_time()
    };
    let shard1 = read(&dirs[0]);
    assert!(!shard1.rows.is_empty() && shard1.rows.len() < 5);
    assert_eq!(read(&merged), read(&whole));
    assert_eq!(read(&whole).rows.len(), 5);
}

/// A combination that does not load, while each of its values does in another run, is a
/// row with its error (the sweep goes on); a value no run loads with is an error before
/// any run.
#[test]
fn a_failing_combination_is_a_row_with_its_error() {
    let dir = tmp("failing");
    let out = sweep(
        &dir,
        "--vary tasks.2.joints=[3],[3,4] --vary tasks.2.reference.q=[0.4],[0.4,0.1] --duration 0.1",
    );
    assert_eq!(out.status.code(), Some(1), "{}", text(&out));
    let t = SummaryTable::read(&dir.join("summary.csv")).unwrap();
    let e = t.column("error").unwrap();
    let tool = t.column("tool_err_max").unwrap();
    assert_eq!(t.rows.len(), 4);
    for (run, ok) in [(0, true), (1, false), (2, false), (3, true)] {
        let r = &t.rows[run];
        assert_eq!(r[e].is_empty(), ok, "{r:?}");
        assert_eq!(!r[tool].is_empty(), ok, "{r:?}");
        if !ok {
            assert!(r[e].contains("tasks[2].reference.q"), "{r:?}");
        }
    }
    assert!(text(&out).contains("2 of 4 runs failed"), "{}", text(&out));
    let dir = tmp("failing_value");
    let out = sweep(
        &dir,
        "--vary controller.kind=priority,nonsense --duration 0.1",
    );
    assert_eq!(out.status.code(), Some(1), "{}", text(&out));
    assert!(!dir.join("summary.csv").exists());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--vary controller.kind=nonsense (from the command line)"),
        "{err}"
    );
}

#[test]
fn expectations_pass_and_fail_as_written() {
    let run = |expect: &str| {
        scene(&[
            "run",
            SCENE,
            "--no-record",
            "--duration",
            "0.1",
            "--expect",
            "sim_time > 0.05",
            "--expect",
            expect,
        ])
    };
    let pass = run("saturated_steps == 0");
    assert_eq!(pass.status.code(), Some(0), "{}", text(&pass));
    let fail = run("tool_err_max < 0");
    assert_eq!(fail.status.code(), Some(3), "{}", text(&fail));
    let err = String::from_utf8_lossy(&fail.stderr);
    assert!(
        err.contains("expected tool_err_max < 0, measured tool_err_max = "),
        "{err}"
    );
    assert!(!err.contains("sim_time"), "{err}");
    for bad in [
        "tool_error < 1e-4",
        "tool_err_max << 1",
        "task9_err_max < 1",
    ] {
        let o = run(bad);
        assert_eq!(o.status.code(), Some(1), "{}", text(&o));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(bad) && err.lines().count() == 1, "{err}");
    }
}

#[test]
fn sweep_and_compare_check_expectations_of_every_run() {
    let dir = tmp("expect");
    let out = sweep(
        &dir,
        "--vary tasks.2.kp=40,81 --duration 0.1 --expect tool_err_max<0",
    );
    assert_eq!(out.status.code(), Some(3), "{}", text(&out));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("run_0000: expected") && err.contains("run_0001: expected"),
        "{err}"
    );
    let cmp = scene(&[
        "compare",
        SCENE,
        "scenes/case1_damped.toml",
        "--no-record",
        "--duration",
        "0.1",
        "--expect",
        "tool_err_max >= 0",
    ]);
    assert_eq!(cmp.status.code(), Some(0), "{}", text(&cmp));
}

/// `scene compare SCENES --no-record --duration SHORT --csv DIR [extra]`, which must succeed.
fn compare_csvs(scenes: &[&str], dir: &Path, extra: &[&str]) -> Output {
    let mut args = vec!["compare"];
    args.extend(scenes);
    args.extend(["--no-record", "--duration", SHORT, "--csv", s(dir)]);
    args.extend(extra);
    let out = scene(&args);
    assert!(out.status.success(), "{}", text(&out));
    out
}

/// The CSV of `scene run SCENE --no-record --duration SHORT --csv CSV [extra]`.
fn single_csv(sc: &str, csv: &Path, extra: &[&str]) -> Vec<u8> {
    let mut args = vec![
        "run",
        sc,
        "--no-record",
        "--duration",
        SHORT,
        "--csv",
        s(csv),
    ];
    args.extend(extra);
    let o = scene(&args);
    assert!(o.status.success(), "{}", text(&o));
    std::fs::read(csv).unwrap()
}

/// The CSV `compare` wrote for scene file `sc` in `dir`.
fn compared_csv(dir: &Path, sc: &str) -> (String, Vec<u8>) {
    let name = Path::new(sc).file_stem().unwrap().to_str().unwrap();
    let csv = std::fs::read(dir.join(format!("{name}.csv"))).unwrap();
    (name.to_string(), csv)
}

#[test]
fn parallel_compare_writes_the_single_runs_csvs() {
    let dir = tmp("compare");
    let scenes = [
        SCENE,
        "scenes/case1_damped.toml",
        "scenes/case1_posture.toml",
    ];
    let out = compare_csvs(&scenes, &dir, &["--jobs", "2"]);
    let table = String::from_utf8_lossy(&out.stdout);
    let header = table.lines().next().unwrap_or("");
    let at = |n: &str| header.find(n).unwrap_or(usize::MAX);
    assert!(at("case1_dls") < at("case1_damped") && at("case1_damped") < at("case1_posture"));
    for sc in scenes {
        let (name, compared) = compared_csv(&dir, sc);
        let single = single_csv(sc, &dir.join(format!("single_{name}.csv")), &[]);
        assert!(compared == single, "{name}");
    }
}

/// `compare A B --set KEY=VALUE` applies the override to every scene: each run's CSV is the
/// single run's with the same `--set` (and not the one without); a key one of the scenes
/// cannot take is a one-line error naming that scene's file and the key.
#[test]
fn compare_applies_set_to_every_scene() {
    let dir = tmp("compare_set");
    let scenes = [SCENE, "scenes/case1_posture.toml"];
    let set = ["--set", "tasks.0.kp=50.0"];
    compare_csvs(&scenes, &dir, &set);
    for sc in scenes {
        let (name, compared) = compared_csv(&dir, sc);
        assert!(
            compared == single_csv(sc, &dir.join("with.csv"), &set),
            "{name}"
        );
        let without = single_csv(sc, &dir.join("without.csv"), &[]);
        assert!(compared != without, "{name}: the --set acts");
    }
    let bad = scene(&[
        "compare",
        SCENE,
        "scenes/case2_ideal_msr.toml",
        "--no-record",
        "--set",
        "tasks.2.kp=5.0",
    ]);
    let err = String::from_utf8_lossy(&bad.stderr);
    assert_eq!(bad.status.code(), Some(1), "{}", text(&bad));
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(
        err.starts_with("error: ")
            && err.contains("case2_ideal_msr.toml")
            && err.contains("tasks.2"),
        "{err}"
    );
}

#[test]
fn bad_sweep_arguments_are_one_line_errors() {
    for (args, needle) in [
        ("--vary tasks.0.kp=[1,2", "tasks.0.kp=[1,2"),
        ("--vary a=1,2 --vary b=1 --zip", "--zip"),
        ("--vary a=1 --shard 4/3", "--shard 4/3"),
        ("--vary a=1 --sort speed", "--sort speed"),
        ("--vary a=1 --record best:0", "--record best:0"),
    ] {
        let o = sweep(&tmp("bad"), args);
        assert_eq!(o.status.code(), Some(1), "{}", text(&o));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(needle) && err.lines().count() == 1, "{err}");
    }
}

/// Every `--vary` value, `--sort`, `--plot-y` and `--expect` is checked against the scene
/// before the first run: one line naming the argument and saying it came from the command
/// line, exit code 1, nothing run (no `summary.csv`).
#[test]
fn arguments_are_checked_against_the_scene_before_any_run() {
    for (args, needles) in [
        (
            "--vary tasks.1.kdd=1,2",
            &["--vary tasks.1.kdd=1", "(from the command line)", "kdd"][..],
        ),
        (
            "--vary tasks.0.kp=50,abc",
            &[
                "--vary tasks.0.kp=abc",
                "tasks[0].kp",
                "expected a number or one per",
            ][..],
        ),
        (
            "--vary tasks.0.kp=50 --sort task9_err_max",
            &[
                "--sort task9_err_max (from the command line)",
                "the scene has no such figure",
            ][..],
        ),
        (
            "--vary tasks.0.kp=50 --plot-y forearm.clearance_min --plot p.png",
            &["--plot-y forearm.clearance_min", "task3_err_max"][..],
        ),
        (
            "--vary tasks.0.kp=50 --expect clearance_min>0",
            &[
                "--expect \"clearance_min>0\"",
                "the run has no figure 'clearance_min'",
            ][..],
        ),
    ] {
        let dir = tmp("checked");
        let o = sweep(&dir, args);
        assert_eq!(o.status.code(), Some(1), "{args}: {}", text(&o));
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(err.trim().lines().count(), 1, "{args}: {err}");
        for n in needles {
            assert!(err.contains(n), "{args}: '{n}' not in {err}");
        }
        assert!(!dir.join("summary.csv").exists(), "{args}: it ran");
    }
}

/// The summary lines of an avoidance scene with bounds are figures of `summary.csv`, and
/// `--expect` checks them.
#[test]
fn clearance_and_limit_figures_are_columns_and_expectations() {
    let dir = tmp("clearance");
    let o = scene(&[
        "sweep",
        "scenes/avoid_forearm.toml",
        "--vary",
        "tasks.1.safety=0.05,0.08",
        "--duration",
        "0.2",
        "--sort",
        "forearm.clearance_min",
        "--expect",
        "bound_steps == 0",
        "--expect",
        "clearance_min > 0.01",
        "--out",
        s(&dir),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let t = SummaryTable::read(&dir.join("summary.csv")).unwrap();
    for c in [
        "clearance_min",
        "clearance_time",
        "forearm.clearance_min",
        "forearm.clearance_time",
        "stops_hit",
        "bound_steps",
        "limit_distance_min",
        "velocity_ratio_max",
        "clamped_steps",
    ] {
        let i = t
            .column(c)
            .unwrap_or_else(|| panic!("{c} in {:?}", t.header));
        assert!(t.rows.iter().all(|r| r[i].parse::<f64>().is_ok()), "{c}");
    }
    let (a, b) = (
        t.column("clearance_min").unwrap(),
        t.column("forearm.clearance_min").unwrap(),
    );
    assert!(
        t.rows.iter().all(|r| r[a] == r[b]),
        "one obstacle: the same figure"
    );
}

#[test]
fn every_figure_is_documented_in_docs_command_and_docs_sweeps() {
    for file in ["docs/command.md", "docs/sweeps.md"] {
        let text = std::fs::read_to_string(common::repo(file)).unwrap();
        for f in nullspace::sweep::FIGURES {
            assert!(
                text.contains(&format!("| `{}` |", f.name)),
                "{file} does not document {} ({})",
                f.name,
                f.meaning
            );
        }
        // And no row of its figure table names a figure that does not exist.
        let table = text
            .split("| figure | meaning | unit |")
            .nth(1)
            .expect("a figure table");
        for line in table.lines().skip(2).take_while(|l| l.starts_with('|')) {
            let name = line.split('`').nth(1).unwrap_or("");
            assert!(
                nullspace::sweep::FIGURES.iter().any(|f| f.name == name),
                "{file}: figure table row '{name}' is not a figure"
            );
        }
    }
}
