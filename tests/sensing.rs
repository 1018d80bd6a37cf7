//! Imperfect sensing and an imperfect model (issue 21, item 4): no settings change nothing; a
//! seed makes runs reproducible; the noise has the configured σ; a delay shifts the
//! measurement by exactly its steps; perturbed models stay physical and are perturbed as the
//! file asks, while the engine keeps the true URDF.

mod common;

use std::sync::atomic::AtomicBool;

use nalgebra::{DVector, Matrix3, Matrix4};
use nullspace::model::{validate_inertial, Inertia, RobotModel};
use nullspace::record::Trace;
use nullspace::scene::{run, NoSink, Scene};
use nullspace::sensing::SensorConfig;

fn scene(name: &str, set: &[&str]) -> Scene {
    let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
    Scene::load(&common::repo(&format!("scenes/{name}.toml")), &set)
        .unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn simulate(s: &Scene, duration: f64) -> Trace {
    let out = run(s, Some(duration), &mut NoSink, &AtomicBool::new(false)).expect("run starts");
    assert!(out.stopped.is_none(), "{}: {:?}", s.name, out.stopped);
    out.trace
}

fn bits(trace: &Trace, name: &str) -> Vec<u64> {
    let c = trace
        .column(name)
        .unwrap_or_else(|| panic!("no column {name}"));
    c.iter().map(|x| x.to_bits()).collect()
}

/// A `[sensing]` section with nothing but a seed measures exactly: every column of the run
/// without sensing is bit-identical, and `q_meas`, `qd_meas` equal `q`, `q̇`.
#[test]
fn zero_sensing_settings_change_nothing() {
    let plain = simulate(&scene("case2_engine_msr", &[]), 0.3);
    let zero = simulate(&scene("case2_engine_msr", &["sensing.seed=5"]), 0.3);
    assert!(!plain.columns().iter().any(|c| c.contains("meas")));
    assert_eq!(&zero.columns()[..plain.width()], plain.columns());
    assert_eq!(
        zero.width(),
        plain.width() + 21,
        "q_meas1..7, qd_meas1..7, tau_cmd1..7"
    );
    for c in plain.columns() {
        assert_eq!(bits(&zero, c), bits(&plain, c), "column {c}");
    }
    for i in 1..=7 {
        assert_eq!(
            bits(&zero, &format!("q_meas{i}")),
            bits(&plain, &format!("q{i}"))
        );
        assert_eq!(
            bits(&zero, &format!("qd_meas{i}")),
            bits(&plain, &format!("qd{i}"))
        );
        assert_eq!(
            bits(&zero, &format!("tau_cmd{i}")),
            bits(&plain, &format!("tau{i}")),
            "nothing clamped, no delay: the commanded torque is the applied one"
        );
    }
}

/// The same seed gives the same run, bit for bit; another seed another run.
#[test]
fn the_seed_makes_runs_reproducible() {
    let a = simulate(&scene("case2_engine_msr_real", &[]), 0.2);
    let b = simulate(&scene("case2_engine_msr_real", &[]), 0.2);
    let c = simulate(&scene("case2_engine_msr_real", &["sensing.seed=2"]), 0.2);
    for name in a.columns() {
        assert_eq!(bits(&a, name), bits(&b, name), "column {name}");
    }
    assert_ne!(bits(&a, "q_meas1"), bits(&c, "q_meas1"));
    assert_ne!(
        bits(&a, "tau1"),
        bits(&c, "tau1"),
        "the noise reaches the torque"
    );
}

/// Sample standard deviation and mean of `x`.
fn stats(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (var.sqrt(), mean)
}

/// Over 10⁴ samples the noise of every channel has the configured σ within 5 % (and the
/// configured bias as its mean), per joint.
#[test]
fn the_noise_has_the_configured_sigma() {
    let config: SensorConfig = toml::from_str(
        "seed = 11\nq_sigma = [1e-4, 2e-4, 5e-4]\nqd_sigma = 0.01\ntau_sigma = [0.5, 0.1, 2.0]\n\
         tau_bias = 0.3",
    )
    .unwrap();
    let mut sensors = config.build(3, 1e-3).unwrap();
    let q = DVector::from_vec(vec![0.3, -1.2, 2.0]);
    let (qd, tau) = (DVector::from_vec(vec![0.5, 0.0, -0.5]), DVector::zeros(3));
    let samples = 10_000;
    let mut err = vec![[Vec::new(), Vec::new(), Vec::new()]; 3];
    for _ in 0..samples {
        sensors.measure_state(&q, &qd);
        sensors.measure_tau(&tau);
        for i in 0..3 {
            err[i][0].push(sensors.q()[i] - q[i]);
            err[i][1].push(sensors.qd()[i] - qd[i]);
            err[i][2].push(sensors.tau_msr()[i] - tau[i]);
        }
    }
    let sigma = [[1e-4, 0.01, 0.5], [2e-4, 0.01, 0.1], [5e-4, 0.01, 2.0]];
    for i in 0..3 {
        for (c, what) in ["q", "qd", "tau"].iter().enumerate() {
            let (s, mean) = stats(&err[i][c]);
            let want = sigma[i][c];
            assert!(
                (s / want - 1.0).abs() < 0.05,
                "{what}{}: σ = {s:e}, configured {want:e}",
                i + 1
            );
            let bias = if *what == "tau" { 0.3 } else { 0.0 };
            assert!((mean - bias).abs() < 4.0 * want / (samples as f64).sqrt() + 1e-15);
        }
    }
}

/// With a delay of 2 steps and nothing else, the measured state of step `k` is the true
/// state of step `k − 2` exactly (the first value while `k < 2`); the torque delay shifts
/// the commanded torque the same way.
#[test]
fn the_delay_shifts_the_measurement_by_exactly_its_steps() {
    let d = 2;
    let trace = simulate(&scene("case2_engine_msr", &["sensing.delay=2"]), 0.3);
    for i in 1..=7 {
        for (meas, truth) in [
            (format!("q_meas{i}"), format!("q{i}")),
            (format!("qd_meas{i}"), format!("qd{i}")),
        ] {
            let (m, t) = (bits(&trace, &meas), bits(&trace, &truth));
            assert_eq!(m[..d], [t[0]; 2], "{meas} holds the first value");
            assert_eq!(m[d..], t[..t.len() - d], "{meas} is {truth} {d} steps late");
            assert_ne!(m, t, "{truth} moves");
        }
    }
    let config: SensorConfig = toml::from_str("tau_delay = 3").unwrap();
    let mut sensors = config.build(2, 1e-3).unwrap();
    let tau = |k: usize| DVector::from_vec(vec![k as f64, -2.0 * k as f64]);
    for k in 0..10 {
        sensors.delay_torque(&tau(k));
        assert_eq!(sensors.torque(), &tau(k.saturating_sub(3)), "k = {k}");
    }
}

/// `steps` measurements of the constant true `q`, `q̇`, `τ_ext` (3 joints) by the sensors of
/// `text`: each channel's readings, step by step.
fn readings(text: &str, steps: usize) -> [Vec<DVector<f64>>; 3] {
    let mut sensors = toml::from_str::<SensorConfig>(text)
        .unwrap()
        .build(3, 1e-3)
        .unwrap();
    let q = DVector::from_vec(vec![0.3, -1.2, 2.0]);
    let (qd, tau) = (DVector::from_vec(vec![0.5, 0.0, -0.5]), DVector::zeros(3));
    let mut out = [Vec::new(), Vec::new(), Vec::new()];
    for _ in 0..steps {
        sensors.measure_state(&q, &qd);
        sensors.measure_tau(&tau);
        out[0].push(sensors.q().clone());
        out[1].push(sensors.qd().clone());
        out[2].push(sensors.tau_msr().clone());
    }
    out
}

/// One noise stream per channel and joint: changing `q_sigma` (here from one σ for every
/// joint to another σ on joint 1, none on joint 2) leaves the `q̇` and `τ_msr` noise
/// sequences identical bit for bit, and joint 3's `q` noise too (its σ is unchanged); the
/// changed joints' `q` noise changes.
#[test]
fn changing_q_sigma_leaves_the_other_noise_sequences_identical() {
    let rest = "seed = 4\nqd_sigma = 0.01\ntau_sigma = [0.5, 0.1, 2.0]";
    let a = readings(&format!("{rest}\nq_sigma = 1e-4"), 500);
    let b = readings(&format!("{rest}\nq_sigma = [3e-4, 0.0, 1e-4]"), 500);
    let bits =
        |v: &[DVector<f64>], i: usize| -> Vec<u64> { v.iter().map(|x| x[i].to_bits()).collect() };
    for i in 0..3 {
        assert_eq!(bits(&a[1], i), bits(&b[1], i), "q̇ noise of joint {}", i + 1);
        assert_eq!(bits(&a[2], i), bits(&b[2], i), "τ noise of joint {}", i + 1);
    }
    assert_eq!(bits(&a[0], 2), bits(&b[0], 2), "q noise of joint 3");
    assert_ne!(bits(&a[0], 0), bits(&b[0], 0));
    assert!(b[0].iter().all(|q| q[1] == -1.2), "no q noise on joint 2");
    // And the channels' streams differ from one another: q̇ and τ do not share their noise.
    let (w_qd, w_tau): (Vec<f64>, Vec<f64>) = a[1]
        .iter()
        .zip(&a[2])
        .map(|(qd, tau)| (qd[1] / 0.01, tau[1] / 0.1))
        .unzip();
    assert_ne!(w_qd, w_tau);
}

/// `qd_source = "encoder"`: `q̇` is the backward difference of the quantized `q`. At 2²⁰
/// counts per turn and 1 kHz a slow ramp (2e-3 rad/s, a third of a count per step) reads as
/// 0 or one quantum `2π/2²⁰/0.001 ≈ 6.0e-3` rad/s, averaging the true rate; with
/// `qd_cutoff` the low-pass smooths the quantum away.
#[test]
fn the_encoder_velocity_shows_its_analytic_quantum() {
    let (dt, rate) = (1e-3, 2e-3);
    let quantum = std::f64::consts::TAU / (1u64 << 20) as f64 / dt;
    assert!((quantum - 5.99e-3).abs() < 1e-5, "{quantum}");
    let run = |extra: &str| -> Vec<f64> {
        let text = format!("q_counts = 1048576\nqd_source = \"encoder\"\n{extra}");
        let mut sensors = toml::from_str::<SensorConfig>(&text)
            .unwrap()
            .build(1, dt)
            .unwrap();
        (0..3000)
            .map(|k| {
                let q = DVector::from_element(1, 0.3 + rate * k as f64 * dt);
                sensors.measure_state(&q, &DVector::from_element(1, rate));
                sensors.qd()[0]
            })
            .collect()
    };
    let raw = run("");
    assert_eq!(raw[0], 0.0, "no earlier reading");
    let (mut zeros, mut quanta) = (0, 0);
    for v in &raw[1..] {
        if *v == 0.0 {
            zeros += 1;
        } else {
            assert!((v - quantum).abs() < 1e-9 * quantum, "{v} is one quantum");
            quanta += 1;
        }
    }
    assert!(zeros > 0 && quanta > 0, "{zeros} zeros, {quanta} quanta");
    let mean = raw[1..].iter().sum::<f64>() / (raw.len() - 1) as f64;
    assert!(
        (mean - rate).abs() < quantum / raw.len() as f64 * 2.0,
        "{mean}"
    );
    let filtered = run("qd_cutoff = 5.0");
    let jitter = |v: &[f64]| v.iter().map(|x| (x - rate).abs()).fold(0.0, f64::max);
    assert!(jitter(&filtered[1000..]) < 0.2 * jitter(&raw[1000..]));
    // q̇'s own settings are refused with the encoder.
    let e = toml::from_str::<SensorConfig>("qd_source = \"encoder\"\nqd_sigma = 0.1")
        .unwrap()
        .build(1, dt)
        .unwrap_err();
    assert_eq!(e.field, "qd_sigma");
}

/// The observer is given the commanded torque: with `tau_delay = 2` the engine applies
/// `τ_cmd` of two steps before (bit for bit, nothing clamps), and before the contact (an exact
/// model, an exact state) the residual is the difference `τ_cmd − τ` through the observer's
/// own first-order filter, `r_k = ((1 − ½K dt) r_{k−1} + K dt (τ_cmd − τ)_{k−1}) / (1 + ½K dt)`,
/// up to the engine's departure from the model (4e-4 N·m on joint 2 in these 3 s without the
/// delay). Given the applied torque, the residual would stay at that 4e-4 N·m while the
/// delay's difference reaches 6e-3 N·m on joint 2.
#[test]
fn the_observer_sees_the_torque_delay_as_external_torque() {
    let trace = simulate(
        &scene("case2_engine_observer", &["sensing.tau_delay=2"]),
        3.0,
    );
    let (k_o, dt) = (50.0, 1e-3);
    for i in 1..=7 {
        let (cmd, tau) = (
            trace.column(&format!("tau_cmd{i}")).unwrap(),
            trace.column(&format!("tau{i}")).unwrap(),
        );
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&tau[2..]), bits(&cmd[..cmd.len() - 2]), "joint {i}");
        let r = trace.column(&format!("tau_msr{i}")).unwrap();
        let (mut expect, mut worst, mut peak) = (0.0, 0.0f64, 0.0f64);
        for k in 1..r.len() {
            let a = 0.5 * k_o * dt;
            expect = ((1.0 - a) * expect + k_o * dt * (cmd[k - 1] - tau[k - 1])) / (1.0 + a);
            worst = worst.max((r[k] - expect).abs());
            peak = peak.max(expect.abs());
        }
        assert!(worst < 1e-3, "joint {i}: {worst} against {peak}");
        if i == 2 {
            assert!(peak > 4e-3, "joint {i}: the delay shows ({peak} N·m)");
        }
    }
}

