//! The nearest feasible point of a set of two-sided linear bounds,
//! `min ½‖y‖²  s.t.  lo_r ≤ a_rᵀ y ≤ hi_r`, by the dual active-set method of Goldfarb and
//! Idnani (Math. Programming 27, 1983) with `H = I`: start at the unconstrained minimum
//! `y = 0`, add the most violated bound, step in the primal and dual spaces, drop a bound
//! whose multiplier would turn negative. Finite; reports infeasibility when a violated bound
//! can be met by no step. Allocation-free after [`NearestFeasible::new`]; sizes are small
//! (n ≤ 7 variables, 2n rows here); the Cholesky factor of the Gram matrix of the active
//! normals gains a row when a bound is added and is factored afresh when one is dropped.
//! The buffers are sized for a largest problem; each solve uses the first `d` variables
//! (the leading `d` entries of each row), so that problems of every size a step meets
//! share one workspace.

use nalgebra::{DMatrix, DVector};

use super::linalg::cholesky_block;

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
    /// The point (capacity n; the first `d` entries are the answer).
    pub y: DVector<f64>,
    /// Variables of the current problem, `d ≤ n`.
    d: usize,
    /// Active bounds: row and side (`true` = upper), at most n.
    pub active: Vec<(usize, bool)>,
    /// Their multipliers (≤ n, plus one for the bound being added).
    u: Vec<f64>,
    /// Active normals as columns (n×n, `σ a_r`, σ = −1 on the upper side).
    normals: DMatrix<f64>,
    /// Cholesky factor `L` of the Gram matrix `NᵀN` of the active normals (n×n, top-left
    /// q×q used), kept up to date as bounds are added (one new row) and dropped (refactored).
    gram: DMatrix<f64>,
    /// Dual step direction `r = G⁻¹ Nᵀ n_p` (n), `w = L⁻¹ Nᵀ n_p` (n, the row `n_p` adds
    /// to `L`) and primal step direction `z` (n).
    r: DVector<f64>,
    w: DVector<f64>,
    z: DVector<f64>,
    /// The candidate normal (n).
    np: DVector<f64>,
    /// `1 / ‖a_r‖` of every row of the problem (k ≤ 2n), set at each solve.
    inv_norm: Vec<f64>,
    /// The size each row's tolerance is relative to (k): `|bound|` unless the caller sets
    /// [`NearestFeasible::scale`] (a problem whose bounds were shifted to a new origin keeps
    /// the tolerance of its original bounds).
    pub scale: DVector<f64>,
    /// Whether [`NearestFeasible::scale`] is used.
    pub scaled: bool,
}

impl NearestFeasible {
    /// Buffers for `n` variables.
    pub fn new(n: usize) -> Self {
        Self {
            y: DVector::zeros(n),
            d: n,
            active: Vec::with_capacity(n),
            u: Vec::with_capacity(n + 1),
            normals: DMatrix::zeros(n, n),
            gram: DMatrix::zeros(n, n),
            r: DVector::zeros(n),
            w: DVector::zeros(n),
            z: DVector::zeros(n),
            np: DVector::zeros(n),
            inv_norm: Vec::with_capacity(3 * n + 1),
            scale: DVector::zeros(0),
            scaled: false,
        }
    }

    /// Solves for the rows `a_r` given as the columns of `at` (`Aᵀ`, n×k: each row
    /// contiguous; only the first `d` entries of each column are read) and bounds `lo`, `hi`
    /// (k; `±∞` for a one-sided row), skipping rows with `skip[r]`; the first `d` entries of
    /// `y` and `active` hold the answer.
    pub fn solve(
        &mut self,
        d: usize,
        at: &DMatrix<f64>,
        lo: &DVector<f64>,
        hi: &DVector<f64>,
        skip: &[bool],
    ) -> Result<(), Infeasible> {
        debug_assert!(d <= self.y.len() && d <= at.nrows());
        self.d = d;
        self.y.fill(0.0);
        self.active.clear();
        self.u.clear();
        // Skipped rows are never read: their entry stays 0. (Written in place: `extend`
        // from the column iterator cost more than the norms.)
        self.inv_norm.resize(at.ncols(), 0.0);
        let rows = at.nrows();
        for ((x, a), &skipped) in self
            .inv_norm
            .iter_mut()
            .zip(at.as_slice().chunks_exact(rows))
            .zip(skip)
        {
            *x = if skipped {
                0.0
            } else {
                1.0 / norm_as_nalgebra(&a[..d]).max(1e-300)
            };
        }
        let limit = 20 * at.ncols() + 20;
        for _ in 0..limit {
            let scale = self.scaled.then_some(&self.scale);
            let Some((p, upper)) =
                most_violated(d, at, [lo, hi], scale, skip, &self.inv_norm, &self.y)
            else {
                return Ok(());
            };
            self.add(at, lo, hi, p, upper)?;
        }
        Err(Infeasible::Iterations)
    }

