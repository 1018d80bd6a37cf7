//! The kernels' compiled form of a body's origin in its parent ([`LocalOffset`], classified
//! once in [`super::Data::new`]). A revolute joint's origin `p` is constant, and in most
//! robot descriptions it lies on a coordinate axis (every joint of the LWR: `(0, 0, d)`) or
//! at the parent's origin (two of the Panda's): the moment shifts `p × f` and the
//! parallel-axis shift of an inertia then skip their zero terms.
//!
//! Every closed form here gives the same value as the general formula, operation for
//! operation, except for the sign of an exact zero (the general one adds `0 · x` terms).

use nalgebra::{Matrix3, Vector3};

use super::permutation::PLANE;
use crate::model::{Inertia, Joint, JointKind};

/// The origin of a body in its parent, as far as the algorithms can exploit it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum LocalOffset {
    /// `p = 0`, constant (a revolute joint at its parent's origin).
    Zero,
    /// `p = d e_k`, constant (`k` = 0, 1, 2; `d ≠ 0`).
    Axis(usize),
    /// Anything else, or a prismatic joint (its origin moves with `q`).
    General,
}

impl LocalOffset {
    /// The kind of the origin of `joint`'s body in its parent.
    pub(crate) fn of(joint: &Joint) -> Self {
        let p = joint.placement.translation.vector;
        if joint.kind != JointKind::Revolute {
            return Self::General;
        }
        let mut nonzero = (0..3).filter(|&k| p[k] != 0.0);
        match (nonzero.next(), nonzero.next()) {
            (None, _) => Self::Zero,
            (Some(k), None) => Self::Axis(k),
            _ => Self::General,
        }
    }
}

/// `b + (d e_K) × f`: two entries change.
#[inline(always)]
pub(crate) fn add_axis_cross<const K: usize>(
    b: &Vector3<f64>,
    d: f64,
    f: &Vector3<f64>,
) -> Vector3<f64> {
    let (u, v) = PLANE[K];
    let mut o = *b;
    o[u] = b[u] - d * f[v];
    o[v] = b[v] + d * f[u];
    o
}

/// [`Inertia::translated_by`] for an origin `p` of kind `off`: `y` (already in the parent's
/// orientation) expressed about the parent's origin, skipping the zero terms.
#[inline(always)]
pub(crate) fn translate_inertia(y: &Inertia, off: LocalOffset, p: &Vector3<f64>) -> Inertia {
    match off {
        LocalOffset::Zero => *y,
        LocalOffset::Axis(0) => translate_along::<0>(y, p[0]),
        LocalOffset::Axis(1) => translate_along::<1>(y, p[1]),
        LocalOffset::Axis(_) => translate_along::<2>(y, p[2]),
        LocalOffset::General => y.translated_by(p),
    }
}

/// [`Inertia::translated_by`] with `p = d e_k`: with `u = h + m p / 2`, the diagonal gains
/// `2 u_k d` (less `2 u_k d` again at `(k, k)`), the entries `(k, a)` lose `d u_a`, and
/// `h_k` gains `m d`; the other entries are unchanged. Read from the upper triangle, as
/// the general formula does.
#[inline(always)]
fn translate_along<const K: usize>(y: &Inertia, d: f64) -> Inertia {
    let k = K;
    let m = y.mass;
    let mut u = y.h;
    u[k] = y.h[k] + d * (0.5 * m);
    let two_ud = 2.0 * (u[k] * d);
    // The upper triangle, as the general formula reads it; each entry set on both sides.
    let up = |a: usize, b: usize| y.i_o[(a.min(b), a.max(b))];
    let mut i_o = Matrix3::zeros();
    let mut set = |r: usize, c: usize, x: f64| (i_o[(r, c)], i_o[(c, r)]) = (x, x);
    let (a, b) = PLANE[K];
    set(a, a, up(a, a) + two_ud);
    set(b, b, up(b, b) + two_ud);
    set(k, k, up(k, k) + two_ud - 2.0 * u[k] * d);
    set(k, a, up(k, a) - d * u[a]);
    set(k, b, up(k, b) - d * u[b]);
    set(a, b, up(a, b));
    let mut h = y.h;
    h[k] = y.h[k] + d * m;
    Inertia { mass: m, h, i_o }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each closed form gives the general formula's value (bit for bit, up to the sign of
    /// a zero: compared with `==`).
    #[test]
    fn closed_forms_are_the_general_formulas() {
        let y = crate::dynamics::axis::tests::sample_inertia();
        let f = Vector3::new(0.7, -0.4, 1.1);
        for (off, p) in [
            (LocalOffset::Zero, Vector3::zeros()),
            (LocalOffset::Axis(0), Vector3::new(0.37, 0.0, 0.0)),
            (LocalOffset::Axis(1), Vector3::new(0.0, -0.21, 0.0)),
            (LocalOffset::Axis(2), Vector3::new(0.0, 0.0, 0.113)),
            (LocalOffset::General, Vector3::new(0.1, -0.2, 0.3)),
        ] {
            let b = Vector3::new(-0.3, 0.8, 0.25);
            if let LocalOffset::Axis(k) = off {
                let shifted = match k {
                    0 => add_axis_cross::<0>(&b, p[0], &f),
                    1 => add_axis_cross::<1>(&b, p[1], &f),
                    _ => add_axis_cross::<2>(&b, p[2], &f),
                };
                assert_eq!(shifted, b + p.cross(&f), "{off:?}");
            }
            let (a, b) = (translate_inertia(&y, off, &p), y.translated_by(&p));
            assert_eq!((a.mass, a.h, a.i_o), (b.mass, b.h, b.i_o), "{off:?}");
        }
    }
}
