//! Time laws, point and orientation trajectories and the second-order CLIK generator:
//! derivatives against finite differences, continuity, config validation, CLIK convergence
//! on the paper's case study, null-space motion towards `q_c`, and no allocation per step.

mod common;

use std::f64::consts::{FRAC_PI_2, PI};

use nalgebra::{DVector, Matrix3, Rotation3, Vector3};
use nullspace::dynamics::{forward_kinematics, frame_jacobian, Data};
use nullspace::model::RobotModel;
use nullspace::trajectory::*;

use common::alloc::allocations;

// ---------------------------------------------------------------- helpers

const SHAPES: [TimeLawShape; 3] = [
    TimeLawShape::Linear,
    TimeLawShape::Cosine,
    TimeLawShape::Quintic,
];

/// The paper's start configuration (robot-facts.md).
fn q0() -> DVector<f64> {
    DVector::from_column_slice(&[
        FRAC_PI_2 - 0.4,
        0.0,
        0.4,
        -FRAC_PI_2,
        0.0,
        FRAC_PI_2,
        2.0 * PI / 3.0,
    ])
}

const X_I: [f64; 3] = [0.0, -0.39, 0.61];
const X_F: [f64; 3] = [0.085, -0.085, 0.597];

/// `R_i` of equations.md as printed (three digits), projected onto SO(3).
fn r_i() -> Rotation3<f64> {
    let rows = vec![
        vec![-0.866, -0.5, 0.0],
        vec![0.5, -0.866, 0.0],
        vec![0.0, 0.0, 1.0],
    ];
    rotation_from_rows("R_i", &rows).expect("R_i is a rotation to 3 digits")
}

fn tool_pose(model: &RobotModel, q: &DVector<f64>) -> (Vector3<f64>, Rotation3<f64>) {
    let mut data = Data::new(model);
    forward_kinematics(model, &mut data, q);
    (
        data.of_p[model.tip],
        Rotation3::from_matrix_unchecked(data.of_r[model.tip]),
    )
}

/// `vee(Ṙ Rᵀ)`, the base-frame angular velocity from a matrix derivative.
fn vee(w: &Matrix3<f64>) -> Vector3<f64> {
    Vector3::new(
        0.5 * (w[(2, 1)] - w[(1, 2)]),
        0.5 * (w[(0, 2)] - w[(2, 0)]),
        0.5 * (w[(1, 0)] - w[(0, 1)]),
    )
}

fn paper_gains(n: usize) -> ClikGains {
    let mut kp = nalgebra::Vector6::from_element(100.0);
    let mut kd = nalgebra::Vector6::from_element(20.0);
    kp.fill(100.0);
    kd.fill(20.0);
    ClikGains {
        kp,
        kd,
        kn: DVector::from_element(n, 16.0),
        dn: DVector::from_element(n, 8.0),
    }
}

fn line_law() -> TimeLaw {
    TimeLaw::new(TimeLawShape::Quintic, 6.0, 0.5).unwrap()
}

fn case_study_task() -> ClikTask {
    ClikTask::Pose {
        position: PointTrajectory::Line {
            from: Vector3::from(X_I),
            to: Vector3::from(X_F),
            law: line_law(),
        },
        orientation: OrientationTrajectory::Constant(r_i()),
    }
}

// ---------------------------------------------------------------- time laws

/// Central differences with h = 1e-5 s: truncation h²·s'''/6 ≲ 1e-10 for T = 2 s, rounding
/// ε/h ≈ 1e-11; tolerance 1e-7 on ṡ (1/s) and s̈ (1/s²).
#[test]
fn time_law_derivatives_match_finite_differences() {
    let h = 1e-5;
    for shape in SHAPES {
        let law = TimeLaw::new(shape, 2.0, 0.5).unwrap();
        let mut worst: f64 = 0.0;
        for k in 1..200 {
            let t = 0.5 + 2.0 * k as f64 / 200.0;
            let (a, b, c) = (law.eval(t - h), law.eval(t), law.eval(t + h));
            worst = worst.max((b.ds - (c.s - a.s) / (2.0 * h)).abs());
            worst = worst.max((b.dds - (c.ds - a.ds) / (2.0 * h)).abs());
            assert!((0.0..=1.0).contains(&b.s), "{shape:?}: s({t}) = {}", b.s);
            assert!(b.ds >= 0.0, "{shape:?}: s decreases at {t}");
        }
        assert!(worst < 1e-7, "{shape:?}: derivative error {worst:e}");
        // Holds: s = 0 before the delay, s = 1 after the end, derivatives zero.
        for t in [-1.0, 0.0, 0.25, 0.5] {
            assert_eq!(law.eval(t), TimeLawSample::default(), "{shape:?} at {t}");
        }
        for t in [2.5, 3.0, 100.0] {
            let s = law.eval(t);
            assert_eq!((s.s, s.ds, s.dds), (1.0, 0.0, 0.0), "{shape:?} at {t}");
        }
        // Midpoint: every shape is symmetric, s(T/2) = ½.
        assert!((law.eval(1.5).s - 0.5).abs() < 1e-15);
    }
}