    /// Step 2 of Goldfarb–Idnani for the violated bound `(p, upper)`: partial steps drop
    /// active bounds until the full step makes `p` active.
    fn add(
        &mut self,
        at: &DMatrix<f64>,
        lo: &DVector<f64>,
        hi: &DVector<f64>,
        p: usize,
        upper: bool,
    ) -> Result<(), Infeasible> {
        let sign = if upper { -1.0 } else { 1.0 };
        let bound = if upper { -hi[p] } else { lo[p] };
        self.np.fill(0.0);
        for (x, a) in self.np.iter_mut().zip(at.column(p).iter()).take(self.d) {
            *x = sign * a;
        }
        let mut up = 0.0;
        for _ in 0..=self.d + 1 {
            let q = self.active.len();
            self.directions(q);
            let slack = self.np.dot(&self.y) - bound;
            let (t1, drop) = self.partial_step(q);
            let zz = self.z.dot(&self.np);
            let full = q == self.d;
            let t2 = if !full && zz > 1e-14 * self.np.norm_squared().max(1e-300) {
                -slack / zz
            } else {
                f64::INFINITY
            };
            let t = t1.min(t2);
            if !t.is_finite() {
                return Err(Infeasible::Empty);
            }
            for (u, r) in self.u[..q].iter_mut().zip(self.r.iter()) {
                *u -= t * r;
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

    /// The partial step: the first of the `q` active multipliers to reach zero along `−r`
    /// (its step length and index; `∞`, none if no multiplier decreases).
    fn partial_step(&self, q: usize) -> (f64, Option<usize>) {
        let mut t1 = f64::INFINITY;
        let mut drop = None;
        for (j, (&u, &r)) in self.u[..q].iter().zip(self.r.iter()).enumerate() {
            if r > 1e-14 {
                let t = u / r;
                if t < t1 {
                    t1 = t;
                    drop = Some(j);
                }
            }
        }
        (t1, drop)
    }

    /// `r = G⁻¹ Nᵀ n_p` (with `w = L⁻¹ Nᵀ n_p` on the way) and `z = n_p − N r` for the `q`
    /// active normals (`G = NᵀN = L Lᵀ`).
    fn directions(&mut self, q: usize) {
        let n = self.d;
        // Column-major slices (stride `ld`) instead of two-index lookups: the same
        // operations in the same order.
        let ld = self.gram.nrows();
        let (g, w, r) = (
            self.gram.as_slice(),
            self.w.as_mut_slice(),
            self.r.as_mut_slice(),
        );
        for i in 0..q {
            let mut s = self.normals.column(i).dot(&self.np);
            for k in 0..i {
                s -= g[i + k * ld] * w[k];
            }
            w[i] = s / g[i + i * ld];
        }
        for i in (0..q).rev() {
            let mut s = w[i];
            for k in i + 1..q {
                s -= g[k + i * ld] * r[k];
            }
            r[i] = s / g[i + i * ld];
        }
        self.z.copy_from(&self.np);
        let z = &mut self.z.as_mut_slice()[..n];
        for (j, &rj) in r[..q].iter().enumerate() {
            let normal = &self.normals.as_slice()[j * ld..j * ld + n];
            for (zk, a) in z.iter_mut().zip(normal) {
                *zk -= rj * a;
            }
        }
    }

    /// Makes `(p, upper)` active with multiplier `up`: `n_p` joins the normals and `L` gains
    /// the row `[wᵀ, √(‖n_p‖² − ‖w‖²)]` (`w` from the last [`Self::directions`]).
    fn push(&mut self, p: usize, upper: bool, up: f64) {
        let q = self.active.len();
        self.normals.column_mut(q).copy_from(&self.np);
        let mut d = self.np.norm_squared();
        for k in 0..q {
            self.gram[(q, k)] = self.w[k];
            d -= self.w[k] * self.w[k];
        }
        self.gram[(q, q)] = d.max(1e-300).sqrt();
        self.active.push((p, upper));
        self.u.push(up);
    }

    /// Drops active bound `j`, and factors the Gram matrix of the normals left afresh.
    fn remove(&mut self, j: usize) {
        let q = self.active.len();
        for c in j..q - 1 {
            for k in 0..self.d {
                self.normals[(k, c)] = self.normals[(k, c + 1)];
            }
        }
        self.active.remove(j);
        self.u.remove(j);
        self.refactor(q - 1);
    }

    /// `L` of the Gram matrix of the first `q` normals (Cholesky, a tiny floor on the pivots).
    fn refactor(&mut self, q: usize) {
        for i in 0..q {
            for j in 0..=i {
                let g = self.normals.column(i).dot(&self.normals.column(j));
                self.gram[(i, j)] = g;
            }
        }
        cholesky_block(&mut self.gram, q);
    }
}

/// `‖a‖` summed as nalgebra's `norm` sums a dynamic column (`dotc`: eight partial sums
/// over each block of eight entries, combined pairwise, then the rest in order), so that the
/// value is the one `a.rows(0, d).norm()` gave, bit for bit, without the view.
fn norm_as_nalgebra(a: &[f64]) -> f64 {
    let mut acc = [0.0; 8];
    let mut blocks = a.chunks_exact(8);
    for b in blocks.by_ref() {
        for (s, x) in acc.iter_mut().zip(b) {
            *s += x * x;
        }
    }
    let mut res = 0.0;
    res += acc[0] + acc[4];
    res += acc[1] + acc[5];
    res += acc[2] + acc[6];
    res += acc[3] + acc[7];
    for x in blocks.remainder() {
        res += x * x;
    }
    let outer: f64 = 0.0;
    (outer + res).sqrt()
}

/// The most violated bound of `y` beyond [`FEASIBILITY_TOL`], measured in distance
/// (`inv_norm[r] = 1/‖a_r‖`): row and side.
fn most_violated(
    d: usize,
    at: &DMatrix<f64>,
    [lo, hi]: [&DVector<f64>; 2],
    scale: Option<&DVector<f64>>,
    skip: &[bool],
    inv_norm: &[f64],
    y: &DVector<f64>,
) -> Option<(usize, bool)> {
    let mut worst = None;
    let mut worst_v = 0.0;
    // Plain slices (each column of `at` is contiguous): the same sums in the same order as
    // nalgebra's column iterators, at a third of the instructions.
    // The bounds, scales and norms as slices too (no two-level index per row and side).
    let (rows, entries, y) = (at.nrows(), at.as_slice(), &y.as_slice()[..d]);
    let k = at.ncols();
    let (lo, hi, inv_norm) = (&lo.as_slice()[..k], &hi.as_slice()[..k], &inv_norm[..k]);
    let scale = scale.map(|s| &s.as_slice()[..k]);
    for (r, a) in entries.chunks_exact(rows).enumerate() {
        if skip[r] {
            continue;
        }
        let v: f64 = a[..d].iter().zip(y).map(|(a, y)| a * y).sum();
        let (l, h, w) = (lo[r], hi[r], inv_norm[r]);
        for (viol, upper, b) in [(l - v, false, l), (v - h, true, h)] {
            let size = scale.map_or(b.abs(), |s| s[r]);
            if viol > FEASIBILITY_TOL * (1.0 + size) && viol * w > worst_v {
                worst_v = viol * w;
                worst = Some((r, upper));
            }
        }
    }
    worst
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
        s.solve(3, &a.transpose(), &lo, &hi, &[false; 3]).unwrap();
        assert!((s.y.clone() - DVector::from_vec(vec![1.0, -1.0, 0.0])).amax() < 1e-12);
        assert_eq!(s.active.len(), 2);
    }

    /// The norm of the rows is nalgebra's, bit for bit, at every length (the blocks of
    /// eight and the rest), for values of every size.
    #[test]
    fn the_row_norm_is_nalgebras_bit_for_bit() {
        let mut seed = 0x2545_f491_4f6c_dd1d_u64;
        for len in 0..40 {
            for _ in 0..50 {
                let v = DVector::from_fn(len, |_, _| {
                    seed ^= seed << 13;
                    seed ^= seed >> 7;
                    seed ^= seed << 17;
                    let u = (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
                    u * 10f64.powi((seed % 9) as i32 - 4)
                });
                let m = DMatrix::from_column_slice(len, 1, v.as_slice());
                assert_eq!(
                    norm_as_nalgebra(v.as_slice()).to_bits(),
                    m.column(0).rows(0, len).norm().to_bits(),
                    "length {len}: {v}"
                );
            }
        }
    }

    /// Two parallel bounds that exclude each other are reported infeasible.
    #[test]
    fn contradicting_bounds_are_infeasible() {
        let a = DMatrix::from_row_slice(2, 2, &[1.0, 1.0, 2.0, 2.0]);
        let lo = DVector::from_vec(vec![1.0, -10.0]);
        let hi = DVector::from_vec(vec![2.0, 1.0]);
        let mut s = NearestFeasible::new(2);
        let at = a.transpose();
        assert_eq!(
            s.solve(2, &at, &lo, &hi, &[false; 2]),
            Err(Infeasible::Empty)
        );
    }
}
