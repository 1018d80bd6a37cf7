//! The rigid-body algorithms against independent identities, on the LWR, on a branched
//! test arm with tilted axes, a prismatic joint and fixed joints, on the Panda and on a test
//! arm with modified-DH joint frames (quarter and half turns, which the kernels run in
//! turned body frames: `src/dynamics/chain.rs`).

mod common;

use common::plant::rk4_step;
use common::{arm, lwr, panda, repo, turned_arm, Rng};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use nullspace::dynamics::*;
use nullspace::model::RobotModel;

fn models() -> Vec<RobotModel> {
    vec![lwr(), arm(), panda(), turned_arm()]
}

fn max_abs(m: &DMatrix<f64>) -> f64 {
    m.iter().fold(0.0f64, |a, x| a.max(x.abs()))
}

#[test]
fn mass_matrix_is_symmetric_positive_definite() {
    let mut rng = Rng(1);
    for model in models() {
        let mut data = Data::new(&model);
        for _ in 0..50 {
            let q = rng.config(&model);
            crba(&model, &mut data, &q);
            let m = data.m.clone();
            assert!(max_abs(&(&m - m.transpose())) < 1e-15);
            let eig = m.symmetric_eigenvalues();
            assert!(eig.min() > 0.0, "{}: eigenvalues {eig}", model.name);
            factor_mass_matrix(&mut data).expect("positive definite");
        }
    }
}

#[test]
fn crba_equals_mass_matrix_rebuilt_from_rnea_columns() {
    let mut rng = Rng(2);
    for model in models() {
        let n = model.nv();
        let mut data = Data::new(&model);
        for _ in 0..20 {
            let q = rng.config(&model);
            let zero = DVector::zeros(n);
            let g = gravity_torque(&model, &mut data, &q).clone();
            let mut m_rnea = DMatrix::zeros(n, n);
            for k in 0..n {
                let mut e = DVector::zeros(n);
                e[k] = 1.0;
                let col = rnea(&model, &mut data, &q, &zero, &e) - &g;
                m_rnea.set_column(k, &col);
            }
            let m = crba(&model, &mut data, &q).clone();
            let err = max_abs(&(&m - &m_rnea));
            assert!(err < 1e-12, "{}: |M_crba − M_rnea| = {err:e}", model.name);
        }
    }
}

#[test]
fn inverse_dynamics_splits_into_inertia_and_nonlinear_effects() {
    let mut rng = Rng(3);
    for model in models() {
        let n = model.nv();
        let mut data = Data::new(&model);
        for _ in 0..20 {
            let (q, qd, qdd) = (rng.config(&model), rng.vector(n, 2.0), rng.vector(n, 5.0));
            let tau = rnea(&model, &mut data, &q, &qd, &qdd).clone();
            let h = nonlinear_effects(&model, &mut data, &q, &qd).clone();
            let m = crba(&model, &mut data, &q).clone();
            let err = (&tau - (&m * &qdd + &h)).amax();
            assert!(err < 1e-11, "{}: τ − (M q̈ + h) = {err:e}", model.name);
            // Cholesky solve recovers q̈ from τ − h.
            factor_mass_matrix(&mut data).unwrap();
            let mut x = &tau - &h;
            solve_mass_matrix(&data, &mut x);
            assert!((&x - &qdd).amax() < 1e-10);
        }
    }
}

#[test]
fn coriolis_matrix_is_christoffel() {
    let mut rng = Rng(4);
    for model in models() {
        let n = model.nv();
        let mut data = Data::new(&model);
        for _ in 0..10 {
            let (q, qd) = (rng.config(&model), rng.vector(n, 2.0));
            // C q̇ = h − g
            let h = nonlinear_effects(&model, &mut data, &q, &qd).clone();
            let g = gravity_torque(&model, &mut data, &q).clone();
            let c = coriolis_matrix(&model, &mut data, &q, &qd).clone();
            let err = (&c * &qd - (&h - &g)).amax();
            assert!(err < 1e-11, "{}: C q̇ − (h − g) = {err:e}", model.name);
            // Ṁ − 2C skew-symmetric, Ṁ by central differences along q̇.
            let eps = 1e-6;
            let mp = crba(&model, &mut data, &(&q + &qd * eps)).clone();
            let mm = crba(&model, &mut data, &(&q - &qd * eps)).clone();
            let mdot = (mp - mm) / (2.0 * eps);
            let s = &mdot - &c * 2.0;
            let skew_err = max_abs(&(&s + s.transpose()));
            assert!(
                skew_err < 1e-7,
                "{}: Ṁ − 2C not skew ({skew_err:e})",
                model.name
            );
            // Symmetry of the Christoffel symbols: C(q, x) y = C(q, y) x.
            let (x, y) = (rng.vector(n, 1.0), rng.vector(n, 1.0));
            let cx = coriolis_matrix(&model, &mut data, &q, &x).clone();
            let cy = coriolis_matrix(&model, &mut data, &q, &y).clone();
            assert!((&cx * &y - &cy * &x).amax() < 1e-11);
        }
    }
}

