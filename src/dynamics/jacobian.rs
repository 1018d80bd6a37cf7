//! Geometric Jacobians and `J̇ q̇` of points and frames fixed on bodies.

use nalgebra::{DMatrix, Vector3, Vector6};

use super::kinematics::world_axis;
use super::Data;
use crate::model::{FrameId, LinkPoint, RobotModel};

/// Position of `point` in the root frame (3), after `forward_kinematics`.
#[inline]
pub fn point_position(data: &Data, point: &LinkPoint) -> Vector3<f64> {
    data.o_p[point.body] + data.o_r[point.body] * point.offset
}

/// Geometric Jacobian of a point fixed on a body, in the root frame: `j` (6×n) gets
/// `[ṗ; ω] = J q̇`, rows 0..3 linear, 3..6 angular. Needs `forward_kinematics`.
pub fn point_jacobian(model: &RobotModel, data: &Data, point: &LinkPoint, j: &mut DMatrix<f64>) {
    debug_assert_eq!(j.shape(), (6, model.nv()));
    let p = point_position(data, point);
    let b = point.body;
    // Column by column over J's storage (column-major, 6 rows) and the bodies up to the
    // point's, sliced first (no bounds check, no view in the loop); zero past the body.
    let (joints, o_r, o_p) = (&model.joints[..b], &data.o_r[1..=b], &data.o_p[1..=b]);
    let axes = &data.consts.joint_axis[..b];
    for (k, col) in j.as_mut_slice().chunks_exact_mut(6).enumerate() {
        if k < b {
            let z = world_axis(&joints[k], axes[k], &o_r[k]);
            let (lin, ang) = joints[k].point_motion(&z, &o_p[k], &p);
            col[..3].copy_from_slice(lin.as_slice());
            col[3..].copy_from_slice(ang.as_slice());
        } else {
            col.fill(0.0);
        }
    }
}

/// Geometric Jacobian (6×n) of the origin of frame `frame`, rows linear then angular.
pub fn frame_jacobian(model: &RobotModel, data: &Data, frame: FrameId, j: &mut DMatrix<f64>) {
    let point = model.frame_point(frame, Vector3::zeros());
    point_jacobian(model, data, &point, j);
}

/// Velocity `[ṗ; ω]` (6) of a point fixed on a body. Needs `forward_kinematics_derivatives`.
pub fn point_velocity(data: &Data, point: &LinkPoint) -> Vector6<f64> {
    let b = point.body;
    let r = data.o_r[b] * point.offset;
    let v = data.ov[b] + data.ow[b].cross(&r);
    let w = data.ow[b];
    Vector6::new(v.x, v.y, v.z, w.x, w.y, w.z)
}

/// `J̇ q̇` (6) of a point fixed on a body: its classical acceleration `[p̈; ω̇]` at `q̈ = 0`.
/// Needs `forward_kinematics_derivatives`.
pub fn point_bias_acceleration(data: &Data, point: &LinkPoint) -> Vector6<f64> {
    let b = point.body;
    let r = data.o_r[b] * point.offset;
    let (w, dw) = (data.ow[b], data.odw[b]);
    let a = data.odv[b] + dw.cross(&r) + w.cross(&w.cross(&r));
    Vector6::new(a.x, a.y, a.z, dw.x, dw.y, dw.z)
}

/// `J̇ q̇` (6) of a point fixed on a body, as [`point_bias_acceleration`], from the body
/// motion that [`nonlinear_effects`](super::nonlinear_effects) leaves in `data` (RNEA's
/// forward pass at `q̈ = 0`, in the body's frame) instead of from
/// [`forward_kinematics_derivatives`](super::forward_kinematics_derivatives): a controller
/// that needs `h` and one point's `J̇ q̇` skips the world-frame rates of every body. Needs
/// `forward_kinematics` and then `nonlinear_effects` at the same `q`.
///
/// In the world frame, with `ω`, `ω̇`, `v_o`, `a_o` the body's angular velocity and
/// acceleration and its origin's velocity and spatial acceleration, and `r` the point's
/// lever arm: `p̈ = a_o + ω̇ × r + ω × (v_o + ω × r) + g` (the pass carries gravity as the
/// root's acceleration `−g`, taken off here), `ω̇` as is.
///
/// # Examples
///
/// ```
/// use nalgebra::{DVector, Vector3};
/// use nullspace::dynamics::*;
/// use nullspace::model::RobotModel;
///
/// let path = concat!(env!("CARGO_MANIFEST_DIR"), "/robots/lwr4.urdf");
/// let model = RobotModel::from_urdf_file(path, "tool")?;
/// let mut data = Data::new(&model);
/// let q = DVector::from_vec(vec![0.3, -0.7, 1.1, -1.4, 0.5, 0.9, -2.0]);
/// let qd = DVector::from_vec(vec![0.4, -0.2, 0.9, 0.1, -0.6, 0.3, 1.2]);
/// let tool = model.frame_point(model.tip, Vector3::new(0.0, 0.02, 0.05));
/// forward_kinematics(&model, &mut data, &q);
/// nonlinear_effects(&model, &mut data, &q, &qd);
/// let from_nle = point_bias_acceleration_from_nle(&model, &data, &tool);
/// forward_kinematics_derivatives(&model, &mut data, &qd);
/// let from_rates = point_bias_acceleration(&data, &tool);
/// assert!((from_nle - from_rates).amax() < 1e-12);
/// # Ok::<(), nullspace::model::ModelError>(())
/// ```
pub fn point_bias_acceleration_from_nle(
    model: &RobotModel,
    data: &Data,
    point: &LinkPoint,
) -> Vector6<f64> {
    debug_assert!(
        data.work.motion_of_nle,
        "the body motion is not that of nonlinear_effects"
    );
    let b = point.body;
    // The pass's frames are the kernel frames (`chain.rs`): `ko_r` takes them to the root.
    let k = &data.work.ko_r[b];
    let (w, dw) = (k * data.work.v_w[b], k * data.work.a_w[b]);
    let (v_o, a_o) = (k * data.work.v_v[b], k * data.work.a_v[b]);
    let r = data.o_r[b] * point.offset;
    let a = a_o + dw.cross(&r) + w.cross(&(v_o + w.cross(&r))) + model.gravity;
    Vector6::new(a.x, a.y, a.z, dw.x, dw.y, dw.z)
}

