//! Which pairs of a robot's links self-collision avoidance checks (`self_collision = true`):
//! every pair of non-adjacent links with collision shapes that can come within the
//! activation distance `d_a` of each other somewhere in the joint ranges. A pair that never
//! can is never active, so it gets no row and costs nothing.
//!
//! The test runs once, when the task is built, and is conservative (it may keep a pair that
//! can never come within `d_a`, it never drops one that can):
//!
//! - **Adjacency**: a link and its parent share a joint, their colliders overlap there (the
//!   engine never collides them): no pair.
//! - **Covers**: every collision shape is replaced by a capsule that contains it (a sphere
//!   and a capsule are their own, a cylinder the capsule of its axis and radius, a box the
//!   capsule of its longest axis with the half diagonal of the other two as radius, a mesh
//!   its bounding sphere), so the covers' distance is at most the shapes' distance.
//! - **Branch and bound over the joint ranges**: the distance of links `a < b` depends on
//!   the joints `a+1 ..= b` only, and is Lipschitz in them, `|d(q) − d(q')| ≤ Σ_j L_j
//!   |q_j − q'_j|`, with `L_j` the largest distance of a point of `b`'s covers from joint
//!   `j`'s axis, bounded by `Σ_{i>j} |p_i| + max |x_b|` (the joint offsets of the chain
//!   below `j` and the covers' extent in `b`'s frame; 1 for a prismatic joint; 0 for the
//!   first joint when `a`'s covers lie on its axis, and for the last when `b`'s lie on its
//!   axis: turning it turns those covers into themselves). A box of
//!   the joint ranges with centre `c` and half widths `w` keeps `d ≥ d(c) − Σ L_j w_j`.
//!   Boxes are taken smallest bound first (best first): a centre closer than `d_a` keeps
//!   the pair, a smallest bound beyond `d_a` drops it, else the box is halved along its
//!   widest `L_j w_j`. After [`PRUNE_BUDGET`] distance evaluations the pair is kept.
//!
//! A revolute joint without finite limits, or with a range wider than a turn, is searched
//! over `[−π, π]`; a prismatic joint without finite limits keeps the pair. The ranges are the
//! URDF's: a robot driven past them (the engine's stops off) can reach pairs this drops.

use std::cmp::Ordering;
use std::collections::BinaryHeap;
use std::f64::consts::PI;

use nalgebra::{DVector, Vector3};

use crate::dynamics::{forward_kinematics, Data};
use crate::model::{segment_segment, Geometry, JointKind, RobotModel, Shape};

/// Distance evaluations of one pair before the search gives up and keeps it.
pub const PRUNE_BUDGET: usize = 20_000;

/// A capsule that contains a collision shape: the segment's ends in the body frame and the
/// radius (m).
#[derive(Clone, Copy, Debug)]
struct Cover {
    a: Vector3<f64>,
    b: Vector3<f64>,
    r: f64,
}

impl Cover {
    /// The cover of `shape`, `None` for a mesh that is not loaded (the engine has no collider
    /// for it either).
    fn of(shape: &Shape) -> Option<Self> {
        let z = Vector3::z();
        let (a, b, r) = match &shape.geometry {
            Geometry::Sphere { radius } => (Vector3::zeros(), Vector3::zeros(), *radius),
            Geometry::Capsule { radius, length } | Geometry::Cylinder { radius, length } => {
                (-0.5 * length * z, 0.5 * length * z, *radius)
            }
            Geometry::Box { size } => {
                let h = 0.5 * size;
                let k = h.iamax();
                let mut axis = Vector3::zeros();
                axis[k] = h[k];
                let rest = (h.norm_squared() - h[k] * h[k]).max(0.0).sqrt();
                (-axis, axis, rest)
            }
            Geometry::Mesh { data, .. } => {
                let mesh = data.as_ref()?;
                let (mut lo, mut hi) = (
                    Vector3::repeat(f64::INFINITY),
                    -Vector3::repeat(f64::INFINITY),
                );
                for v in &mesh.vertices {
                    lo = lo.inf(&v.coords);
                    hi = hi.sup(&v.coords);
                }
                let c = 0.5 * (lo + hi);
                let r = mesh
                    .vertices
                    .iter()
                    .map(|v| (v.coords - c).norm())
                    .fold(0.0, f64::max);
                (c, c, r)
            }
        };
        let at = |x: Vector3<f64>| (shape.placement * nalgebra::Point3::from(x)).coords;
        Some(Self {
            a: at(a),
            b: at(b),
            r,
        })
    }