/// Rotation vector of a small rotation `R_b R_aᵀ`, from its skew-symmetric part (accurate
/// near the identity, where the trace-based angle is not).
fn log_rotation(ra: &Matrix3<f64>, rb: &Matrix3<f64>) -> Vector3<f64> {
    let a = rb * ra.transpose();
    let s = (a - a.transpose()) * 0.5;
    Vector3::new(s[(2, 1)], s[(0, 2)], s[(1, 0)])
}

#[test]
fn jacobians_match_finite_differences_of_forward_kinematics() {
    let mut rng = Rng(5);
    for model in models() {
        let n = model.nv();
        let mut data = Data::new(&model);
        let mut j = DMatrix::zeros(6, n);
        for _ in 0..10 {
            let q = rng.config(&model);
            let offset = rng.vector(3, 0.1);
            for f in 0..model.frames.len() {
                let point = model.frame_point(f, Vector3::new(offset[0], offset[1], offset[2]));
                forward_kinematics(&model, &mut data, &q);
                point_jacobian(&model, &data, &point, &mut j);
                for k in 0..n {
                    let eps = 1e-6;
                    let mut qp = q.clone();
                    qp[k] += eps;
                    let mut qm = q.clone();
                    qm[k] -= eps;
                    forward_kinematics(&model, &mut data, &qp);
                    let (pp, rp) = (point_position(&data, &point), data.of_r[f]);
                    forward_kinematics(&model, &mut data, &qm);
                    let (pm, rm) = (point_position(&data, &point), data.of_r[f]);
                    let dp = (pp - pm) / (2.0 * eps);
                    let dw = log_rotation(&rm, &rp) / (2.0 * eps);
                    for r in 0..3 {
                        assert!(
                            (j[(r, k)] - dp[r]).abs() < 1e-8,
                            "{} frame {f} linear",
                            model.name
                        );
                        assert!(
                            (j[(r + 3, k)] - dw[r]).abs() < 1e-8,
                            "{} frame {f} angular",
                            model.name
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn bias_acceleration_matches_finite_difference_of_jacobian_times_velocity() {
    let mut rng = Rng(6);
    for model in models() {
        let n = model.nv();
        let mut data = Data::new(&model);
        let mut j = DMatrix::zeros(6, n);
        for _ in 0..10 {
            let (q, qd) = (rng.config(&model), rng.vector(n, 1.5));
            for f in 0..model.frames.len() {
                let point = model.frame_point(f, Vector3::new(0.03, -0.02, 0.05));
                forward_kinematics(&model, &mut data, &q);
                forward_kinematics_derivatives(&model, &mut data, &qd);
                let bias = point_bias_acceleration(&data, &point);
                // the velocity of the point is J q̇
                point_jacobian(&model, &data, &point, &mut j);
                let v = point_velocity(&data, &point);
                assert!((&j * &qd - DVector::from_column_slice(v.as_slice())).amax() < 1e-13);
                let eps = 1e-6;
                let mut jqd = [DVector::zeros(6), DVector::zeros(6)];
                for (s, sign) in [1.0, -1.0].iter().enumerate() {
                    forward_kinematics(&model, &mut data, &(&q + &qd * (eps * sign)));
                    point_jacobian(&model, &data, &point, &mut j);
                    jqd[s] = &j * &qd;
                }
                let fd = (&jqd[0] - &jqd[1]) / (2.0 * eps);
                let err = (DVector::from_column_slice(bias.as_slice()) - fd).amax();
                assert!(err < 1e-7, "{} frame {f}: J̇q̇ error {err:e}", model.name);
            }
        }
    }
}

fn energy(model: &RobotModel, data: &mut Data, q: &DVector<f64>, qd: &DVector<f64>) -> f64 {
    crba(model, data, q);
    forward_kinematics(model, data, q);
    kinetic_energy(data, qd) + potential_energy(model, data)
}

#[test]
fn gravity_torque_is_the_gradient_of_potential_energy() {
    let mut rng = Rng(8);
    for model in models() {
        let n = model.nv();
        let mut data = Data::new(&model);
        for _ in 0..10 {
            let q = rng.config(&model);
            let g = gravity_torque(&model, &mut data, &q).clone();
            for k in 0..n {
                let eps = 1e-6;
                let mut u = [0.0; 2];
                for (s, sign) in [1.0, -1.0].iter().enumerate() {
                    let mut qe = q.clone();
                    qe[k] += sign * eps;
                    forward_kinematics(&model, &mut data, &qe);
                    u[s] = potential_energy(&model, &data);
                }
                let du = (u[0] - u[1]) / (2.0 * eps);
                assert!(
                    (g[k] - du).abs() < 1e-7,
                    "{} joint {k}: g = {} vs dU/dq = {du}",
                    model.name,
                    g[k]
                );
            }
        }
    }
}

#[test]
fn passive_motion_conserves_energy() {
    let mut rng = Rng(7);
    for model in models() {
        let n = model.nv();
        let mut data = Data::new(&model);
        let mut q = rng.config(&model);
        let mut qd = rng.vector(n, 1.0);
        let e0 = energy(&model, &mut data, &q, &qd);
        let mut drift = 0.0f64;
        // The fixture's light wrist spins up to ~56 rad/s: it needs a finer step (the drift
        // falls as dt⁴, confirming it is the integrator's and not the model's).
        let dt: f64 = if model.name == "lwr4" { 1e-3 } else { 1e-4 };
        for _ in 0..(2.0 / dt).round() as usize {
            rk4_step(&model, &mut data, &mut q, &mut qd, dt, |q, _| {
                DVector::zeros(q.len())
            });
            drift = drift.max((energy(&model, &mut data, &q, &qd) - e0).abs());
        }
        // 2 s of free swing: RK4 keeps the energy to better than a microjoule.
        assert!(
            drift < 1e-6,
            "{}: energy drift {drift:e} J (E0 = {e0})",
            model.name
        );
    }
}

#[test]
fn energy_balance_holds_with_a_constant_torque() {
    // d/dt E = q̇ᵀ τ: with τ constant the work done is ∫ q̇ᵀτ dt.
    let model = lwr();
    let n = model.nv();
    let mut data = Data::new(&model);
    let tau = DVector::from_fn(n, |i, _| 0.5 - 0.1 * i as f64);
    let (mut q, mut qd) = (DVector::zeros(n), DVector::zeros(n));
    q[1] = 0.3;
    q[3] = -1.0;
    let e0 = energy(&model, &mut data, &q, &qd);
    let dt = 2.5e-4;
    let mut work = 0.0;
    for _ in 0..4000 {
        // With τ constant, RK4's ∫ q̇ᵀτ dt is exactly (q_{k+1} − q_k)ᵀ τ.
        let q_before = q.clone();
        rk4_step(&model, &mut data, &mut q, &mut qd, dt, |_, _| tau.clone());
        work += (&q - &q_before).dot(&tau);
    }
    let e1 = energy(&model, &mut data, &q, &qd);
    assert!(
        ((e1 - e0) - work).abs() < 1e-7,
        "ΔE = {} vs W = {work}",
        e1 - e0
    );
}

#[test]
fn lwr_case_study_geometry() {
    // robot-facts.md: q0 puts the tool at x_i = [0, −0.39, 0.61] with orientation R_i.
    let model = lwr();
    let mut data = Data::new(&model);
    let pi = std::f64::consts::PI;
    let q0 = DVector::from_vec(vec![
        pi / 2.0 - 0.4,
        0.0,
        0.4,
        -pi / 2.0,
        0.0,
        pi / 2.0,
        2.0 * pi / 3.0,
    ]);
    forward_kinematics(&model, &mut data, &q0);
    let p = data.of_p[model.tip];
    assert!(
        (p - Vector3::new(0.0, -0.39, 0.61)).norm() < 1e-9,
        "x_i = {p}"
    );
    let r = data.of_r[model.tip];
    let ri = Matrix3::new(-0.866, -0.5, 0.0, 0.5, -0.866, 0.0, 0.0, 0.0, 1.0);
    assert!((r - ri).amax() < 1e-3, "R_i = {r}");
    // Stretched upright at q = 0: the tool is 0.102 + 0.2085 + 0.4 + 0.39 + 0.078 + 0.0225 high.
    forward_kinematics(&model, &mut data, &DVector::zeros(7));
    assert!((data.of_p[model.tip] - Vector3::new(0.0, 0.0, 1.201)).norm() < 1e-12);
    assert!((model.moving_mass() - 12.41591).abs() < 1e-4);
}

/// The same robot with its quarter and half turns 2e-11 rad off (a real rotation, beyond
/// the kernels' 1e-12 reading of a quarter turn: every joint frame takes the general path).
fn detuned(file: &str, tip: &str) -> RobotModel {
    let text = std::fs::read_to_string(repo(file)).expect("URDF reads");
    let text = text
        .replace("1.5707963267948966", "1.57079632681")
        .replace("3.141592653589793", "3.14159265361");
    RobotModel::from_urdf_str(&text, tip, file).expect("detuned URDF loads")
}

/// Kernels in the turned body frames give what the general path gives for the same robot
/// with its turns detuned by 2e-11 rad: τ, M, the nonlinear effects, C, every body's and
/// frame's placement, the tool Jacobian and J̇ q̇ (to 1e-9, the size of the detuning's
/// effect), on the Panda and the turned test arm, over 50 random states each.
#[test]
fn turned_frames_give_the_general_paths_results() {
    let panda = "robots/panda/example-robot-data/robots/panda_description/urdf/panda.urdf";
    let cases = [
        (panda, "panda_hand_tcp"),
        ("tests/fixtures/turned_arm.urdf", "tool"),
    ];
    for (file, tip) in cases {
        let turned = RobotModel::from_urdf_file(repo(file), tip).expect("loads");
        let general = detuned(file, tip);
        let n = turned.nv();
        let (mut a, mut b) = (Data::new(&turned), Data::new(&general));
        let mut rng = Rng(7);
        for _ in 0..50 {
            let (q, qd, qdd) = (rng.vector(n, 2.0), rng.vector(n, 1.5), rng.vector(n, 3.0));
            let close = |x: &DMatrix<f64>, y: &DMatrix<f64>, what: &str| {
                let err = max_abs(&(x - y)) / max_abs(y).max(1.0);
                assert!(err < 1e-9, "{file}: {what} differs by {err:e}");
            };
            let col = |v: &DVector<f64>| DMatrix::from_column_slice(v.len(), 1, v.as_slice());
            close(
                &col(rnea(&turned, &mut a, &q, &qd, &qdd)),
                &col(rnea(&general, &mut b, &q, &qd, &qdd)),
                "tau",
            );
            close(crba(&turned, &mut a, &q), crba(&general, &mut b, &q), "M");
            close(
                &col(nonlinear_effects(&turned, &mut a, &q, &qd)),
                &col(nonlinear_effects(&general, &mut b, &q, &qd)),
                "nle",
            );
            close(
                coriolis_matrix(&turned, &mut a, &q, &qd),
                coriolis_matrix(&general, &mut b, &q, &qd),
                "C",
            );
            forward_kinematics(&turned, &mut a, &q);
            forward_kinematics(&general, &mut b, &q);
            forward_kinematics_derivatives(&turned, &mut a, &qd);
            forward_kinematics_derivatives(&general, &mut b, &qd);
            for i in 0..=n {
                let d = (a.o_r[i] - b.o_r[i]).amax() + (a.o_p[i] - b.o_p[i]).amax();
                let w = (a.ow[i] - b.ow[i]).amax() + (a.odv[i] - b.odv[i]).amax();
                assert!(
                    d < 1e-9 && w < 1e-8,
                    "{file}: body {i} placed {d:e}, moving {w:e} off"
                );
            }
            for f in 0..turned.frames.len() {
                let (pa, pb) = (a.frame_pose(f), b.frame_pose(f));
                let d = (pa.translation.vector - pb.translation.vector).norm()
                    + pa.rotation.angle_to(&pb.rotation);
                assert!(d < 1e-9, "{file}: frame {f} placed {d:e} off");
            }
            let (mut ja, mut jb) = (DMatrix::zeros(6, n), DMatrix::zeros(6, n));
            frame_jacobian(&turned, &a, turned.tip, &mut ja);
            frame_jacobian(&general, &b, general.tip, &mut jb);
            close(&ja, &jb, "tool Jacobian");
            let (ba, bb) = (
                frame_bias_acceleration(&turned, &a, turned.tip),
                frame_bias_acceleration(&general, &b, general.tip),
            );
            assert!((ba - bb).amax() < 1e-9 * bb.amax().max(1.0), "{file}: J̇q̇");
        }
    }
}