/// A delayed measurement changes the run (the controller sees the old state) but the run's
/// true columns stay those of the plant: the tool position is the true one.
#[test]
fn the_record_keeps_the_true_state() {
    let plain = simulate(&scene("case2_engine_msr", &[]), 0.2);
    let noisy = simulate(&scene("case2_engine_msr", &["sensing.q_sigma=1e-3"]), 0.2);
    // Step 0: the same true state, a different measurement.
    assert_eq!(plain.row(0)[..15], noisy.row(0)[..15], "t, q, q̇ of step 0");
    let (ee, ee_noisy) = (plain.column("ee_x").unwrap(), noisy.column("ee_x").unwrap());
    assert_eq!(
        ee[0].to_bits(),
        ee_noisy[0].to_bits(),
        "ee is the true tool position"
    );
    assert_ne!(plain.column("q_meas1"), noisy.column("q_meas1"));
}

/// The pseudo-inertia `J = [[Σ, h], [hᵀ, m]]` about the body origin (`Σ = ½ tr(I_O) 1 −
/// I_O`): a rigid body's inertia is physical iff `J ≻ 0` (Wensing et al. 2017).
fn pseudo_inertia(x: &Inertia) -> Matrix4<f64> {
    let sigma = Matrix3::identity() * (0.5 * x.i_o.trace()) - x.i_o;
    let mut j = Matrix4::zeros();
    j.fixed_view_mut::<3, 3>(0, 0).copy_from(&sigma);
    j.fixed_view_mut::<3, 1>(0, 3).copy_from(&x.h);
    j.fixed_view_mut::<1, 3>(3, 0).copy_from(&x.h.transpose());
    j[(3, 3)] = x.mass;
    j
}

