//! The generalized-momentum residual observer with our model as the plant (RK4 at 1 ms,
//! Eq. (11) with a known `τ_ext`): first-order convergence `ṙ = K_O(τ_ext − r)`, its time
//! constant and steady error, zero estimate without contact, and no allocation per update.

mod common;

use common::alloc::allocations;
use nalgebra::DVector;
use nullspace::dynamics::{crba, factor_mass_matrix, nonlinear_effects, solve_mass_matrix, Data};
use nullspace::estimation::{MomentumObserver, ObserverConfig, ObserverError};
use nullspace::model::RobotModel;
use nullspace::trajectory::Gain;

const DT: f64 = 1e-3;

/// The plant: Eq. (11), `q̈ = M⁻¹ (τ − C q̇ − g − τ_ext)`.
struct Plant {
    data: Data,
    q: DVector<f64>,
    qd: DVector<f64>,
}

impl Plant {
    fn accel(
        &mut self,
        model: &RobotModel,
        q: &DVector<f64>,
        qd: &DVector<f64>,
        tau: &DVector<f64>,
        tau_ext: &DVector<f64>,
    ) -> DVector<f64> {
        let h = nonlinear_effects(model, &mut self.data, q, qd).clone();
        crba(model, &mut self.data, q);
        factor_mass_matrix(&mut self.data).unwrap();
        let mut a = tau - h - tau_ext;
        solve_mass_matrix(&self.data, &mut a);
        a
    }

    /// One RK4 step of length `h` with `τ` held and `τ_ext(t)` evaluated at the stages.
    fn step(
        &mut self,
        model: &RobotModel,
        t: f64,
        h: f64,
        tau: &DVector<f64>,
        tau_ext: &dyn Fn(f64) -> DVector<f64>,
    ) {
        let (q, v) = (self.q.clone(), self.qd.clone());
        let a1 = self.accel(model, &q, &v, tau, &tau_ext(t));
        let (q2, v2) = (&q + &v * (h / 2.0), &v + &a1 * (h / 2.0));
        let a2 = self.accel(model, &q2, &v2, tau, &tau_ext(t + h / 2.0));
        let (q3, v3) = (&q + &v2 * (h / 2.0), &v + &a2 * (h / 2.0));
        let a3 = self.accel(model, &q3, &v3, tau, &tau_ext(t + h / 2.0));
        let (q4, v4) = (&q + &v3 * h, &v + &a3 * h);
        let a4 = self.accel(model, &q4, &v4, tau, &tau_ext(t + h));
        self.q = &q + (&v + &v2 * 2.0 + &v3 * 2.0 + &v4) * (h / 6.0);
        self.qd = &v + (&a1 + &a2 * 2.0 + &a3 * 2.0 + &a4) * (h / 6.0);
    }
}

fn start() -> (DVector<f64>, DVector<f64>) {
    (
        DVector::from_column_slice(&[1.17, 0.1, 0.4, -1.57, 0.0, 1.57, 2.09]),
        DVector::from_column_slice(&[0.2, -0.1, 0.3, 0.1, -0.2, 0.4, 0.5]),
    )
}

/// The applied torque over the step from `t` (zero-order hold): gravity and `τ_ext`
/// compensation and an inertia-scaled PD towards a moving reference, so the arm keeps moving
/// (|q̇| up to about 1 rad/s, Coriolis terms matter) without stiff modes on the light wrist.
/// Which torque is applied does not matter to the observer, only that it is the true one.
fn applied_torque(
    model: &RobotModel,
    data: &mut Data,
    t: f64,
    plant: &Plant,
    tau_ext: &DVector<f64>,
) -> DVector<f64> {
    let (q0, _) = start();
    let n = model.nv();
    let reference = DVector::from_fn(n, |i, _| {
        q0[i] + 0.4 * (2.0 * std::f64::consts::PI * (0.3 + 0.1 * i as f64) * t).sin()
    });
    let g = nullspace::dynamics::gravity_torque(model, data, &plant.q).clone();
    let m = crba(model, data, &plant.q).clone();
    g + tau_ext + m * ((reference - &plant.q) * 30.0 - &plant.qd * 10.0)
}