/// At both ends: s is continuous for every shape; ṡ for cosine and quintic (linear jumps by
/// 1/T); s̈ for quintic (cosine jumps by π²/(2T²)). δ = 1e-9 s, tolerance 1e-6.
#[test]
fn time_laws_are_continuous_at_start_and_end() {
    let (big_t, delay, d) = (2.0, 0.5, 1e-9);
    for shape in SHAPES {
        let law = TimeLaw::new(shape, big_t, delay).unwrap();
        for edge in [delay, delay + big_t] {
            let (a, b) = (law.eval(edge - d), law.eval(edge + d));
            assert!((a.s - b.s).abs() < 1e-6, "{shape:?}: s jumps at {edge}");
            let ds_jump = (a.ds - b.ds).abs();
            let dds_jump = (a.dds - b.dds).abs();
            match shape {
                TimeLawShape::Linear => {
                    assert!((ds_jump - 1.0 / big_t).abs() < 1e-12);
                    assert!(dds_jump < 1e-12);
                }
                TimeLawShape::Cosine => {
                    assert!(ds_jump < 1e-6, "cosine ṡ jumps by {ds_jump}");
                    assert!((dds_jump - PI * PI / (2.0 * big_t * big_t)).abs() < 1e-6);
                }
                TimeLawShape::Quintic => {
                    assert!(ds_jump < 1e-6, "quintic ṡ jumps by {ds_jump}");
                    assert!(dds_jump < 1e-6, "quintic s̈ jumps by {dds_jump}");
                }
            }
        }
    }
}

// ---------------------------------------------------------------- point and orientation

/// The line: end points exact, `ẋ`, `ẍ` against central differences (tolerance 1e-8 m/s,
/// m/s² with h = 1e-5), constant at both holds, and every sample on the segment.
#[test]
fn line_derivatives_match_finite_differences_and_stay_on_segment() {
    let (xi, xf) = (Vector3::from(X_I), Vector3::from(X_F));
    let h = 1e-5;
    for shape in SHAPES {
        let line = PointTrajectory::Line {
            from: xi,
            to: xf,
            law: TimeLaw::new(shape, 6.0, 1.0).unwrap(),
        };
        assert_eq!(line.eval(0.0).x, xi);
        assert_eq!(line.eval(1.0).x, xi);
        assert!((line.eval(7.0).x - xf).norm() < 1e-15);
        assert_eq!(line.eval(9.0).x, xf);
        assert_eq!(line.eval(9.0).dx, Vector3::zeros());
        let dir = (xf - xi).normalize();
        let mut worst: f64 = 0.0;
        for k in 1..300 {
            let t = 1.0 + 6.0 * k as f64 / 300.0;
            let (a, b, c) = (line.eval(t - h), line.eval(t), line.eval(t + h));
            worst = worst.max((b.dx - (c.x - a.x) / (2.0 * h)).amax());
            worst = worst.max((b.ddx - (c.dx - a.dx) / (2.0 * h)).amax());
            let off = (b.x - xi) - dir * dir.dot(&(b.x - xi));
            assert!(off.norm() < 1e-15, "off the line by {}", off.norm());
        }
        assert!(worst < 1e-8, "{shape:?}: line derivative error {worst:e}");
    }
    let c = PointTrajectory::Constant(xi).eval(3.0);
    assert_eq!((c.x, c.dx, c.ddx), (xi, Vector3::zeros(), Vector3::zeros()));
}

/// Slerp: end rotations, `ω` against `vee(Ṙ Rᵀ)` by central differences and `ω̇` against
/// differences of `ω` (tolerance 1e-8 with h = 1e-5).
#[test]
fn slerp_angular_velocity_matches_finite_differences() {
    let from = r_i();
    let to = Rotation3::from_euler_angles(0.3, -0.7, 1.9);
    for shape in SHAPES {
        let traj = OrientationTrajectory::slerp(from, to, TimeLaw::new(shape, 3.0, 0.2).unwrap());
        assert!((traj.eval(0.0).r.matrix() - from.matrix()).amax() < 1e-15);
        assert!((traj.eval(3.2).r.matrix() - to.matrix()).amax() < 1e-14);
        assert!((traj.eval(5.0).r.matrix() - to.matrix()).amax() < 1e-14);
        let h = 1e-5;
        let mut worst: f64 = 0.0;
        for k in 1..100 {
            let t = 0.2 + 3.0 * k as f64 / 100.0;
            let (a, b, c) = (traj.eval(t - h), traj.eval(t), traj.eval(t + h));
            let rdot = (c.r.matrix() - a.r.matrix()) / (2.0 * h);
            worst = worst.max((b.w - vee(&(rdot * b.r.matrix().transpose()))).amax());
            worst = worst.max((b.dw - (c.w - a.w) / (2.0 * h)).amax());
        }
        assert!(worst < 1e-8, "{shape:?}: slerp derivative error {worst:e}");
    }
}

