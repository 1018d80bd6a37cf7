//! The closest points of a segment and a convex core (a box or a cylinder) by the root of
//! the distance's slope along the segment: the search [`Separation`](super::Separation) runs
//! instead of [`Proximity`](super::Proximity)'s golden-section search (the avoidance's
//! figures keep theirs).
//!
//! The distance `f(t) = |p(t) − π(p(t))|` of the point `p(t) = a0 + t (a1 − a0)` to a convex
//! set (`π` its exact projection, parry's) is convex in `t` and, outside the set,
//! differentiable with `f′(t) = (p − π(p))·(a1 − a0) / f(t)`: the unit vector from the
//! projection is the distance's gradient. `f′` does not decrease, so the closest point is
//! `t = 0` when `f′(0) ≥ 0`, `t = 1` when `f′(1) ≤ 0`, else the root of `f′` in between,
//! which Brent's method (*Algorithms for Minimization without Derivatives*, 1973, ch. 4:
//! bisection, secant and inverse quadratic steps, the bracket kept) finds to 1e-12 of the
//! segment, started between the cylinder's cap planes where the root lies (`f′` is smooth
//! between them): in `scenes/ssm_approach.toml` 494 instructions a call (callgrind), where
//! the golden-section search takes 2578 (61 projections, a hard-to-predict branch each).

use rapier3d_f64::math::{Pose, Vector};

use nalgebra::Vector3;

use super::convert::to_na;
use super::proximity::Core;

/// The root's bracket width in `t` (fraction of the segment), as the golden-section search.
const TOLERANCE: f64 = 1e-12;

/// The closest points (world) of the segment `[a0, a1]` (world) and the box or cylinder
/// core `c` at `pc` (module doc); a point (`a0 = a1`) takes one projection. `None` when
/// they overlap.
pub(super) fn segment_convex_slope(
    a0: Vector,
    a1: Vector,
    pc: &Pose,
    c: &Core,
) -> (Option<Vector3<f64>>, Option<Vector3<f64>>) {
    let (l0, l1) = (
        pc.inverse_transform_point(a0),
        pc.inverse_transform_point(a1),
    );
    let along = l1 - l0;
    let at = |t: f64| l0 + along * t;
    // The slope at `t`, or `None` inside the core (the distance is 0 there: they overlap).
    let slope = |t: f64| {
        let x = at(t);
        let (q, inside) = c.project(x);
        let w = x - q;
        let gap = w.length();
        (!inside && gap > 0.0).then(|| w.dot(along) / gap)
    };
    let t = if l0 == l1 {
        Some(0.0)
    } else {
        match (slope(0.0), slope(1.0)) {
            (Some(s0), _) if s0 >= 0.0 => Some(0.0),
            (_, Some(s1)) if s1 <= 0.0 => Some(1.0),
            (Some(s0), Some(s1)) => smooth_bracket(&slope, (l0, along), c, (s0, s1))
                .and_then(|(a, b)| brent_root(slope, a, b)),
            _ => None,
        }
    };
    let Some(t) = t else {
        return (None, None);
    };
    let (q, inside) = c.project(at(t));
    if inside {
        return (None, None);
    }
    (
        Some(to_na(pc.transform_point(at(t)))),
        Some(to_na(pc.transform_point(q))),
    )
}

/// A bracket `((a, f′(a) < 0), (b, f′(b) ≥ 0))` of the slope's root inside `[0, 1]` (the
/// slopes at the ends `s`) with no cap plane of a cylinder `c` between `a` and `b`: `f′` is
/// smooth between (the side's distance, the cap's), so Brent's interpolation converges fast
/// even where the segment runs nearly along the side (`f′` almost 0 over the side's span,
/// steep beyond its kinks at the caps: 18 projections a call in `ssm_approach` without this
/// bracket). `None` when a point is inside the core.
fn smooth_bracket(
    slope: &impl Fn(f64) -> Option<f64>,
    (l0, along): (Vector, Vector),
    c: &Core,
    (s0, s1): (f64, f64),
) -> Option<((f64, f64), (f64, f64))> {
    let (mut a, mut b) = ((0.0, s0), (1.0, s1));
    let Core::Cylinder(y) = c else {
        return Some((a, b));
    };
    if along.y == 0.0 {
        return Some((a, b));
    }
    // The parameters where the segment crosses the caps' planes (parry's y = ±half height).
    let (t1, t2) = (
        (y.half_height - l0.y) / along.y,
        (-y.half_height - l0.y) / along.y,
    );
    for t in [t1.min(t2), t1.max(t2)] {
        if t > 0.0 && t < 1.0 {
            let st = slope(t)?;
            if st >= 0.0 {
                b = (t, st);
                break;
            }
            a = (t, st);
        }
    }
    Some((a, b))
}

