//! Kinetic and potential energy, for energy-balance checks.

use nalgebra::DVector;

use super::Data;
use crate::model::RobotModel;

/// Kinetic energy `½ q̇ᵀ M q̇` (J), with `data.m` from [`crba`](fn@super::crba) at the same `q`.
pub fn kinetic_energy(data: &Data, qd: &DVector<f64>) -> f64 {
    0.5 * qd.dot(&(&data.m * qd))
}

/// Potential energy `−Σ m_i gᵀ c_i` (J) of the moving bodies, `c_i` their centres of mass in
/// the root frame, after [`forward_kinematics`](super::forward_kinematics).
pub fn potential_energy(model: &RobotModel, data: &Data) -> f64 {
    (1..=model.nv())
        .map(|i| {
            let inr = &model.bodies[i].inertia;
            let c = data.o_p[i] + data.o_r[i] * inr.com();
            -inr.mass * model.gravity.dot(&c)
        })
        .sum()
}
