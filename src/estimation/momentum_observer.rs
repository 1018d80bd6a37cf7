//! The generalized-momentum residual observer (De Luca & Mattone 2003, De Luca et al. 2006),
//! with the sign of Eq. (11): `M q̈ + C q̇ + g + τ_ext = τ`.
//!
//! With `p = M q̇` and `Ṁ = C + Cᵀ` (Christoffel form), Eq. (11) gives
//! `ṗ = τ + Cᵀ q̇ − g − τ_ext`. The residual
//!
//! ```text
//! r(t) = K_O ( ∫₀ᵗ (τ + Cᵀ q̇ − g − r) ds − (p(t) − p(0)) )
//! ```
//!
//! then obeys `ṙ = K_O (τ_ext − r)`: each `r_i` is `τ_ext,i` through a first-order low-pass
//! with time constant `1/K_O,i`. (De Luca writes `τ_ext` on the torque side, `+τ_k`, and gets
//! `+r` inside the integral; with Eq. (11)'s sign the residual enters with `−r`.)
//!
//! Discrete update over a step `[t_{k−1}, t_k]` of length `dt`: the applied `τ` is held
//! constant over the step (zero-order hold, so its integral is exact), `β = Cᵀ q̇ − g` is
//! integrated by the trapezoidal rule and `r` by the trapezoidal (Tustin) rule, solved
//! explicitly for the diagonal `K_O`:
//!
//! ```text
//! σ' = σ + dt (τ + ½(β_{k−1} + β_k) − ½ r_{k−1})
//! r_k = K_O (σ' − (p_k − p_0)) / (1 + ½ K_O dt),     σ = σ' − ½ dt r_k
//! ```
//!
//! so `r_k = ((1 − ½K_O dt) r_{k−1} + K_O dt τ̄_ext)/(1 + ½K_O dt)`, `τ̄_ext` the step average
//! of `τ_ext` up to the O(dt²) error of the trapezoid on `β`: stable for every `K_O dt > 0`,
//! and the discrete pole `(1 − ½K_O dt)/(1 + ½K_O dt)` matches `e^{−K_O dt}` to O((K_O dt)³).
//!
//! **Joint losses.** A model whose joints have URDF `<dynamics damping friction>` loses
//! `τ_loss` in the joints besides Eq. (11) (the engine applies them, `sim/joint_losses.rs`):
//! `M q̈ + C q̇ + g + τ_loss + τ_ext = τ`, so the observer integrates `τ − τ̄_loss` instead of
//! `τ`, with `τ̄_loss` the step average of the engine's law on the measured motion, per joint:
//!
//! - damping `d`: `d (q_k − q_{k−1})/dt`, the exact average of `d q̇` over the step whatever
//!   the velocity's course within it;
//! - Coulomb friction `f_c`: `f_c sign(q̇)` when the joint slides through the step (`q̇` of the
//!   same sign at both ends, each beyond [`STICK_VELOCITY`]); otherwise the joint sticks or
//!   reverses within the step and its friction is whatever the rest of the torque needs,
//!   within `±f_c`: the step's unexplained torque `τ + β̄ − (p_k − p_{k−1})/dt − damping`
//!   clamped to `[−f_c, f_c]`. An external torque on a sticking joint smaller than what its
//!   friction can hold is not observable (it moves nothing) and is not reported.
//!
//! Without `<dynamics>` the update is the one above, bit for bit.

use nalgebra::DVector;
use serde::Deserialize;

use super::ObserverError;
use crate::dynamics::{coriolis_matrix, crba, gravity_torque, Data};
use crate::gain::{Gain, GainSign};
use crate::model::RobotModel;
use crate::trajectory::error::{finite_list, ConfigError};

/// The speed (rad/s or m/s) at or below which the observer takes a joint with Coulomb
/// friction as sticking (module docs): above the engine's creep of a held joint (its friction
/// row's softness, ≈ 1e-8 rad/s, `docs/engine.md`), below any commanded motion.
pub const STICK_VELOCITY: f64 = 1e-6;

