//! The workspaces of the null-space tasks, built from the stack of tasks above them: `J_A`,
//! `N_A`, `Ṅ_A` (Eq. 17, 23), the minimal basis `Z(q)` of Eq. (41), and the implicit
//! null-space damping option. The tasks themselves are `task/null_space_velocity.rs` and
//! `task/impedance.rs`.

use nalgebra::{DMatrix, DVector};

use super::inverse::{GeneralizedInverse, InverseKind};
use super::linalg::{cholesky_in_place, cholesky_solve, gauss_solve, gemm, gemm_tr};
use super::task::TaskData;
use super::ControlError;

/// The augmented Jacobian `J_A` of the tasks above a null-space task (Eq. 17) and what is
/// built from it.
#[derive(Clone, Debug)]
pub struct StackAbove {
    /// Rows `r = Σ m_i` of the tasks above.
    pub r: usize,
    /// `J_A` (r×n).
    pub ja: DMatrix<f64>,
    /// `J̇_A` (r×n).
    pub jadot: DMatrix<f64>,
    inv: GeneralizedInverse,
    /// Orthogonal projector `N_A = I − J_A† J_A` (n×n).
    pub na: DMatrix<f64>,
    /// Its derivative `Ṅ_A = −(J_A† J̇_A N_A + (J_A† J̇_A N_A)ᵀ)` (n×n), valid at constant rank.
    pub na_dot: DMatrix<f64>,
    t1: DMatrix<f64>,
    t2: DMatrix<f64>,
    dummy_chol: DMatrix<f64>,
    v1: DVector<f64>,
    v2: DVector<f64>,
}

impl StackAbove {
    /// Buffers for `r` rows above, `n` joints.
    pub fn new(r: usize, n: usize) -> Self {
        Self {
            r,
            ja: DMatrix::zeros(r, n),
            jadot: DMatrix::zeros(r, n),
            inv: GeneralizedInverse::new(r, n),
            na: DMatrix::identity(n, n),
            na_dot: DMatrix::zeros(n, n),
            t1: DMatrix::zeros(n, n),
            t2: DMatrix::zeros(n, n),
            dummy_chol: DMatrix::identity(n, n),
            v1: DVector::zeros(n),
            v2: DVector::zeros(n),
        }
    }

    /// Stacks `J` and `J̇` of `above` into `ja`, `jadot`.
    pub(crate) fn stack(&mut self, above: &[TaskData]) {
        let mut row = 0;
        for t in above {
            let m = t.j.nrows();
            self.ja.rows_mut(row, m).copy_from(&t.j);
            self.jadot.rows_mut(row, m).copy_from(&t.jdot);
            row += m;
        }
    }

    /// `N_A` and `Ṅ_A` from the stacked Jacobians. Returns `σ_min(J_A)`.
    pub(crate) fn projector(&mut self, tol: f64) -> Result<f64, ControlError> {
        let rep = self
            .inv
            .compute(InverseKind::Pseudo, &self.ja, &self.dummy_chol, tol, None)?;
        let pinv = &self.inv.inv_proj;
        self.na.fill_with_identity();
        gemm(-1.0, pinv, &self.ja, 1.0, &mut self.na);
        // t1 = J† J̇ (n×n), t2 = t1 N.
        gemm(1.0, pinv, &self.jadot, 0.0, &mut self.t1);
        gemm(1.0, &self.t1, &self.na, 0.0, &mut self.t2);
        self.na_dot.tr_copy_from(&self.t2);
        self.na_dot += &self.t2;
        self.na_dot.neg_mut();
        Ok(rep.sigma_min)
    }

    /// `(N_A, Ṅ_A)` and two n-vector scratches, for the rows of Eq. (23)
    /// (`task/null_space_velocity.rs`).
    #[allow(clippy::type_complexity)]
    pub(crate) fn projector_and_scratch(
        &mut self,
    ) -> (
        (&DMatrix<f64>, &DMatrix<f64>),
        (&mut DVector<f64>, &mut DVector<f64>),
    ) {
        ((&self.na, &self.na_dot), (&mut self.v1, &mut self.v2))
    }
}

/// Implicit null-space damping: `q̈_c ← (I + dt N M_d⁻¹ B_d)⁻¹ q̈_c`, i.e. the damping of the
/// impedance evaluated at the predicted velocity `q̇ + dt q̈_c`. Leaves `J_i q̈_c` of every
/// task above untouched, since `J_i N = 0`.
#[derive(Clone, Debug)]
pub struct ImplicitDamping {
    a: DMatrix<f64>,
    w: DMatrix<f64>,
}

impl ImplicitDamping {
    /// Buffers for `n` joints.
    pub fn new(n: usize) -> Self {
        Self {
            a: DMatrix::zeros(n, n),
            w: DMatrix::zeros(n, n),
        }
    }