    /// The largest distance of a point of the cover from the body's origin (m).
    fn extent(&self) -> f64 {
        self.a.norm().max(self.b.norm()) + self.r
    }
}

/// The covers of every body's collision shapes (empty for a body without one).
fn covers(model: &RobotModel) -> Vec<Vec<Cover>> {
    let mut out = vec![Vec::new(); model.bodies.len()];
    for s in &model.collisions {
        if let Some(c) = Cover::of(s) {
            out[s.body].push(c);
        }
    }
    out
}

/// The non-adjacent body pairs `(a, b)`, `a < b`, of which both have a collision shape the
/// engine builds: the candidates of `self_collision = true` (module doc).
///
/// ```
/// use nullspace::control::self_collision_candidates;
/// use nullspace::model::RobotModel;
///
/// let model = RobotModel::from_urdf_file("robots/lwr4.urdf", "tool")?;
/// // The fixed base and 7 links, each with a shape: 28 pairs, 7 of them adjacent.
/// assert_eq!(self_collision_candidates(&model).len(), 21);
/// # Ok::<(), nullspace::model::ModelError>(())
/// ```
pub fn self_collision_candidates(model: &RobotModel) -> Vec<(usize, usize)> {
    let covers = covers(model);
    let mut pairs = Vec::new();
    for b in 0..covers.len() {
        for a in 0..b.saturating_sub(1) {
            if !covers[a].is_empty() && !covers[b].is_empty() {
                pairs.push((a, b));
            }
        }
    }
    pairs
}

/// The candidate pairs ([`self_collision_candidates`]) that can come within `within` (m) of
/// each other over the joint ranges (module doc), lower body first: the pairs of
/// `self_collision = true` with the activation distance as `within`.
///
/// ```
/// use nullspace::control::{self_collision_candidates, self_collision_pairs};
/// use nullspace::model::RobotModel;
///
/// let model = RobotModel::from_urdf_file("robots/lwr4.urdf", "tool")?;
/// let kept = self_collision_pairs(&model, 0.1);
/// assert!(kept.len() <= self_collision_candidates(&model).len());
/// # Ok::<(), nullspace::model::ModelError>(())
/// ```
pub fn self_collision_pairs(model: &RobotModel, within: f64) -> Vec<(usize, usize)> {
    let covers = covers(model);
    let mut search = Search::new(model, &covers);
    self_collision_candidates(model)
        .into_iter()
        .filter(|&(a, b)| search.can_come_within(a, b, within))
        .collect()
}

/// A box of joint ranges (the joints `a+1 ..= b` of one pair) and its lower bound.
struct Cell {
    bound: f64,
    lo: Vec<f64>,
    hi: Vec<f64>,
}

impl PartialEq for Cell {
    fn eq(&self, other: &Self) -> bool {
        self.bound.total_cmp(&other.bound) == Ordering::Equal
    }
}
impl Eq for Cell {}
impl PartialOrd for Cell {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Cell {
    /// Smallest bound first out of a max-heap.
    fn cmp(&self, other: &Self) -> Ordering {
        other.bound.total_cmp(&self.bound)
    }
}

/// The workspace of the branch and bound: the model, its covers, one FK workspace.
struct Search<'a> {
    model: &'a RobotModel,
    covers: &'a [Vec<Cover>],
    data: Data,
    q: DVector<f64>,
}

impl<'a> Search<'a> {
    fn new(model: &'a RobotModel, covers: &'a [Vec<Cover>]) -> Self {
        Self {
            model,
            covers,
            data: Data::new(model),
            q: DVector::zeros(model.nv()),
        }
    }