/// Runs the plant and the observer for `duration` with steps `dt`; calls `probe(t, r, τ_ext(t), plant)` after
/// every step.
fn run_dt(
    model: &RobotModel,
    observer: &mut MomentumObserver,
    duration: f64,
    dt: f64,
    tau_ext: &dyn Fn(f64) -> DVector<f64>,
    mut probe: impl FnMut(f64, &DVector<f64>, &DVector<f64>, &Plant),
) {
    let (q, qd) = start();
    let mut plant = Plant {
        data: Data::new(model),
        q,
        qd,
    };
    let mut data = Data::new(model);
    observer.reset(model, &plant.q, &plant.qd).unwrap();
    let steps = (duration / dt).round() as usize;
    for k in 0..steps {
        let t = k as f64 * dt;
        let tau = applied_torque(model, &mut data, t, &plant, &tau_ext(t));
        plant.step(model, t, dt, &tau, tau_ext);
        let r = observer
            .update(model, &plant.q, &plant.qd, &tau, dt)
            .unwrap()
            .clone();
        probe(t + dt, &r, &tau_ext(t + dt), &plant);
    }
}

/// [`run_dt`] at the 1 ms control step.
fn run(
    model: &RobotModel,
    observer: &mut MomentumObserver,
    duration: f64,
    tau_ext: &dyn Fn(f64) -> DVector<f64>,
    probe: impl FnMut(f64, &DVector<f64>, &DVector<f64>, &Plant),
) {
    run_dt(model, observer, duration, DT, tau_ext, probe);
}

fn observer(model: &RobotModel, gain: Gain) -> MomentumObserver {
    let (q, qd) = start();
    ObserverConfig { gain }
        .build("observer", model, &q, &qd)
        .unwrap()
}

fn paper_like_tau_ext() -> DVector<f64> {
    DVector::from_column_slice(&[3.0, -5.0, 2.0, -4.0, 1.0, -0.5, 0.2])
}

/// No interaction: the estimate stays at zero while the arm moves. Its only source is the
/// O(dt²) trapezoid error on `Cᵀq̇ − g` (and the plant's RK4 error); measured max |r| is
/// printed, asserted < 1e-4 N·m.
#[test]
fn no_external_torque_gives_a_zero_estimate() {
    let model = common::lwr();
    let mut obs = observer(&model, Gain::Scalar(50.0));
    let zero = DVector::zeros(7);
    let mut worst: f64 = 0.0;
    let mut fastest: f64 = 0.0;
    run(&model, &mut obs, 5.0, &|_| zero.clone(), |_, r, _, p| {
        worst = worst.max(r.amax());
        fastest = fastest.max(p.qd.amax());
    });
    println!("τ_ext = 0: max |r| = {worst:.2e} N·m (max |q̇| = {fastest:.2} rad/s)");
    assert!(fastest > 0.5, "the arm should move");
    assert!(worst < 1e-4, "max |r| = {worst:e}");
}

/// The zero-contact estimate is the discretisation error of the update (trapezoid on
/// `Cᵀq̇ − g`, O(dt²)): halving dt divides max |r| by about 4 (asserted between 3 and 5).
#[test]
fn estimate_error_without_contact_is_second_order_in_dt() {
    let model = common::lwr();
    let zero = DVector::zeros(7);
    let worst = |dt: f64| {
        let mut obs = observer(&model, Gain::Scalar(50.0));
        let mut w: f64 = 0.0;
        run_dt(
            &model,
            &mut obs,
            2.0,
            dt,
            &|_| zero.clone(),
            |_, r, _, _| {
                w = w.max(r.amax());
            },
        );
        w
    };
    let (coarse, fine) = (worst(1e-3), worst(5e-4));
    println!(
        "max |r| without contact: {coarse:.2e} (1 ms), {fine:.2e} (0.5 ms), ratio {:.2}",
        coarse / fine
    );
    assert!(
        (3.0..5.0).contains(&(coarse / fine)),
        "ratio {}",
        coarse / fine
    );
}