/// The root of the non-decreasing `f` between `(a, f(a) < 0)` and `(b, f(b) ≥ 0)` to
/// [`TOLERANCE`], by Brent's method (the form of *Numerical Recipes*' `zbrent`); `None` as
/// soon as `f` is (`None`: the point inside the core).
fn brent_root(
    f: impl Fn(f64) -> Option<f64>,
    (mut a, mut fa): (f64, f64),
    (mut b, mut fb): (f64, f64),
) -> Option<f64> {
    let (mut c, mut fc) = (b, fb);
    let (mut d, mut e) = (b - a, b - a);
    // At most one bisection's worth of steps per halving of the bracket: 40 halve 1 to 1e-12;
    // Brent's steps cost at most a few more each (the bound is never reached in practice).
    for _ in 0..200 {
        if (fb > 0.0) == (fc > 0.0) {
            (c, fc) = (a, fa);
            d = b - a;
            e = d;
        }
        if fc.abs() < fb.abs() {
            (a, fa) = (b, fb);
            (b, fb) = (c, fc);
            (c, fc) = (a, fa);
        }
        let tol = 2.0 * f64::EPSILON * b.abs() + 0.5 * TOLERANCE;
        let half = 0.5 * (c - b);
        if half.abs() <= tol || fb == 0.0 {
            return Some(b);
        }
        if e.abs() >= tol && fa.abs() > fb.abs() {
            // Interpolation: the secant when only two points are known, else inverse quadratic.
            let s = fb / fa;
            let (mut p, mut q) = if a == c {
                (2.0 * half * s, 1.0 - s)
            } else {
                let (qa, r) = (fa / fc, fb / fc);
                (
                    s * (2.0 * half * qa * (qa - r) - (b - a) * (r - 1.0)),
                    (qa - 1.0) * (r - 1.0) * (s - 1.0),
                )
            };
            if p > 0.0 {
                q = -q;
            }
            p = p.abs();
            if 2.0 * p < (3.0 * half * q - (tol * q).abs()).min((e * q).abs()) {
                e = d;
                d = p / q;
            } else {
                d = half;
                e = d;
            }
        } else {
            d = half;
            e = d;
        }
        (a, fa) = (b, fb);
        b += if d.abs() > tol { d } else { tol.copysign(half) };
        fb = f(b)?;
    }
    Some(b)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::convert::{pose_to_glam, to_glam};
    use nalgebra::{Isometry3, UnitQuaternion};
    use rapier3d_f64::parry::shape::{Cuboid, Cylinder};

    /// Brent's root of a smooth and of a kinked increasing function, to the tolerance.
    #[test]
    fn brent_finds_the_root_of_increasing_functions() {
        for (f, root) in [
            (
                (|t: f64| Some(t * t * t + t - 0.5)) as fn(f64) -> Option<f64>,
                0.423_853_799_069_838_9,
            ),
            (
                |t: f64| Some(if t < 0.3 { t - 0.3 } else { 5.0 * (t - 0.3) }),
                0.3,
            ),
        ] {
            let t = brent_root(f, (0.0, f(0.0).unwrap()), (1.0, f(1.0).unwrap())).unwrap();
            assert!((t - root).abs() < 2.0 * TOLERANCE, "{t} vs {root}");
        }
    }

    /// Against sampled points of the segment: the distance found is the smallest, on a
    /// cylinder's side, cap and rim and a box, and the points lie on both shapes.
    #[test]
    fn the_slope_search_finds_the_closest_points() {
        let cyl = Core::Cylinder(Cylinder::new(0.05, 0.04));
        let cube = Core::Cuboid(Cuboid::new(Vector::new(0.1, 0.02, 0.05)));
        let rotation = UnitQuaternion::from_scaled_axis(Vector3::new(0.3, -0.5, 0.2));
        let pose = pose_to_glam(&Isometry3::from_parts(
            Vector3::new(0.1, -0.2, 0.3).into(),
            rotation,
        ));
        let ends = [
            (Vector::new(-0.5, -0.2, 0.31), Vector::new(0.6, -0.1, 0.25)),
            (Vector::new(0.1, 0.2, -0.3), Vector::new(0.2, 0.3, 0.8)),
            (Vector::new(0.3, 0.0, 0.3), Vector::new(0.35, 0.1, 0.9)),
            (Vector::new(0.4, -0.5, 0.0), Vector::new(0.4, -0.5, 0.0)),
        ];
        // Nearly along the cylinder's side (its axis is the pose's y).
        let along = (
            pose.transform_point(Vector::new(0.1, -0.3, 0.0)),
            pose.transform_point(Vector::new(0.1 + 1e-4, 0.3, 2e-5)),
        );
        for core in [&cyl, &cube] {
            for &(a0, a1) in ends.iter().chain([&along]) {
                let mut best = f64::INFINITY;
                for k in 0..=20_000 {
                    let x = a0 + (a1 - a0) * (k as f64 / 20_000.0);
                    let (y, inside) = core.project(pose.inverse_transform_point(x));
                    let gap = if inside {
                        0.0
                    } else {
                        (x - pose.transform_point(y)).length()
                    };
                    best = best.min(gap);
                }
                let (Some(p), Some(q)) = segment_convex_slope(a0, a1, &pose, core) else {
                    // Overlapping: some sample lies inside.
                    assert_eq!(best, 0.0, "{a0:?}–{a1:?}: no overlap");
                    continue;
                };
                let found = (p - q).norm();
                assert!(found <= best + 1e-12, "{found} > sampled {best}");
                assert!(best - found < 1e-6, "{found} ≪ sampled {best}");
                let (y, _) = core.project(pose.inverse_transform_point(to_glam(&q)));
                assert!((pose.transform_point(y) - to_glam(&q)).length() < 1e-12);
            }
        }
    }
}
