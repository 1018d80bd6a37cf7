//! The kernels' compiled form of a joint's rotation ([`LocalAxis`], classified once in
//! [`super::Data::new`]). Revolute joints about a coordinate axis with no fixed rotation,
//! `R = R(±e_k, θ)`, have closed-form products (a plane rotation) instead of 3×3 matrix
//! products.

use nalgebra::{Matrix3, Vector3};

use super::offset::{translate_inertia, LocalOffset};
use crate::model::{mul3, Inertia, Joint, JointKind};

/// The rotation of a body in its parent, as far as the algorithms can exploit it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum LocalAxis {
    /// A revolute joint with an identity fixed rotation and axis `±e_k` (`k` = 0, 1, 2):
    /// `R` is a plane rotation by `±θ` in the plane `(e_{k+1}, e_{k+2})`.
    Aligned(usize),
    /// Anything else: `R` is the full matrix `li_r`.
    General,
}

impl LocalAxis {
    /// The kind of `joint`, and the sign of its axis (`+1` for a general joint).
    pub(crate) fn of(joint: &Joint) -> (Self, f64) {
        let r0 = *joint.placement.rotation.to_rotation_matrix().matrix();
        match coordinate_axis(joint) {
            Some((k, sign)) if r0 == Matrix3::identity() => (Self::Aligned(k), sign),
            _ => (Self::General, 1.0),
        }
    }
}

/// `(k, ±1)` when `joint` is revolute about `±e_k` of its own frame, whatever its fixed
/// rotation in its parent (every joint of the LWR and of the Panda): its `S` and `Sᵀ` then
/// pick out entries.
pub(crate) fn coordinate_axis(joint: &Joint) -> Option<(usize, f64)> {
    let a = joint.axis.into_inner();
    if joint.kind != JointKind::Revolute {
        return None;
    }
    (0..3).find_map(|k| {
        let e = Vector3::ith(k, 1.0);
        (a == e)
            .then_some((k, 1.0))
            .or((a == -e).then_some((k, -1.0)))
    })
}

pub(crate) use super::permutation::PLANE;

#[inline(always)]
const fn plane<const K: usize>() -> (usize, usize) {
    PLANE[K]
}

/// `R(e_K, θ) v` with `(c, s) = (cos θ, sin θ)`.
#[inline(always)]
pub(crate) fn rotate_k<const K: usize>(c: f64, s: f64, v: &Vector3<f64>) -> Vector3<f64> {
    let (a, b) = plane::<K>();
    let mut w = *v;
    w[a] = c * v[a] - s * v[b];
    w[b] = s * v[a] + c * v[b];
    w
}

/// `R(e_K, θ) I Rᵀ` of a symmetric `I`.
#[inline(always)]
fn rotate_sym_k<const K: usize>(c: f64, s: f64, i: &Matrix3<f64>) -> Matrix3<f64> {
    let (a, b) = plane::<K>();
    let (iaa, ibb, iab) = (i[(a, a)], i[(b, b)], i[(a, b)]);
    let (ika, ikb) = (i[(K, a)], i[(K, b)]);
    let (cc, ss, cs) = (c * c, s * s, c * s);
    let mut o = *i;
    o[(a, a)] = cc * iaa - 2.0 * cs * iab + ss * ibb;
    o[(b, b)] = ss * iaa + 2.0 * cs * iab + cc * ibb;
    let oab = cs * (iaa - ibb) + (cc - ss) * iab;
    o[(a, b)] = oab;
    o[(b, a)] = oab;
    let oka = c * ika - s * ikb;
    let okb = s * ika + c * ikb;
    o[(K, a)] = oka;
    o[(a, K)] = oka;
    o[(K, b)] = okb;
    o[(b, K)] = okb;
    o
}