    /// Applies the correction to `qdd` (n) with projector `n_proj`, `M_d` (`None` = `M`).
    pub(crate) fn apply(
        &mut self,
        dt: f64,
        n_proj: &DMatrix<f64>,
        md: Option<&DVector<f64>>,
        bd: &DVector<f64>,
        data: &crate::dynamics::Data,
        qdd: &mut DVector<f64>,
    ) -> Result<(), ControlError> {
        let n = qdd.len();
        // w = M_d⁻¹ B_d.
        self.w.fill(0.0);
        for j in 0..n {
            self.w[(j, j)] = bd[j];
        }
        match md {
            Some(md) => {
                for j in 0..n {
                    self.w[(j, j)] /= md[j];
                }
            }
            None => crate::dynamics::solve_mass_matrix_columns(data, &mut self.w),
        }
        self.a.fill_with_identity();
        gemm(dt, n_proj, &self.w, 1.0, &mut self.a);
        gauss_solve(
            &mut self.a,
            qdd,
            "implicit damping matrix I + dt N M_d⁻¹ B_d",
        )
    }
}

/// Scratch vectors of [`MinimalBasis`]: three of n, three of n − r.
#[derive(Clone, Debug)]
struct Scratch {
    n1: DVector<f64>,
    n2: DVector<f64>,
    n3: DVector<f64>,
    r1: DVector<f64>,
    r2: DVector<f64>,
    r3: DVector<f64>,
}

impl Scratch {
    fn new(n: usize, nr: usize) -> Self {
        Self {
            n1: DVector::zeros(n),
            n2: DVector::zeros(n),
            n3: DVector::zeros(n),
            r1: DVector::zeros(nr),
            r2: DVector::zeros(nr),
            r3: DVector::zeros(nr),
        }
    }
}

/// The minimal null-space basis `Z = [−J_m⁻¹ J_r; I]` (n×(n−r), rows permuted by the pivot)
/// of the stacked Jacobian above, its derivative, and the law of Eq. (41).
#[derive(Clone, Debug)]
pub struct MinimalBasis {
    r: usize,
    nr: usize,
    piv: Vec<usize>,
    rest: Vec<usize>,
    chosen: bool,
    scratch: DMatrix<f64>,
    jm: DMatrix<f64>,
    y: DMatrix<f64>,
    ydot: DMatrix<f64>,
    /// `Z` (n×(n−r)), `J_A Z = 0`.
    pub z: DMatrix<f64>,
    /// `Ż` (n×(n−r)).
    pub zdot: DMatrix<f64>,
    mz: DMatrix<f64>,
    /// `Λ = Zᵀ M Z` factor.
    lam: DMatrix<f64>,
    /// `Ṁ = C + Cᵀ` (n×n).
    mdot: DMatrix<f64>,
    /// `B_d` (n−r).
    bd: DVector<f64>,
    /// Scratch vectors.
    s: Scratch,
    /// `v = Z# q̇` (n−r) of the last step.
    pub v: DVector<f64>,
    /// `Ż# q̇` (n−r) of the last step.
    pub zsharp_dot_qd: DVector<f64>,
}

impl MinimalBasis {
    /// Buffers for `r` rows above, `n` joints; `pivot` the fixed pivot joints (0-based) if
    /// given, `bd` the damping gain (1 value or n − r).
    pub fn new(
        r: usize,
        n: usize,
        pivot: Option<&[usize]>,
        bd: &DVector<f64>,
    ) -> Result<Self, ControlError> {
        if r == 0 || r >= n {
            return Err(ControlError::Unsupported(format!(
                "Eq. (41) needs 0 < r < n rows above (r = {r}, n = {n})"
            )));
        }
        let nr = n - r;
        let bd = match bd.len() {
            1 => DVector::from_element(nr, bd[0]),
            l if l == nr => bd.clone(),
            l => {
                return Err(ControlError::BadLength {
                    what: "Eq. (41) B_d".into(),
                    expected: nr,
                    got: l,
                })
            }
        };
        let mut s = Self {
            r,
            nr,
            piv: (0..r).collect(),
            rest: (r..n).collect(),
            chosen: false,
            scratch: DMatrix::zeros(r, n),
            jm: DMatrix::zeros(r, r),
            y: DMatrix::zeros(r, nr),
            ydot: DMatrix::zeros(r, nr),
            z: DMatrix::zeros(n, nr),
            zdot: DMatrix::zeros(n, nr),
            mz: DMatrix::zeros(n, nr),
            lam: DMatrix::zeros(nr, nr),
            mdot: DMatrix::zeros(n, n),
            bd,
            s: Scratch::new(n, nr),
            v: DVector::zeros(nr),
            zsharp_dot_qd: DVector::zeros(nr),
        };
        if let Some(p) = pivot {
            if p.len() != r {
                return Err(ControlError::BadLength {
                    what: "Eq. (41) pivot joints".into(),
                    expected: r,
                    got: p.len(),
                });
            }
            s.set_pivot(p, n)?;
        }
        Ok(s)
    }

