//! The nearest feasible point of a set of two-sided linear bounds,
//! `min ½‖y‖²  s.t.  lo_r ≤ a_rᵀ y ≤ hi_r`, by the dual active-set method of Goldfarb and
//! Idnani (Math. Programming 27, 1983) with `H = I`: start at the unconstrained minimum
//! `y = 0`, add the most violated bound, step in the primal and dual spaces, drop a bound
//! whose multiplier would turn negative. Finite; reports infeasibility when a violated bound
//! can be met by no step. Allocation-free after [`NearestFeasible::new`]; sizes are small
//! (n ≤ 7 variables, 2n rows here), so the Gram matrix of the active normals is factored
//! afresh at each iteration.

use nalgebra::{DMatrix, DVector};

/// Relative tolerance on a bound (a bound is met within `FEASIBILITY_TOL · (1 + |bound|)`).
pub const FEASIBILITY_TOL: f64 = 1e-11;

/// Why no feasible point was returned.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Infeasible {
    /// The bounds have no common point.
    Empty,
    /// The iteration limit was reached (degenerate rows).
    Iterations,
}

/// Workspace and result: `y` and the active bounds (row, `true` = upper side).
#[derive(Clone, Debug)]
pub(crate) struct NearestFeasible {
    /// The point (n).
    pub y: DVector<f64>,
    /// Active bounds: row and side (`true` = upper), at most n.
    pub active: Vec<(usize, bool)>,
    /// Their multipliers (≤ n, plus one for the bound being added).
    u: Vec<f64>,
    /// Active normals as columns (n×n, `σ a_r`, σ = −1 on the upper side).
    normals: DMatrix<f64>,
    /// Cholesky factor of the Gram matrix of the normals (n×n, top-left q×q used).
    gram: DMatrix<f64>,
    /// Dual step direction (n) and primal step direction (n).
    r: DVector<f64>,
    z: DVector<f64>,
    /// The candidate normal (n).
    np: DVector<f64>,
}

impl NearestFeasible {
    /// Buffers for `n` variables.
    pub fn new(n: usize) -> Self {
        Self {
            y: DVector::zeros(n),
            active: Vec::with_capacity(n),
            u: Vec::with_capacity(n + 1),
            normals: DMatrix::zeros(n, n),
            gram: DMatrix::zeros(n, n),
            r: DVector::zeros(n),
            z: DVector::zeros(n),
            np: DVector::zeros(n),
        }
    }

    /// Solves for the rows of `a` (k×n) and bounds `lo`, `hi` (k), skipping rows with
    /// `skip[r]`; `y`, `active` hold the answer.
    pub fn solve(
        &mut self,
        a: &DMatrix<f64>,
        lo: &DVector<f64>,
        hi: &DVector<f64>,
        skip: &[bool],
    ) -> Result<(), Infeasible> {
        self.y.fill(0.0);
        self.active.clear();
        self.u.clear();
        let limit = 20 * a.nrows() + 20;
        for _ in 0..limit {
            let Some((p, upper)) = most_violated(a, lo, hi, skip, &self.y) else {
                return Ok(());
            };
            self.add(a, lo, hi, p, upper)?;
        }
        Err(Infeasible::Iterations)
    }

    /// Step 2 of Goldfarb–Idnani for the violated bound `(p, upper)`: partial steps drop
    /// active bounds until the full step makes `p` active.
    fn add(
        &mut self,
        a: &DMatrix<f64>,
        lo: &DVector<f64>,
        hi: &DVector<f64>,
        p: usize,
        upper: bool,
    ) -> Result<(), Infeasible> {
        let sign = if upper { -1.0 } else { 1.0 };
        let bound = if upper { -hi[p] } else { lo[p] };
        for (k, x) in self.np.iter_mut().enumerate() {
            *x = sign * a[(p, k)];
        }
        let mut up = 0.0;
        for _ in 0..=self.y.len() + 1 {
            let q = self.active.len();
            self.directions(q);
            let slack = self.np.dot(&self.y) - bound;
            // Partial step: the first active multiplier to reach zero.
            let mut t1 = f64::INFINITY;
            let mut drop = None;
            for j in 0..q {
                if self.r[j] > 1e-14 {
                    let t = self.u[j] / self.r[j];
                    if t < t1 {
                        t1 = t;
                        drop = Some(j);
                    }
                }
            }
            let zz = self.z.dot(&self.np);
            let full = q == self.y.len();
            let t2 = if !full && zz > 1e-14 * self.np.norm_squared().max(1e-300) {
                -slack / zz
            } else {
                f64::INFINITY
            };
            let t = t1.min(t2);
            if !t.is_finite() {
                return Err(Infeasible::Empty);
            }
            for j in 0..q {
                self.u[j] -= t * self.r[j];
            }
            up += t;
            if t2.is_finite() {
                self.y.axpy(t, &self.z, 1.0);
            }
            if t == t2 {
                self.push(p, upper, up);
                return Ok(());
            }
            if let Some(j) = drop {
                self.remove(j);
            }
        }
        Err(Infeasible::Iterations)
    }

