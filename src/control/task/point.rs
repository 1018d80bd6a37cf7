//! What the point tasks share (position, orientation, pose, and the avoidance rows): the
//! rows of a point's Jacobian, its drift and PD command (Eq. 21), the orientation error and
//! `J̇` of a point.

use nalgebra::{DMatrix, Quaternion, Rotation3, UnitQuaternion, Vector3, Vector6};

use super::kind::{Evaluation, Rows};
use crate::control::ControlError;
use crate::dynamics::{
    point_bias_acceleration, point_jacobian, point_position, point_velocity, Data,
};
use crate::model::{FrameId, LinkPoint, RobotModel};

/// The frame `name` of `model`, for task `index`.
pub(crate) fn frame(model: &RobotModel, index: usize, name: &str) -> Result<FrameId, ControlError> {
    model
        .frame_id(name)
        .ok_or_else(|| ControlError::UnknownFrame {
            task: index,
            frame: name.to_string(),
        })
}

/// `J`, drift, command (Eq. 21) and `J̇` of a point task: `range` of its 6×n Jacobian (0..3
/// linear, 3..6 angular, 0..6 both); the error `e` is already set.
pub(crate) fn evaluate_point(
    rows: &mut Rows,
    ev: &mut Evaluation,
    point: &LinkPoint,
    range: std::ops::Range<usize>,
) {
    let (first, m) = (range.start, range.len());
    let (model, data) = (ev.model, ev.data);
    point_jacobian(model, data, point, ev.j6);
    rows.j.copy_from(&ev.j6.rows(first, m));
    let b: Vector6<f64> = point_bias_acceleration(data, point);
    rows.bias.copy_from(&b.rows(first, m));
    let v: Vector6<f64> = point_velocity(data, point);
    let (r, gains) = (rows.reference, rows.gains);
    gains.command(r, (rows.error, rows.command), &v.as_slice()[range]);
    if ev.need_jdot {
        point_jacobian_derivative(model, data, point, ev.j6);
        rows.jdot.copy_from(&ev.j6.rows(first, m));
    }
}

/// `e = p_d − p` (3 rows from `first`) of a point whose `p_d` starts the reference.
pub(crate) fn position_error(rows: &mut Rows, data: &Data, point: &LinkPoint, first: usize) {
    let r = rows.reference.x.as_slice();
    let e = Vector3::new(r[0], r[1], r[2]) - point_position(data, point);
    rows.error.fixed_rows_mut::<3>(first).copy_from(&e);
}

/// Stores the quaternion error and its vector part in the error rows from `first`.
pub(crate) fn set_quaternion_error(rows: &mut Rows, qe: UnitQuaternion<f64>, first: usize) {
    *rows.quaternion_error = [qe.w, qe.i, qe.j, qe.k];
    rows.error.fixed_rows_mut::<3>(first).copy_from(&qe.imag());
}

/// Orientation error `Q_d Q⁻¹` (base frame) as a unit quaternion with `η ≥ 0`; its vector part
/// `ε = η ε_d − η_d ε − ε_d × ε` is the error `e_o` of the PD law.
pub fn orientation_error(
    data: &Data,
    frame: FrameId,
    qd: &[f64],
) -> Result<UnitQuaternion<f64>, ControlError> {
    let raw = Quaternion::new(qd[0], qd[1], qd[2], qd[3]);
    let norm = raw.norm();
    if !(norm.is_finite() && norm > 1e-12) {
        return Err(ControlError::NonFinite(
            "orientation reference (zero or non-finite quaternion)",
        ));
    }
    let desired = UnitQuaternion::new_unchecked(raw / norm);
    let actual =
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(data.of_r[frame]));
    let e = desired * actual.inverse();
    Ok(if e.w < 0.0 {
        UnitQuaternion::new_unchecked(-e.into_inner())
    } else {
        e
    })
}

/// `J̇` (6×n) of a point fixed on a body, rows linear then angular, root frame, at the
/// `q, q̇` of the last `forward_kinematics_derivatives`. For a revolute joint with world
/// axis `z` at `o`: column `[ż × (p − o) + z × (ṗ − ȯ); ż]`, `ż = ω × z`.
/// (An addition of the control module; `J̇ q̇` equals `point_bias_acceleration`.)
pub fn point_jacobian_derivative(
    model: &RobotModel,
    data: &Data,
    point: &LinkPoint,
    jdot: &mut DMatrix<f64>,
) {
    let p = point_position(data, point);
    let pv = point_velocity(data, point);
    let pdot = Vector3::new(pv[0], pv[1], pv[2]);
    jdot.fill(0.0);
    for (k, joint) in model.joints.iter().enumerate().take(point.body) {
        let i = k + 1;
        let z = data.o_r[i] * joint.axis.into_inner();
        let zdot = data.ow[i].cross(&z);
        let (lin, ang) =
            joint.point_motion_rate((&z, &zdot), (&data.o_p[i], &data.ov[i]), (&p, &pdot));
        jdot.fixed_view_mut::<3, 1>(0, k).copy_from(&lin);
        jdot.fixed_view_mut::<3, 1>(3, k).copy_from(&ang);
    }
}