/// `(η, ε)` of `R_d Rᵀ`: identity gives (1, 0); `R_d = Exp(θu) R` gives
/// `(cos θ/2, sin θ/2 u)` for θ up to just below π (to 1e-12).
#[test]
fn quaternion_error_is_the_rotation_from_actual_to_desired() {
    let r = Rotation3::from_euler_angles(0.4, 0.1, -2.0);
    let (eta, eps) = quaternion_error(&r, &r);
    assert!((eta - 1.0).abs() < 1e-15 && eps.norm() < 1e-15);
    let u = Vector3::new(1.0, -2.0, 0.5).normalize();
    for theta in [1e-3, 0.5, 2.0, 3.1] {
        let r_d = Rotation3::from_scaled_axis(u * theta) * r;
        let (eta, eps) = quaternion_error(&r_d, &r);
        assert!((eta - (theta / 2.0).cos()).abs() < 1e-12);
        assert!(
            (eps - u * (theta / 2.0).sin()).amax() < 1e-12,
            "θ = {theta}"
        );
    }
}

// ---------------------------------------------------------------- config

fn parse<T: serde::de::DeserializeOwned>(text: &str) -> Result<T, toml::de::Error> {
    toml::from_str(text)
}

#[test]
fn configs_parse_and_build() {
    let law: TimeLawConfig = parse("shape = \"cosine\"\nduration = 6\ndelay = 1").unwrap();
    let law = law.build("law").unwrap();
    assert_eq!(
        (law.shape, law.duration, law.delay),
        (TimeLawShape::Cosine, 6.0, 1.0)
    );

    let line: PointTrajectoryConfig = parse(
        "kind = \"line\"\nto = [0.085, -0.085, 0.597]\ntime_law = { shape = \"quintic\", duration = 7.1 }",
    )
    .unwrap();
    let start = Vector3::from(X_I);
    match line.build("line", start).unwrap() {
        PointTrajectory::Line { from, to, law } => {
            assert_eq!(from, start);
            assert_eq!(to, Vector3::from(X_F));
            assert_eq!(law.delay, 0.0);
        }
        other => panic!("{other:?}"),
    }

    let ori: OrientationTrajectoryConfig =
        parse("kind = \"constant\"\nrotation = [[-0.866, -0.5, 0], [0.5, -0.866, 0], [0, 0, 1]]")
            .unwrap();
    let OrientationTrajectory::Constant(r) = ori.build("ori", Rotation3::identity()).unwrap()
    else {
        panic!("not constant")
    };
    // Projected onto SO(3): orthonormal to rounding, within 1e-4 of the printed entries.
    assert!((r.matrix().transpose() * r.matrix() - Matrix3::identity()).amax() < 1e-15);
    assert!((r.matrix() - r_i().matrix()).amax() < 1e-15);
    assert!((r.matrix()[(0, 0)] + 0.866).abs() < 1e-4);

    let model = common::lwr();
    let joint: JointTrajectoryConfig = parse(
        r#"
kind = "clik"
posture = [0.0, 0.5, 0.0, -1.2, 0.0, 0.8, 0.0]
kp = 100
kd = [20, 20, 20]
integrator = "semi_implicit_euler"
[task]
kind = "orientation"
orientation = { kind = "constant" }
"#,
    )
    .unwrap();
    let traj = joint.build("null_space", &model, &q0(), 0.0).unwrap();
    let JointTrajectory::Clik(c) = &traj else {
        panic!("not CLIK")
    };
    assert_eq!(c.task().dim(), 3);
    assert_eq!(traj.q(), &q0());
    // R_d defaulted to the start orientation: zero error at t = 0.
    assert!(c.error().norm() < 1e-15);

    let constant: JointTrajectoryConfig = parse("kind = \"constant\"").unwrap();
    let constant = constant.build("q", &model, &q0(), 0.0).unwrap();
    assert_eq!(constant.q(), &q0());
    assert_eq!(constant.qdd(), &DVector::zeros(7));
}