/// A constant `τ_ext` from t = 0 (up to 5 N·m), gains K_O = 50 and 200 /s at dt = 1 ms:
/// - `r` equals the exact response of the discrete update, `(1 − p^k) τ_ext` with the Tustin
///   pole `p = (1 − K_O dt/2)/(1 + K_O dt/2)`, to 1e-4 N·m (the rest is the O(dt²) trapezoid
///   error on `Cᵀq̇ − g` and the plant's RK4 error);
/// - it follows the continuous `(1 − e^{−K_O t}) τ_ext` of `ṙ = K_O(τ_ext − r)` to
///   `0.04 (K_O dt)² max|τ_ext| + 1e-4` (the Tustin pole's error, (K_O dt)²/12 relative at
///   most, times e^{−1});
/// - at `t = 1/K_O` the fraction `r/τ_ext` is `1 − e^{−1}` = 0.632 to 2e-3 (1e-4 at 50 /s);
/// - after `10/K_O` the steady error is < 1e-3 N·m (e^{−10}·5 = 2.3e-4 is the transient).
#[test]
fn constant_external_torque_is_estimated_with_first_order_dynamics() {
    let model = common::lwr();
    let ext = paper_like_tau_ext();
    for k_o in [50.0, 200.0] {
        let pole: f64 = (1.0 - 0.5 * k_o * DT) / (1.0 + 0.5 * k_o * DT);
        let mut obs = observer(&model, Gain::Scalar(k_o));
        let (mut discrete, mut continuous, mut steady, mut at_tau): (f64, f64, f64, f64) =
            (0.0, 0.0, 0.0, 0.0);
        run(&model, &mut obs, 3.0, &|_| ext.clone(), |t, r, e, _| {
            let k = (t / DT).round() as i32;
            discrete = discrete.max((r - e * (1.0 - pole.powi(k))).amax());
            continuous = continuous.max((r - e * (1.0 - (-k_o * t).exp())).amax());
            if ((t - 1.0 / k_o) / DT).abs() < 0.5 {
                at_tau = (0..7).fold(0.0, |a: f64, i| {
                    a.max((r[i] / e[i] - (1.0 - (-1f64).exp())).abs())
                });
            }
            if t >= 10.0 / k_o {
                steady = steady.max((r - e).amax());
            }
        });
        let tol = 0.04 * (k_o * DT).powi(2) * ext.amax() + 1e-4;
        println!(
            "K_O = {k_o}: |r − discrete response| ≤ {discrete:.2e}, |r − continuous| ≤ {continuous:.2e} (tol {tol:.1e}), |r/τ_ext − 0.632| at 1/K = {at_tau:.2e}, steady error after 10/K = {steady:.2e} N·m"
        );
        assert!(discrete < 1e-4, "K_O = {k_o}: {discrete:e}");
        assert!(continuous < tol, "K_O = {k_o}: {continuous:e}");
        assert!(at_tau < 2e-3, "K_O = {k_o}: {at_tau:e}");
        assert!(steady < 1e-3, "K_O = {k_o}: {steady:e}");
    }
}

/// One gain per joint: each joint has its own time constant. With
/// `K_O = [5, 10, 20, 40, 50, 100, 200]` /s joint i reaches `1 − e^{−1}` of its `τ_ext` at
/// `t = 1/K_i` (to 2e-3, the Tustin pole's error at K_O dt = 0.2).
#[test]
fn per_joint_gains_set_per_joint_time_constants() {
    let model = common::lwr();
    let gains = [5.0, 10.0, 20.0, 40.0, 50.0, 100.0, 200.0];
    let mut obs = observer(&model, Gain::Diagonal(gains.to_vec()));
    let ext = paper_like_tau_ext();
    let mut fraction = [f64::NAN; 7];
    run(&model, &mut obs, 0.25, &|_| ext.clone(), |t, r, e, _| {
        for i in 0..7 {
            if ((t - 1.0 / gains[i]) / DT).abs() < 0.5 {
                fraction[i] = r[i] / e[i];
            }
        }
    });
    println!("r_i/τ_ext,i at t = 1/K_i: {fraction:.4?}");
    for (i, f) in fraction.iter().enumerate() {
        assert!(
            (f - (1.0 - (-1f64).exp())).abs() < 2e-3,
            "joint {}: {f}",
            i + 1
        );
    }
}

