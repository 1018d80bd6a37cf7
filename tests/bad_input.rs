//! Every kind of bad input docs/scenes.md lists, through the `scene` command as a user meets it:
//! exit code 1 (never 101, a panic), one line on stderr naming the file and the field (link,
//! joint or scene field), no panic message. The library-level messages are checked in
//! `tests/urdf_errors.rs` and `tests/scenes.rs`; this file checks the whole path.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

fn dir() -> PathBuf {
    common::scratch("bad_input")
}

/// Runs `scene run FILE --no-record [extra]` and returns stderr, checking the exit code and
/// the one line; `scene check FILE [extra]` must fail with the same line and exit code.
fn fails(scene: &Path, extra: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_scene"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .arg("run")
        .arg(scene)
        .args(["--no-record", "--duration", "0.01"])
        .args(extra)
        .output()
        .expect("scene runs");
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(1), "exit code for {scene:?}: {err}");
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
    assert!(err.starts_with("error: "), "{err}");
    assert_eq!(
        check(scene, &[&["--duration", "0.01"], extra].concat()),
        (1, err.clone())
    );
    err
}

/// Runs `scene check FILE [extra]`: its exit code and stderr.
fn check(scene: &Path, extra: &[&str]) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_scene"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .arg("check")
        .arg(scene)
        .args(extra)
        .output()
        .expect("scene runs");
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    (out.status.code().unwrap_or(-1), err)
}

/// The LWR scene of Case I with its text edited (`from` → `to`, which must occur) and the
/// URDF path made absolute (or replaced by `urdf`); written as `name.toml`.
fn scene_with(name: &str, edits: &[(&str, &str)], urdf: Option<&Path>) -> PathBuf {
    let mut text = std::fs::read_to_string(common::repo("scenes/case2_engine_msr.toml")).unwrap();
    let urdf = urdf
        .map(Path::to_path_buf)
        .unwrap_or_else(|| common::repo("robots/lwr4.urdf"));
    text = text.replace(
        "urdf = \"../robots/lwr4.urdf\"",
        &format!("urdf = {:?}", urdf.display().to_string()),
    );
    for (from, to) in edits {
        assert!(text.contains(from), "{name}: '{from}' not in the scene");
        text = text.replacen(from, to, 1);
    }
    let path = dir().join(format!("{name}.toml"));
    std::fs::write(&path, text).unwrap();
    path
}

/// The LWR URDF with `from` replaced by `to`, written as `name.urdf`.
fn urdf_with(name: &str, from: &str, to: &str) -> PathBuf {
    let text = std::fs::read_to_string(common::repo("robots/lwr4.urdf")).unwrap();
    assert!(text.contains(from), "{name}: '{from}' not in the URDF");
    let path = dir().join(format!("{name}.urdf"));
    std::fs::write(&path, text.replacen(from, to, 1)).unwrap();
    path
}

