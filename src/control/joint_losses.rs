//! Compensation of the joints' losses — the URDF `<dynamics damping friction>` the engine
//! applies (`sim/joint_losses.rs`) — as a torque added to `τ` outside the hierarchy, like
//! `n(q, q̇)`: the paper's `q̈_c` is untouched, and `τ = M q̈_c + n + τ_loss (+ τ_msr)`.
//!
//! Per joint `k` with damping `d`, Coulomb friction `f_c`, inertia `I = 1/(M⁻¹)_kk` (the
//! joint's with the others free, as the engine's damping diagonal takes it) and a control
//! period `Δt` of `n` engine substeps `h`, `τ_loss,k = F − I q̈_c,k` where `F` is the constant
//! force under which the engine's own substeps take the joint alone from `v₀ = q̇_k` to the
//! commanded `v₁ = q̇_k + Δt q̈_c,k` in one period:
//!
//! - **damping only**: in closed form, `F = d v₀ + (I + c) q̈_c`, `c = `[`damping_diagonal`]`(I,
//!   d, Δt)`: the engine's substep is the exact exponential (`sim/joint_losses.rs`), so a
//!   constant `F` ends the period at `e^(−X) v₀ + (1 − e^(−X)) F/d`, `X = Δt d/I`, whatever
//!   `n`; `τ_loss = d q̇ + c q̈_c` (`c ≈ d Δt/2` for small `X`: the damping of the period's mean
//!   velocity);
//! - **with friction**: the engine's friction is a velocity row per substep whose impulse is
//!   bounded by `f_c h` (the joint sticks when the rest of its force cannot move it, and slides
//!   against `f_c` otherwise), so the period's end velocity is a piecewise-linear,
//!   non-decreasing function of `F` (each substep `u = v + h (F − d v)/(I + c_h)`, then
//!   `v⁺ = 0` if `|u| ≤ h f_c/(I + c_h)`, else `u ∓ h f_c/(I + c_h)`); `F` is its root, by
//!   bisection in `[F₀ − f_c, F₀ + f_c]` (`F₀` the damping-only force). Away from `q̇ = 0` this
//!   is `F₀ + f_c sign(q̇)`; a joint commanded to stay at rest gets nothing (its friction holds
//!   it); a command that crosses `q̇ = 0` within the period gets the force that crosses in the
//!   engine too: the engine's own stick/slip rule is the model.
//!
//! The model is one joint at a time. On a chain the friction rows are coupled through `M⁻¹`,
//! but when every joint the compensation drives slides against its full `f_c` the engine's
//! coupled friction problem is linear and its solution cancels `f_c sign(q̇)` joint by joint,
//! and a joint commanded to stay at rest gets no friction torque to hold: the per-joint force
//! is then the coupled problem's solution too, provided the engine solves that problem
//! (Rapier's one sweep per pass did not, vendor patch 0006; `docs/controller.md`, joint losses).
//! Without a control period (a controller from
//! [`Controller::new`](super::Controller::new)) it is the continuous-time
//! `d q̇ + f_c sign(q̇)`. The compensation is on whenever the model has a joint with
//! `<dynamics>` and `compensate_joint_losses` is true (the default).

use nalgebra::DVector;

use super::limits::ControlPeriod;
use crate::dynamics::Data;
use crate::model::RobotModel;
use crate::sim::{damping_diagonal, inverse_diagonal};

/// The losses of the model's joints the controller compensates (n each).
#[derive(Clone, Debug)]
pub(crate) struct LossesModel {
    /// Viscous damping `d` per joint (N·m·s/rad).
    pub damping: DVector<f64>,
    /// Coulomb friction `f_c` per joint (N·m).
    pub friction: DVector<f64>,
}

impl LossesModel {
    /// The model's joint dynamics, or `None` when no joint has any.
    pub fn new(model: &RobotModel) -> Option<Self> {
        if model.joints.iter().all(|j| j.dynamics.is_none()) {
            return None;
        }
        let of = |f: fn(&crate::model::JointDynamics) -> f64| {
            DVector::from_iterator(model.nv(), model.joints.iter().map(|j| f(&j.dynamics)))
        };
        Some(Self {
            damping: of(|d| d.damping),
            friction: of(|d| d.friction),
        })
    }
}

/// The buffers of the compensation (n each).
#[derive(Clone, Debug)]
pub(crate) struct LossesData {
    /// `τ_loss` of the last step.
    pub tau: DVector<f64>,
    /// `L⁻¹ e_k` while computing `(M⁻¹)_kk`.
    column: DVector<f64>,
}

impl LossesData {
    /// Buffers for `n` joints.
    pub fn new(n: usize) -> Self {
        Self {
            tau: DVector::zeros(n),
            column: DVector::zeros(n),
        }
    }
}

