//! Every URDF defect gives its documented error, naming the file and the link or joint.

mod common;

use nullspace::model::{ModelError, RobotModel};

/// A two-link arm; `{..}` placeholders are replaced by the tests.
const TEMPLATE: &str = r#"<?xml version="1.0"?>
<robot name="two">
  <link name="base"/>
  <link name="a">
    <inertial><origin xyz="0 0 0.1"/><mass value="MASS_A"/>
      <inertia ixx="IXX_A" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <link name="b">
    <inertial><origin xyz="0 0 0.1"/><mass value="1"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  EXTRA_LINKS
  <joint name="j1" type="JOINT1_TYPE">
    <parent link="base"/><child link="a"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="10" velocity="1"/>
  </joint>
  <joint name="j2" type="revolute">
    <parent link="J2_PARENT"/><child link="b"/>
    <origin xyz="0 0 ORIGIN_Z"/><axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="10" velocity="1"/>
  </joint>
  EXTRA_JOINTS
</robot>"#;

fn urdf(replacements: &[(&str, &str)]) -> String {
    let mut s = TEMPLATE.to_string();
    let defaults = [
        ("MASS_A", "1"),
        ("IXX_A", "0.01"),
        ("JOINT1_TYPE", "revolute"),
        ("J2_PARENT", "a"),
        ("ORIGIN_Z", "0.2"),
        ("EXTRA_LINKS", ""),
        ("EXTRA_JOINTS", ""),
    ];
    for (k, v) in replacements {
        s = s.replace(k, v);
    }
    for (k, v) in defaults {
        s = s.replace(k, v);
    }
    s
}

fn load(text: &str, tip: &str) -> Result<RobotModel, ModelError> {
    RobotModel::from_urdf_str(text, tip, "test.urdf")
}

fn message(r: Result<RobotModel, ModelError>) -> String {
    let e = r.expect_err("the URDF must be rejected");
    // The message with its sources, as the binaries print it (`{:#}`).
    let m = e.with_sources();
    assert!(
        m.starts_with("test.urdf: ") || m.contains("missing.urdf"),
        "{m}"
    );
    assert!(!m.contains('\n'), "one line: {m}");
    m
}

#[test]
fn the_template_itself_loads() {
    let m = load(&urdf(&[]), "b").unwrap();
    assert_eq!(m.nv(), 2);
}

#[test]
fn missing_file() {
    let e = RobotModel::from_urdf_file("robots/missing.urdf", "tool").unwrap_err();
    assert!(matches!(e, ModelError::Io { .. }));
    assert!(e.to_string().contains("robots/missing.urdf"), "{e}");
}

#[test]
fn malformed_xml() {
    let m = message(load("<robot name='x'><link name='a'></robot>", "a"));
    assert!(m.contains("malformed URDF"), "{m}");
}

#[test]
fn unknown_joint_type() {
    let m = message(load(&urdf(&[("JOINT1_TYPE", "hinge")]), "b"));
    assert!(m.contains("malformed URDF"), "{m}");
}

#[test]
fn unsupported_joint_type_on_the_chain() {
    let m = message(load(&urdf(&[("JOINT1_TYPE", "floating")]), "b"));
    assert!(m.contains("joint 'j1'") && m.contains("floating"), "{m}");
}

#[test]
fn joint_naming_a_missing_link() {
    let m = message(load(&urdf(&[("J2_PARENT", "nowhere")]), "b"));
    assert!(m.contains("joint 'j2'") && m.contains("'nowhere'"), "{m}");
}

#[test]
fn two_roots() {
    let m = message(load(
        &urdf(&[("EXTRA_LINKS", "<link name=\"stray\"/>")]),
        "b",
    ));
    assert!(
        m.contains("more than one root") && m.contains("'stray'"),
        "{m}"
    );
}

#[test]
fn a_link_with_two_parents_is_a_loop() {
    let extra = r#"<joint name="j3" type="fixed"><parent link="base"/><child link="b"/></joint>"#;
    let m = message(load(&urdf(&[("EXTRA_JOINTS", extra)]), "b"));
    assert!(m.contains("link 'b'") && m.contains("loop"), "{m}");
}