#[test]
fn every_urdf_defect_is_one_line_naming_the_file_and_the_element() {
    let end = "</robot>";
    let cases: Vec<(&str, &str, String, &str)> = vec![
        // (name, text replaced, replacement, what the message must name)
        ("malformed", "<robot", "<robot <<".into(), "malformed URDF"),
        (
            "no_root",
            end,
            format!(
                r#"<joint name="j_back" type="fixed"><parent link="tool"/><child link="link_0"/></joint>{end}"#
            ),
            "no root link",
        ),
        (
            "two_roots",
            end,
            format!(r#"<link name="stray"/>{end}"#),
            "'stray'",
        ),
        (
            "loop",
            end,
            format!(
                r#"<joint name="j_extra" type="fixed"><parent link="link_0"/><child link="link_3"/></joint>{end}"#
            ),
            "link 'link_3'",
        ),
        (
            "unknown_joint_type",
            r#"<joint name="joint_4" type="revolute">"#,
            r#"<joint name="joint_4" type="hinge">"#.into(),
            "malformed URDF",
        ),
        (
            "unknown_joint_type_on_a_side_branch",
            end,
            format!(
                r#"<link name="sensor"/><joint name="sensor_joint" type="hinge"><parent link="link_2"/><child link="sensor"/></joint>{end}"#
            ),
            "malformed URDF",
        ),
        (
            "unsupported_joint_type",
            r#"<joint name="joint_4" type="revolute">"#,
            r#"<joint name="joint_4" type="planar">"#.into(),
            "joint 'joint_4'",
        ),
        (
            "missing_link",
            r#"<parent link="link_3"/>"#,
            r#"<parent link="link_9"/>"#.into(),
            "'link_9'",
        ),
        (
            "zero_mass",
            r#"<mass value="2.30342"/>"#,
            r#"<mass value="0"/>"#.into(),
            "link 'link_3'",
        ),
        (
            "negative_mass",
            r#"<mass value="2.30342"/>"#,
            r#"<mass value="-2.3"/>"#.into(),
            "link 'link_3'",
        ),
        (
            "inertia_not_positive_definite",
            r#"ixx="0.0156098""#,
            r#"ixx="-0.0156098""#.into(),
            "not positive definite",
        ),
        (
            "inertia_triangle_inequality",
            r#"ixx="0.0156098""#,
            r#"ixx="0.05""#.into(),
            "triangle inequality",
        ),
        (
            "nan",
            r#"<mass value="2.30342"/>"#,
            r#"<mass value="nan"/>"#.into(),
            "link 'link_3'",
        ),
    ];
    for (name, from, to, what) in cases {
        let urdf = urdf_with(name, from, &to);
        let scene = scene_with(name, &[], Some(&urdf));
        let err = fails(&scene, &[]);
        assert!(
            err.contains(&scene.display().to_string()) && err.contains(&urdf.display().to_string()),
            "{name}: names the scene and the URDF: {err}"
        );
        assert!(err.contains(what), "{name}: expected '{what}' in: {err}");
    }
    let missing = dir().join("missing.urdf");
    let scene = scene_with("missing_urdf", &[], Some(&missing));
    let err = fails(&scene, &[]);
    assert!(err.contains(&missing.display().to_string()), "{err}");
    let scene = scene_with("unknown_tip", &[("tip = \"tool\"", "tip = \"hand\"")], None);
    let err = fails(&scene, &[]);
    assert!(err.contains("unknown tip link 'hand'"), "{err}");
}

/// Text replacements in a scene file.
type Edits<'a> = &'a [(&'a str, &'a str)];

#[test]
fn every_scene_defect_is_one_line_naming_the_file_and_the_field() {
    let q0 = "q0 = [1.1707963267948966, 0.0, 0.4,";
    let line =
        r#"to = [0.085, -0.085, 0.597], time_law = { shape = "quintic", duration = 10.0 } }"#;
    let cases: &[(&str, Edits, &str)] = &[
        // (name, edits, the field the message must name)
        (
            "unknown_field",
            &[("duration = 25.0", "duration = 25.0\ncolour = 1")],
            "colour",
        ),
        (
            "unknown_nested_field",
            &[("substeps = 4", "substeps = 4\nsubstep = 4")],
            "substep",
        ),
        ("q0_length", &[(q0, "q0 = [0.4,")], "robot.q0"),
        (
            "qd0_length",
            &[(q0, "qd0 = [0.0]\nq0 = [1.1707963267948966, 0.0, 0.4,")],
            "robot.qd0",
        ),
        (
            "reference_length",
            &[(
                line,
                r#"to = [0.085, -0.085], time_law = { shape = "quintic", duration = 10.0 } }"#,
            )],
            "tasks[0].reference.to",
        ),
        (
            "posture_length",
            &[(
                "posture = [1.1707963267948966, 0.0, 0.4,",
                "posture = [0.4,",
            )],
            "tasks[1].reference.posture",
        ),
        (
            "keyframe_length",
            &[(
                "{ t = 9.0 , position = [0.1921, 0.3753, 1.0789]",
                "{ t = 9.0 , position = [0.1921, 0.3753]",
            )],
            "obstacles[0].path[1].position",
        ),
        ("nan_gain", &[("kp = 100.0", "kp = nan")], "tasks[0].kp"),
        (
            "gain_length",
            &[("kp = 100.0", "kp = [100.0, 100.0]")],
            "tasks[0].kp",
        ),
        (
            "zero_desired_inertia",
            &[("md = { diagonal = 3.0 }", "md = { diagonal = 0.0 }")],
            "tasks[1].md",
        ),
        ("negative_gain", &[("bd = 8.0", "bd = -8.0")], "tasks[1].bd"),
        (
            "negative_stiffness",
            &[("stiffness = 1000.0", "stiffness = -1.0")],
            "contact.stiffness",
        ),
        ("zero_dt", &[("dt = 0.001", "dt = 0.0")], "engine.dt"),
        ("negative_dt", &[("dt = 0.001", "dt = -0.001")], "engine.dt"),
        (
            "unknown_coriolis",
            &[("substeps = 4", "substeps = 4\ncoriolis = \"fast\"")],
            "engine.coriolis",
        ),
        (
            "zero_duration",
            &[("duration = 25.0", "duration = 0.0")],
            "duration",
        ),
        (
            "negative_duration",
            &[("duration = 25.0", "duration = -25.0")],
            "duration",
        ),
        (
            "q0_outside_the_limits",
            &[(q0, "q0 = [1.1707963267948966, 2.5, 0.4,")],
            "robot.q0[1]",
        ),
        (
            "task_frame",
            &[("frame = \"tool\"", "frame = \"hand\"")],
            "tasks[0].frame",
        ),
        (
            "clik_frame",
            &[("kn = 16.0", "kn = 16.0\nframe = \"hand\"")],
            "tasks[1].reference.frame",
        ),
        (
            "time_law",
            &[("duration = 10.0 } }", "duration = -10.0 } }")],
            "tasks[0].reference.time_law.duration",
        ),
        (
            "time_law_period",
            &[("duration = 10.0 } }", "duration = 10.0, period = 15.0 } }")],
            "tasks[0].reference.time_law.period",
        ),
        (
            "obstacle_period",
            &[("name = \"forearm\"", "name = \"forearm\"\nperiod = 5.0")],
            "obstacles[0].period",
        ),
        (
            "malformed",
            &[("duration = 25.0", "duration = [25.0,")],
            "malformed TOML",
        ),
    ];
    for (name, edits, field) in cases {
        let scene = scene_with(name, edits, None);
        let err = fails(&scene, &[]);
        assert!(
            err.contains(&scene.display().to_string()),
            "{name}: names the file: {err}"
        );
        assert!(err.contains(field), "{name}: expected '{field}' in: {err}");
    }
    // A task on a missing frame of the ideal contact.
    let mut text = std::fs::read_to_string(common::repo("scenes/case2_ideal_msr.toml")).unwrap();
    text = text.replace(
        "urdf = \"../robots/lwr4.urdf\"",
        &format!(
            "urdf = {:?}",
            common::repo("robots/lwr4.urdf").display().to_string()
        ),
    );
    let path = dir().join("contact_frame.toml");
    let edited = text.replace(
        "point = { frame = \"link_4\" }",
        "point = { frame = \"hand\" }",
    );
    assert_ne!(edited, text);
    std::fs::write(&path, edited).unwrap();
    let err = fails(&path, &[]);
    assert!(err.contains("contact.point.frame"), "{err}");
    // The missing scene file; a bad duration or override on the command line.
    let missing = dir().join("missing.toml");
    let err = fails(&missing, &[]);
    assert!(err.contains(&missing.display().to_string()), "{err}");
    let good = scene_with("good", &[], None);
    for bad in ["0", "-1", "nan"] {
        let out = Command::new(env!("CARGO_BIN_EXE_scene"))
            .args(["run", good.to_str().unwrap(), "--no-record"])
            .arg(format!("--duration={bad}"))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "--duration {bad}: {err}");
        assert!(
            err.contains("--duration") && err.contains(&good.display().to_string()),
            "{err}"
        );
        assert_eq!(err.trim().lines().count(), 1, "{err}");
        assert_eq!(
            check(&good, &[&format!("--duration={bad}")]),
            (1, err.into_owned())
        );
    }
    assert_eq!(
        check(&good, &[]),
        (0, String::new()),
        "the good scene checks"
    );
    let err = fails(&good, &["--set", "tasks.0.kp=-1"]);
    assert!(err.contains("tasks[0].kp"), "{err}");
    let err = fails(&good, &["--set", "tasks.9.kp=1"]);
    assert!(err.contains("--set tasks.9.kp=1"), "{err}");
}

