//! Rigid-body algorithms over a ([`RobotModel`](crate::model::RobotModel), [`Data`]) pair.
//!
//! [`Data`] is the preallocated workspace of one model: every algorithm writes its results
//! into it and none allocates. Vectors of length `n` are joint-space (`q`, `q̇`, `τ`);
//! spatial quantities are 6-vectors `(angular; linear)` internally, while Jacobians follow
//! the robotics convention *linear rows first, then angular*.
//!
//! | algorithm | fills | needs first |
//! |---|---|---|
//! | [`forward_kinematics`] | body and frame placements | — |
//! | [`forward_kinematics_derivatives`] | body velocities and bias accelerations (q̈ = 0) | `forward_kinematics` |
//! | [`point_jacobian`], [`frame_jacobian`] | a 6×n geometric Jacobian | `forward_kinematics` |
//! | [`point_bias_acceleration`], [`frame_bias_acceleration`] | `J̇ q̇` (6) | `forward_kinematics_derivatives` |
//! | [`point_bias_acceleration_from_nle`] | `J̇ q̇` (6) from RNEA's pass | `forward_kinematics`, then `nonlinear_effects` |
//! | [`frame_kinematics`](fn@frame_kinematics) | one frame's placement, Jacobian, `J q̇`, `J̇ q̇` in one sweep | — |
//! | [`rnea`](fn@rnea), [`nonlinear_effects`], [`gravity_torque`] | `tau`, `nle`, `g` | — |
//! | [`crba`](fn@crba) | `m` (upper and lower triangle) | — |
//! | [`factor_mass_matrix`], [`solve_mass_matrix`] | `m_chol` | `crba` |
//! | [`coriolis_matrix`] | `c` | — |

mod axis;
mod chain;
mod cholesky;
mod coriolis;
mod crba;
mod data;
mod energy;
mod frame_kinematics;
mod jacobian;
mod kinematics;
mod offset;
mod permutation;
mod rnea;

pub use cholesky::{
    cholesky_in_place, cholesky_solve_in_place, factor_mass_matrix, solve_mass_matrix,
    solve_mass_matrix_columns, NotPositiveDefinite,
};
pub use coriolis::coriolis_matrix;
pub use crba::crba;
pub use data::Data;
pub use energy::{kinetic_energy, potential_energy};
pub use frame_kinematics::{frame_kinematics, FrameMotion};
pub use jacobian::{
    frame_bias_acceleration, frame_jacobian, point_bias_acceleration,
    point_bias_acceleration_from_nle, point_jacobian, point_position, point_velocity,
};
pub use kinematics::{forward_kinematics, forward_kinematics_derivatives};
pub use rnea::{gravity_torque, nonlinear_effects, rnea};

/// What the kernels' unit tests share.
#[cfg(test)]
pub(crate) mod test_robots {
    use crate::model::RobotModel;

    /// The LWR, the branched test arm (tilted axes, a prismatic joint, fixed joints), the
    /// Panda and the turned test arm (joint frames turned by quarter and half turns: kernel
    /// frames), each to its tool frame.
    pub(crate) fn four() -> Vec<(&'static str, RobotModel)> {
        let panda = "robots/panda/example-robot-data/robots/panda_description/urdf/panda.urdf";
        [
            ("robots/lwr4.urdf", "tool"),
            ("tests/fixtures/arm_branch.urdf", "tool"),
            (panda, "panda_hand_tcp"),
            ("tests/fixtures/turned_arm.urdf", "tool"),
        ]
        .into_iter()
        .map(|(path, tip)| {
            let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(path);
            let model = RobotModel::from_urdf_file(&file, tip).expect("URDF loads");
            (path, model)
        })
        .collect()
    }
}