/// `τ_loss` (module docs) at `q̇ = qd`, `q̈_c = qdd` into `ld.tau`, for a control period
/// `period` (`None`: `D q̇ + F_c sign q̇`). Reads the Cholesky factor of `M` in `data`.
/// Allocates nothing.
pub(crate) fn loss_torque(
    lm: &LossesModel,
    ld: &mut LossesData,
    data: &Data,
    qd: &DVector<f64>,
    qdd: &DVector<f64>,
    period: Option<ControlPeriod>,
) {
    for (k, (&v0, &a)) in qd.iter().zip(qdd.iter()).enumerate() {
        let joint = Joint {
            damping: lm.damping[k],
            friction: lm.friction[k],
            inertia: 0.0,
        };
        ld.tau[k] = match period {
            _ if joint.damping == 0.0 && joint.friction == 0.0 => 0.0,
            None => joint.damping * v0 + joint.friction * sign(v0),
            Some(p) => {
                let inertia = 1.0 / inverse_diagonal(&data.m_chol, k, &mut ld.column);
                let joint = Joint { inertia, ..joint };
                joint.period_force(v0, a, p) - inertia * a
            }
        };
    }
}

/// Bisection steps of the friction force: the bracket `2 f_c` halved to below round-off.
const FRICTION_BISECTIONS: usize = 64;

/// One joint as the engine integrates it alone.
#[derive(Clone, Copy, Debug)]
struct Joint {
    damping: f64,
    friction: f64,
    inertia: f64,
}

impl Joint {
    /// The constant force `F` under which the engine takes the joint from `v0` to
    /// `v0 + Δt a` in the period `p` (module docs).
    fn period_force(&self, v0: f64, a: f64, p: ControlPeriod) -> f64 {
        let (d, i) = (self.damping, self.inertia);
        let f0 = d * v0 + (i + damping_diagonal(i, d, p.dt)) * a;
        if self.friction == 0.0 {
            return f0;
        }
        let v1 = v0 + p.dt * a;
        let h = p.dt / p.substeps as f64;
        let m = self.inertia + damping_diagonal(self.inertia, self.damping, h);
        let (mut lo, mut hi) = (f0 - self.friction, f0 + self.friction);
        for _ in 0..FRICTION_BISECTIONS {
            let mid = 0.5 * (lo + hi);
            let end = self.period_end(v0, mid, (h, m, p.substeps));
            if end == v1 || mid == lo || mid == hi {
                return mid;
            }
            if end < v1 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    }

    /// The engine's velocity at the period's end from `v0` under the constant force `f`:
    /// `substeps` substeps of length `h`, each the implicit damping with the diagonal
    /// `m = I + c_h`, then the friction row.
    fn period_end(&self, v0: f64, f: f64, (h, m, substeps): (f64, f64, usize)) -> f64 {
        let stop = h * self.friction / m;
        let mut v = v0;
        for _ in 0..substeps {
            let u = v + h * (f - self.damping * v) / m;
            v = if u.abs() <= stop {
                0.0
            } else {
                u - stop * u.signum()
            };
        }
        v
    }
}

/// `sign(x)`, 0 at 0.
fn sign(x: f64) -> f64 {
    if x == 0.0 {
        0.0
    } else {
        x.signum()
    }
}

/// `b += D q̇ + F_c sign(q̇)`: `τ_loss` at `q̈_c = 0`, the part the bounded solve's torque
/// rows count in their offset `b` (`bounded.rs`; the rest, `c q̈_c` and the friction's change
/// near `q̇ = 0`, is not bounded there). Allocates nothing.
pub(crate) fn add_rest_losses(lm: &LossesModel, qd: &DVector<f64>, b: &mut DVector<f64>) {
    for (((b, &v), &d), &fc) in b
        .iter_mut()
        .zip(qd.iter())
        .zip(lm.damping.iter())
        .zip(lm.friction.iter())
    {
        *b += d * v + fc * sign(v);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn period() -> ControlPeriod {
        ControlPeriod::new(1e-3, 4).unwrap()
    }

    #[test]
    fn the_period_force_brings_the_engine_joint_to_the_commanded_velocity() {
        let p = period();
        for (d, fc) in [(0.0, 1.0), (10.0, 1.0), (2.0, 0.0)] {
            let joint = Joint {
                damping: d,
                friction: fc,
                inertia: 0.05,
            };
            // Sliding, from rest, to rest, crossing zero both ways.
            for (v0, a) in [
                (0.3, 2.0),
                (0.0, 1.0),
                (1e-4, -0.1),
                (2e-4, -0.5),
                (-1e-4, 0.4),
            ] {
                let f = joint.period_force(v0, a, p);
                let h = p.dt / 4.0;
                let m = 0.05 + damping_diagonal(0.05, d, h);
                let end = joint.period_end(v0, f, (h, m, 4));
                assert!(
                    (end - (v0 + p.dt * a)).abs() < 1e-12,
                    "{d} {fc} {v0} {a}: {end}"
                );
            }
        }
    }

    #[test]
    fn a_sliding_joint_gets_its_friction_and_a_resting_one_nothing() {
        let p = period();
        let joint = Joint {
            damping: 0.0,
            friction: 1.5,
            inertia: 0.05,
        };
        let f = joint.period_force(0.3, 2.0, p);
        assert!((f - (0.05 * 2.0 + 1.5)).abs() < 1e-12, "{f}");
        assert_eq!(joint.period_force(0.0, 0.0, p), 0.0);
    }
}
