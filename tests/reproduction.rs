//! The qualitative results of the paper's simulation study (Section 7), on the scenes in
//! `scenes/`, with the measures of `docs/reproduction.md` and `docs/contact.md`.
//!
//! Case I (Figs. 1–2): with DLS the joints keep oscillating after task 3 turns singular, with
//! the damped treatment (30)+(31) they come to rest; the posture variant (K = 2I) ends with a
//! larger task-3 error than K = 0. Case II (Figs. 3–4), with the ideal and with the
//! engine-resolved contact: with τ_msr the main-task error stays below 1e-4 m during the
//! contact; without it the error is of the order of millimetres and returns below 1e-4 m; the
//! orientation yields during the contact and recovers.

mod common;

use std::sync::atomic::AtomicBool;
use std::sync::OnceLock;

use nullspace::record::Trace;
use nullspace::scene::{run, NoSink, Scene};

fn simulate(name: &str) -> Trace {
    let s = Scene::load(&common::repo(&format!("scenes/{name}.toml")), &[])
        .unwrap_or_else(|e| panic!("{name}: {e}"));
    let out = run(&s, None, &mut NoSink, &AtomicBool::new(false)).expect("run starts");
    assert!(out.stopped.is_none(), "{name}: {:?}", out.stopped);
    out.trace
}

/// Runs the scenes two at a time (the machine has two cores).
fn simulate_all(names: &[&'static str]) -> Vec<(&'static str, Trace)> {
    names
        .chunks(2)
        .flat_map(|pair| {
            std::thread::scope(|s| {
                let handles: Vec<_> = pair
                    .iter()
                    .map(|&n| s.spawn(move || (n, simulate(n))))
                    .collect();
                handles
                    .into_iter()
                    .map(|h| h.join().expect("simulation thread"))
                    .collect::<Vec<_>>()
            })
        })
        .collect()
}

fn col(trace: &Trace, name: &str) -> Vec<f64> {
    trace
        .column(name)
        .unwrap_or_else(|| panic!("no column {name}"))
}

/// Rows with `t0 ≤ t < t1`.
fn rows(trace: &Trace, t0: f64, t1: f64) -> Vec<usize> {
    let t = col(trace, "t");
    (0..t.len()).filter(|&i| t0 <= t[i] && t[i] < t1).collect()
}

fn max_over(x: &[f64], idx: &[usize]) -> f64 {
    idx.iter().map(|&i| x[i]).fold(f64::NEG_INFINITY, f64::max)
}

/// RMS of the joint-speed norm ‖q̇‖ over the rows `idx` (rad/s): the oscillation measure.
fn rms_joint_speed(trace: &Trace, idx: &[usize]) -> f64 {
    let qd: Vec<Vec<f64>> = (1..=trace.joints())
        .map(|j| col(trace, &format!("qd{j}")))
        .collect();
    let sum: f64 = idx
        .iter()
        .map(|&i| qd.iter().map(|c| c[i] * c[i]).sum::<f64>())
        .sum();
    (sum / idx.len() as f64).sqrt()
}

/// ‖x_d − x‖ of the tool position per row (m).
fn position_error(trace: &Trace) -> Vec<f64> {
    let c: Vec<Vec<f64>> = ["ee_x", "ee_y", "ee_z", "ee_xd", "ee_yd", "ee_zd"]
        .iter()
        .map(|n| col(trace, n))
        .collect();
    (0..trace.len())
        .map(|i| {
            (0..3)
                .map(|a| (c[a][i] - c[a + 3][i]).powi(2))
                .sum::<f64>()
                .sqrt()
        })
        .collect()
}

/// The rotation angle of the orientation error, `2 acos|η|` (rad), per row.
fn orientation_angle(trace: &Trace) -> Vec<f64> {
    col(trace, "ori_eta")
        .iter()
        .map(|eta| 2.0 * eta.abs().min(1.0).acos())
        .collect()
}

/// The rows of the contact: from the first to the last step with `contact_active`.
fn contact_rows(trace: &Trace) -> (usize, usize) {
    let a = col(trace, "contact_active");
    let first = a.iter().position(|&x| x > 0.5).expect("a contact");
    let last = a.iter().rposition(|&x| x > 0.5).expect("a contact");
    (first, last)
}

fn case1() -> &'static [(&'static str, Trace)] {
    static RUNS: OnceLock<Vec<(&'static str, Trace)>> = OnceLock::new();
    RUNS.get_or_init(|| simulate_all(&["case1_dls", "case1_damped", "case1_posture"]))
}

fn case2() -> &'static [(&'static str, Trace)] {
    static RUNS: OnceLock<Vec<(&'static str, Trace)>> = OnceLock::new();
    RUNS.get_or_init(|| {
        simulate_all(&[
            "case2_ideal_msr",
            "case2_engine_msr",
            "case2_ideal_nomsr",
            "case2_engine_nomsr",
            "case2_ideal_observer",
            "case2_engine_observer",
        ])
    })
}

fn trace_of(runs: &'static [(&'static str, Trace)], name: &str) -> &'static Trace {
    &runs
        .iter()
        .find(|(n, _)| *n == name)
        .unwrap_or_else(|| panic!("no run {name}"))
        .1
}

