//! Products of 3-vectors and 3×3 matrices written out term by term: nalgebra's generic
//! versions are loops over columns, these compile to straight-line code. Shared by the
//! joints ([`super::Joint`]) and the dynamics kernels.

use nalgebra::{Matrix3, Vector3};

/// `[a]×`, the cross-product matrix.
#[inline]
pub(crate) fn skew(a: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}

/// `a · b`, written out (the same operations, in the same order, as nalgebra's `dot` of two
/// 3-vectors).
#[inline(always)]
pub(crate) fn dot3(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    a.x * b.x + a.y * b.y + a.z * b.z
}

/// `M v`, written out.
#[inline(always)]
pub(crate) fn mul3(m: &Matrix3<f64>, v: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(
        m[(0, 0)] * v.x + m[(0, 1)] * v.y + m[(0, 2)] * v.z,
        m[(1, 0)] * v.x + m[(1, 1)] * v.y + m[(1, 2)] * v.z,
        m[(2, 0)] * v.x + m[(2, 1)] * v.y + m[(2, 2)] * v.z,
    )
}
