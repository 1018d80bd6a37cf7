//! A diverging run and an interrupted run both stop cleanly: a one-line message, a non-zero
//! exit code, and the CSV and recording of what was simulated so far, valid.

mod common;

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn tmp(name: &str) -> std::path::PathBuf {
    common::scratch("robustness").join(name)
}

fn csv_rows(path: &std::path::Path) -> usize {
    let text = std::fs::read_to_string(path).expect("CSV written");
    let mut lines = text.lines();
    assert!(lines.next().unwrap().starts_with("t,q1,"), "header");
    lines.count()
}

/// The time of the CSV's last row.
fn csv_end(path: &std::path::Path) -> f64 {
    let text = std::fs::read_to_string(path).expect("CSV written");
    let last = text.lines().last().expect("a row");
    last.split(',')
        .next()
        .and_then(|t| t.parse().ok())
        .expect("t")
}

/// The time of the recording's last `plots/q` row (every entity ends with the run's last
/// step; rows inside runs of equal values are left out, so their number is not the CSV's).
fn rrd_plot_end(path: &std::path::Path) -> f64 {
    common::read_rrd(path)["entities"]["/plots/q"]["t_max"]
        .as_f64()
        .unwrap_or(-1.0)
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
    assert!(
        (rrd_plot_end(&rrd) - csv_end(&csv)).abs() < 1e-9,
        "recorded to the end"
    );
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
    assert!(
        (rrd_plot_end(&rrd) - csv_end(&csv)).abs() < 1e-9,
        "recorded to the end"
    );
}

/// Random references of the right layout for every task of `c` (unit quaternions where the
/// task wants one).
fn random_references(c: &mut nullspace::control::Controller, rng: &mut common::Rng) {
    for k in 0..c.task_count() {
        let (m, v) = {
            let t = c.task(k).unwrap();
            (t.reference().x.len(), t.reference().v.len())
        };
        let quat = |rng: &mut common::Rng| {
            let q = nalgebra::UnitQuaternion::from_euler_angles(
                rng.range(-3.0, 3.0),
                rng.range(-1.5, 1.5),
                rng.range(-3.0, 3.0),
            );
            [q.w, q.i, q.j, q.k]
        };
        let x: Vec<f64> = match m {
            4 => quat(rng).to_vec(),
            7 => {
                let mut x = vec![
                    rng.range(-0.5, 0.5),
                    rng.range(-0.5, 0.5),
                    rng.range(0.2, 1.0),
                ];
                x.extend(quat(rng));
                x
            }
            _ => (0..m).map(|_| rng.range(-0.5, 0.5)).collect(),
        };
        let vel: Vec<f64> = (0..v).map(|_| rng.range(-0.5, 0.5)).collect();
        let acc: Vec<f64> = (0..v).map(|_| rng.range(-1.0, 1.0)).collect();
        let r = c
            .task_model(k)
            .unwrap()
            .reference_from_slices(&x, &vel, &acc);
        c.set_reference(k, r.unwrap()).unwrap();
    }
}

#[test]
fn every_controller_output_is_finite_on_a_hundred_thousand_random_states() {
    use nullspace::control::Controller;
    let scenes = [
        "case1_dls",
        "case1_damped",
        "case1_posture",
        "case2_ideal_msr",
        "case2_ideal_nomsr",
    ];
    let mut rng = common::Rng(2024);
    let model = common::lwr();
    let n = model.nv();
    let mut controllers: Vec<Controller> = scenes
        .iter()
        .map(|s| {
            let scene =
                nullspace::scene::Scene::load(&common::repo(&format!("scenes/{s}.toml")), &[])
                    .unwrap();
            Controller::new(&model, scene.controller.clone()).unwrap()
        })
        .collect();
    let total = 100_000;
    for i in 0..total {
        let c = &mut controllers[i % scenes.len()];
        let q = rng.config(&model);
        let qd = rng.vector(n, 2.0);
        let tau_msr = rng.vector(n, 5.0);
        random_references(c, &mut rng);
        let out = c
            .step(&model, &q, &qd, &tau_msr)
            .unwrap_or_else(|e| panic!("{}: state {i}: {e}", scenes[i % scenes.len()]));
        assert!(
            out.tau.iter().all(|x| x.is_finite()),
            "state {i}: τ = {}",
            out.tau
        );
        for r in &out.reports {
            assert!(
                r.error_norm.is_finite()
                    && r.lambda.is_finite()
                    && (r.sigma.is_finite() || r.sigma.is_nan())
            );
        }
    }
}