/// A value of the wrong type from `--set` names the field, what it takes and that it came
/// from the command line (not serde's "did not match any variant of untagged enum").
#[test]
fn a_bad_value_from_set_names_the_field_the_type_and_the_command_line() {
    let good = scene_with("set_typed", &[], None);
    let err = fails(&good, &["--set", "tasks.0.kp=abc"]);
    assert!(
        err.contains(
            "tasks[0].kp: expected a number or one per axis or joint, got \"abc\" \
             (from --set tasks.0.kp=abc)"
        ),
        "{err}"
    );
    let err = fails(&good, &["--set", "tasks.0.kp=[1, \"x\", 3]"]);
    assert!(
        err.contains("tasks[0].kp") && err.contains("expected a number, got \"x\""),
        "{err}"
    );
    let err = fails(&good, &["--set", "tasks.1.kdd=1"]);
    assert!(
        err.contains("tasks[1]")
            && err.contains("kdd")
            && err.contains("(from --set tasks.1.kdd=1)"),
        "{err}"
    );
    // A field of the file itself is not said to come from the command line.
    let bad = scene_with("file_typed", &[("kp = 100.0", "kp = \"abc\"")], None);
    let err = fails(&bad, &["--set", "duration=1.0"]);
    assert!(
        err.contains("tasks[0].kp") && !err.contains("from --set"),
        "{err}"
    );
}

