//! Conversions between nalgebra (the model) and glam (Rapier 0.36's math types).

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
use rapier3d_f64::math::{Pose, Rotation, Vector};

/// nalgebra → glam vector.
#[inline]
pub(crate) fn to_glam(v: &Vector3<f64>) -> Vector {
    Vector::new(v.x, v.y, v.z)
}

/// glam → nalgebra vector.
#[inline]
pub(crate) fn to_na(v: Vector) -> Vector3<f64> {
    Vector3::new(v.x, v.y, v.z)
}

/// nalgebra → glam rotation.
#[inline]
pub(crate) fn quat_to_glam(q: &UnitQuaternion<f64>) -> Rotation {
    Rotation::from_xyzw(q.i, q.j, q.k, q.w)
}

/// glam → nalgebra rotation.
#[inline]
pub(crate) fn quat_to_na(q: &Rotation) -> UnitQuaternion<f64> {
    UnitQuaternion::new_unchecked(Quaternion::new(q.w, q.x, q.y, q.z))
}

/// nalgebra → glam pose.
#[inline]
pub(crate) fn pose_to_glam(p: &Isometry3<f64>) -> Pose {
    Pose::from_parts(to_glam(&p.translation.vector), quat_to_glam(&p.rotation))
}

/// glam → nalgebra pose.
#[inline]
pub(crate) fn pose_to_na(p: &Pose) -> Isometry3<f64> {
    let t = p.translation;
    Isometry3::from_parts(Translation3::new(t.x, t.y, t.z), quat_to_na(&p.rotation))
}
