//! The `model` binary: JSON out for good input, one-line errors and exit code 1 or 2 (never
//! a panic's 101) for bad input.

mod common;

use std::process::Command;

fn model(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_model"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("model binary runs")
}

#[test]
fn prints_the_documented_json() {
    let out = model(&[
        "--urdf",
        "robots/lwr4.urdf",
        "--tip",
        "tool",
        "--q=1.1707963267948966,0,0.4,-1.5707963267948966,0,1.5707963267948966,2.0943951023931953",
        "--qd=0.1,-0.2,0,0,0,0,0.3",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in [
        "q",
        "qd",
        "M",
        "g",
        "h",
        "tau",
        "tip_position",
        "tip_rotation",
        "J",
        "Jdot_qd",
    ] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    assert_eq!(v["M"].as_array().unwrap().len(), 7);
    assert_eq!(v["J"].as_array().unwrap().len(), 6);
    assert_eq!(v["J"][0].as_array().unwrap().len(), 7);
    assert_eq!(v["Jdot_qd"].as_array().unwrap().len(), 6);
    let p: Vec<f64> = serde_json::from_value(v["tip_position"].clone()).unwrap();
    assert!((p[0] - 0.0).abs() < 1e-9 && (p[1] + 0.39).abs() < 1e-9 && (p[2] - 0.61).abs() < 1e-9);
    // q̈ = 0: τ = h.
    let tau: Vec<f64> = serde_json::from_value(v["tau"].clone()).unwrap();
    let h: Vec<f64> = serde_json::from_value(v["h"].clone()).unwrap();
    assert!(tau.iter().zip(&h).all(|(a, b)| (a - b).abs() < 1e-12));
}

fn assert_clean_error(out: &std::process::Output, needle: &str) {
    let err = String::from_utf8_lossy(&out.stderr);
    let code = out.status.code().unwrap_or(-1);
    assert!(code == 1 || code == 2, "exit code {code}: {err}");
    assert!(err.contains(needle), "stderr lacks '{needle}': {err}");
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn wrong_length_vector() {
    let out = model(&["--urdf", "robots/lwr4.urdf", "--tip", "tool", "--q=0,0,0"]);
    assert_clean_error(&out, "--q: 3 values given, the chain has 7");
    let out = model(&[
        "--urdf",
        "robots/lwr4.urdf",
        "--tip",
        "tool",
        "--q=0,0,0,0,0,0,0",
        "--qd=1",
    ]);
    assert_clean_error(&out, "--qd: 1 values given");
}

#[test]
fn not_a_number() {
    let out = model(&[
        "--urdf",
        "robots/lwr4.urdf",
        "--tip",
        "tool",
        "--q=0,0,x,0,0,0,0",
    ]);
    assert_clean_error(&out, "--q: 'x' is not a number");
    let out = model(&[
        "--urdf",
        "robots/lwr4.urdf",
        "--tip",
        "tool",
        "--q=0,0,nan,0,0,0,0",
    ]);
    assert_clean_error(&out, "--q: 'nan' is not finite");
}

#[test]
fn unknown_tip_and_missing_file() {
    let out = model(&["--urdf", "robots/lwr4.urdf", "--tip", "hand", "--q=0"]);
    assert_clean_error(&out, "robots/lwr4.urdf: unknown tip link 'hand'");
    let out = model(&["--urdf", "robots/nope.urdf", "--tip", "tool", "--q=0"]);
    assert_clean_error(&out, "robots/nope.urdf: cannot read URDF");
}

#[test]
fn missing_argument() {
    let out = model(&["--urdf", "robots/lwr4.urdf"]);
    assert_clean_error(&out, "--tip");
}

/// Every frame's pose, not only the tip's; a tip inside the arm (`link_4`, 4 joint values)
/// gives no warning about the links beyond it, which the user cut off by choosing the tip.
#[test]
fn prints_every_frame_and_no_warning_for_the_links_beyond_the_tip() {
    let out = model(&[
        "--urdf",
        "robots/lwr4.urdf",
        "--tip",
        "link_4",
        "--q=0.1,0.2,0.3,0.4",
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.trim().is_empty(), "no warning: {err}");
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let frames = v["frames"].as_array().unwrap();
    let names: Vec<&str> = frames.iter().filter_map(|f| f["name"].as_str()).collect();
    for l in ["link_0", "link_1", "link_4", "link_7", "tool"] {
        assert!(names.contains(&l), "{l} in {names:?}");
    }
    let tip = frames.iter().find(|f| f["name"] == "link_4").unwrap();
    assert_eq!(tip["position"], v["tip_position"]);
    assert_eq!(tip["rotation"], v["tip_rotation"]);
    // Beyond the tip: on the tip's body, held at zero.
    let tool = frames.iter().find(|f| f["name"] == "tool").unwrap();
    assert_eq!(tool["body"], "link_4");
}