/// Side branches are not part of the chain: an unknown joint type there is still a malformed
/// file, a known but unsupported one (floating, planar) is held fixed with a warning.
#[test]
fn a_side_branch_joint_of_an_unknown_type_is_an_error_of_a_known_type_a_warning() {
    use nullspace::model::RobotModel;
    let text = std::fs::read_to_string(common::repo("robots/lwr4.urdf")).unwrap();
    let branch = |kind: &str| {
        text.replacen(
            "</robot>",
            &format!(
                r#"<link name="sensor"/><joint name="sensor_joint" type="{kind}"><parent link="link_2"/><child link="sensor"/></joint></robot>"#
            ),
            1,
        )
    };
    let e = RobotModel::from_urdf_str(&branch("hinge"), "tool", "side.urdf")
        .expect_err("an unknown joint type is rejected wherever it is")
        .to_string();
    assert!(
        e.starts_with("side.urdf: ") && e.contains("malformed URDF"),
        "{e}"
    );
    assert!(!e.contains('\n'), "{e}");
    for kind in ["floating", "planar"] {
        let m = RobotModel::from_urdf_str(&branch(kind), "tool", "side.urdf").expect("loads");
        assert_eq!(m.nv(), 7);
        assert!(
            m.warnings
                .iter()
                .any(|w| w.contains("'sensor_joint'") && w.contains("held fixed")),
            "{kind}: {:?}",
            m.warnings
        );
    }
}

/// Task numbers in scene errors count from 1, as the file and the summaries do (the field
/// path keeps the array index): not "below the avoidance task 1" for the second task.
#[test]
fn scene_errors_number_tasks_from_1() {
    let (code, err) = check(
        &common::repo("scenes/avoid_forearm.toml"),
        &[
            "--set",
            "tasks.2.variant=eq41",
            "--set",
            "controller.compensate_tau_msr=true",
        ],
    );
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("tasks[2]: below the avoidance task 2 (tasks[1]) only"),
        "{err}"
    );
    let (code, err) = check(
        &common::repo("scenes/avoid_forearm.toml"),
        &["--set", "controller.inverse=dynamically_consistent"],
    );
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("task 2 (tasks[1]) (avoidance) needs"), "{err}");
}