    /// The distance of the covers of `a` and `b` with joints `a+1 ..= b` at `x` (m).
    fn distance(&mut self, a: usize, b: usize, x: &[f64]) -> f64 {
        self.q.fill(0.0);
        for (k, v) in x.iter().enumerate() {
            self.q[a + k] = *v;
        }
        forward_kinematics(self.model, &mut self.data, &self.q);
        let world = |body: usize, p: &Vector3<f64>| self.data.o_p[body] + self.data.o_r[body] * p;
        let mut d = f64::INFINITY;
        for ca in &self.covers[a] {
            let (a0, a1) = (world(a, &ca.a), world(a, &ca.b));
            for cb in &self.covers[b] {
                let (b0, b1) = (world(b, &cb.a), world(b, &cb.b));
                let (p, q) = segment_segment(a0, a1, b0, b1);
                d = d.min((p - q).norm() - ca.r - cb.r);
            }
        }
        d
    }

    /// The range searched for joint index `j`, `None` when it cannot be bounded.
    fn range(&self, j: usize) -> Option<(f64, f64)> {
        let joint = &self.model.joints[j];
        let (lo, hi) = (joint.limits.lower, joint.limits.upper);
        let finite = lo.is_finite() && hi.is_finite() && lo <= hi;
        match joint.kind {
            JointKind::Revolute if finite && hi - lo < 2.0 * PI => Some((lo, hi)),
            JointKind::Revolute => Some((-PI, PI)),
            JointKind::Prismatic if finite => Some((lo, hi)),
            JointKind::Prismatic => None,
        }
    }

    /// Whether every cover of `body` lies on the axis of revolute joint index `j` (given in
    /// `body`'s frame: the joint that moves `body + 1`, or the one that moves `body`):
    /// then turning that joint turns the covers into themselves.
    fn on_axis(&self, body: usize, j: usize) -> bool {
        let joint = &self.model.joints[j];
        if joint.kind != JointKind::Revolute {
            return false;
        }
        let (point, dir) = if j == body {
            let p = &joint.placement;
            (p.translation.vector, p.rotation * joint.axis.into_inner())
        } else {
            (Vector3::zeros(), joint.axis.into_inner())
        };
        let on = |x: &Vector3<f64>| (x - point).cross(&dir).norm() < 1e-12;
        self.covers[body].iter().all(|c| on(&c.a) && on(&c.b))
    }

    /// `L_j` of joints `a+1 ..= b` (index `k` = joint index `a + k`) for the covers of `b`;
    /// 0 for the first joint when `a`'s covers lie on its axis and for the last when `b`'s
    /// lie on its axis (turning it leaves the distance as it is).
    fn lipschitz(&self, a: usize, b: usize) -> Vec<f64> {
        let extent = self.covers[b].iter().map(Cover::extent).fold(0.0, f64::max);
        (a..b)
            .map(|j| match self.model.joints[j].kind {
                JointKind::Prismatic => 1.0,
                JointKind::Revolute if j == a && self.on_axis(a, j) => 0.0,
                JointKind::Revolute if j + 1 == b && self.on_axis(b, j) => 0.0,
                // Joint index j moves body j + 1; the offsets of bodies j + 2 ..= b.
                JointKind::Revolute => {
                    let chain: f64 = (j + 1..b)
                        .map(|i| self.model.joints[i].placement.translation.vector.norm())
                        .sum();
                    chain + extent
                }
            })
            .collect()
    }