/// `Σ` about the centre of mass: its diagonal holds the second moments along the body axes.
fn second_moments(x: &Inertia) -> Matrix3<f64> {
    let i_c = x.inertia_at_com();
    Matrix3::identity() * (0.5 * i_c.trace()) - i_c
}

fn assert_physical(model: &RobotModel) {
    for b in &model.bodies[1..] {
        let i_c = b.inertia.inertia_at_com();
        assert!(
            (i_c - i_c.transpose()).norm() < 1e-15,
            "{}: symmetric",
            b.name
        );
        assert!(
            i_c.cholesky().is_some(),
            "{}: I_c positive definite",
            b.name
        );
        assert!(
            pseudo_inertia(&b.inertia).cholesky().is_some(),
            "{}: J ≻ 0",
            b.name
        );
        assert_eq!(
            validate_inertial(b.inertia.mass, &i_c),
            Ok(()),
            "{}",
            b.name
        );
    }
}

/// `±10 %` at random: every body of the controller's model stays physical, each mass, centre
/// of mass coordinate and second moment is off by at most 10 % and some by more than 5 %;
/// the engine's model is the URDF's, untouched; the seed fixes the draw.
#[test]
fn a_random_model_error_stays_physical_and_within_its_percentage() {
    let s = scene("case2_engine_nomsr_model10", &[]);
    let truth = common::lwr();
    let model = s
        .controller_model
        .as_ref()
        .expect("a controller model of its own");
    assert_physical(model);
    let mut largest = 0.0f64;
    for (b, t) in model.bodies[1..].iter().zip(&truth.bodies[1..]) {
        let (x, y) = (&b.inertia, &t.inertia);
        let mut ratios = vec![x.mass / y.mass];
        let (c, c0) = (x.com(), y.com());
        ratios.extend((0..3).filter(|&a| c0[a].abs() > 1e-9).map(|a| c[a] / c0[a]));
        let (sm, sm0) = (second_moments(x), second_moments(y));
        ratios.extend((0..3).map(|a| sm[(a, a)] / sm0[(a, a)]));
        for r in ratios {
            assert!((r - 1.0).abs() <= 0.1 + 1e-12, "{}: factor {r}", b.name);
            largest = largest.max((r - 1.0).abs());
        }
    }
    assert!(largest > 0.05, "the error is there: {largest}");
    for (b, t) in s.model.bodies.iter().zip(&truth.bodies) {
        assert_eq!(b.inertia, t.inertia, "the plant is the URDF");
    }
    let again = scene("case2_engine_nomsr_model10", &[]);
    let other = scene("case2_engine_nomsr_model10", &["robot.model_error.seed=2"]);
    let inertias = |s: &Scene| -> Vec<Inertia> {
        s.control_model().bodies.iter().map(|b| b.inertia).collect()
    };
    assert_eq!(inertias(&again), inertias(&s));
    assert_ne!(inertias(&other), inertias(&s));
}

