//! The correctness details of the controller review (issue 14): each test fails on the code
//! before its fix.

#[allow(clippy::approx_constant)] // tests/common/mod.rs writes ±3.14 (not our file)
mod common;

use std::path::Path;

use nalgebra::{DMatrix, DVector, Vector3};
use nullspace::control::*;
use nullspace::scene::Scene;

fn q() -> DVector<f64> {
    DVector::from_column_slice(&[1.17, 0.3, 0.4, -1.2, 0.2, 1.1, 0.5])
}

fn scene(name: &str, overrides: &[&str]) -> Result<Scene, String> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenes")
        .join(name);
    let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    Scene::load(&path, &o).map_err(|e| e.to_string())
}

/// A position task with 3 rows below a pose task (6 rows) has one direction left: two of
/// its singular values are structurally zero. Eq. (31) must read the remaining one, not
/// damp at λ_M for ever.
#[test]
fn singular_damping_reads_the_rank_relevant_singular_value() {
    let model = common::lwr();
    let config = ControllerConfig::pseudo_inverse(vec![
        TaskConfig::pose("tool").kp(100.0).kd(20.0),
        TaskConfig::position("link_4").kp(10.0).kd(5.0),
    ])
    .singular(SingularTreatment::dls(1, 0.01, 0.2));
    let mut c = Controller::new(&model, config).unwrap();
    let (q, qd) = (q(), DVector::from_element(7, 0.1));
    let out = c.step(&model, &q, &qd, &DVector::zeros(7)).unwrap();
    let lambda = out.reports[1].lambda;
    let jbar = &c.task(1).unwrap().j * &c.task(0).unwrap().projector;
    let sigma = jbar.singular_values();
    assert!(sigma.min() < 1e-9, "two structural zeros: {sigma}");
    let expected = variable_damping(sigma.max(), 0.01, 0.2);
    assert!(
        sigma.max() > 0.01,
        "the remaining direction is regular here"
    );
    assert_eq!(lambda, expected, "λ = {lambda}, σ = {sigma}");
}

/// Below the posture term of Eq. (30), the null-space impedance must follow Eq. (14): the
/// null-space part of `q̈_c` is the impedance command, `N_{k−1} q̈_c = N_{k−1} ẍ_kc`.
#[test]
fn impedance_below_the_posture_term_follows_eq14() {
    let model = common::lwr();
    let treatment = SingularTreatment::Damped {
        task: 1,
        // A singular region wider than any σ: λ > 0 at every state, the posture term acts.
        epsilon: 100.0,
        lambda_max: 0.2,
        b: Gain::Scalar(2.0),
        k: 50.0,
        stiffness: Gain::Scalar(5.0),
        q_ds: Some(vec![0.5; 7]),
    };
    let config = ControllerConfig::pseudo_inverse(vec![
        TaskConfig::position("tool").kp(100.0).kd(20.0),
        TaskConfig::joints(&[0]).kp(81.0).kd(18.0),
        TaskConfig::null_space_impedance(ImpedanceVariant::Eq36, 7.0, 9.0).md(2.0),
    ])
    .singular(treatment);
    let mut c = Controller::new(&model, config).unwrap();
    let (q, qd) = (q(), DVector::from_element(7, 0.3));
    c.set_reference(2, Reference::joints(&[0.2; 7])).unwrap();
    let out = c.step(&model, &q, &qd, &DVector::zeros(7)).unwrap();
    assert!(out.reports[1].lambda > 0.0);
    let qdd = out.qdd.clone();
    // N_{k−1} after the position and joint tasks: a 3-dimensional null space is left.
    let n = &c.task(1).unwrap().projector;
    assert!((n.trace() - 3.0).abs() < 1e-9);
    let command = &c.task(2).unwrap().command;
    let e = (n * &qdd - n * command).amax();
    assert!(e < 1e-9 * command.amax().max(1.0), "N (q̈_c − ẍ_c) = {e:e}");
}

/// Eq. (41) assumes `J_A Z = 0` removes every higher acceleration: below the posture term
/// it is refused with a clear error.
#[test]
fn eq41_below_the_posture_term_is_refused() {
    let model = common::lwr();
    let config = ControllerConfig::dynamically_consistent(vec![
        TaskConfig::position("tool").kp(100.0).kd(20.0),
        TaskConfig::null_space_impedance(ImpedanceVariant::Eq41, 7.0, 9.0),
    ])
    .singular(SingularTreatment::damped(0, 0.01, 0.2, 2.0, 10.0));
    let e = Controller::new(&model, config).unwrap_err();
    assert!(e.to_string().contains("Eq. (41)"), "{e}");
}