/// `J̇ q̇` (6) of the origin of frame `frame`. Needs `forward_kinematics_derivatives`.
pub fn frame_bias_acceleration(model: &RobotModel, data: &Data, frame: FrameId) -> Vector6<f64> {
    point_bias_acceleration(data, &model.frame_point(frame, Vector3::zeros()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::{forward_kinematics, forward_kinematics_derivatives, nonlinear_effects};
    use nalgebra::DVector;

    /// `J̇ q̇` from RNEA's pass is the one from the world-frame rates (to rounding: 1e-12
    /// relative to the largest term), at points off every body's origin of the LWR, the
    /// branched test arm (tilted axes, a prismatic joint), the Panda and the turned test arm
    /// (kernel frames turned by quarter and half turns), at varied states.
    #[test]
    fn bias_from_nle_is_the_bias_from_the_rates() {
        for (path, model) in crate::dynamics::test_robots::four() {
            let (n, mut data) = (model.nv(), Data::new(&model));
            for s in 0..30 {
                let x = |k: usize, a: f64| (a * (s * n + k) as f64).sin() * 2.5;
                let q = DVector::from_fn(n, |k, _| x(k, 1.3));
                let qd = DVector::from_fn(n, |k, _| x(k, 0.7));
                forward_kinematics(&model, &mut data, &q);
                nonlinear_effects(&model, &mut data, &q, &qd);
                forward_kinematics_derivatives(&model, &mut data, &qd);
                for body in 0..=n {
                    let offset = Vector3::new(x(body, 0.3), x(body, 0.9), x(body, 1.7)) * 0.1;
                    let point = LinkPoint { body, offset };
                    let want = point_bias_acceleration(&data, &point);
                    let got = point_bias_acceleration_from_nle(&model, &data, &point);
                    let scale = want.amax().max(model.gravity.norm());
                    assert!((got - want).amax() < 1e-12 * scale, "{path} body {body}");
                }
            }
        }
    }

    /// With debug assertions (this crate has them in the release profile, the tests' one),
    /// reading `J̇ q̇` from a body motion that is not the nonlinear effects' (here `rnea`'s,
    /// with `q̈ ≠ 0`) is caught; so is one of another `q`.
    #[test]
    #[cfg(debug_assertions)]
    fn bias_from_nle_checks_where_the_motion_comes_from() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/robots/lwr4.urdf");
        let model = RobotModel::from_urdf_file(path, "tool").expect("LWR URDF loads");
        let (q, qd) = (DVector::from_element(7, 0.3), DVector::from_element(7, 0.5));
        let tool = model.frame_point(model.tip, Vector3::zeros());
        let mut data = Data::new(&model);
        forward_kinematics(&model, &mut data, &q);
        nonlinear_effects(&model, &mut data, &q, &qd);
        assert!(data.work.motion_of_nle);
        crate::dynamics::rnea(&model, &mut data, &q, &qd, &qd);
        assert!(!data.work.motion_of_nle, "rnea's motion");
        nonlinear_effects(&model, &mut data, &q, &qd);
        forward_kinematics(&model, &mut data, &q.add_scalar(0.1));
        assert!(!data.work.motion_of_nle, "placements of another q");
        let panicked =
            std::panic::catch_unwind(|| point_bias_acceleration_from_nle(&model, &data, &tool));
        assert!(panicked.is_err());
    }
}