#[test]
fn exact_singular_configurations_give_finite_outputs() {
    use nullspace::control::Controller;
    let model = common::lwr();
    let n = model.nv();
    let pi = std::f64::consts::PI;
    // The stretched arm, aligned wrist axes (q6 = 0: axes 5 and 7 coincide), shoulder and
    // elbow aligned, and the state where Case I's joint-3 task is most singular.
    let case1 = nullspace::scene::Scene::load(&common::repo("scenes/case1_dls.toml"), &[]).unwrap();
    let out = nullspace::scene::run(
        &case1,
        Some(6.0),
        &mut nullspace::scene::NoSink,
        &std::sync::atomic::AtomicBool::new(false),
    )
    .unwrap();
    let sigma = out.trace.column("task3_sigma").unwrap();
    let i = (0..sigma.len())
        .min_by(|&a, &b| sigma[a].total_cmp(&sigma[b]))
        .unwrap();
    assert!(
        sigma[i] < 1e-3,
        "Case I reaches its singularity (σ₃ = {})",
        sigma[i]
    );
    let row = out.trace.row(i);
    let q_case1: Vec<f64> = row[1..=n].to_vec();
    let configs: Vec<Vec<f64>> = vec![
        vec![0.0; n],
        vec![0.3, 0.5, -0.2, 1.0, 0.4, 0.0, 0.2],
        vec![0.3, 0.0, 0.7, 0.0, -0.4, 0.8, 0.2],
        vec![
            pi / 2.0 - 0.4,
            0.0,
            0.4,
            -pi / 2.0,
            0.0,
            0.0,
            2.0 * pi / 3.0,
        ],
        q_case1,
    ];
    let mut rng = common::Rng(7);
    for s in [
        "case1_dls",
        "case1_damped",
        "case1_posture",
        "case2_ideal_msr",
        "case2_ideal_nomsr",
    ] {
        let scene =
            nullspace::scene::Scene::load(&common::repo(&format!("scenes/{s}.toml")), &[]).unwrap();
        let mut c = Controller::new(&model, scene.controller.clone()).unwrap();
        for q in &configs {
            for qd in [nalgebra::DVector::zeros(n), rng.vector(n, 1.0)] {
                random_references(&mut c, &mut rng);
                let q = nalgebra::DVector::from_column_slice(q);
                let out = c
                    .step(&model, &q, &qd, &nalgebra::DVector::zeros(n))
                    .unwrap_or_else(|e| panic!("{s} at {q}: {e}"));
                assert!(
                    out.tau.iter().all(|x| x.is_finite()),
                    "{s} at {q}: τ = {}",
                    out.tau
                );
            }
        }
    }
}

#[test]
fn the_same_scene_gives_byte_identical_csv() {
    let mut files = Vec::new();
    for k in 0..2 {
        let csv = tmp(&format!("same{k}.csv"));
        let out = Command::new(env!("CARGO_BIN_EXE_scene"))
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .args([
                "run",
                "scenes/case2_engine_nomsr.toml",
                "--duration",
                "13",
                "--no-record",
                "--csv",
            ])
            .arg(&csv)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        files.push(std::fs::read(&csv).unwrap());
    }
    assert!(files[0].len() > 1_000_000);
    assert!(files[0] == files[1], "two runs of the same scene differ");
}