/// Bad input gives an error naming the field, never a panic.
#[test]
fn bad_configs_are_rejected_with_the_field_named() {
    let err = |text: &str| -> String {
        let c: PointTrajectoryConfig = parse(text).unwrap();
        c.build("task.position", Vector3::zeros())
            .unwrap_err()
            .to_string()
    };
    let e =
        err("kind = \"line\"\nto = [1, 2, 3]\ntime_law = { shape = \"linear\", duration = -1 }");
    assert!(
        e.contains("task.position.time_law.duration") && e.contains("positive"),
        "{e}"
    );
    let e = err("kind = \"line\"\nto = [1, 2, 3]\ntime_law = { shape = \"linear\", duration = 1, delay = -0.5 }");
    assert!(e.contains("task.position.time_law.delay"), "{e}");
    let e = err("kind = \"line\"\nto = [1, 2]\ntime_law = { shape = \"linear\", duration = 1 }");
    assert!(
        e.contains("task.position.to") && e.contains("expected 3"),
        "{e}"
    );
    let e =
        err("kind = \"line\"\nto = [1, nan, 3]\ntime_law = { shape = \"linear\", duration = 1 }");
    assert!(
        e.contains("task.position.to[1]") && e.contains("finite"),
        "{e}"
    );
    let e = err("kind = \"constant\"\nposition = [1, 2, 3, 4]");
    assert!(e.contains("task.position.position"), "{e}");

    // Unknown fields and kinds are parse errors that name them.
    let e = parse::<PointTrajectoryConfig>("kind = \"line\"\nto = [1, 2, 3]\nspeed = 3\ntime_law = { shape = \"linear\", duration = 1 }").unwrap_err().to_string();
    assert!(e.contains("speed"), "{e}");
    let e = parse::<PointTrajectoryConfig>("kind = \"circle\"")
        .unwrap_err()
        .to_string();
    assert!(e.contains("circle"), "{e}");
    let e = parse::<TimeLawConfig>("shape = \"cubic\"\nduration = 1")
        .unwrap_err()
        .to_string();
    assert!(e.contains("cubic"), "{e}");

    // Not a rotation: scaled, reflected, wrong shape.
    let ori = |text: &str| -> String {
        let c: OrientationTrajectoryConfig = parse(text).unwrap();
        c.build("ori", Rotation3::identity())
            .unwrap_err()
            .to_string()
    };
    let e = ori("kind = \"constant\"\nrotation = [[2, 0, 0], [0, 1, 0], [0, 0, 1]]");
    assert!(
        e.contains("ori.rotation") && e.contains("not a rotation"),
        "{e}"
    );
    let e = ori("kind = \"constant\"\nrotation = [[-1, 0, 0], [0, 1, 0], [0, 0, 1]]");
    assert!(e.contains("reflection"), "{e}");
    let e = ori("kind = \"constant\"\nrotation = [[1, 0, 0], [0, 1, 0]]");
    assert!(
        e.contains("ori.rotation") && e.contains("expected 3"),
        "{e}"
    );
    let e = ori("kind = \"constant\"\nrotation = [[1, 0, 0], [0, 1, 0], [0, 0]]");
    assert!(e.contains("ori.rotation[2]"), "{e}");

    // CLIK: wrong-length posture and gains, negative gains, unknown frame.
    let model = common::lwr();
    let clik = |extra: &str| -> String {
        let text = format!(
            "kind = \"clik\"\n{extra}\n[task]\nkind = \"orientation\"\norientation = {{ kind = \"constant\" }}"
        );
        let c: JointTrajectoryConfig = parse(&text).unwrap();
        c.build("ns", &model, &q0(), 0.0).unwrap_err().to_string()
    };
    let e = clik("posture = [0, 0, 0]");
    assert!(e.contains("ns.posture") && e.contains("expected 7"), "{e}");
    let e = clik("posture = [0, 0, 0, 0, 0, 0, 0]\nkp = [1, 2]");
    assert!(e.contains("ns.kp") && e.contains("expected 3"), "{e}");
    let e = clik("posture = [0, 0, 0, 0, 0, 0, 0]\nkn = -1");
    assert!(e.contains("ns.kn") && e.contains("negative"), "{e}");
    let e = clik("posture = [0, 0, 0, 0, 0, 0, 0]\nmu = nan");
    assert!(e.contains("ns.mu"), "{e}");
    let e = clik("posture = [0, 0, 0, 0, 0, 0, 0]\nframe = \"hand\"");
    assert!(e.contains("ns.frame") && e.contains("hand"), "{e}");
}

// ---------------------------------------------------------------- CLIK

/// A CLIK of the LWR's tool started at `q0` at t = 0 with the paper's gains.
fn clik_from_q0(task: ClikTask, posture: DVector<f64>, integrator: Integrator) -> Clik {
    let model = common::lwr();
    let gains = paper_gains(7);
    Clik::new(
        &model,
        task,
        model.tip,
        posture,
        gains,
        1e-6,
        integrator,
        &q0(),
        0.0,
    )
    .unwrap()
}

fn case_study_clik(
    orientation: Rotation3<f64>,
    integrator: Integrator,
    start: &DVector<f64>,
) -> Clik {
    let model = common::lwr();
    let task = ClikTask::Pose {
        position: PointTrajectory::Line {
            from: Vector3::from(X_I),
            to: Vector3::from(X_F),
            law: line_law(),
        },
        orientation: OrientationTrajectory::Constant(orientation),
    };
    let posture = DVector::from_column_slice(&[0.8, 0.3, 0.4, -1.4, 0.0, 1.2, 1.5]);
    Clik::new(
        &model,
        task,
        model.tip,
        posture,
        paper_gains(7),
        1e-6,
        integrator,
        start,
        0.0,
    )
    .unwrap()
}