fn case1_trace(name: &str) -> &'static Trace {
    trace_of(case1(), name)
}

/// Task 3 turns singular near t ≈ 5.5 s (Fig. 1) in every variant; tasks 1–2 are kept.
#[test]
fn case1_task3_turns_singular_near_5_5_s_and_tasks_1_2_are_kept() {
    for (name, trace) in case1() {
        let t = col(trace, "t");
        let sigma = col(trace, "task3_sigma");
        let first = sigma.iter().position(|&s| s < 0.01).expect("σ₃ < ε");
        assert!(
            (5.3..5.7).contains(&t[first]),
            "{name}: σ₃ < ε first at {} s",
            t[first]
        );
        let late = rows(trace, 7.0, 20.0);
        let e1 = max_over(&col(trace, "task1_err"), &late);
        let e2 = max_over(&col(trace, "task2_err"), &late);
        assert!(
            e1 < 1e-4 && e2 < 1e-4,
            "{name}: tasks 1–2 after 7 s: {e1:e}, {e2:e}"
        );
    }
}

/// Fig. 1 against Fig. 2: RMS ‖q̇‖ over 10–20 s, long after the crossing. Measured: DLS
/// 2.25 rad/s (a ~8.4 Hz oscillation to the end), damped (K = 0) 5.5e-5, posture 2.5e-3 rad/s;
/// ratios 4.1e4 and 900.
#[test]
fn case1_dls_oscillates_clearly_more_than_the_damped_variants() {
    let late = |n| rms_joint_speed(case1_trace(n), &rows(case1_trace(n), 10.0, 20.0));
    let (dls, damped, posture) = (
        late("case1_dls"),
        late("case1_damped"),
        late("case1_posture"),
    );
    eprintln!("RMS ‖q̇‖ 10–20 s: DLS {dls:e}, damped {damped:e}, posture {posture:e}");
    assert!(dls > 0.5, "DLS oscillation {dls} rad/s");
    assert!(dls / damped > 1e3, "DLS / damped = {}", dls / damped);
    assert!(dls / posture > 1e2, "DLS / posture = {}", dls / posture);
}

/// Fig. 2: with K = 2I towards q_ds the posture term competes with task 3 at its priority,
/// so task 3 ends further from its target than with K = 0. Measured at 20 s: 0.04257 against
/// 0.04238 rad — K = 0 ends where task 3 is best given tasks 1–2 (σ₃ → 0), the posture term
/// holds the arm off that point.
#[test]
fn case1_posture_ends_with_a_larger_task3_error_than_k0() {
    let last = |n| *col(case1_trace(n), "task3_err").last().expect("rows");
    let (k0, posture) = (last("case1_damped"), last("case1_posture"));
    eprintln!("task-3 error at 20 s: K = 0 {k0}, K = 2I {posture}");
    assert!(posture - k0 > 1e-4, "K = 2I {posture} against K = 0 {k0}");
    assert!(posture < 0.05, "task 3 bounded: {posture}");
}

/// With τ_msr (Eq. 32, perfect sensor) the main task does not feel the contact: measured
/// max ‖x_d − x‖ during the contact 1.8e-5 m (ideal), 2.5e-5 m (engine; 5.5e-5 m before the
/// read τ_ext was the applied one, issue 18).
#[test]
fn case2_with_tau_msr_keeps_the_main_task_during_contact() {
    for name in ["case2_ideal_msr", "case2_engine_msr"] {
        let trace = trace_of(case2(), name);
        let (first, last) = contact_rows(trace);
        assert!(last - first > 3000, "{name}: contact for over 3 s");
        let e = position_error(trace);
        let during = e[first..=last].iter().fold(0.0f64, |a, &b| a.max(b));
        assert!(during < 1e-4, "{name}: error during contact {during:e} m");
    }
}