    fn set_pivot(&mut self, p: &[usize], n: usize) -> Result<(), ControlError> {
        for (a, &j) in self.piv.iter_mut().zip(p) {
            *a = j;
        }
        let mut k = 0;
        for j in 0..n {
            if !p.contains(&j) {
                if k >= self.nr {
                    return Err(ControlError::BadParameter(
                        "Eq. (41) pivot joints repeat".into(),
                    ));
                }
                self.rest[k] = j;
                k += 1;
            }
        }
        if k != self.nr {
            return Err(ControlError::BadParameter(
                "Eq. (41) pivot joints repeat".into(),
            ));
        }
        self.chosen = true;
        Ok(())
    }

    /// Greedy column pivoting (Gram–Schmidt) on `J_A`: the `r` best-conditioned columns.
    #[allow(clippy::needless_range_loop)]
    fn choose_pivot(&mut self, ja: &DMatrix<f64>) -> Result<(), ControlError> {
        let n = ja.ncols();
        self.scratch.copy_from(ja);
        let mut used = [false; 64];
        if n > used.len() {
            return Err(ControlError::Unsupported(
                "Eq. (41) pivoting with n > 64".into(),
            ));
        }
        for k in 0..self.r {
            let mut best = (0, -1.0);
            for j in 0..n {
                if used[j] {
                    continue;
                }
                let nn = self.scratch.column(j).norm_squared();
                if nn > best.1 {
                    best = (j, nn);
                }
            }
            let (jb, nb) = best;
            if nb <= 0.0 {
                return Err(ControlError::Singular("stacked Jacobian above Eq. (41)"));
            }
            used[jb] = true;
            self.piv[k] = jb;
            let norm = nb.sqrt();
            for i in 0..self.r {
                self.scratch[(i, jb)] /= norm;
            }
            for j in 0..n {
                if used[j] {
                    continue;
                }
                let mut d = 0.0;
                for i in 0..self.r {
                    d += self.scratch[(i, jb)] * self.scratch[(i, j)];
                }
                for i in 0..self.r {
                    self.scratch[(i, j)] -= d * self.scratch[(i, jb)];
                }
            }
        }
        let mut k = 0;
        for (j, &u) in used.iter().enumerate().take(n) {
            if !u {
                self.rest[k] = j;
                k += 1;
            }
        }
        self.chosen = true;
        Ok(())
    }

    /// `Z`, `Ż`, `Λ = ZᵀMZ` (factored), `Ṁ = C + Cᵀ` from `J_A`, `J̇_A`, `data.m`, `data.c`.
    pub(crate) fn update(
        &mut self,
        ja: &DMatrix<f64>,
        jadot: &DMatrix<f64>,
        data: &crate::dynamics::Data,
    ) -> Result<(), ControlError> {
        if !self.chosen {
            self.choose_pivot(ja)?;
        }
        // Y = −J_m⁻¹ J_r.
        for (c, &j) in self.piv.iter().enumerate() {
            self.jm.column_mut(c).copy_from(&ja.column(j));
        }
        for (c, &j) in self.rest.iter().enumerate() {
            self.y.column_mut(c).copy_from(&ja.column(j));
        }
        self.y.neg_mut();
        gauss_solve(&mut self.jm, &mut self.y, "pivot block J_m of Z (Eq. 41)")?;
        // Ẏ = −J_m⁻¹ (J̇_r + J̇_m Y).
        for (c, &j) in self.rest.iter().enumerate() {
            self.ydot.column_mut(c).copy_from(&jadot.column(j));
        }
        for (c, &j) in self.piv.iter().enumerate() {
            for k in 0..self.nr {
                let ycj = self.y[(c, k)];
                for i in 0..self.r {
                    self.ydot[(i, k)] += jadot[(i, j)] * ycj;
                }
            }
        }
        self.ydot.neg_mut();
        for (c, &j) in self.piv.iter().enumerate() {
            self.jm.column_mut(c).copy_from(&ja.column(j));
        }
        gauss_solve(
            &mut self.jm,
            &mut self.ydot,
            "pivot block J_m of Z (Eq. 41)",
        )?;
        self.z.fill(0.0);
        self.zdot.fill(0.0);
        for (row, &j) in self.piv.iter().enumerate() {
            self.z.row_mut(j).copy_from(&self.y.row(row));
            self.zdot.row_mut(j).copy_from(&self.ydot.row(row));
        }
        for (k, &j) in self.rest.iter().enumerate() {
            self.z[(j, k)] = 1.0;
        }
        gemm(1.0, &data.m, &self.z, 0.0, &mut self.mz);
        gemm_tr(1.0, &self.z, &self.mz, 0.0, &mut self.lam);
        cholesky_in_place(&mut self.lam)?;
        self.mdot.copy_from(&data.c);
        self.mdot.tr_copy_from(&data.c);
        self.mdot += &data.c;
        Ok(())
    }

