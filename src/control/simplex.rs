//! The largest value of one variable over a set of two-sided linear bounds,
//! `max u_{d−1}  s.t.  lo_r ≤ a_rᵀ u ≤ hi_r`, by the primal active-set method for linear
//! programs (the simplex method in its active-set form, Nocedal & Wright, *Numerical
//! Optimization*, §16.5 with a linear objective): from a feasible point, move along the
//! objective projected on the null space of the active rows' normals until a row blocks
//! (it joins the active set); when the projection vanishes, the multipliers of the active
//! rows decide: all `≥ 0` is optimal, else the row with a negative one leaves. Bland's rule
//! (the lowest row index, on both sides) keeps degenerate steps from cycling.
//!
//! The start is a feasible point (the bounded resolution takes it from [`NearestFeasible`]).
//! Every iterate stays feasible, so the answer is feasible even when the iteration limit
//! stops the search early ([`Simplex::optimal`] then says so). Allocation-free after
//! [`Simplex::new`]; each solve uses the first `d` variables of its buffers.
//!
//! [`NearestFeasible`]: super::feasible::NearestFeasible

use nalgebra::{DMatrix, DVector};

use super::linalg::{cholesky_block, cholesky_block_solve};

/// A direction or multiplier below this (relative to the objective's norm 1) counts as 0.
const ZERO: f64 = 1e-12;

/// Workspace and result of [`Simplex::maximize_last`].
#[derive(Clone, Debug)]
pub(crate) struct Simplex {
    /// The point (capacity n; the first `d` entries are the answer).
    pub u: DVector<f64>,
    /// Whether the last solve proved optimality (false: the iteration limit was reached;
    /// `u` is feasible but perhaps not the largest).
    pub optimal: bool,
    /// Active rows: index and side (`true` = upper), at most `d`.
    active: Vec<(usize, bool)>,
    /// Orthonormal basis of the active normals (capacity n×n; first `d` rows, `q` columns).
    basis: DMatrix<f64>,
    /// Projected objective `p` and scratch (n).
    p: DVector<f64>,
    w: DVector<f64>,
    /// Multipliers of the active rows (capacity n), and the Gram system's factor (n×n).
    lambda: DVector<f64>,
    gram: DMatrix<f64>,
}

impl Simplex {
    /// Buffers for at most `n` variables.
    pub fn new(n: usize) -> Self {
        Self {
            u: DVector::zeros(n),
            optimal: false,
            active: Vec::with_capacity(n),
            basis: DMatrix::zeros(n, n),
            p: DVector::zeros(n),
            w: DVector::zeros(n),
            lambda: DVector::zeros(n),
            gram: DMatrix::zeros(n, n),
        }
    }

    /// Maximises the last variable `u_{d−1}` over the first `k` rows, given as the first `d`
    /// entries of the columns of `at` (`Aᵀ`), bounds `lo`, `hi` (`±∞` for a one-sided row),
    /// from the feasible point `start` (its first `d` entries); the answer is in `self.u`.
    pub fn maximize_last(
        &mut self,
        d: usize,
        k: usize,
        at: &DMatrix<f64>,
        lo: &DVector<f64>,
        hi: &DVector<f64>,
        start: &DVector<f64>,
    ) {
        self.u.fill(0.0);
        self.u.rows_mut(0, d).copy_from(&start.rows(0, d));
        self.active.clear();
        self.optimal = false;
        for _ in 0..8 * (k + d) + 8 {
            self.orthonormal_active(d, at);
            self.project_objective(d);
            // A full active set is a vertex: nothing is left to move along.
            if self.active.len() < d && self.p.rows(0, d).norm() > ZERO {
                if !self.step(d, k, at, lo, hi) {
                    // Unbounded along p: cannot happen with the scale's own row [0, 1].
                    return;
                }
            } else if !self.drop_negative(d, at) {
                self.optimal = true;
                return;
            }
        }
    }