/// The case study on its path: the pose task (straight line `x_i → x_f`, quintic, 6 s after
/// a 0.5 s delay, constant orientation) from the paper's `q0`, dt = 1 ms. With the exact start
/// orientation `R(q0)` the continuous law keeps the error at zero; measured: RK4 ≤ 9.5e-13
/// (the floor set by μ = 1e-6), ABM4 ≤ 9.3e-13, semi-implicit Euler ≤ 6.0e-6 (its O(dt)
/// integration error), asserted < 1e-11, < 1e-11 and < 2e-5. The tool pose of `q_d` is recomputed independently.
#[test]
fn clik_stays_on_the_case_study_line_with_constant_orientation() {
    let model = common::lwr();
    let (p0, r0) = tool_pose(&model, &q0());
    assert!((p0 - Vector3::from(X_I)).norm() < 1e-12, "x(q0) = {p0}");
    let line = PointTrajectory::Line {
        from: Vector3::from(X_I),
        to: Vector3::from(X_F),
        law: line_law(),
    };
    for (integrator, tol) in [
        (Integrator::Rk4, 1e-11),
        (Integrator::Abm4, 1e-11),
        (Integrator::SemiImplicitEuler, 2e-5),
    ] {
        let mut clik = case_study_clik(r0, integrator, &q0());
        let mut worst: f64 = 0.0;
        for k in 1..=8000 {
            clik.advance_to(&model, k as f64 * 1e-3).unwrap();
            let (p, r) = tool_pose(&model, clik.q());
            let pos = (line.eval(clik.time()).x - p).norm();
            let (_, eps) = quaternion_error(&r0, &r);
            assert!((clik.error().norm() - pos.max(eps.norm())).abs() < 1e-15);
            worst = worst.max(pos).max(eps.norm());
        }
        println!("{integrator:?}: max pose error on the line {worst:.3e}");
        assert!(worst < tol, "{integrator:?}: {worst:e}");
    }
}

/// With the paper's `R_i` as printed (3 digits; `q0` is 6.4e-6 off it in ‖ε‖) the position
/// error stays < 1e-11 while the orientation error decays as the linearised loop
/// `ε̈ + K_D ε̇ + ½ K_P ε = 0` predicts (`ε̇ ≈ ½ Δω`): slow pole −10 + √50 = −2.93 /s, so
/// ε(2 s)/ε(1 s) = e^{−2.93} = 0.0535 (measured 0.0535; tolerance 2 %).
#[test]
fn clik_orientation_error_decays_with_the_quaternion_loop_rate() {
    let model = common::lwr();
    let (_, r0) = tool_pose(&model, &q0());
    let (_, eps0) = quaternion_error(&r_i(), &r0);
    assert!(
        eps0.norm() > 1e-6 && eps0.norm() < 1e-5,
        "‖ε(q0)‖ = {:e}",
        eps0.norm()
    );
    let mut clik = case_study_clik(r_i(), Integrator::Rk4, &q0());
    let (mut e1, mut e2, mut worst_pos, mut worst): (f64, f64, f64, f64) = (0.0, 0.0, 0.0, 0.0);
    for k in 1..=8000 {
        clik.advance_to(&model, k as f64 * 1e-3).unwrap();
        let e = clik.error();
        worst_pos = worst_pos.max(e.position.norm());
        worst = worst.max(e.epsilon.norm());
        if k == 1000 {
            e1 = e.epsilon.norm();
        }
        if k == 2000 {
            e2 = e.epsilon.norm();
        }
    }
    let rate = -10.0 + 50f64.sqrt();
    println!("‖ε‖(1 s) = {e1:.3e}, ‖ε‖(2 s) = {e2:.3e}, ratio {:.4} (e^rate = {:.4}), max position error {worst_pos:.2e}", e2 / e1, rate.exp());
    assert!(((e2 / e1) / rate.exp() - 1.0).abs() < 0.02);
    assert!(worst <= eps0.norm() * (1.0 + 1e-9));
    assert!(worst_pos < 1e-11);
    assert!(clik.error().norm() < 1e-11);
}

/// Started off the path (q0 + 0.1 rad on every joint: tool 8 cm and ‖ε‖ = 0.1 away), the pose
/// error of `q_d` falls below 1e-6 within 5 s (the orientation pole −2.93 /s sets the pace:
/// measured 4.0 s) and stays below it while the line is traversed.
#[test]
fn clik_converges_from_off_the_path() {
    let model = common::lwr();
    let start = q0().add_scalar(0.1);
    let (p, r) = tool_pose(&model, &start);
    let (_, eps) = quaternion_error(&r_i(), &r);
    let e0 = ((p - Vector3::from(X_I)).norm(), eps.norm());
    let mut clik = case_study_clik(r_i(), Integrator::Rk4, &start);
    let mut converged_at = None;
    let mut worst_after: f64 = 0.0;
    for k in 1..=8000 {
        clik.advance_to(&model, k as f64 * 1e-3).unwrap();
        let e = clik.error().norm();
        if converged_at.is_none() && e < 1e-6 {
            converged_at = Some(clik.time());
        }
        if converged_at.is_some() {
            worst_after = worst_after.max(e);
        }
    }
    println!(
        "start error ({:.3} m, ‖ε‖ {:.3}), below 1e-6 at t = {converged_at:?}, worst after {worst_after:.2e}, at 8 s {:.2e}",
        e0.0, e0.1, clik.error().norm()
    );
    assert!(e0.0 > 0.03 && e0.1 > 0.05, "start not off the path: {e0:?}");
    let t = converged_at.expect("CLIK converges");
    assert!(t < 5.0, "converged only at {t} s");
    assert!(worst_after < 1e-6, "left the path again: {worst_after:e}");
    assert!(clik.error().norm() < 1e-11);
}