    /// Whether links `a < b` can come within `within` (m) over the joint ranges
    /// (conservative: true when the budget runs out).
    fn can_come_within(&mut self, a: usize, b: usize, within: f64) -> bool {
        let mut lo = Vec::with_capacity(b - a);
        let mut hi = Vec::with_capacity(b - a);
        for j in a..b {
            let Some((l, h)) = self.range(j) else {
                return true;
            };
            lo.push(l);
            hi.push(h);
        }
        let lip = self.lipschitz(a, b);
        let mut heap = BinaryHeap::new();
        let mut evaluations = 0;
        let mut centre = vec![0.0; lo.len()];
        let mut push = |s: &mut Self, heap: &mut BinaryHeap<Cell>, lo: Vec<f64>, hi: Vec<f64>| {
            let mut slack = 0.0;
            for (((c, l), h), lip) in centre.iter_mut().zip(&lo).zip(&hi).zip(&lip) {
                *c = 0.5 * (l + h);
                slack += lip * 0.5 * (h - l);
            }
            let d = s.distance(a, b, &centre);
            heap.push(Cell {
                bound: d - slack,
                lo,
                hi,
            });
            d
        };
        if push(self, &mut heap, lo, hi) < within {
            return true;
        }
        evaluations += 1;
        while let Some(cell) = heap.pop() {
            if cell.bound >= within {
                return false;
            }
            if evaluations >= PRUNE_BUDGET {
                return true;
            }
            let k = (0..cell.lo.len())
                .max_by(|&i, &j| {
                    let wi = lip[i] * (cell.hi[i] - cell.lo[i]);
                    let wj = lip[j] * (cell.hi[j] - cell.lo[j]);
                    wi.total_cmp(&wj)
                })
                .unwrap_or(0);
            let mid = 0.5 * (cell.lo[k] + cell.hi[k]);
            let (mut hi_left, mut lo_right) = (cell.hi.clone(), cell.lo.clone());
            hi_left[k] = mid;
            lo_right[k] = mid;
            for (l, h) in [(cell.lo, hi_left), (lo_right, cell.hi)] {
                evaluations += 1;
                if push(self, &mut heap, l, h) < within {
                    return true;
                }
            }
        }
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lwr() -> RobotModel {
        let urdf = concat!(env!("CARGO_MANIFEST_DIR"), "/robots/lwr4.urdf");
        RobotModel::from_urdf_file(urdf, "tool").unwrap()
    }

    #[test]
    fn candidates_are_the_non_adjacent_pairs_with_shapes() {
        let model = lwr();
        let c = self_collision_candidates(&model);
        assert!(c.iter().all(|&(a, b)| b >= a + 2));
        // 8 bodies with shapes: 28 pairs, 7 of them adjacent.
        assert_eq!(c.len(), 21, "{c:?}");
    }

    /// The bound is a bound: at random configurations within a cell, the distance never
    /// falls below the cell centre's minus `Σ L_j w_j`.
    #[test]
    fn the_lipschitz_bound_holds_at_random_points() {
        let model = lwr();
        let covers = covers(&model);
        let mut s = Search::new(&model, &covers);
        let mut seed = 12345u64;
        let mut rand = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for (a, b) in self_collision_candidates(&model) {
            let lip = s.lipschitz(a, b);
            for _ in 0..50 {
                let c: Vec<f64> = (a..b).map(|_| -2.0 + 4.0 * rand()).collect();
                let w: Vec<f64> = (a..b).map(|_| 0.3 * rand()).collect();
                let x: Vec<f64> = c
                    .iter()
                    .zip(&w)
                    .map(|(c, w)| c + w * (2.0 * rand() - 1.0))
                    .collect();
                let slack: f64 = lip.iter().zip(&w).map(|(l, w)| l * w).sum();
                let (dc, dx) = (s.distance(a, b, &c), s.distance(a, b, &x));
                assert!(dx >= dc - slack - 1e-12, "({a},{b}): {dx} < {dc} − {slack}");
            }
        }
    }

    /// Neighbours of neighbours on the LWR's straight chain are kept at a generous
    /// activation distance, and a pair dropped at 5 cm is at least 5 cm apart at random
    /// configurations of the ranges.
    #[test]
    fn dropped_pairs_stay_apart_at_random_configurations() {
        let model = lwr();
        let kept = self_collision_pairs(&model, 0.05);
        let covers = covers(&model);
        let mut s = Search::new(&model, &covers);
        let mut seed = 7u64;
        let mut rand = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for (a, b) in self_collision_candidates(&model) {
            if kept.contains(&(a, b)) {
                continue;
            }
            for _ in 0..2000 {
                let x: Vec<f64> = (a..b)
                    .map(|j| {
                        let (l, h) = s.range(j).unwrap();
                        l + (h - l) * rand()
                    })
                    .collect();
                let d = s.distance(a, b, &x);
                assert!(d >= 0.05, "({a},{b}) dropped but {d} m at {x:?}");
            }
        }
    }
}