    /// After an optimal [`Simplex::maximize_last`] over the rows `at` (its first `d`
    /// entries): an upper bound on `u_{d−1}` over every point `u` with `‖u‖∞ ≤ u_max` whose
    /// rows meet `side(r, upper)` (the bound of row `r` on that side, widened by whatever
    /// tolerance the caller counts as met). Weak duality with the final multipliers: with
    /// `e_{d−1} = Σ λ_j σ_j a_j + ρ` (`σ = +1` upper, `−1` lower, `λ_j` clamped at 0 and the
    /// rest counted in `ρ`), every such `u` has
    /// `u_{d−1} ≤ Σ λ_j σ_j side_j + ‖ρ‖₁ u_max`; the rounding of that sum and of `ρ` is
    /// added. `∞` if the last solve was not optimal or an active side is infinite.
    ///
    /// ```ignore
    /// lp.maximize_last(d, k, &at, &lo, &hi, &start);
    /// let top = lp.dual_bound(d, &at, |r, up| if up { hi[r] } else { lo[r] }, 10.0);
    /// // no feasible point has u[d - 1] > top
    /// ```
    pub fn dual_bound(
        &mut self,
        d: usize,
        at: &DMatrix<f64>,
        side: impl Fn(usize, bool) -> f64,
        u_max: f64,
    ) -> f64 {
        if !self.optimal {
            return f64::INFINITY;
        }
        // ρ in the scratch `p` (not needed after the solve).
        self.p.fill(0.0);
        self.p[d - 1] = 1.0;
        let (mut bound, mut size, mut weight) = (0.0, 0.0, 0.0);
        for (j, &(r, upper)) in self.active.iter().enumerate() {
            let l = self.lambda[j].max(0.0);
            if l == 0.0 {
                continue;
            }
            let (sigma, b) = (if upper { 1.0 } else { -1.0 }, side(r, upper));
            if !b.is_finite() {
                return f64::INFINITY;
            }
            bound += l * sigma * b;
            size += (l * b).abs();
            for i in 0..d {
                self.p[i] -= l * sigma * at[(i, r)];
                weight += (l * at[(i, r)]).abs();
            }
        }
        let residual: f64 = self.p.rows(0, d).iter().map(|x| x.abs()).sum();
        // Each term of the sums is rounded at most a few times (d ≤ 8 terms): 1e-13 of
        // their sizes covers it.
        bound + (residual + 1e-13 * (1.0 + weight)) * u_max + 1e-13 * size
    }

    /// Modified Gram–Schmidt of the active normals `σ a_r` into `basis`.
    fn orthonormal_active(&mut self, d: usize, at: &DMatrix<f64>) {
        for (j, &(r, _)) in self.active.iter().enumerate() {
            for i in 0..d {
                self.basis[(i, j)] = at[(i, r)];
            }
            for k in 0..j {
                let dot: f64 = (0..d)
                    .map(|i| self.basis[(i, k)] * self.basis[(i, j)])
                    .sum();
                for i in 0..d {
                    self.basis[(i, j)] -= dot * self.basis[(i, k)];
                }
            }
            let norm = (0..d)
                .map(|i| self.basis[(i, j)].powi(2))
                .sum::<f64>()
                .sqrt();
            for i in 0..d {
                self.basis[(i, j)] /= norm.max(1e-300);
            }
        }
    }

    /// `p = e − Q Qᵀ e` (`e = e_{d−1}`): the objective's component free of every active row.
    fn project_objective(&mut self, d: usize) {
        self.p.fill(0.0);
        self.p[d - 1] = 1.0;
        for j in 0..self.active.len() {
            let c = self.basis[(d - 1, j)];
            for i in 0..d {
                self.p[i] -= c * self.basis[(i, j)];
            }
        }
    }

    /// Moves along `p` to the first blocking row (lowest index among ties) and makes it
    /// active; false if nothing blocks.
    fn step(
        &mut self,
        d: usize,
        k: usize,
        at: &DMatrix<f64>,
        lo: &DVector<f64>,
        hi: &DVector<f64>,
    ) -> bool {
        let mut best: Option<(f64, usize, bool)> = None;
        let pnorm = self.p.rows(0, d).norm();
        for r in 0..k {
            if self.active.iter().any(|&(a, _)| a == r) {
                continue;
            }
            let (ap, au) = self.along(d, at, r);
            // Rates below rounding relative to the row and the direction are 0: such a row
            // lies in the span of the active normals (the caller repairs what a long step
            // moves it by, see `bounded::largest_scale`).
            let small = ZERO * pnorm * (0..d).map(|i| at[(i, r)].powi(2)).sum::<f64>().sqrt();
            let (t, upper) = if ap > small && hi[r].is_finite() {
                (((hi[r] - au) / ap).max(0.0), true)
            } else if ap < -small && lo[r].is_finite() {
                (((lo[r] - au) / ap).max(0.0), false)
            } else {
                continue;
            };
            if best.is_none_or(|(tb, _, _)| t < tb) {
                best = Some((t, r, upper));
            }
        }
        let Some((t, r, upper)) = best else {
            return false;
        };
        for i in 0..d {
            self.u[i] += t * self.p[i];
        }
        self.active.push((r, upper));
        true
    }

    /// `(a_rᵀ p, a_rᵀ u)` of row `r`.
    fn along(&self, d: usize, at: &DMatrix<f64>, r: usize) -> (f64, f64) {
        let (mut ap, mut au) = (0.0, 0.0);
        for i in 0..d {
            ap += at[(i, r)] * self.p[i];
            au += at[(i, r)] * self.u[i];
        }
        (ap, au)
    }

