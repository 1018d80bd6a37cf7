//! The scenes of stack changes (issue 31): `handover` and `insert_clearance`, each with an
//! `_instant` twin that makes the same changes at once. During a transition the torque
//! changes per step no more than 1 N·m above the run's largest change outside transitions;
//! the twins step it by several N·m. The trace carries each task's level and activation,
//! the events mark each change, and bad `[[events]]` are one-line errors naming the event.

mod common;

use std::sync::atomic::AtomicBool;

use nullspace::record::{EventKind, Trace};
use nullspace::scene::{run, NoSink, Scene};

fn run_scene(name: &str, overrides: &[String]) -> Trace {
    let path = common::repo(&format!("scenes/{name}.toml"));
    let s = Scene::load(&path, overrides).expect("scene");
    let out = run(&s, None, &mut NoSink, &AtomicBool::new(false)).expect("run starts");
    assert!(out.stopped.is_none(), "{name}: {:?}", out.stopped);
    out.trace
}

/// The largest per-step torque change (max over joints) inside and outside the transitions
/// (a step is inside when a level or an activation changes, or an activation is strictly
/// between 0 and 1), after the first 50 steps.
fn torque_steps(trace: &Trace) -> (f64, f64) {
    let col = |c: &str| trace.column(c).unwrap_or_else(|| panic!("no column {c}"));
    let tau: Vec<Vec<f64>> = (1..=7).map(|i| col(&format!("tau{i}"))).collect();
    let tasks = trace.task_count();
    let stack: Vec<Vec<f64>> = (1..=tasks)
        .flat_map(|k| [format!("task{k}_level"), format!("task{k}_activation")])
        .map(|c| col(&c))
        .collect();
    let (mut inside, mut outside) = (0.0_f64, 0.0_f64);
    for s in 50..trace.len() {
        let d = tau
            .iter()
            .map(|t| (t[s] - t[s - 1]).abs())
            .fold(0.0, f64::max);
        let changing = stack.iter().any(|c| c[s] != c[s - 1])
            || stack
                .iter()
                .skip(1)
                .step_by(2)
                .any(|a| a[s] > 0.0 && a[s] < 1.0);
        if changing {
            inside = inside.max(d);
        } else {
            outside = outside.max(d);
        }
    }
    (inside, outside)
}

#[test]
fn transitions_add_no_torque_step_in_the_scenes() {
    for name in ["handover", "insert_clearance"] {
        let (inside, outside) = torque_steps(&run_scene(name, &[]));
        let instant = format!("{name}_instant");
        let (at_once, outside_at_once) = torque_steps(&run_scene(&instant, &[]));
        eprintln!(
            "{name}: largest step {inside:.4} N·m in transitions, {outside:.3} outside; \
             {instant}: {at_once:.3} N·m at the changes, {outside_at_once:.3} outside"
        );
        assert!(inside <= outside + 1.0, "{name}: {inside} vs {outside}");
        assert!(inside < 0.1, "{name}: {inside} N·m in a transition");
        assert!(at_once > 3.0, "{instant}: only {at_once} N·m at once");
    }
}

/// The handover's order over time: the elbow below the tool, then leading, then below it
/// again, then gone; its activation runs 0 → 1 over the insertion; one start and one end
/// event per change; the leader holds its task.
#[test]
fn the_handover_changes_the_order_as_its_events_say() {
    let trace = run_scene("handover", &[]);
    let (t, elbow, act) = (
        trace.column("t").unwrap(),
        trace.column("task2_level").unwrap(),
        trace.column("task2_activation").unwrap(),
    );
    let at = |time: f64| t.iter().position(|&x| x >= time - 1e-9).unwrap();
    assert_eq!((elbow[at(5.0)], act[at(5.0)]), (0.0, 0.0));
    assert_eq!(elbow[at(10.1)], 2.0);
    assert!(act[at(10.15)] > 0.2 && act[at(10.15)] < 0.8);
    assert_eq!((elbow[at(12.0)], act[at(12.0)]), (1.0, 1.0));
    assert_eq!(elbow[at(16.0)], 2.0);
    assert_eq!((elbow[at(19.5)], act[at(19.5)]), (0.0, 0.0));
    let starts = trace
        .events
        .iter()
        .filter(|e| e.kind == EventKind::TransitionStart);
    let ends = trace
        .events
        .iter()
        .filter(|e| e.kind == EventKind::TransitionEnd);
    assert_eq!((starts.count(), ends.count()), (4, 4));
    assert!(trace
        .events
        .iter()
        .any(|e| e.kind == EventKind::Stack && e.text.contains("1 elbow")));
    // Leading, link 4 reaches its point (1 cm up) and the tool's pose gives way.
    let (tool, link4) = (
        trace.column("task1_err").unwrap(),
        trace.column("task2_err").unwrap(),
    );
    assert!(
        link4[at(13.0)] < 1e-4 && tool[at(13.0)] > 1e-2,
        "{} {}",
        link4[at(13.0)],
        tool[at(13.0)]
    );
    assert!(
        tool[at(17.0)] < 1e-3,
        "the tool recovers: {}",
        tool[at(17.0)]
    );
}

