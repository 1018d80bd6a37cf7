//! One frame's kinematics in one sweep: the placement, geometric Jacobian, velocity and
//! `J̇ q̇` of a single frame (a tool), for the algorithms that need nothing else (the CLIK
//! reference evaluates them four times per control step).

use nalgebra::{DMatrix, DVector, Matrix3, Vector3, Vector6};

use super::kinematics::{carry_rates, place_bodies, place_frame, update_local};
use super::{point_bias_acceleration, point_jacobian, point_velocity, Data};
use crate::model::{FrameId, RobotModel};

/// What [`frame_kinematics`] gives of its frame, all in the root frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameMotion {
    /// Position of the frame's origin (3).
    pub position: Vector3<f64>,
    /// Orientation of the frame (3×3).
    pub rotation: Matrix3<f64>,
    /// `J q̇ = [ṗ; ω]` (6, linear first).
    pub velocity: Vector6<f64>,
    /// `J̇ q̇ = [p̈; ω̇]` at `q̈ = 0` (6, linear first).
    pub bias: Vector6<f64>,
}

/// The kinematics of frame `frame` at `(q, q̇)` (n each), and its geometric Jacobian into `j`
/// (6×n, linear rows first): the bodies from the root to the frame's placed and their rates
/// carried, then the frame itself and its Jacobian. Bodies past the frame's and every other
/// frame are left alone.
///
/// The values are those of [`forward_kinematics`](super::forward_kinematics),
/// [`forward_kinematics_derivatives`](super::forward_kinematics_derivatives),
/// [`frame_jacobian`](super::frame_jacobian), [`point_velocity`] and
/// [`point_bias_acceleration`] of the frame's origin, bit for bit: the same stages in the
/// same order. `data` holds the placements and rates of the bodies up to the frame's, and
/// the frame's `of_r`, `of_p`.
///
/// # Examples
///
/// ```
/// use nalgebra::{DMatrix, DVector};
/// use nullspace::dynamics::{forward_kinematics, frame_jacobian, frame_kinematics, Data};
/// use nullspace::model::RobotModel;
///
/// let path = concat!(env!("CARGO_MANIFEST_DIR"), "/robots/lwr4.urdf");
/// let model = RobotModel::from_urdf_file(path, "tool")?;
/// let (q, qd) = (DVector::from_element(7, 0.3), DVector::from_element(7, -0.2));
/// let mut j = DMatrix::zeros(6, 7);
/// let tool = frame_kinematics(&model, &mut Data::new(&model), model.tip, &q, &qd, &mut j);
///
/// let mut data = Data::new(&model);
/// forward_kinematics(&model, &mut data, &q);
/// let mut j_fk = DMatrix::zeros(6, 7);
/// frame_jacobian(&model, &data, model.tip, &mut j_fk);
/// assert_eq!(tool.position, data.of_p[model.tip]);
/// assert_eq!(j, j_fk);
/// assert!((tool.velocity - &j * &qd).amax() < 1e-12);
/// # Ok::<(), nullspace::model::ModelError>(())
/// ```
pub fn frame_kinematics(
    model: &RobotModel,
    data: &mut Data,
    frame: FrameId,
    q: &DVector<f64>,
    qd: &DVector<f64>,
    j: &mut DMatrix<f64>,
) -> FrameMotion {
    debug_assert_eq!(j.shape(), (6, model.nv()));
    let point = model.frame_point(frame, Vector3::zeros());
    update_local(model, data, q);
    place_bodies(data, point.body);
    carry_rates(model, data, qd, point.body);
    place_frame(model, data, frame);
    point_jacobian(model, data, &point, j);
    FrameMotion {
        position: data.of_p[frame],
        rotation: data.of_r[frame],
        velocity: point_velocity(data, &point),
        bias: point_bias_acceleration(data, &point),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::{forward_kinematics, forward_kinematics_derivatives, frame_jacobian};

    /// Bit for bit the separate kernels' values, on every frame (the first on the root, the
    /// tool past the last body) of the LWR, of the branched test arm (tilted axes, a
    /// prismatic joint, fixed joints), of the Panda and of the turned test arm (joint frames
    /// turned by quarter and half turns: kernel frames), at varied states.
    #[test]
    fn one_sweep_gives_the_separate_kernels_values() {
        for (_, model) in crate::dynamics::test_robots::four() {
            compare_on(&model);
        }
    }

    fn compare_on(model: &RobotModel) {
        let n = model.nv();
        let (mut fused, mut apart) = (Data::new(model), Data::new(model));
        let (mut j, mut j_apart) = (DMatrix::zeros(6, n), DMatrix::zeros(6, n));
        for s in 0..50 {
            let x = |k: usize, a: f64| (a * (s * n + k) as f64).sin() * 2.5;
            let q = DVector::from_fn(n, |k, _| x(k, 1.3));
            let qd = DVector::from_fn(n, |k, _| x(k, 0.7));
            forward_kinematics(model, &mut apart, &q);
            forward_kinematics_derivatives(model, &mut apart, &qd);
            for f in 0..model.frames.len() {
                j.fill(f64::NAN);
                let got = frame_kinematics(model, &mut fused, f, &q, &qd, &mut j);
                frame_jacobian(model, &apart, f, &mut j_apart);
                let point = model.frame_point(f, Vector3::zeros());
                assert_eq!(j, j_apart, "frame {f}");
                assert_eq!(got.position, apart.of_p[f]);
                assert_eq!(got.rotation, apart.of_r[f]);
                assert_eq!(got.velocity, point_velocity(&apart, &point));
                assert_eq!(got.bias, point_bias_acceleration(&apart, &point));
            }
        }
    }
}