#[test]
fn no_root_when_every_link_has_a_parent() {
    let extra = r#"<joint name="j0" type="fixed"><parent link="b"/><child link="base"/></joint>"#;
    let m = message(load(&urdf(&[("EXTRA_JOINTS", extra)]), "b"));
    assert!(m.contains("no root link"), "{m}");
}

#[test]
fn a_detached_cycle_is_a_loop() {
    let links = r#"<link name="c"/><link name="d"/>"#;
    let joints = r#"<joint name="jc" type="fixed"><parent link="c"/><child link="d"/></joint>
                    <joint name="jd" type="fixed"><parent link="d"/><child link="c"/></joint>"#;
    let m = message(load(
        &urdf(&[("EXTRA_LINKS", links), ("EXTRA_JOINTS", joints)]),
        "b",
    ));
    assert!(m.contains("not connected to the root"), "{m}");
}

#[test]
fn negative_mass() {
    let m = message(load(&urdf(&[("MASS_A", "-1")]), "b"));
    assert!(
        m.contains("link 'a'") && m.contains("mass must be > 0"),
        "{m}"
    );
}

#[test]
fn zero_mass() {
    let m = message(load(&urdf(&[("MASS_A", "0")]), "b"));
    assert!(m.contains("link 'a'") && m.contains("mass"), "{m}");
}

#[test]
fn inertia_not_positive_definite() {
    let m = message(load(&urdf(&[("IXX_A", "-0.01")]), "b"));
    assert!(
        m.contains("link 'a'") && m.contains("not positive definite"),
        "{m}"
    );
}

#[test]
fn inertia_violating_the_triangle_inequality() {
    let m = message(load(&urdf(&[("IXX_A", "0.05")]), "b"));
    assert!(
        m.contains("link 'a'") && m.contains("triangle inequality"),
        "{m}"
    );
}

#[test]
fn nan_in_a_number() {
    let m = message(load(&urdf(&[("MASS_A", "nan")]), "b"));
    assert!(m.contains("link 'a'") && m.contains("non-finite"), "{m}");
    let m = message(load(&urdf(&[("ORIGIN_Z", "NaN")]), "b"));
    assert!(m.contains("joint 'j2'") && m.contains("non-finite"), "{m}");
}

#[test]
fn unknown_tip() {
    let m = message(load(&urdf(&[]), "hand"));
    assert!(
        m.contains("unknown tip link 'hand'") && m.contains("base, a, b"),
        "{m}"
    );
}

#[test]
fn side_branches_are_frozen_with_a_warning_and_lumped() {
    let model = common::arm();
    assert_eq!(model.nv(), 4);
    assert_eq!(model.warnings.len(), 2, "{:?}", model.warnings);
    assert!(model.warnings[0].contains("finger_"));
    // Every link but the base is carried by a moving body: the masses add up.
    let links = [2.0, 0.4, 1.5, 0.8, 0.6, 0.05, 0.05];
    assert!((model.moving_mass() - links.iter().sum::<f64>()).abs() < 1e-12);
    // Fixed links keep their frames; the sensor plate is lumped into `upper` (body 1).
    let plate = model.frame_id("sensor_plate").unwrap();
    assert_eq!(model.frames[plate].body, 1);
    assert_eq!(model.frames[model.frame_id("tool").unwrap()].body, 4);
    // The missing mesh of the sensor plate did not stop the load.
    assert!(model.visuals.iter().any(|v| v.link == "sensor_plate"));
}

#[test]
fn a_tip_inside_the_chain_lumps_what_lies_beyond_without_a_warning() {
    let text = std::fs::read_to_string(common::repo("robots/lwr4.urdf")).unwrap();
    let model = load(&text, "link_4").unwrap();
    assert_eq!(model.nv(), 4);
    // Joints 5–7 are frozen and their links lumped into link 4, without a warning: the tip
    // says where the chain ends (a side branch still warns, above).
    assert!(model.warnings.is_empty(), "{:?}", model.warnings);
    assert!((model.moving_mass() - 12.41591).abs() < 1e-4);
    let tool = model.frame_id("tool").unwrap();
    assert_eq!(model.frames[tool].body, model.frames[model.tip].body);
}