/// Given factors are applied exactly: mass ×1.2, centre of mass ×0.9, rotational inertia
/// about the centre of mass ×1.1 on every body; one factor per body for the mass.
#[test]
fn given_factors_are_applied_exactly() {
    let s = scene(
        "case2_engine_nomsr",
        &["robot.model_error={ mass = [1.2, 1.2, 1.2, 1.2, 1.2, 1.2, 0.5], com = 0.9, inertia = 1.1 }"],
    );
    let (model, truth) = (s.control_model(), common::lwr());
    assert_physical(model);
    for (k, (b, t)) in model.bodies[1..].iter().zip(&truth.bodies[1..]).enumerate() {
        let (x, y) = (&b.inertia, &t.inertia);
        let km = if k == 6 { 0.5 } else { 1.2 };
        assert!((x.mass - km * y.mass).abs() <= 1e-14 * y.mass, "{}", b.name);
        assert!((x.com() - y.com() * 0.9).norm() <= 1e-14, "{}", b.name);
        let i_c = y.inertia_at_com() * 1.1;
        assert!(
            (x.inertia_at_com() - i_c).norm() <= 1e-12 * i_c.norm(),
            "{}",
            b.name
        );
    }
    let run = simulate(&s, 0.2);
    assert!(run.column("q7").unwrap().iter().all(|x| x.is_finite()));
}