/// Issue 18: the perfect sensor on the engine contact holds the tool as tightly as on the
/// ideal contact while the forearm is held still (12.5–16 s): measured 7.5e-6 m against
/// 1.2e-5 m (5.5e-5 m before the read τ_ext was the generalized force Rapier applied).
#[test]
fn case2_engine_sensor_holds_the_tool_as_tightly_as_the_ideal() {
    let hold = |name: &str| {
        let trace = trace_of(case2(), name);
        max_over(&position_error(trace), &rows(trace, 12.5, 16.0))
    };
    let (ideal, engine) = (hold("case2_ideal_msr"), hold("case2_engine_msr"));
    eprintln!("tool error while held: ideal {ideal:.2e} m, engine {engine:.2e} m");
    assert!(engine <= ideal, "engine {engine:e} vs ideal {ideal:e}");
}

/// Without τ_msr (Eq. 36 with J₁#, M_d = M) the main task yields by millimetres during the
/// contact and returns below 1e-4 m after it: measured 7.2 mm (ideal) and 11.9 mm (engine),
/// below 1e-4 m for good 0.5 s after the contact ends.
#[test]
fn case2_without_tau_msr_yields_by_millimetres_and_recovers() {
    for name in ["case2_ideal_nomsr", "case2_engine_nomsr"] {
        let trace = trace_of(case2(), name);
        let (first, last) = contact_rows(trace);
        let t = col(trace, "t");
        let e = position_error(trace);
        let during = e[first..=last].iter().fold(0.0f64, |a, &b| a.max(b));
        let after = max_over(&e, &rows(trace, t[last] + 2.0, f64::INFINITY));
        assert!(
            (1e-3..3e-2).contains(&during),
            "{name}: error during contact {during:e} m"
        );
        assert!(after < 1e-4, "{name}: error after contact {after:e} m");
    }
}

/// The orientation, a null-space task, yields during the contact and recovers: measured max
/// angle 9.9° / 3.6° (ideal / engine, with τ_msr) and 5.8° / 1.4° (without), back to < 0.04°
/// at 25 s.
#[test]
fn case2_orientation_yields_during_contact_and_recovers() {
    for name in [
        "case2_ideal_msr",
        "case2_ideal_nomsr",
        "case2_engine_msr",
        "case2_engine_nomsr",
    ] {
        let trace = trace_of(case2(), name);
        let (first, last) = contact_rows(trace);
        let a = orientation_angle(trace);
        let before = a[..first].iter().fold(0.0f64, |x, &y| x.max(y));
        let during = a[first..=last].iter().fold(0.0f64, |x, &y| x.max(y));
        let end = *a.last().expect("rows");
        eprintln!(
            "{name}: orientation error before {before:e}, during {during:e}, end {end:e} rad"
        );
        assert!(during > 1f64.to_radians(), "{name}: yields {during} rad");
        assert!(
            during > 20.0 * before,
            "{name}: before {before}, during {during}"
        );
        assert!(end < 0.1f64.to_radians(), "{name}: recovers to {end} rad");
    }
}

/// The momentum observer (K_O = 50 /s) in place of the sensor: during the steady push
/// (14–16 s) its residual equals τ_ext to within 5 % of τ_ext's size (measured 2.5 % on the
/// ideal, 3.5 % on the engine contact), and the main task keeps within 1 mm (measured 0.35 and
/// 0.63 mm: the observer's 20-ms lag lets the contact's onset through).
#[test]
fn case2_the_momentum_observer_tracks_tau_ext_and_keeps_the_main_task() {
    for name in ["case2_ideal_observer", "case2_engine_observer"] {
        let trace = trace_of(case2(), name);
        let hold = rows(trace, 14.0, 16.0);
        let (mut worst, mut peak) = (0.0f64, 0.0f64);
        for j in 1..=trace.joints() {
            let ext = col(trace, &format!("tau_ext{j}"));
            let msr = col(trace, &format!("tau_msr{j}"));
            for &i in &hold {
                worst = worst.max((ext[i] - msr[i]).abs());
                peak = peak.max(ext[i].abs());
            }
        }
        assert!(peak > 0.5, "{name}: push too weak: {peak}");
        assert!(
            worst < 0.05 * peak,
            "{name}: observer error {worst:e} N·m against τ_ext {peak}"
        );
        let (first, last) = contact_rows(trace);
        let during = position_error(trace)[first..=last]
            .iter()
            .fold(0.0f64, |a, &b| a.max(b));
        assert!(during < 1e-3, "{name}: error during contact {during:e} m");
    }
}