    /// The multipliers of `e_{d−1} = Σ λ_j σ_j a_j` over the active rows (`σ = +1` upper, `−1`
    /// lower); drops the lowest-index row with `λ < 0`. False when every `λ ≥ 0` (optimal).
    fn drop_negative(&mut self, d: usize, at: &DMatrix<f64>) -> bool {
        let q = self.active.len();
        // Normal equations (NᵀN) λ = Nᵀ e by Cholesky (q ≤ d ≤ 8, independent normals).
        for a in 0..q {
            let (ra, sa) = self.active[a];
            let sa = if sa { 1.0 } else { -1.0 };
            self.w[a] = sa * at[(d - 1, ra)];
            for b in 0..=a {
                let (rb, sb) = self.active[b];
                let sb = if sb { 1.0 } else { -1.0 };
                let g: f64 = (0..d).map(|i| at[(i, ra)] * at[(i, rb)]).sum();
                self.gram[(a, b)] = sa * sb * g;
            }
        }
        cholesky_block(&mut self.gram, q);
        self.lambda.copy_from(&self.w);
        cholesky_block_solve(&self.gram, q, &mut self.lambda);
        let leave = (0..q)
            .filter(|&j| self.lambda[j] < -ZERO)
            .min_by_key(|&j| self.active[j].0);
        match leave {
            Some(j) => {
                self.active.remove(j);
                true
            }
            None => false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `max u₁` over `u₁ + u₀ ≤ 1`, `u₁ − u₀ ≤ 0.5`, `u₀ ∈ [−1, 1]` from the origin: the
    /// vertex `(0.25, 0.75)`.
    #[test]
    fn finds_the_vertex() {
        let at = DMatrix::from_column_slice(2, 3, &[1.0, 1.0, -1.0, 1.0, 1.0, 0.0]);
        let lo = DVector::from_vec(vec![f64::NEG_INFINITY, f64::NEG_INFINITY, -1.0]);
        let hi = DVector::from_vec(vec![1.0, 0.5, 1.0]);
        let mut s = Simplex::new(2);
        s.maximize_last(2, 3, &at, &lo, &hi, &DVector::zeros(2));
        assert!(s.optimal);
        assert!(
            (s.u[1] - 0.75).abs() < 1e-14 && (s.u[0] - 0.25).abs() < 1e-14,
            "{}",
            s.u
        );
    }

    /// The dual bound is the optimum (to rounding) where the LP is optimal, lies above every
    /// point meeting the rows within their widened sides, and is `∞` after a stop short of
    /// the optimum.
    #[test]
    fn the_dual_bound_certifies_the_optimum() {
        let at = DMatrix::from_column_slice(2, 3, &[1.0, 1.0, -1.0, 1.0, 1.0, 0.0]);
        let lo = DVector::from_vec(vec![f64::NEG_INFINITY, f64::NEG_INFINITY, -1.0]);
        let hi = DVector::from_vec(vec![1.0, 0.5, 1.0]);
        let mut s = Simplex::new(2);
        s.maximize_last(2, 3, &at, &lo, &hi, &DVector::zeros(2));
        let side = |r: usize, up: bool| if up { hi[r] } else { lo[r] };
        let top = s.dual_bound(2, &at, side, 10.0);
        assert!((0.75..0.75 + 1e-11).contains(&top), "{top}");
        // Widened by 0.1 on every side: both rows still bind, at 0.85.
        let wide = |r: usize, up: bool| if up { hi[r] + 0.1 } else { lo[r] - 0.1 };
        let top = s.dual_bound(2, &at, wide, 10.0);
        assert!((top - 0.85).abs() < 1e-11, "{top}");
        s.optimal = false;
        assert_eq!(s.dual_bound(2, &at, side, 10.0), f64::INFINITY);
    }

    /// A row that is active at the start but does not bind the optimum is released.
    #[test]
    fn releases_a_row_active_at_the_start() {
        // u₀ ≥ 0 is active at the start (0, 0); the optimum of max u₁ under u₁ ≤ 1 + u₀,
        // u₀ ≤ 2 is (2, 3), which leaves u₀ ≥ 0.
        let at = DMatrix::from_column_slice(2, 2, &[1.0, 0.0, -1.0, 1.0]);
        let lo = DVector::from_vec(vec![0.0, f64::NEG_INFINITY]);
        let hi = DVector::from_vec(vec![2.0, 1.0]);
        let mut s = Simplex::new(2);
        s.maximize_last(2, 2, &at, &lo, &hi, &DVector::zeros(2));
        assert!(s.optimal);
        assert!(
            (s.u[1] - 3.0).abs() < 1e-13 && (s.u[0] - 2.0).abs() < 1e-13,
            "{}",
            s.u
        );
    }
}