    /// `out = Z# y = Λ⁻¹ (MZ)ᵀ y` (n−r).
    fn zsharp(&self, y: &DVector<f64>, out: &mut DVector<f64>) {
        out.gemv_tr(1.0, &self.mz, y, 0.0);
        cholesky_solve(&self.lam, out);
    }

    /// `out = Ż# y = Λ⁻¹ [Żᵀ M u + Zᵀ Ṁ u − (MZ)ᵀ Ż w]`, `w = Z# y`, `u = y − Z w`.
    fn zsharp_dot(&mut self, y: &DVector<f64>, m: &DMatrix<f64>, out: &mut DVector<f64>) {
        let mut w = std::mem::take(&mut self.s.r3);
        self.zsharp(y, &mut w);
        self.s.n1.copy_from(y);
        self.s.n1.gemv(-1.0, &self.z, &w, 1.0);
        self.s.n2.gemv(1.0, m, &self.s.n1, 0.0);
        self.s.n3.gemv(1.0, &self.mdot, &self.s.n1, 0.0);
        out.gemv_tr(1.0, &self.zdot, &self.s.n2, 0.0);
        out.gemv_tr(1.0, &self.z, &self.s.n3, 1.0);
        self.s.n1.gemv(1.0, &self.zdot, &w, 0.0);
        out.gemv_tr(-1.0, &self.mz, &self.s.n1, 1.0);
        cholesky_solve(&self.lam, out);
        self.s.r3 = w;
    }

    /// Eq. (41): adds `Z (ẍ_2c − Ż# q̇)` to `qdd`, with
    /// `ẍ_2c = v̇_d + Λ⁻¹ (B_d ṽ + Zᵀ K_d q̃)`, `v_d = Z# q̇_d`, `v̇_d = Z# q̈_d + Ż# q̇_d`.
    /// Fills `task.error = q̃` and `task.command = ẍ_2c` padded with zeros to n.
    pub(crate) fn command(
        &mut self,
        task: &mut TaskData,
        kd: &DVector<f64>,
        q: &DVector<f64>,
        qd: &DVector<f64>,
        m: &DMatrix<f64>,
        qdd: &mut DVector<f64>,
    ) {
        let mut zdq = std::mem::take(&mut self.zsharp_dot_qd);
        self.zsharp_dot(qd, m, &mut zdq);
        self.zsharp_dot_qd = zdq;
        let mut v = std::mem::take(&mut self.v);
        self.zsharp(qd, &mut v);
        self.v = v;
        // r1 = v̇_d = Z# q̈_d + Ż# q̇_d.
        let mut r1 = std::mem::take(&mut self.s.r1);
        let mut r2 = std::mem::take(&mut self.s.r2);
        self.zsharp_dot(&task.reference.v, m, &mut r1);
        self.zsharp(&task.reference.a, &mut r2);
        r1 += &r2;
        // r2 = ṽ = Z# q̇_d − v.
        self.zsharp(&task.reference.v, &mut r2);
        r2 -= &self.v;
        for i in 0..self.nr {
            r2[i] *= self.bd[i];
        }
        // n1 = K_d q̃; r2 += Zᵀ K_d q̃; r2 ← Λ⁻¹ r2.
        for i in 0..q.len() {
            task.error[i] = task.reference.x[i] - q[i];
            self.s.n1[i] = kd[i] * task.error[i];
        }
        r2.gemv_tr(1.0, &self.z, &self.s.n1, 1.0);
        cholesky_solve(&self.lam, &mut r2);
        r1 += &r2;
        task.command.fill(0.0);
        task.command.rows_mut(0, self.nr).copy_from(&r1);
        r1 -= &self.zsharp_dot_qd;
        task.qdd.gemv(1.0, &self.z, &r1, 0.0);
        *qdd += &task.qdd;
        self.s.r1 = r1;
        self.s.r2 = r2;
    }

    /// `Z# y` for tests and reports (allocates the output).
    pub fn apply_zsharp(&self, y: &DVector<f64>) -> DVector<f64> {
        let mut out = DVector::zeros(self.nr);
        self.zsharp(y, &mut out);
        out
    }
}