/// Configuration: `[observer] gain = 50.0` (or one per joint), in 1/s.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObserverConfig {
    /// `K_O` (diagonal, > 0, 1/s): the bandwidth of the estimate.
    pub gain: Gain,
}

/// The momentum observer: state, gain and preallocated workspace (its own [`Data`]).
#[derive(Clone, Debug)]
pub struct MomentumObserver {
    /// `K_O` (n).
    gain: DVector<f64>,
    /// `p(0) = M(q_0) q̇_0` (n).
    p0: DVector<f64>,
    /// `p = M q̇` at the last update (n).
    p: DVector<f64>,
    /// `σ = ∫ (τ + Cᵀ q̇ − g − r)` (n).
    sigma: DVector<f64>,
    /// `β = Cᵀ q̇ − g` at the last update (n).
    beta: DVector<f64>,
    /// `β` at the new sample (n).
    beta_new: DVector<f64>,
    /// The residual `r ≈ τ_ext` (n).
    r: DVector<f64>,
    /// The joints' URDF damping `d` and Coulomb friction `f_c` (n each).
    damping: DVector<f64>,
    friction: DVector<f64>,
    /// `q`, `q̇` and `p` at the last update (n each).
    q_prev: DVector<f64>,
    qd_prev: DVector<f64>,
    p_prev: DVector<f64>,
    data: Data,
}

impl ObserverConfig {
    /// Validates and builds an observer started at `(q0, q̇0)` with `r = 0`.
    pub fn build(
        &self,
        field: &str,
        model: &RobotModel,
        q0: &DVector<f64>,
        qd0: &DVector<f64>,
    ) -> Result<MomentumObserver, ConfigError> {
        let n = model.nv();
        let gain = self
            .gain
            .diagonal_at(&format!("{field}.gain"), n, GainSign::Positive)?;
        finite_list(&format!("{field}.q0"), q0.as_slice(), n)?;
        finite_list(&format!("{field}.qd0"), qd0.as_slice(), n)?;
        let mut obs = MomentumObserver::new(model, gain);
        obs.reset(model, q0, qd0)
            .map_err(|source| ConfigError::Observer {
                field: field.to_string(),
                source,
            })?;
        Ok(obs)
    }
}

fn check(what: &'static str, v: &DVector<f64>, n: usize) -> Result<(), ObserverError> {
    if v.len() != n {
        return Err(ObserverError::Length {
            what,
            expected: n,
            got: v.len(),
        });
    }
    if !v.iter().all(|x| x.is_finite()) {
        return Err(ObserverError::NotFinite { what });
    }
    Ok(())
}

impl MomentumObserver {
    /// An observer with gain `K_O = diag(gain)` (n entries, > 0; not checked here — use
    /// [`ObserverConfig::build`] for validation). Call [`reset`](Self::reset) before use.
    pub fn new(model: &RobotModel, gain: DVector<f64>) -> Self {
        let n = model.nv();
        let z = DVector::zeros(n);
        let of = |f: fn(&crate::model::JointDynamics) -> f64| {
            DVector::from_iterator(n, model.joints.iter().map(|j| f(&j.dynamics)))
        };
        Self {
            gain,
            p0: z.clone(),
            p: z.clone(),
            sigma: z.clone(),
            beta: z.clone(),
            beta_new: z.clone(),
            damping: of(|d| d.damping),
            friction: of(|d| d.friction),
            q_prev: z.clone(),
            qd_prev: z.clone(),
            p_prev: z.clone(),
            r: z,
            data: Data::new(model),
        }
    }

    /// Restarts at `(q0, q̇0)`: `p(0) = M q̇0`, `σ = 0`, `r = 0`.
    pub fn reset(
        &mut self,
        model: &RobotModel,
        q0: &DVector<f64>,
        qd0: &DVector<f64>,
    ) -> Result<(), ObserverError> {
        let n = model.nv();
        check("q", q0, n)?;
        check("qd", qd0, n)?;
        if self.gain.len() != n || self.data.nv() != n {
            return Err(ObserverError::Length {
                what: "gain",
                expected: n,
                got: self.gain.len(),
            });
        }
        momentum_and_beta(model, &mut self.data, q0, qd0, &mut self.p0, &mut self.beta);
        self.p.copy_from(&self.p0);
        self.q_prev.copy_from(q0);
        self.qd_prev.copy_from(qd0);
        self.sigma.fill(0.0);
        self.r.fill(0.0);
        Ok(())
    }