/// A scene without events has no level or activation columns.
#[test]
fn scenes_without_events_have_no_stack_columns() {
    let path = common::repo("scenes/case2_engine_msr.toml");
    let s = Scene::load(&path, &[]).unwrap();
    assert!(!s.extra_columns.iter().any(|c| c.ends_with("_level")));
}

/// Bad events: one line naming the event, its index and time; `--set` reaches every field.
#[test]
fn bad_events_are_refused_at_load() {
    let path = common::repo("scenes/handover.toml");
    let load = |set: &[&str]| {
        let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
        Scene::load(&path, &set)
            .map(|_| ())
            .map_err(|e| e.to_string())
    };
    load(&["events.0.t=9.5"]).expect("--set moves an event");
    let cases: [(&[&str], &str); 9] = [
        (&["events.0.task=\"elbw\""], "events[0].task (t = 10 s)"),
        (&["events.0.action=\"jump\""], "events[0].action"),
        (
            &["events.1.t=25.0"],
            "events[1].t (t = 25 s): must be within the run",
        ),
        (
            &["events.0.level=7"],
            "events[0] (t = 10 s): level 7 is out of range: the stack then has levels 1 to 3",
        ),
        (
            &["events.1.t=10.1"],
            "events[1].t (t = 10.1 s): changes a task that is still changing",
        ),
        (
            &["events.3.action=\"insert\"", "events.3.level=1"],
            "events[3] (t = 18 s): \"elbow\" is already active",
        ),
        (
            &["events.0.action=\"remove\""],
            "events[0] (t = 10 s): \"elbow\" is not active",
        ),
        (&["events.0.duration=-1.0"], "events[0].duration"),
        (&["events.1.tasks=[\"tool\"]"], "events[1].tasks"),
    ];
    for (set, want) in cases {
        let e = load(set).expect_err(want);
        assert!(e.contains(want), "{set:?}: {e}");
        assert!(e.contains("handover.toml"), "{e}");
        assert_eq!(e.lines().count(), 1, "{e}");
    }
}

/// What the user sees in the recording: each task's level and activation as series, the
/// changes in the events log, and the `stack` document with the order over time (the
/// elbow leading at one write).
#[test]
fn the_recording_shows_the_stack() {
    let file = common::scratch("transitions").join("handover.rrd");
    let out = common::scene_ok(&[
        "run",
        "scenes/handover.toml",
        "--save",
        file.to_str().unwrap(),
    ]);
    assert!(out.status.success());
    let summary = common::read_rrd(&file);
    let entities = summary["entities"].as_object().unwrap();
    for e in [
        "/plots/task_level",
        "/plots/task_activation",
        "/stack",
        "/events",
    ] {
        assert!(
            entities.contains_key(e),
            "{e} missing: {:?}",
            entities.keys()
        );
    }
    let chunks = common::rrd::chunks(&file);
    let texts: Vec<String> = chunks
        .iter()
        .filter(|(bp, c)| !bp && c.entity_path().to_string() == "/stack")
        .flat_map(|(_, c)| common::rrd::chunk_strings(c, "TextDocument:text"))
        .collect();
    assert!(texts.len() >= 5, "{texts:?}");
    assert!(texts.iter().any(|t| t.contains("1. elbow")), "{texts:?}");
    assert!(
        texts[0].contains("1. tool") && !texts[0].contains("elbow"),
        "{texts:?}"
    );
}
