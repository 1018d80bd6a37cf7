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
    let axes = &data.joint_axis[..b];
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

/// `J̇ q̇` (6) of the origin of frame `frame`. Needs `forward_kinematics_derivatives`.
pub fn frame_bias_acceleration(model: &RobotModel, data: &Data, frame: FrameId) -> Vector6<f64> {
    point_bias_acceleration(data, &model.frame_point(frame, Vector3::zeros()))
}