    /// One step: `q`, `q̇` sampled now, `tau` the joint torque over the step that ends now
    /// (zero-order hold; a scene run gives the commanded one, so the actuators' clamp and
    /// delay enter the residual as external torque), `dt` the step length. Returns `r ≈ τ_ext` (n, Eq. (11) sign).
    /// Allocation-free.
    pub fn update(
        &mut self,
        model: &RobotModel,
        q: &DVector<f64>,
        qd: &DVector<f64>,
        tau: &DVector<f64>,
        dt: f64,
    ) -> Result<&DVector<f64>, ObserverError> {
        let n = model.nv();
        if self.gain.len() != n || self.data.nv() != n {
            return Err(ObserverError::Length {
                what: "the observer's state (built for another model)",
                expected: n,
                got: self.gain.len(),
            });
        }
        check("q", q, n)?;
        check("qd", qd, n)?;
        check("tau", tau, n)?;
        if !(dt > 0.0 && dt.is_finite()) {
            return Err(ObserverError::BadStep { dt });
        }
        self.p_prev.copy_from(&self.p);
        momentum_and_beta(
            model,
            &mut self.data,
            q,
            qd,
            &mut self.p,
            &mut self.beta_new,
        );
        for i in 0..n {
            let k = self.gain[i];
            let tau = tau[i] - self.loss(i, q, qd, tau[i], dt);
            let s = self.sigma[i]
                + dt * (tau + 0.5 * (self.beta[i] + self.beta_new[i]) - 0.5 * self.r[i]);
            let r = k * (s - (self.p[i] - self.p0[i])) / (1.0 + 0.5 * k * dt);
            self.sigma[i] = s - 0.5 * dt * r;
            self.r[i] = r;
        }
        self.beta.copy_from(&self.beta_new);
        self.q_prev.copy_from(q);
        self.qd_prev.copy_from(qd);
        Ok(&self.r)
    }

    /// `τ̄_loss` of joint `i` over the step that ends at `(q, q̇)` under `tau_i` (module docs);
    /// exactly 0 for a joint without `<dynamics>`. Reads `p`, `β` of both ends.
    fn loss(&self, i: usize, q: &DVector<f64>, qd: &DVector<f64>, tau_i: f64, dt: f64) -> f64 {
        let (d, fc) = (self.damping[i], self.friction[i]);
        if d == 0.0 && fc == 0.0 {
            return 0.0;
        }
        let damping = d * (q[i] - self.q_prev[i]) / dt;
        let (v0, v1) = (self.qd_prev[i], qd[i]);
        if fc == 0.0 {
            damping
        } else if v0 * v1 > 0.0 && v0.abs() > STICK_VELOCITY && v1.abs() > STICK_VELOCITY {
            damping + fc * v1.signum()
        } else {
            let unexplained = tau_i + 0.5 * (self.beta[i] + self.beta_new[i])
                - (self.p[i] - self.p_prev[i]) / dt
                - damping;
            damping + unexplained.clamp(-fc, fc)
        }
    }

    /// The current estimate `r ≈ τ_ext` (n).
    pub fn residual(&self) -> &DVector<f64> {
        &self.r
    }

    /// `K_O` (n).
    pub fn gain(&self) -> &DVector<f64> {
        &self.gain
    }
}

/// `p = M(q) q̇` and `β = C(q, q̇)ᵀ q̇ − g(q)`.
fn momentum_and_beta(
    model: &RobotModel,
    data: &mut Data,
    q: &DVector<f64>,
    qd: &DVector<f64>,
    p: &mut DVector<f64>,
    beta: &mut DVector<f64>,
) {
    crba(model, data, q);
    data.m.mul_to(qd, p);
    coriolis_matrix(model, data, q, qd);
    data.c.tr_mul_to(qd, beta);
    gravity_torque(model, data, q);
    *beta -= &data.g;
}