    /// `r = G⁻¹ Nᵀ n_p` and `z = n_p − N r` for the `q` active normals (`G = NᵀN`).
    fn directions(&mut self, q: usize) {
        let n = self.y.len();
        for i in 0..q {
            for j in 0..=i {
                let g: f64 = (0..n)
                    .map(|k| self.normals[(k, i)] * self.normals[(k, j)])
                    .sum();
                self.gram[(i, j)] = g;
            }
            self.r[i] = (0..n).map(|k| self.normals[(k, i)] * self.np[k]).sum();
        }
        cholesky_solve_block(&mut self.gram, q, &mut self.r);
        self.z.copy_from(&self.np);
        for j in 0..q {
            let rj = self.r[j];
            for k in 0..n {
                self.z[k] -= rj * self.normals[(k, j)];
            }
        }
    }

    fn push(&mut self, p: usize, upper: bool, up: f64) {
        let q = self.active.len();
        self.normals.column_mut(q).copy_from(&self.np);
        self.active.push((p, upper));
        self.u.push(up);
    }

    fn remove(&mut self, j: usize) {
        let q = self.active.len();
        for c in j..q - 1 {
            for k in 0..self.y.len() {
                self.normals[(k, c)] = self.normals[(k, c + 1)];
            }
        }
        self.active.remove(j);
        self.u.remove(j);
    }
}

/// The most violated bound of `y` beyond [`FEASIBILITY_TOL`]: row and side.
fn most_violated(
    a: &DMatrix<f64>,
    lo: &DVector<f64>,
    hi: &DVector<f64>,
    skip: &[bool],
    y: &DVector<f64>,
) -> Option<(usize, bool)> {
    let mut worst = None;
    let mut worst_v = 0.0;
    for r in 0..a.nrows() {
        if skip[r] {
            continue;
        }
        let v: f64 = (0..y.len()).map(|k| a[(r, k)] * y[k]).sum();
        let scale = a.row(r).norm().max(1e-300);
        for (viol, upper, b) in [(lo[r] - v, false, lo[r]), (v - hi[r], true, hi[r])] {
            if viol > FEASIBILITY_TOL * (1.0 + b.abs()) && viol / scale > worst_v {
                worst_v = viol / scale;
                worst = Some((r, upper));
            }
        }
    }
    worst
}

/// Solves `G x = r` in place for the top-left `q×q` block of `g` (lower triangle filled),
/// factoring it in place (Cholesky, with a tiny floor on the pivots).
fn cholesky_solve_block(g: &mut DMatrix<f64>, q: usize, r: &mut DVector<f64>) {
    for j in 0..q {
        let mut d = g[(j, j)];
        for k in 0..j {
            d -= g[(j, k)] * g[(j, k)];
        }
        let d = d.max(1e-300).sqrt();
        g[(j, j)] = d;
        for i in j + 1..q {
            let mut s = g[(i, j)];
            for k in 0..j {
                s -= g[(i, k)] * g[(j, k)];
            }
            g[(i, j)] = s / d;
        }
    }
    for i in 0..q {
        let mut s = r[i];
        for k in 0..i {
            s -= g[(i, k)] * r[k];
        }
        r[i] = s / g[(i, i)];
    }
    for i in (0..q).rev() {
        let mut s = r[i];
        for k in i + 1..q {
            s -= g[(k, i)] * r[k];
        }
        r[i] = s / g[(i, i)];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A box: the nearest point to 0 of `[1, 2] × [−3, −1] × [−1, 1]` is `(1, −1, 0)`.
    #[test]
    fn a_box_gives_its_nearest_corner() {
        let a = DMatrix::identity(3, 3);
        let lo = DVector::from_vec(vec![1.0, -3.0, -1.0]);
        let hi = DVector::from_vec(vec![2.0, -1.0, 1.0]);
        let mut s = NearestFeasible::new(3);
        s.solve(&a, &lo, &hi, &[false; 3]).unwrap();
        assert!((s.y.clone() - DVector::from_vec(vec![1.0, -1.0, 0.0])).amax() < 1e-12);
        assert_eq!(s.active.len(), 2);
    }

    /// Two parallel bounds that exclude each other are reported infeasible.
    #[test]
    fn contradicting_bounds_are_infeasible() {
        let a = DMatrix::from_row_slice(2, 2, &[1.0, 1.0, 2.0, 2.0]);
        let lo = DVector::from_vec(vec![1.0, -10.0]);
        let hi = DVector::from_vec(vec![2.0, 1.0]);
        let mut s = NearestFeasible::new(2);
        assert_eq!(s.solve(&a, &lo, &hi, &[false; 2]), Err(Infeasible::Empty));
    }
}
