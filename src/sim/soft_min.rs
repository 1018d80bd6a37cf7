//! The direction of an avoidance row: the gradient of a soft minimum of the link–obstacle
//! distance, continuous where the exact closest point jumps.
//!
//! The exact distance `d = min_k g_k` of a link to an obstacle is continuous, but its
//! gradient is not: it jumps when the minimiser jumps — a segment turning through parallel
//! to a flat face (the closest point runs from one end to the other), or the nearest of a
//! link's colliders (body 7: `link_7` and `tool`) or of an obstacle's parts changing. A
//! repulsive row built on that gradient steps the torque (11.9 N·m in one step in
//! `avoid_flange` before this file). The row therefore takes the gradient of the soft
//! minimum (log-sum-exp, temperature `ε`) over candidates `k` — points sampled along the
//! segment core of every (link collider, obstacle part) pair —
//!
//! `d̃ = −ε ln Σ_k exp(−g_k/ε)`, `∇d̃ = Σ_k w_k ∇g_k`, `w_k = exp(−g_k/ε) / Σ_j exp(−g_j/ε)`,
//!
//! which is smooth in the configuration. Each candidate is a material point `p_k` of the
//! link with its normal `n_k` (obstacle → link), `∇g_k = n_kᵀ J_p(p_k)` (the obstacle's
//! closest point to a fixed link point, or the link's closest point to a fixed obstacle point
//! by the envelope theorem). All `p_k` lie on one rigid body, `J_p(p) = J_v − [p − o]_× J_ω`,
//! so the sum is one point Jacobian and one angular term:
//!
//! `∇d̃ = n̄ᵀ J_p(p̄) + cᵀ J_ω`, `p̄ = Σ w_k p_k`, `n̄ = Σ w_k n_k`, `c = Σ w_k (p_k − p̄) × n_k`.
//!
//! (`c = 0` when every `n_k` is the same, as against a flat face; at an exact tie of a
//! segment parallel to a face, `p̄` is the midpoint of the set of closest points.) The
//! distance the task compares with `d_s` and `d_a` stays the exact one; `d̃` only gives the
//! direction.
//!
//! A link–link pair (self-collision) carries a second material point `q_k` per candidate, on
//! the other link, with `∇g_k = n_kᵀ (J_p(a, p_k) − J_p(b, q_k))`; summed the same way, the
//! other link's side is `n̄ᵀ J_p(b, q̄) + c_bᵀ J_ω(b)`, `q̄ = Σ w_k q_k`,
//! `c_b = Σ w_k (q_k − q̄) × n_k` ([`DistanceGradient::other_point`],
//! [`DistanceGradient::other_couple`]). The accumulation is streaming (a running minimum rescales the sums, as a
//! numerically stable softmax does): nothing is stored per candidate, nothing allocates.

use nalgebra::Vector3;

/// Temperature `ε` (m) of the soft minimum: candidates within a few `ε` of the nearest share
/// the direction. A segment turning through parallel to a face hands the direction over
/// while the distances of its ends differ by about ±3ε (±6 mm).
pub const SOFT_MIN_TEMPERATURE: f64 = 0.002;

/// Points sampled along a segment core (both ends included) for the soft minimum.
pub const SOFT_MIN_SAMPLES: usize = 16;

/// The soft minimum `d̃` of a link–obstacle distance and its gradient's terms (module doc).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DistanceGradient {
    /// `d̃` (m): at most the smallest candidate, at least it minus `ε ln(candidates)`.
    pub distance: f64,
    /// `p̄`: the weighted mean of the candidates' link points (world, m).
    pub point: Vector3<f64>,
    /// `n̄`: the weighted mean of their normals, obstacle → link (world; norm ≤ 1).
    pub normal: Vector3<f64>,
    /// `c = Σ w_k (p_k − p̄) × n_k` (world, m): the angular term of the gradient.
    pub couple: Vector3<f64>,
    /// `q̄`: the weighted mean of the other side's material points (world, m): the
    /// obstacle's, or for a link–link pair the other link's.
    pub other_point: Vector3<f64>,
    /// `c_b = Σ w_k (q_k − q̄) × n_k` (world, m): the other side's angular term.
    pub other_couple: Vector3<f64>,
}

impl DistanceGradient {
    /// A single candidate: the exact closest point and normal, no couple; the other side's
    /// point `point − distance · normal` (`point` itself at an infinite distance).
    pub fn exact(distance: f64, point: Vector3<f64>, normal: Vector3<f64>) -> Self {
        let other_point = match distance.is_finite() {
            true => point - distance * normal,
            false => point,
        };
        Self {
            distance,
            point,
            normal,
            couple: Vector3::zeros(),
            other_point,
            other_couple: Vector3::zeros(),
        }
    }
}

/// The streaming log-sum-exp over candidates: sums scaled by `exp(−(g − m)/ε)` with `m` the
/// smallest `g` so far.
#[derive(Clone, Copy, Debug)]
pub(crate) struct SoftMin {
    /// `ε` (m).
    eps: f64,
    /// `m`: the smallest candidate distance so far (m).
    min: f64,
    /// `Σ exp(−(g_k − m)/ε)`.
    sum: f64,
    /// `Σ w_k p_k`, `Σ w_k n_k`, `Σ w_k p_k × n_k` (unnormalised weights).
    point: Vector3<f64>,
    normal: Vector3<f64>,
    moment: Vector3<f64>,
    /// `Σ w_k q_k`, `Σ w_k q_k × n_k`: the other side's points.
    other: Vector3<f64>,
    other_moment: Vector3<f64>,
}