/// `R v` for the rotation `r` of a body of kind `axis`, `(c, s)` its cosine and signed sine.
#[inline(always)]
pub(crate) fn rotate(
    axis: LocalAxis,
    r: &Matrix3<f64>,
    (c, s): (f64, f64),
    v: &Vector3<f64>,
) -> Vector3<f64> {
    match axis {
        LocalAxis::Aligned(0) => rotate_k::<0>(c, s, v),
        LocalAxis::Aligned(1) => rotate_k::<1>(c, s, v),
        LocalAxis::Aligned(_) => rotate_k::<2>(c, s, v),
        LocalAxis::General => mul3(r, v),
    }
}

/// `A R` for the rotation `r` of a body of kind `axis` (`(c, s)` its cosine and signed sine),
/// `a` its parent's rotation in the root frame: for a plane rotation, the plane's two columns
/// of `A` rotated and the axis column kept.
#[inline(always)]
pub(crate) fn compose(
    axis: LocalAxis,
    a: &Matrix3<f64>,
    r: &Matrix3<f64>,
    (c, s): (f64, f64),
) -> Matrix3<f64> {
    match axis {
        LocalAxis::Aligned(k) => {
            let (u, v) = PLANE[k];
            let (au, av) = (a.column(u), a.column(v));
            let mut o = *a;
            o.set_column(u, &(au * c + av * s));
            o.set_column(v, &(av * c - au * s));
            o
        }
        LocalAxis::General => a * r,
    }
}

/// The inertia `y` of a body expressed in its parent: rotation `r` (of kind `axis`, cosine
/// and signed sine `(c, s)`), origin `p` (of kind `off`).
#[inline]
pub(crate) fn transform_inertia(
    y: &Inertia,
    axis: LocalAxis,
    r: &Matrix3<f64>,
    (c, s): (f64, f64),
    (off, p): (LocalOffset, &Vector3<f64>),
) -> Inertia {
    let rotated = match axis {
        LocalAxis::Aligned(k) => {
            let i_o = match k {
                0 => rotate_sym_k::<0>(c, s, &y.i_o),
                1 => rotate_sym_k::<1>(c, s, &y.i_o),
                _ => rotate_sym_k::<2>(c, s, &y.i_o),
            };
            Inertia {
                mass: y.mass,
                h: rotate(axis, r, (c, s), &y.h),
                i_o,
            }
        }
        LocalAxis::General => y.rotated_by(r),
    };
    translate_inertia(&rotated, off, p)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use nalgebra::Rotation3;

    /// A body inertia with every entry non-zero, for the closed-form tests.
    pub(crate) fn sample_inertia() -> Inertia {
        let i_c = Matrix3::new(0.3, 0.01, 0.02, 0.01, 0.4, 0.03, 0.02, 0.03, 0.5);
        Inertia::from_com(2.0, Vector3::new(0.1, -0.2, 0.3), i_c)
    }

    #[test]
    fn closed_forms_match_the_matrix_products() {
        let y = sample_inertia();
        let p = Vector3::new(0.05, -0.1, 0.2);
        let v = Vector3::new(0.7, -0.4, 1.1);
        for k in 0..3 {
            for theta in [0.3f64, -2.1] {
                let r = *Rotation3::from_axis_angle(&Vector3::ith_axis(k), theta).matrix();
                let cs = (theta.cos(), theta.sin());
                let ax = LocalAxis::Aligned(k);
                assert!((rotate(ax, &r, cs, &v) - r * v).norm() < 1e-15);
                let cs_t = (cs.0, -cs.1);
                assert!((rotate(ax, &r, cs_t, &v) - r.transpose() * v).norm() < 1e-15);
                let a = *Rotation3::from_euler_angles(0.3, -1.2, 2.0).matrix();
                assert_eq!(compose(ax, &a, &r, cs), a * r);
                let a = transform_inertia(&y, ax, &r, cs, (LocalOffset::General, &p));
                let b = y.transformed_by(&r, &p);
                assert!((a.h - b.h).norm() < 1e-15);
                assert!((a.i_o - b.i_o).norm() < 1e-14);
                assert_eq!(a.mass, b.mass);
            }
        }
    }
}
