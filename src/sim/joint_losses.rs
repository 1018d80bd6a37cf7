//! The URDF `<dynamics damping friction>` of the joints in the engine, inside Rapier's
//! multibody solver rather than as explicit torques:
//!
//! - **viscous damping** `−d q̇` is Rapier's per-DoF implicit damping (`Multibody::damping`):
//!   each substep of length `h` solves `(M + c) (q̇⁺ − q̇) = h (f − d q̇)` with `c` added to
//!   the DoF's diagonal. Rapier's own `c = h d` is backward Euler; here each damped joint gets
//!   [`damping_diagonal`]`(I, d, h)` instead (the difference `c − h d` goes into the DoF's
//!   armature), with `I = 1/(M⁻¹)_kk` its inertia with the other joints free at the step's
//!   start: the substep is then the exact solution `q̇⁺ = e^(−x) q̇ + (1 − e^(−x)) f/d`,
//!   `x = h d/I`, for a joint alone under a constant force `f` (and for any one damped joint of
//!   a chain), stable for every `x` (`c ≥ 0`);
//! - **Coulomb friction** `f_c` is Rapier's per-DoF dry friction (`Multibody::frictions`,
//!   MuJoCo's `frictionloss`): a velocity constraint `q̇⁺ = 0` whose impulse is bounded by
//!   `f_c h`, so a joint sticks while the rest of its generalized force is below `f_c` and
//!   slides against exactly `f_c` above it.

use nalgebra::{DMatrix, DVector};
use rapier3d_f64::prelude::{Multibody, MultibodyJointHandle, PhysicsWorld};

use super::{EngineConfig, SimError};
use crate::dynamics::{crba, factor_mass_matrix, Data};
use crate::model::RobotModel;

/// `x = h d/I` below which [`damping_diagonal`] uses its series (`x/(1 − e^(−x)) − 1` cancels).
pub const DAMPING_SERIES_BELOW: f64 = 1e-4;

/// The diagonal `c` (N·m·s²/rad or kg) a joint of inertia `inertia` and damping `damping`
/// adds to the multibody's mass matrix for a substep of length `h`, so that Rapier's
/// implicit step `(I + c) (q̇⁺ − q̇) = h (f − d q̇)` is the exact
/// `q̇⁺ = e^(−x) q̇ + (1 − e^(−x)) f/d`, `x = h d/I`: `c = I (x/(1 − e^(−x)) − 1)`
/// (≈ `h d/2` for small `x`, ≈ `h d − I` for large; backward Euler's is `h d`).
///
/// ```
/// use nullspace::sim::damping_diagonal;
/// let (i, d, h) = (1.3e-4, 2.0, 2.5e-4);
/// let c = damping_diagonal(i, d, h);
/// let (qd, f) = (1.0, 0.01);
/// let next = qd + h * (f - d * qd) / (i + c);
/// let x: f64 = h * d / i;
/// let exact = (-x).exp() * qd + (1.0 - (-x).exp()) * f / d;
/// assert!((next - exact).abs() < 1e-12);
/// assert_eq!(damping_diagonal(i, 0.0, h), 0.0);
/// ```
pub fn damping_diagonal(inertia: f64, damping: f64, h: f64) -> f64 {
    let x = h * damping / inertia;
    if x < DAMPING_SERIES_BELOW {
        // x/(1 − e^(−x)) = 1 + x/2 + x²/12 − x⁴/720 + …
        inertia * x * (0.5 + x / 12.0)
    } else {
        inertia * (x / -(-x).exp_m1() - 1.0)
    }
}

/// Which joints lose energy in the engine and the workspace to keep their damping exact.
pub(super) struct JointLosses {
    /// The joints with damping (model order).
    damped: Vec<usize>,
    /// The substep length `h = dt / substeps` (s).
    h: f64,
    /// `L⁻¹ e_k` (n; `M = L Lᵀ`).
    column: DVector<f64>,
}

impl JointLosses {
    /// [`JointLosses::new`] on the multibody of `mb_handle` in `world`, for the substep of
    /// `config`.
    pub(super) fn in_world(
        world: &mut PhysicsWorld,
        mb_handle: MultibodyJointHandle,
        model: &RobotModel,
        dof: &[usize],
        config: &EngineConfig,
    ) -> Result<Self, SimError> {
        let (mb, _) = world
            .multibody_joints
            .get_mut(mb_handle)
            .ok_or_else(|| SimError::Model("multibody missing".into()))?;
        let h = config.dt / config.substeps as f64;
        Ok(Self::new(model, mb, dof, h))
    }

    /// Sets the multibody's per-DoF damping and dry friction from the model's joints
    /// (`dof[k]`: joint `k`'s generalized coordinate) and armature to zero.
    pub(super) fn new(model: &RobotModel, mb: &mut Multibody, dof: &[usize], h: f64) -> Self {
        mb.damping_mut().fill(0.0);
        mb.armature_mut().fill(0.0);
        mb.frictions_mut().fill(0.0);
        for (joint, &i) in model.joints.iter().zip(dof) {
            mb.damping_mut()[i] = joint.dynamics.damping;
            mb.frictions_mut()[i] = joint.dynamics.friction;
        }
        let damped = (0..model.nv())
            .filter(|&k| model.joints[k].dynamics.damping > 0.0)
            .collect();
        Self {
            damped,
            h,
            column: DVector::zeros(model.nv()),
        }
    }

    /// Whether any joint has damping (then [`JointLosses::update`] has work at each step).
    pub(super) fn any_damped(&self) -> bool {
        !self.damped.is_empty()
    }

    /// Every damped joint's [`damping_diagonal`] at `q` (the step's start), as the armature
    /// `c − h d` of its DoF; nothing without damped joints.
    pub(super) fn update(
        &mut self,
        model: &RobotModel,
        data: &mut Data,
        q: &DVector<f64>,
        mb: &mut Multibody,
        dof: &[usize],
    ) -> Result<(), SimError> {
        if self.damped.is_empty() {
            return Ok(());
        }
        crba(model, data, q);
        factor_mass_matrix(data).map_err(|_| SimError::Engine("M(q) not positive definite"))?;
        for &k in &self.damped {
            let inertia = 1.0 / inverse_diagonal(&data.m_chol, k, &mut self.column);
            let d = model.joints[k].dynamics.damping;
            mb.armature_mut()[dof[k]] = damping_diagonal(inertia, d, self.h) - self.h * d;
        }
        Ok(())
    }
}

/// `(M⁻¹)_kk = ‖L⁻¹ e_k‖²` from the Cholesky factor `l` (`M = L Lᵀ`, lower): a forward
/// substitution from row `k` (`L⁻¹ e_k` is zero above it) into `y`. The joint inertia the
/// engine's damping sees is its inverse (also the controller's, `control::joint_losses`).
pub(crate) fn inverse_diagonal(l: &DMatrix<f64>, k: usize, y: &mut DVector<f64>) -> f64 {
    y[k] = 1.0 / l[(k, k)];
    let mut sum = y[k] * y[k];
    for i in (k + 1)..l.nrows() {
        let mut s = 0.0;
        for j in k..i {
            s -= l[(i, j)] * y[j];
        }
        y[i] = s / l[(i, i)];
        sum += y[i] * y[i];
    }
    sum
}
