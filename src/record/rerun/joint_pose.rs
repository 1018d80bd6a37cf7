//! A joint's transform in a recording (parent link frame → child link frame), written the
//! way the viewer composes a `Transform3D` — translation, then `rotation_axis_angle`, then
//! `quaternion` — so that a revolute joint's rows change in one number, its angle: the
//! translation (the URDF origin), the turned axis and the origin's rotation are the same in
//! every row and Rerun's LZ4 compresses them away.
//!
//! Every row carries every component and the joint's named frames: the viewer resolves a
//! transform from one row, the latest holding any of its components, and takes what that row
//! lacks as unset (`re_tf`; tests/common/viewer.rs checks the recording with it).

use ::rerun::{Angle, Quaternion, RotationAxisAngle, Transform3D};
use nalgebra::{Isometry3, UnitQuaternion, Vector3};

use super::iso_parts;

/// One joint's transform at a snapshot, in `f32`.
///
/// ```
/// use nalgebra::{Isometry3, Vector3};
/// use nullspace::record::rerun::JointPose;
/// let p = JointPose::of(&Isometry3::translation(0.0, 0.0, 0.3), None);
/// assert_eq!(p.translation, [0.0, 0.0, 0.3]);
/// assert_eq!(p.quaternion, [0.0, 0.0, 0.0, 1.0]);
/// assert_eq!(p.angle, None);
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointPose {
    /// Position of the child link frame in the parent link frame (m).
    pub translation: [f32; 3],
    /// The rotation, quaternion `xyzw`.
    pub quaternion: [f32; 4],
    /// For a revolute joint, its angle (rad, in [−π, π]): the rotation is `R(axis, angle) ·
    /// origin` ([`Revolute`]); `None` for other joints (the quaternion is written).
    pub angle: Option<f32>,
}

impl JointPose {
    /// The transform `parent_from_child`, with the angle about `revolute`'s axis if given.
    pub fn of(parent_from_child: &Isometry3<f64>, revolute: Option<&Revolute>) -> Self {
        let (translation, quaternion) = iso_parts(parent_from_child);
        let angle = revolute.map(|r| r.angle(&parent_from_child.rotation) as f32);
        Self {
            translation,
            quaternion,
            angle,
        }
    }

    /// The values whose change makes a new row: translation and angle, or translation and
    /// quaternion.
    pub(super) fn values(&self, out: &mut Vec<f32>) {
        out.extend_from_slice(&self.translation);
        match self.angle {
            Some(a) => out.push(a),
            None => out.extend_from_slice(&self.quaternion),
        }
    }
}

/// A revolute (or continuous) URDF joint's rotation `origin · R(a, θ)` written as the viewer
/// composes it: `R(axis, θ) · origin`, with `axis = origin · a` (the same rotation).
///
/// ```
/// use nalgebra::{UnitQuaternion, Vector3};
/// use nullspace::record::rerun::Revolute;
/// let origin = UnitQuaternion::from_euler_angles(1.5707963267948966, 0.0, 0.0);
/// let r = Revolute::new(origin, Vector3::z());
/// let turned = origin * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.4);
/// assert!((r.angle(&turned) - 0.4).abs() < 1e-12);
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Revolute {
    /// Unit joint axis in the parent link frame: the origin's rotation of the URDF axis.
    axis: Vector3<f64>,
    /// Rotation of the URDF joint origin.
    origin: UnitQuaternion<f64>,
}

impl Revolute {
    /// The joint of origin rotation `origin` about `axis` (URDF `<axis>`, in the child frame).
    pub fn new(origin: UnitQuaternion<f64>, axis: Vector3<f64>) -> Self {
        Self {
            axis: origin * axis.normalize(),
            origin,
        }
    }

    /// The joint's angle in [−π, π] for the rotation `parent_from_child`: the angle of
    /// `parent_from_child · origin⁻¹` about the axis (exact for a rotation about the axis;
    /// the rest, round-off, is dropped).
    pub fn angle(&self, parent_from_child: &UnitQuaternion<f64>) -> f64 {
        let q = (parent_from_child * self.origin.inverse()).into_inner();
        let (w, s) = (q.w, q.imag().dot(&self.axis));
        let (w, s) = if w < 0.0 { (-w, -s) } else { (w, s) };
        2.0 * s.atan2(w)
    }
}

/// The `Transform3D` of the rows `keep` of one joint's `poses`: its named frames
/// `(parent, child)` and translation in every row, then `R(axis, θ)` and the origin's
/// rotation for a revolute joint, its quaternion for any other.
pub(super) fn joint_rows(
    (parent, child): (&str, &str),
    revolute: Option<&Revolute>,
    poses: &[JointPose],
    keep: &[usize],
) -> Transform3D {
    let n = keep.len();
    let fields = Transform3D::update_fields()
        .with_many_parent_frame(std::iter::repeat_n(parent, n))
        .with_many_child_frame(std::iter::repeat_n(child, n))
        .with_many_translation(keep.iter().map(|i| poses[*i].translation));
    match revolute {
        Some(r) => {
            let axis = [r.axis.x as f32, r.axis.y as f32, r.axis.z as f32];
            let o = r.origin.quaternion();
            let origin = [o.i as f32, o.j as f32, o.k as f32, o.w as f32];
            let turn = |i: &usize| {
                let a = poses[*i].angle.unwrap_or(0.0);
                RotationAxisAngle::new(axis, Angle::from_radians(a))
            };
            fields
                .with_many_rotation_axis_angle(keep.iter().map(turn))
                .with_many_quaternion(std::iter::repeat_n(Quaternion::from_xyzw(origin), n))
        }
        None => fields.with_many_quaternion(
            keep.iter()
                .map(|i| Quaternion::from_xyzw(poses[*i].quaternion)),
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// Origins, axes and angles over the whole range, ±π included: the angle comes back, and
    /// the viewer's composition `R(axis, θ) · origin` is the URDF's `origin · R(a, θ)`.
    #[test]
    fn the_angle_and_the_split_rotation_are_the_joint_s() {
        let mut worst: f64 = 0.0;
        for i in 0..400 {
            let f = |k: u32| ((i * 7919 + k * 104_729) % 1000) as f64 / 1000.0;
            let origin = UnitQuaternion::from_euler_angles(
                (2.0 * f(1) - 1.0) * PI,
                (f(2) - 0.5) * PI,
                (2.0 * f(3) - 1.0) * PI,
            );
            let a = Vector3::new(f(4) - 0.5, f(5) - 0.5, f(6) - 0.5 + 1e-3);
            let theta = match i {
                0 => PI,
                1 => -PI,
                _ => (2.0 * f(7) - 1.0) * PI,
            };
            let r = Revolute::new(origin, a);
            let urdf =
                origin * UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_normalize(a), theta);
            let got = r.angle(&urdf);
            let wrapped = (got - theta + PI).rem_euclid(2.0 * PI) - PI;
            worst = worst.max(wrapped.abs().min((wrapped.abs() - 2.0 * PI).abs()));
            let split =
                UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_normalize(r.axis), got)
                    * r.origin;
            worst = worst.max(split.angle_to(&urdf));
            assert!((-PI..=PI).contains(&got), "{got}");
        }
        assert!(worst < 1e-12, "largest difference {worst:e}");
    }
}