/// Eq. (36) is the law without torque information: with a `τ_msr` source the scene must say
/// whether `τ` adds it; it no longer does so silently.
#[test]
fn eq36_with_a_tau_msr_source_needs_an_explicit_choice() {
    let e = scene("case2_ideal_nomsr.toml", &["tau_msr.source=\"ideal\""]).unwrap_err();
    assert!(e.contains("controller.compensate_tau_msr"), "{e}");
    for (on, expected) in [("true", true), ("false", false)] {
        let set = format!("controller.compensate_tau_msr={on}");
        let s = scene(
            "case2_ideal_nomsr.toml",
            &["tau_msr.source=\"ideal\"", &set],
        )
        .unwrap();
        assert_eq!(s.controller.compensate_tau_msr, expected);
    }
    // Without a source nothing changes (τ_msr = 0), and Eq. (32) keeps Eq. (18).
    assert!(
        scene("case2_ideal_nomsr.toml", &[])
            .unwrap()
            .controller
            .compensate_tau_msr
    );
    assert!(
        scene("case2_ideal_msr.toml", &[])
            .unwrap()
            .controller
            .compensate_tau_msr
    );
}

/// The scene numbers the singular task and joints from 1; its errors show those numbers.
#[test]
fn scene_errors_show_the_numbers_the_file_has() {
    let set = "controller.singular={kind=\"dls\", task=2, epsilon=0.01, lambda_max=0.1}";
    let e = scene("case2_ideal_msr.toml", &[set]).unwrap_err();
    assert!(e.contains("controller.singular.task"), "{e}");
    assert!(
        e.contains("task 2 "),
        "the file's number 2, not the library's 1: {e}"
    );
    // Joints are converted to 0-based for the library: joint 3 of the file is index 2.
    let s = scene("case1_damped.toml", &[]).unwrap();
    let joints = s.controller.tasks.iter().find_map(|t| match &t.kind {
        TaskKind::Joints { joints, .. } => Some(joints.clone()),
        _ => None,
    });
    assert_eq!(joints, Some(vec![2]));
    let e = scene("case1_damped.toml", &["tasks.2.joints=[0]"]).unwrap_err();
    assert!(e.contains("joint 0 does not exist"), "{e}");
}

/// A gain error keeps the gain's own error as its `source`.
#[test]
fn gain_errors_keep_their_source() {
    let model = common::lwr();
    let config = ControllerConfig::pseudo_inverse(vec![
        TaskConfig::position("tool").kp(vec![1.0, -1.0, 1.0])
    ]);
    let e = Controller::new(&model, config).unwrap_err();
    assert_eq!(
        e.to_string(),
        "tasks[0].kp[1]: must not be negative, got -1"
    );
    let source = std::error::Error::source(&e).expect("a source");
    assert_eq!(source.to_string(), "must not be negative, got -1");
}

/// The dynamically consistent inverse damps `J̄ M⁻¹ J̄ᵀ + λ²I`: `λ` follows Eq. (31) with `σ`
/// of the weighted `J̄ L⁻ᵀ` (`M = L Lᵀ`), the matrix it regularises.
#[test]
fn dynamically_consistent_damping_measures_the_weighted_matrix() {
    let model = common::lwr();
    let config = ControllerConfig::dynamically_consistent(vec![
        TaskConfig::position("tool").kp(100.0).kd(20.0),
        TaskConfig::orientation("tool").kp(100.0).kd(20.0),
        TaskConfig::joints(&[2]).kp(81.0).kd(18.0),
    ])
    .singular(SingularTreatment::dls(2, 5.0, 0.2));
    let mut c = Controller::new(&model, config).unwrap();
    let out = c
        .step(&model, &q(), &DVector::zeros(7), &DVector::zeros(7))
        .unwrap();
    let lambda = out.reports[2].lambda;
    let jbar = &c.task(2).unwrap().j * &c.task(1).unwrap().projector;
    let l = c.data().m.clone().cholesky().unwrap().l();
    let weighted: DMatrix<f64> = &jbar * l.transpose().try_inverse().unwrap();
    let sigma = weighted.singular_values()[0];
    let expected = variable_damping(sigma, 5.0, 0.2);
    assert!(
        (lambda - expected).abs() < 1e-9,
        "λ = {lambda}, expected {expected}"
    );
    let unweighted = variable_damping(jbar.singular_values()[0], 5.0, 0.2);
    assert!(
        (unweighted - expected).abs() > 1e-3,
        "the test tells the two apart"
    );
}

#[test]
fn typed_references_are_checked_against_the_task() {
    let model = common::lwr();
    let config = ControllerConfig::pseudo_inverse(vec![
        TaskConfig::position("tool").kp(1.0),
        TaskConfig::joints(&[0, 3]).kp(1.0),
    ]);
    let mut c = Controller::new(&model, config).unwrap();
    c.set_reference(0, Reference::position(Vector3::new(0.1, 0.2, 0.3)))
        .unwrap();
    assert_eq!(
        c.task(0).unwrap().reference().x.as_slice(),
        &[0.1, 0.2, 0.3]
    );
    let e = c
        .set_reference(1, Reference::joints(&[0.0; 3]))
        .unwrap_err();
    assert!(matches!(
        e,
        ControlError::ReferenceLength {
            task: 1,
            expected: 2,
            got: 3,
            ..
        }
    ));
    let e = c
        .set_reference(0, Reference::joints(&[0.0; 2]))
        .unwrap_err();
    assert!(
        matches!(e, ControlError::ReferenceKind { task: 0, .. }),
        "{e}"
    );
    assert!(c.set_reference(2, Reference::joints(&[])).is_err());
    assert_eq!(c.task_model(1).unwrap().reference_kind(), "joints");
}
