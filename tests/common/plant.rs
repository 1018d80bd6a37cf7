//! Our own model as the plant of a test: `M(q) q̈ + h(q, q̇) = τ`, integrated by classical RK4.

use nalgebra::DVector;
use nullspace::dynamics::{crba, factor_mass_matrix, nonlinear_effects, solve_mass_matrix, Data};
use nullspace::model::RobotModel;

/// Forward dynamics `q̈ = M⁻¹ (τ − h)` (n).
pub fn forward_dynamics(
    model: &RobotModel,
    plant: &mut Data,
    q: &DVector<f64>,
    qd: &DVector<f64>,
    tau: &DVector<f64>,
) -> DVector<f64> {
    let mut a = tau - nonlinear_effects(model, plant, q, qd);
    crba(model, plant, q);
    factor_mass_matrix(plant).expect("M positive definite");
    solve_mass_matrix(plant, &mut a);
    a
}

/// One RK4 step of length `dt` with the torque `tau(q, q̇)` evaluated at every stage: a
/// controller inside it is the continuous closed loop; `|_, _| tau.clone()` is a zero-order
/// hold.
pub fn rk4_step(
    model: &RobotModel,
    plant: &mut Data,
    q: &mut DVector<f64>,
    qd: &mut DVector<f64>,
    dt: f64,
    mut tau: impl FnMut(&DVector<f64>, &DVector<f64>) -> DVector<f64>,
) {
    let mut acc = |plant: &mut Data, q: &DVector<f64>, qd: &DVector<f64>| {
        let t = tau(q, qd);
        forward_dynamics(model, plant, q, qd, &t)
    };
    let k1v = qd.clone();
    let k1a = acc(plant, q, qd);
    let k2v = &*qd + &k1a * (dt / 2.0);
    let k2a = acc(plant, &(&*q + &k1v * (dt / 2.0)), &k2v);
    let k3v = &*qd + &k2a * (dt / 2.0);
    let k3a = acc(plant, &(&*q + &k2v * (dt / 2.0)), &k3v);
    let k4v = &*qd + &k3a * dt;
    let k4a = acc(plant, &(&*q + &k3v * dt), &k4v);
    *q += (k1v + &k2v * 2.0 + &k3v * 2.0 + &k4v) * (dt / 6.0);
    *qd += (k1a + k2a * 2.0 + k3a * 2.0 + k4a) * (dt / 6.0);
}