fn orientation_clik(r_d: Rotation3<f64>, posture: &DVector<f64>, kn: f64) -> Clik {
    let model = common::lwr();
    let mut gains = paper_gains(7);
    gains.kn.fill(kn);
    Clik::new(
        &model,
        ClikTask::Orientation(OrientationTrajectory::Constant(r_d)),
        model.tip,
        posture.clone(),
        gains,
        1e-6,
        Integrator::Rk4,
        &q0(),
        0.0,
    )
    .unwrap()
}

/// The null-space term of an orientation-only CLIK (the Case II reference), started at `q0`
/// with `R_d = R(q0)`:
/// - `q_c` with another orientation: ‖q_c − q_d‖ decreases monotonically, the orientation is
///   held (‖ε‖ < 1e-9) and `q_d` comes to rest where the exactly projected gradient
///   `N (q_c − q_d)` vanishes (< 1e-6): the first-order condition of the configuration closest
///   to `q_c` with orientation `R_d`.
/// - `q_c` with orientation `R_d` (reachable in the null space): `q_d → q_c` (< 1e-6 rad).
/// - `K_N = 0`: `q_d` does not move.
#[test]
fn clik_null_space_motion_goes_towards_the_posture() {
    let model = common::lwr();
    let n = 7;
    let (_, r0) = tool_pose(&model, &q0());
    let posture = DVector::from_column_slice(&[FRAC_PI_2, -0.3, 0.0, -1.2, 0.3, 1.0, 2.0]);
    let mut clik = orientation_clik(r0, &posture, 16.0);
    let d0 = (&posture - q0()).norm();
    let mut worst: f64 = 0.0;
    let mut last = d0;
    for k in 1..=10000 {
        clik.advance_to(&model, k as f64 * 1e-3).unwrap();
        worst = worst.max(clik.error().norm());
        if k % 100 == 0 {
            let d = (&posture - clik.q()).norm();
            assert!(d <= last + 1e-12, "distance to q_c grew: {last} → {d}");
            last = d;
        }
    }
    let mut data = Data::new(&model);
    forward_kinematics(&model, &mut data, clik.q());
    let mut j = nalgebra::DMatrix::zeros(6, n);
    frame_jacobian(&model, &data, model.tip, &mut j);
    let jo = j.rows(3, 3).into_owned();
    let pinv = jo.clone().pseudo_inverse(1e-12).unwrap();
    let proj = nalgebra::DMatrix::identity(n, n) - &pinv * &jo;
    let grad = &proj * (&posture - clik.q());
    println!(
        "‖q_c − q_d‖: {d0:.3} → {last:.3}; ‖N(q_c − q_d)‖ = {:.2e}; max ‖ε‖ = {worst:.2e}",
        grad.norm()
    );
    assert!(last < d0 - 0.1, "q_d did not approach q_c: {d0} → {last}");
    assert!(grad.norm() < 1e-6, "N(q_c − q_d) = {}", grad.norm());
    assert!(worst < 1e-9, "orientation error {worst:e}");

    // A posture with the same orientation: reached exactly.
    let (_, r_c) = tool_pose(&model, &posture);
    let mut reach = orientation_clik(r_c, &posture, 16.0);
    let start_err = reach.error().norm();
    for k in 1..=15000 {
        reach.advance_to(&model, k as f64 * 1e-3).unwrap();
    }
    let miss = (reach.q() - &posture).amax();
    println!("reachable q_c: ‖ε(q0)‖ = {start_err:.2e}, |q_d − q_c| = {miss:.2e} after 15 s");
    assert!(miss < 1e-6, "q_d → q_c missed by {miss:e}");

    // K_N = 0: nothing drives the null space.
    let mut still = orientation_clik(r0, &posture, 0.0);
    for k in 1..=1000 {
        still.advance_to(&model, k as f64 * 1e-3).unwrap();
    }
    assert!((still.q() - q0()).amax() < 1e-12);
}

