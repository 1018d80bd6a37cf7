//! A diverging run and an interrupted run both stop cleanly: a one-line message, a non-zero
//! exit code, and the CSV and recording of what was simulated so far, valid.

mod common;

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("nullspace-robust-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

fn csv_rows(path: &std::path::Path) -> usize {
    let text = std::fs::read_to_string(path).expect("CSV written");
    let mut lines = text.lines();
    assert!(lines.next().unwrap().starts_with("t,q1,"), "header");
    lines.count()
}

fn rrd_plot_rows(path: &std::path::Path) -> u64 {
    let out = Command::new("python3")
        .arg(common::repo("tests/read_rrd.py"))
        .arg(path)
        .output()
        .expect("python3 runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    v["entities"]["/plots/q/1"]["rows"].as_u64().unwrap_or(0)
}

#[test]
fn a_diverging_run_stops_with_the_time_and_keeps_its_data() {
    // Eq. (36) with M_d = M and explicit damping is unstable at 1 kHz (equations.md).
    let (csv, rrd) = (tmp("div.csv"), tmp("div.rrd"));
    let out = Command::new(env!("CARGO_BIN_EXE_scene"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args([
            "run",
            "scenes/case2_ideal_nomsr.toml",
            "--set",
            "controller.implicit_damping=false",
        ])
        .args([
            "--csv",
            csv.to_str().unwrap(),
            "--save",
            rrd.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("diverged at t = ") && err.contains("exceeds 10× its limit"),
        "{err}"
    );
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    let rows = csv_rows(&csv);
    assert!(
        (1..1000).contains(&rows),
        "{rows} rows before the divergence"
    );
    assert_eq!(rrd_plot_rows(&rrd), rows as u64);
}

#[test]
fn ctrl_c_flushes_the_csv_and_the_recording() {
    let (csv, rrd) = (tmp("int.csv"), tmp("int.rrd"));
    let mut child = Command::new(env!("CARGO_BIN_EXE_scene"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(["run", "scenes/case2_engine_msr.toml", "--duration", "600"])
        .args([
            "--csv",
            csv.to_str().unwrap(),
            "--save",
            rrd.to_str().unwrap(),
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(1500));
    let kill = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let start = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "no exit after SIGINT"
        );
        std::thread::sleep(Duration::from_millis(50));
    };
    let mut err = String::new();
    std::io::Read::read_to_string(child.stderr.as_mut().unwrap(), &mut err).unwrap();
    assert_eq!(status.code(), Some(130), "{err}");
    assert!(err.contains("interrupted at t = "), "{err}");
    let rows = csv_rows(&csv);
    assert!(rows > 0 && rows < 600_000, "{rows}");
    assert_eq!(rrd_plot_rows(&rrd), rows as u64);
}