/// A slowly varying `τ_ext(t) = a sin(2π·0.5 t)`: `r` equals `τ_ext` low-pass filtered by
/// `ṙ_f = K_O(τ_ext − r_f)` (integrated alongside, exactly for a sine); K_O = 50, max
/// deviation < 1e-3 N·m, while `r − τ_ext` itself shows the lag (≈ ωa/K_O ≈ 0.3 N·m).
#[test]
fn slowly_varying_external_torque_is_low_pass_filtered() {
    let model = common::lwr();
    let k_o: f64 = 50.0;
    let w = 2.0 * std::f64::consts::PI * 0.5;
    let amp = paper_like_tau_ext();
    let ext = |t: f64| &amp * (w * t).sin();
    // Exact response of ṙ = K(a sin ωt − r), r(0) = 0.
    let filtered = |t: f64| {
        let d = k_o * k_o + w * w;
        let c = k_o / d * (k_o * (w * t).sin() - w * (w * t).cos() + w * (-k_o * t).exp());
        &amp * c
    };
    let mut obs = observer(&model, Gain::Scalar(k_o));
    let (mut worst, mut lag): (f64, f64) = (0.0, 0.0);
    run(&model, &mut obs, 4.0, &ext, |t, r, e, _| {
        worst = worst.max((r - filtered(t)).amax());
        lag = lag.max((r - e).amax());
    });
    println!("sine τ_ext: max |r − filtered| = {worst:.2e} N·m, max |r − τ_ext| = {lag:.2e} N·m");
    assert!(worst < 1e-3, "{worst:e}");
    assert!(lag > 0.1, "the lag should be visible: {lag}");
}

#[test]
fn bad_input_is_an_error() {
    let model = common::lwr();
    let (q, qd) = start();
    let e = ObserverConfig {
        gain: Gain::Scalar(-1.0),
    }
    .build("observer", &model, &q, &qd)
    .unwrap_err()
    .to_string();
    assert!(e.contains("observer.gain") && e.contains("positive"), "{e}");
    let e = ObserverConfig {
        gain: Gain::Diagonal(vec![1.0; 6]),
    }
    .build("observer", &model, &q, &qd)
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("observer.gain") && e.contains("expected 7"),
        "{e}"
    );
    let c: ObserverConfig = toml::from_str("gain = 50").unwrap();
    assert_eq!(c.gain, Gain::Scalar(50.0));
    assert!(toml::from_str::<ObserverConfig>("gain = 50\nrate = 3").is_err());

    let mut obs = observer(&model, Gain::Scalar(50.0));
    let tau = DVector::zeros(7);
    assert!(matches!(
        obs.update(&model, &q, &qd, &tau, 0.0),
        Err(ObserverError::BadStep { .. })
    ));
    assert!(matches!(
        obs.update(&model, &q, &qd, &DVector::zeros(3), DT),
        Err(ObserverError::Length { what: "tau", .. })
    ));
    assert!(matches!(
        obs.update(&common::arm(), &q, &qd, &tau, DT),
        Err(ObserverError::Length { .. })
    ));
    let mut bad = qd.clone();
    bad[2] = f64::NAN;
    assert!(matches!(
        obs.update(&model, &q, &bad, &tau, DT),
        Err(ObserverError::NotFinite { what: "qd" })
    ));
}

#[test]
fn observer_update_allocates_nothing() {
    let model = common::lwr();
    let mut obs = observer(&model, Gain::Scalar(50.0));
    let (q, qd) = start();
    let tau = DVector::from_element(7, 1.0);
    let n = allocations(|| {
        for _ in 0..100 {
            let r = obs.update(&model, &q, &qd, &tau, DT).unwrap();
            std::hint::black_box(r[0]);
        }
    });
    assert_eq!(n, 0, "the observer allocated {n} times");
}