#[test]
fn clik_rejects_bad_steps() {
    let model = common::lwr();
    let mut clik = Clik::new(
        &model,
        case_study_task(),
        model.tip,
        q0(),
        paper_gains(7),
        1e-6,
        Integrator::Rk4,
        &q0(),
        1.0,
    )
    .unwrap();
    assert!(matches!(
        clik.advance_to(&model, 0.5),
        Err(ClikError::Backwards { .. })
    ));
    assert!(matches!(
        clik.step(&model, f64::NAN),
        Err(ClikError::BadStep { .. })
    ));
    assert!(matches!(
        clik.step(&model, 0.0),
        Err(ClikError::BadStep { .. })
    ));
    clik.advance_to(&model, 1.0).unwrap();
    assert_eq!(clik.time(), 1.0);
    // Another model (the branched test arm, fewer joints): an error, not a panic.
    assert!(matches!(
        clik.step(&common::arm(), 1e-3),
        Err(ClikError::Length { .. })
    ));
    let short = DVector::zeros(3);
    assert!(matches!(
        Clik::new(
            &model,
            case_study_task(),
            model.tip,
            short,
            paper_gains(7),
            1e-6,
            Integrator::Rk4,
            &q0(),
            0.0
        ),
        Err(ClikError::Length {
            what: "posture",
            ..
        })
    ));
}

#[test]
fn evaluation_and_clik_steps_allocate_nothing() {
    let model = common::lwr();
    let law = TimeLaw::new(TimeLawShape::Cosine, 2.0, 0.1).unwrap();
    let line = PointTrajectory::Line {
        from: Vector3::from(X_I),
        to: Vector3::from(X_F),
        law,
    };
    let slerp = OrientationTrajectory::slerp(r_i(), Rotation3::identity(), law);
    let mut trajs = [
        JointTrajectory::Clik(Box::new(clik_from_q0(
            case_study_task(),
            q0(),
            Integrator::Rk4,
        ))),
        JointTrajectory::Clik(Box::new(clik_from_q0(
            ClikTask::Orientation(slerp),
            q0(),
            Integrator::SemiImplicitEuler,
        ))),
        JointTrajectory::Clik(Box::new(clik_from_q0(
            case_study_task(),
            q0(),
            Integrator::Abm4,
        ))),
        JointTrajectory::constant(q0()),
    ];
    let n = allocations(|| {
        let mut acc = 0.0;
        for k in 1..=50 {
            let t = k as f64 * 1e-3;
            acc += law.eval(t).s + line.eval(t).x.x + slerp.eval(t).w.y;
            for traj in trajs.iter_mut() {
                traj.advance_to(&model, t).unwrap();
                acc += traj.q()[0] + traj.qd()[1] + traj.qdd()[2];
            }
        }
        std::hint::black_box(acc);
    });
    assert_eq!(n, 0, "trajectory evaluation allocated {n} times");
}

/// An orientation-only CLIK following a slerp (a 1.2 rad turn over 3 s) from `R(q0)`, RK4 at
/// 1 ms. Quintic law: the feedforward `ω_d`, `ω̇_d` keeps ‖ε‖ < 1e-10 (measured 3.6e-13; a
/// wrong `ω̇_d` would leave ~|ω̇_d|/K_P ≈ 1e-2). Cosine law: the jump of `s̈` at both ends
/// costs RK4 its order, ‖ε‖ of order dt²·Δω̇ (measured 2.2e-6, asserted < 1e-5). Linear
/// law: `ω_d` itself jumps by 0.4 rad/s, which no second-order CLIK can follow: a transient
/// (measured 8.2e-3, asserted < 1e-2).
#[test]
fn clik_follows_a_slerp_with_its_feedforward() {
    let model = common::lwr();
    let (_, r0) = tool_pose(&model, &q0());
    let to = Rotation3::from_scaled_axis(Vector3::new(0.3, -1.0, 0.6).normalize() * 1.2) * r0;
    for (shape, tol) in [
        (TimeLawShape::Quintic, 1e-10),
        (TimeLawShape::Cosine, 1e-5),
        (TimeLawShape::Linear, 1e-2),
    ] {
        let slerp = OrientationTrajectory::slerp(r0, to, TimeLaw::new(shape, 3.0, 0.5).unwrap());
        let mut clik = Clik::new(
            &model,
            ClikTask::Orientation(slerp),
            model.tip,
            q0(),
            paper_gains(7),
            1e-6,
            Integrator::Rk4,
            &q0(),
            0.0,
        )
        .unwrap();
        let mut worst: f64 = 0.0;
        for k in 1..=8000 {
            clik.advance_to(&model, k as f64 * 1e-3).unwrap();
            let (_, r) = tool_pose(&model, clik.q());
            let (_, eps) = quaternion_error(&slerp.eval(clik.time()).r, &r);
            worst = worst.max(eps.norm());
        }
        let (_, r) = tool_pose(&model, clik.q());
        let (_, end) = quaternion_error(&to, &r);
        println!(
            "slerp CLIK, {shape:?}: max ‖ε‖ = {worst:.2e}, at 8 s {:.2e}",
            end.norm()
        );
        assert!(worst < tol, "{shape:?}: {worst:e}");
        // The linear law's transient decays with the slow orientation pole (−2.93 /s).
        let end_tol = if shape == TimeLawShape::Linear {
            1e-6
        } else {
            1e-9
        };
        assert!(end.norm() < end_tol, "{shape:?}: {:e}", end.norm());
    }
}

