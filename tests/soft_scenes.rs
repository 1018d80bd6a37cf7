//! Soft contact in scenes (issue 18, items 3–5): the torso approach's peak force does not
//! depend on the step; the safety figures, their events and summary lines; bad soft-contact
//! input is a one-line error naming the field.

mod common;

use std::sync::atomic::AtomicBool;

use nullspace::record::{summary_table, EventKind};
use nullspace::scene::{run, NoSink, RunOutcome, Scene};

fn outcome(name: &str, set: &[&str], duration: f64) -> RunOutcome {
    let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
    let s = Scene::load(&common::repo(&format!("scenes/{name}.toml")), &set)
        .unwrap_or_else(|e| panic!("{name}: {e}"));
    let out = run(&s, Some(duration), &mut NoSink, &AtomicBool::new(false)).expect("runs");
    assert!(out.stopped.is_none(), "{name}: {:?}", out.stopped);
    out
}

/// A torso (chest, 25 N/mm) walking into the elbow: the peak force at dt = 1 ms and at
/// 0.25 ms agree within 10 % (the rigid contact's was 1/dt: 2204 N and 8078 N).
#[test]
fn torso_peak_force_does_not_depend_on_the_step() {
    let peak = |dt: &str| {
        let out = outcome("torso_approach", &[dt], 13.5);
        out.summary.safety[0].peak_force
    };
    let (p1, p4) = (peak("engine.dt=0.001"), peak("engine.dt=0.00025"));
    eprintln!("torso peak force: {p1:.2} N at 1 ms, {p4:.2} N at 0.25 ms");
    assert!(p1 > 20.0, "no contact: {p1}");
    assert!((p1 - p4).abs() < 0.1 * p4, "{p1} vs {p4}");
}

/// The safety figures: peak force and pressure with their ratios to the limits, impulse;
/// lowering `max_force` below the peak gives an event and a summary count.
#[test]
fn safety_figures_events_and_summary_lines() {
    let out = outcome("torso_approach", &["obstacles.0.max_force=30.0"], 13.5);
    let s = &out.summary.safety[0];
    eprintln!("{s:?}");
    assert_eq!(s.name, "torso");
    assert!(s.peak_force > 30.0 && s.force_ratio().unwrap() > 1.0);
    assert!(s.force_exceeded >= 1);
    let p = s.peak_pressure.expect("soft contact has an area");
    assert!(p > 0.0 && p < 110.0, "pressure {p}");
    assert!(s.impulse > 0.0);
    let events: Vec<_> = out
        .trace
        .events
        .iter()
        .filter(|e| e.kind == EventKind::LimitExceeded(0))
        .collect();
    assert_eq!(events.len(), s.force_exceeded, "{events:?}");
    assert!(
        events[0].text.contains("above max_force 30 N"),
        "{}",
        events[0].text
    );
    let table = summary_table(std::slice::from_ref(&out.summary));
    for line in [
        "torso: peak force",
        "torso: peak pressure",
        "torso: impulse",
    ] {
        assert!(table.contains(line), "{line} missing:\n{table}");
    }
    assert!(table.contains("× limit"), "{table}");
}

/// A scene without soft contact or limits has no safety lines (its summary is unchanged).
#[test]
fn rigid_scenes_have_no_safety_lines() {
    let out = outcome("case2_engine_msr", &[], 0.1);
    assert!(out.summary.safety.is_empty());
    assert!(!summary_table(&[out.summary]).contains("peak pressure"));
}

/// Bad soft-contact input: one line naming the file and the field.
#[test]
fn bad_soft_contact_input_names_the_field() {
    let cases = [
        (
            "obstacles.0.contact_stiffness=-1.0",
            "obstacles[0].contact_stiffness",
        ),
        (
            "obstacles.0.contact_damping=-5.0",
            "obstacles[0].contact_damping",
        ),
        ("obstacles.0.max_pressure=0.0", "obstacles[0].max_pressure"),
        ("contact.model=\"ideal\"", "obstacles[0].contact_stiffness"),
        ("obstacles.0.friction=-0.5", "obstacles[0].friction"),
        (
            "obstacles.0.contact_exponent=1.5",
            "obstacles[0].contact_exponent",
        ),
        (
            "obstacles.0.contact_model=\"hertz\"",
            "obstacles[0].contact_model",
        ),
    ];
    for (set, field) in cases {
        let e = Scene::load(
            &common::repo("scenes/torso_approach.toml"),
            &[set.to_string()],
        )
        .err()
        .unwrap_or_else(|| panic!("{set} accepted"))
        .to_string();
        eprintln!("{e}");
        assert!(
            e.contains("torso_approach.toml") && e.contains(field),
            "{set}: {e}"
        );
        assert_eq!(e.trim().lines().count(), 1, "{e}");
    }
}

/// The recording of a scene with safety figures holds them as a document (`/safety`) and its
/// limit events in the log.
#[test]
fn recording_holds_the_safety_figures() {
    let rrd = common::scratch("soft_scenes").join("torso.rrd");
    let out = common::scene_ok(&[
        "run",
        "scenes/torso_approach.toml",
        "--duration",
        "13.2",
        "--set",
        "obstacles.0.max_force=30.0",
        "--save",
        rrd.to_str().unwrap(),
    ]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("torso: peak force"), "{text}");
    let s = common::read_rrd(&rrd);
    assert!(!s["entities"]["/safety"].is_null(), "no /safety document");
}

/// The soft-contact warnings of a run: its `Warning` events that say a contact chatters.
fn chatter_warnings(out: &RunOutcome) -> Vec<String> {
    out.trace
        .events
        .iter()
        .filter(|e| e.kind == EventKind::Warning && e.text.contains("chatters"))
        .map(|e| e.text.clone())
        .collect()
}

/// A soft contact that chatters (the 0.45-kg hand at 75 N/mm with 200 N·s/m at dt = 1 ms:
/// in contact every other step, `sim::SoftChatter`) is a warning naming the obstacle, the
/// link and its damping number, once; the scene's own damping (50 N·s/m) and the forearm
/// scenes' 200 N·s/m on the heavier forearm give none.
#[test]
fn a_chattering_soft_contact_is_a_warning() {
    let out = outcome("hand_press", &["obstacles.0.contact_damping=200.0"], 13.0);
    let w = chatter_warnings(&out);
    eprintln!("{w:?}");
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(
        w[0].contains("soft contact of hand on ") && w[0].contains("c·dt/m = "),
        "{}",
        w[0]
    );
    let number: f64 = w[0]
        .split("c·dt/m = ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|n| n.parse().ok())
        .expect("a damping number");
    assert!(number > 1.0, "{number}");
    assert!(chatter_warnings(&outcome("hand_press", &[], 13.0)).is_empty());
    let forearm = outcome("case2_engine_msr_soft", &[], 17.0);
    assert!(!forearm.summary.safety.is_empty());
    assert!(chatter_warnings(&forearm).is_empty());
}