/// Bad values name their field; the torque sensor's settings need the sensor.
#[test]
fn bad_settings_name_their_field() {
    let load = |set: &str| {
        Scene::load(
            &common::repo("scenes/case2_engine_nomsr.toml"),
            &[set.to_string()],
        )
        .expect_err(set)
        .to_string()
    };
    let e = load("sensing.q_sigma=[1e-4, 1e-4]");
    assert!(
        e.contains("sensing.q_sigma") && e.contains("expected 7 values"),
        "{e}"
    );
    let e = load("sensing.tau_sigma=0.1");
    assert!(
        e.contains("sensing.tau_sigma") && e.contains("tau_msr.source"),
        "{e}"
    );
    let e = load("robot.model_error.mass=-1.0");
    assert!(
        e.contains("robot.model_error.mass") && e.contains("> 0"),
        "{e}"
    );
    let e = load("robot.model_error.percent=150");
    assert!(e.contains("robot.model_error.percent"), "{e}");
    let e = load("sensing.q_noise=1");
    assert!(e.contains("q_noise"), "{e}");
}

/// `scene run --csv --save` of the real-sensor scene: the CSV ends with `q_meas1..7,
/// qd_meas1..7, tau_cmd1..7` and the recording has their series (`plots/q_meas`,
/// `plots/qd_meas`, `plots/tau_cmd`, one series per joint), one row per step as `plots/q`.
#[test]
fn the_csv_and_the_recording_hold_the_measured_series() {
    let dir = common::scratch("sensing");
    let (csv, rrd) = (dir.join("real.csv"), dir.join("real.rrd"));
    common::scene_ok(&[
        "run",
        "scenes/case2_engine_msr_real.toml",
        "--duration",
        "0.1",
        "--csv",
        csv.to_str().unwrap(),
        "--save",
        rrd.to_str().unwrap(),
    ]);
    let text = std::fs::read_to_string(&csv).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let tail: Vec<String> = ["q_meas", "qd_meas", "tau_cmd"]
        .iter()
        .flat_map(|g| (1..=7).map(move |i| format!("{g}{i}")))
        .collect();
    assert_eq!(header[header.len() - 21..], tail[..]);
    let summary = common::read_rrd(&rrd);
    let rows = |e: &str| summary["entities"][e]["rows"].as_u64().unwrap_or(0);
    assert!(rows("/plots/q") > 0);
    for e in ["/plots/q_meas", "/plots/qd_meas", "/plots/tau_cmd"] {
        assert!(rows(e) > 0, "{e}");
        let width = common::rrd::scalar_series(&rrd, e)
            .first()
            .map(|(_, v)| v.len());
        assert_eq!(width, Some(7), "{e}: a series per joint");
    }
}