/// A CLIK generator with a given integrator.
type MakeClik<'a> = Box<dyn Fn(Integrator) -> Clik + 'a>;

/// The largest `|q_d − q_d,fine|` (rad) and `|q̈_d − q̈_d,fine|` (rad/s²) over `seconds` at the
/// 1 ms points between a generator stepped at 1 ms and the same generator (`make(Rk4)`)
/// stepped at 0.1 ms: the integration error of the 1 ms reference.
fn deviation_from_fine(
    make: &dyn Fn(Integrator) -> Clik,
    integrator: Integrator,
    seconds: usize,
) -> (f64, f64) {
    let model = common::lwr();
    let (mut coarse, mut fine) = (make(integrator), make(Integrator::Rk4));
    let (mut dq, mut dqdd): (f64, f64) = (0.0, 0.0);
    for k in 1..=seconds * 1000 {
        coarse.advance_to(&model, k as f64 * 1e-3).unwrap();
        for j in 1..=10 {
            fine.advance_to(&model, (10 * (k - 1) + j) as f64 * 1e-4)
                .unwrap();
        }
        dq = dq.max((coarse.q() - fine.q()).amax());
        dqdd = dqdd.max((coarse.qdd() - fine.qdd()).amax());
    }
    (dq, dqdd)
}

/// ABM4 (the default) against RK4 at 1 ms, both measured against RK4 at 0.1 ms (whose own
/// error is 10⁴ times smaller) over 4 s of five references: the case study's line from `q0`
/// with the printed `R_i` (an orientation transient), the same from `q0 + 0.1` (8 cm and
/// 0.1 rad off), a slerp with the quintic and with the cosine law (`s̈` jumps at both ends),
/// and the null-space motion of an orientation-only CLIK. Measured max |Δq_d| (rad), RK4 /
/// ABM4: 4.6e-13 / 1.5e-12, 1.5e-11 / 7.8e-11, 4.3e-13 / 4.6e-14, 2.9e-6 / 2.9e-6, 1.1e-12 /
/// 3.4e-12; max |Δq̈_d| (rad/s²) at most 6.7 times RK4's (off the path: 2.7e-9 / 1.8e-8).
/// Asserted: ABM4 within 10 times RK4's on both. Without the restarts at the time laws'
/// breaks (`TimeLaw::breaks_in`) the line's |Δq_d| is 7.5e-10, 1600 times RK4's: the
/// Adams polynomials reach across the quintic's jump in `s⃛`.
#[test]
fn adams_reference_is_as_accurate_as_rk4() {
    let model = common::lwr();
    let (_, r0) = tool_pose(&model, &q0());
    let to = Rotation3::from_scaled_axis(Vector3::new(0.3, -1.0, 0.6).normalize() * 1.2) * r0;
    let slerp = |shape| {
        move |i| {
            let law = TimeLaw::new(shape, 3.0, 0.5).unwrap();
            let task = ClikTask::Orientation(OrientationTrajectory::slerp(r0, to, law));
            clik_from_q0(task, q0(), i)
        }
    };
    let posture = DVector::from_column_slice(&[FRAC_PI_2, -0.3, 0.0, -1.2, 0.3, 1.0, 2.0]);
    let cases: [(&str, MakeClik); 5] = [
        ("line", Box::new(|i| case_study_clik(r_i(), i, &q0()))),
        (
            "line, off the path",
            Box::new(|i| case_study_clik(r_i(), i, &q0().add_scalar(0.1))),
        ),
        ("slerp, quintic", Box::new(slerp(TimeLawShape::Quintic))),
        ("slerp, cosine", Box::new(slerp(TimeLawShape::Cosine))),
        (
            "null space",
            Box::new(|i| {
                let task = ClikTask::Orientation(OrientationTrajectory::Constant(r0));
                clik_from_q0(task, posture.clone(), i)
            }),
        ),
    ];
    for (name, make) in &cases {
        let rk4 = deviation_from_fine(make.as_ref(), Integrator::Rk4, 4);
        let abm = deviation_from_fine(make.as_ref(), Integrator::Abm4, 4);
        let euler = deviation_from_fine(make.as_ref(), Integrator::SemiImplicitEuler, 4);
        println!(
            "{name}: |Δq_d| RK4 {:.2e}, ABM4 {:.2e}, Euler {:.2e}; |Δq̈_d| RK4 {:.2e}, ABM4 {:.2e}, Euler {:.2e}",
            rk4.0, abm.0, euler.0, rk4.1, abm.1, euler.1
        );
        assert!(abm.0 <= 10.0 * rk4.0 && abm.1 <= 10.0 * rk4.1, "{name}");
        assert!(euler.0 > 10.0 * abm.0, "{name}: Euler as accurate as ABM4?");
    }
}