impl SoftMin {
    /// No candidate yet, temperature `eps` (m).
    pub fn new(eps: f64) -> Self {
        Self {
            eps,
            min: f64::INFINITY,
            sum: 0.0,
            point: Vector3::zeros(),
            normal: Vector3::zeros(),
            moment: Vector3::zeros(),
            other: Vector3::zeros(),
            other_moment: Vector3::zeros(),
        }
    }

    /// Adds the candidate at distance `g` with link point `p`, the other side's point `q`
    /// and unit normal `n` (from the other side towards the link).
    pub fn add(&mut self, g: f64, p: Vector3<f64>, q: Vector3<f64>, n: Vector3<f64>) {
        if g < self.min {
            let scale = if self.sum > 0.0 {
                (-(self.min - g) / self.eps).exp()
            } else {
                0.0
            };
            self.sum *= scale;
            self.point *= scale;
            self.normal *= scale;
            self.moment *= scale;
            self.other *= scale;
            self.other_moment *= scale;
            self.min = g;
        }
        let w = (-(g - self.min) / self.eps).exp();
        self.sum += w;
        self.point += w * p;
        self.normal += w * n;
        self.moment += w * p.cross(&n);
        self.other += w * q;
        self.other_moment += w * q.cross(&n);
    }

    /// `d̃`, `p̄`, `n̄` and `c`; `None` before any candidate.
    pub fn finish(&self) -> Option<DistanceGradient> {
        if self.sum.is_nan() || self.sum <= 0.0 {
            return None;
        }
        let point = self.point / self.sum;
        let normal = self.normal / self.sum;
        let other_point = self.other / self.sum;
        Some(DistanceGradient {
            distance: self.min - self.eps * self.sum.ln(),
            point,
            normal,
            couple: self.moment / self.sum - point.cross(&normal),
            other_point,
            other_couple: self.other_moment / self.sum - other_point.cross(&normal),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_candidate_is_itself_and_a_tie_is_the_midpoint() {
        let n = Vector3::z();
        let mut s = SoftMin::new(0.002);
        s.add(0.1, Vector3::new(1.0, 0.0, 0.0), Vector3::zeros(), n);
        let g = s.finish().unwrap();
        assert_eq!(g.distance, 0.1);
        assert!((g.point - Vector3::new(1.0, 0.0, 0.0)).norm() < 1e-15);
        assert!(g.couple.norm() < 1e-15);
        // Two equal candidates with one normal: the midpoint, no couple, d̃ = g − ε ln 2.
        s.add(0.1, Vector3::new(0.0, 1.0, 0.0), Vector3::zeros(), n);
        let g = s.finish().unwrap();
        assert!((g.point - Vector3::new(0.5, 0.5, 0.0)).norm() < 1e-15);
        assert!(g.couple.norm() < 1e-15);
        assert!((g.distance - (0.1 - 0.002 * 2f64.ln())).abs() < 1e-15);
    }

    #[test]
    fn the_order_of_the_candidates_does_not_matter() {
        let c = [
            (0.13, Vector3::new(0.1, 0.2, 0.3), Vector3::x()),
            (0.1, Vector3::new(-0.1, 0.4, 0.0), Vector3::y()),
            (
                0.104,
                Vector3::new(0.3, 0.0, 0.2),
                Vector3::new(0.6, 0.8, 0.0),
            ),
        ];
        let run = |order: [usize; 3]| {
            let mut s = SoftMin::new(0.002);
            for i in order {
                s.add(c[i].0, c[i].1, c[i].1 - c[i].0 * c[i].2, c[i].2);
            }
            s.finish().unwrap()
        };
        let (a, b) = (run([0, 1, 2]), run([2, 1, 0]));
        assert!((a.distance - b.distance).abs() < 1e-15);
        assert!((a.point - b.point).norm() < 1e-14);
        assert!((a.normal - b.normal).norm() < 1e-14);
        assert!((a.couple - b.couple).norm() < 1e-14);
        // Against the direct formulas.
        let w: Vec<f64> = c.iter().map(|x| (-x.0 / 0.002f64).exp()).collect();
        let sw: f64 = w.iter().sum();
        let p: Vector3<f64> = c
            .iter()
            .zip(&w)
            .map(|(x, w)| *w * x.1)
            .sum::<Vector3<f64>>()
            / sw;
        let n: Vector3<f64> = c
            .iter()
            .zip(&w)
            .map(|(x, w)| *w * x.2)
            .sum::<Vector3<f64>>()
            / sw;
        let m: Vector3<f64> = c
            .iter()
            .zip(&w)
            .map(|(x, w)| *w * (x.1 - p).cross(&x.2))
            .sum::<Vector3<f64>>()
            / sw;
        assert!((a.distance + 0.002 * sw.ln()).abs() < 1e-12);
        assert!((a.point - p).norm() < 1e-12 && (a.normal - n).norm() < 1e-12);
        assert!((a.couple - m).norm() < 1e-12);
    }
}