/// The sensors' per-step methods allocate nothing (every stage configured, `q̇` measured on
/// its own or from the encoder).
#[test]
fn the_sensors_allocate_nothing_per_step() {
    for source in [
        "qd_sigma = 1e-2\nqd_source = \"independent\"",
        "qd_source = \"encoder\"",
    ] {
        sensors_allocate_nothing(&format!(
            "seed = 1\nq_sigma = 1e-4\nq_counts = 4096\n{source}\nqd_cutoff = 50.0\n\
             tau_sigma = 0.1\ntau_bias = 0.2\ntau_cutoff = 80.0\ndelay = 3\ntau_delay = 2"
        ));
    }
}

fn sensors_allocate_nothing(text: &str) {
    let config: SensorConfig = toml::from_str(text).unwrap();
    let mut sensors = config.build(7, 1e-3).unwrap();
    let (q, qd, tau) = (
        DVector::from_element(7, 0.3),
        DVector::from_element(7, -0.1),
        DVector::from_element(7, 2.0),
    );
    sensors.measure_state(&q, &qd);
    let n = common::alloc::allocations(|| {
        for _ in 0..100 {
            sensors.measure_state(&q, &qd);
            sensors.measure_tau(&tau);
            sensors.delay_torque(&tau);
        }
    });
    assert_eq!(n, 0);
}

/// `robot.plant_urdf`: the engine simulates another URDF of the same joints (here one link
/// 10 % heavier) while the controller keeps `robot.urdf`; a plant of other joints is refused.
#[test]
fn a_second_urdf_can_be_the_plant() {
    let dir = common::scratch("sensing");
    let text = std::fs::read_to_string(common::repo("robots/lwr4.urdf")).unwrap();
    assert_eq!(text.matches(r#"<mass value="2.30344"/>"#).count(), 2);
    let heavy = dir.join("lwr4_heavy.urdf");
    std::fs::write(
        &heavy,
        text.replacen(
            r#"<mass value="2.30344"/>"#,
            r#"<mass value="2.533784"/>"#,
            1,
        ),
    )
    .unwrap();
    let set = format!("robot.plant_urdf={:?}", heavy.to_str().unwrap());
    let s = scene("case2_engine_nomsr", &[&set]);
    let (plant, model) = (&s.model, s.control_model());
    let changed: Vec<usize> = (1..=7)
        .filter(|&i| plant.bodies[i].inertia != model.bodies[i].inertia)
        .collect();
    assert_eq!(changed.len(), 1, "one body differs");
    let b = changed[0];
    assert!((plant.bodies[b].inertia.mass / model.bodies[b].inertia.mass - 1.1).abs() < 1e-6);
    for (m, t) in model.bodies.iter().zip(&common::lwr().bodies) {
        assert_eq!(m.inertia, t.inertia, "the controller keeps robot.urdf");
    }
    let run = simulate(&s, 0.2);
    assert!(run.column("q3").unwrap().iter().all(|x| x.is_finite()));
    let other = dir.join("lwr4_renamed.urdf");
    std::fs::write(&other, text.replace("joint_7", "wrist_roll")).unwrap();
    let set = format!("robot.plant_urdf={:?}", other.to_str().unwrap());
    let e = Scene::load(&common::repo("scenes/case2_engine_nomsr.toml"), &[set])
        .expect_err("other joints")
        .to_string();
    assert!(
        e.contains("robot.plant_urdf") && e.contains("wrist_roll"),
        "{e}"
    );
}
