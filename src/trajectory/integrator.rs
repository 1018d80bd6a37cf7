//! Integrators of the CLIK state: `q̇ = v`, `v̇ = a(t, q, v)`, one step at a time, with `a`
//! the CLIK law ([`super::Clik`]). Every integrator leaves the law at the new state to its
//! caller (it is `q̈_d`, needed whatever the method); what differs is how many evaluations a
//! step takes besides that one.

use nalgebra::DVector;
use serde::Deserialize;

use super::error::ClikError;

/// How the CLIK state is integrated over one step.
///
/// ```toml
/// integrator = "abm4"   # default; or "rk4", "semi_implicit_euler"
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Integrator {
    /// Adams–Bashforth–Moulton of order 4 in PECE mode: the 4-step Adams–Bashforth formula
    /// predicts, the law is evaluated at the prediction, the 3-step Adams–Moulton formula
    /// (order 4) corrects: 1 evaluation per step (+1 for `q̈_d`). The formulas need the last
    /// three steps' `q̇`, `q̈` at the same step size, on a smooth stretch of the law: the
    /// first three steps, the three after any change of the step (beyond
    /// [`STEP_TOLERANCE`]), and a step over a break of the desired values
    /// ([`super::TimeLaw::breaks_in`]) with the three after it are RK4 steps.
    #[default]
    Abm4,
    /// Classical Runge–Kutta 4 on `(q_d, q̇_d)`: 3 evaluations per step (+1 for `q̈_d`; the
    /// first stage is `q̈_d` of the step's start).
    Rk4,
    /// `q̇_d += dt q̈_d; q_d += dt q̇_d`: no evaluation besides `q̈_d`.
    SemiImplicitEuler,
}

/// Relative difference up to which two steps count as the same step for the Adams formulas.
/// The runner's steps `t_k − t_(k−1)` with `t_k = k dt` differ from `dt` by the rounding of
/// `t_k`: at most 4e-12 relative for dt = 1 ms over a 25 s run. Treating steps a relative
/// `δ` apart as equal costs about `δ · dt² · |ȧ|` per step in `q̇_d` (1e-13 rad/s for
/// δ = 1e-9, dt = 1 ms and a jerk of 100 rad/s³); a real change of the step restarts the
/// history.
pub const STEP_TOLERANCE: f64 = 1e-9;

/// The acceleration law `a(t, q, v)` into `out` (n), as the integrators call it.
pub(super) trait AccelerationLaw {
    fn eval(
        &mut self,
        t: f64,
        q: &DVector<f64>,
        v: &DVector<f64>,
        out: &mut DVector<f64>,
    ) -> Result<(), ClikError>;
}

/// One step to take: from `t` over `dt`, the state `(q, v)` advanced in place, `a` the law at
/// `(t, q, v)` (n each).
pub(super) struct Step<'a> {
    pub(super) t: f64,
    pub(super) dt: f64,
    pub(super) q: &'a mut DVector<f64>,
    pub(super) v: &'a mut DVector<f64>,
    pub(super) a: &'a DVector<f64>,
}

/// An integrator with its preallocated buffers (n each).
#[derive(Clone, Debug)]
pub(super) struct Integration {
    kind: Integrator,
    rk4: Rk4Stages,
    adams: AdamsHistory,
}

/// RK4 stage buffers (n each); `q` is the stage's configuration, `k*` the stages' `q̈`, `v*`
/// their `q̇` (stage 1's are the step's own). The Adams step reuses `q`, `v2`, `k2` for its prediction.
#[derive(Clone, Debug)]
struct Rk4Stages {
    q: DVector<f64>,
    k1: DVector<f64>,
    k2: DVector<f64>,
    k3: DVector<f64>,
    k4: DVector<f64>,
    v2: DVector<f64>,
    v3: DVector<f64>,
    v4: DVector<f64>,
}

/// The past step points the Adams formulas use, newest first.
#[derive(Clone, Debug)]
struct AdamsHistory {
    /// The step between the stored points (s); meaningless while `len == 0`.
    h: f64,
    /// How many past points are stored (0..=3).
    len: usize,
    /// `q̇` at `t_(n−1)`, `t_(n−2)`, `t_(n−3)` (n each).
    v: [DVector<f64>; 3],
    /// `q̈` at the same points (n each).
    a: [DVector<f64>; 3],
}

impl Integration {
    /// Buffers for `n` joints.
    pub(super) fn new(kind: Integrator, n: usize) -> Self {
        let z = DVector::zeros(n);
        Self {
            kind,
            rk4: Rk4Stages {
                q: z.clone(),
                k1: z.clone(),
                k2: z.clone(),
                k3: z.clone(),
                k4: z.clone(),
                v2: z.clone(),
                v3: z.clone(),
                v4: z.clone(),
            },
            adams: AdamsHistory {
                h: 0.0,
                len: 0,
                v: [z.clone(), z.clone(), z.clone()],
                a: [z.clone(), z.clone(), z],
            },
        }
    }

    /// The method.
    pub(super) fn kind(&self) -> Integrator {
        self.kind
    }

    /// Takes `step`; `smooth()`: whether the law is smooth in time over `(t, t + dt]`, asked
    /// only by the method that needs it (ABM4). The law at the new state is the caller's to
    /// evaluate. Allocation-free.
    pub(super) fn step(
        &mut self,
        law: &mut impl AccelerationLaw,
        smooth: impl FnOnce() -> bool,
        step: Step,
    ) -> Result<(), ClikError> {
        match self.kind {
            Integrator::SemiImplicitEuler => {
                step.v.axpy(step.dt, step.a, 1.0);
                step.q.axpy(step.dt, step.v, 1.0);
                Ok(())
            }
            Integrator::Rk4 => rk4(&mut self.rk4, law, step),
            Integrator::Abm4 => {
                let hist = &mut self.adams;
                if !smooth() {
                    // The points before the break do not continue past it.
                    hist.len = 0;
                    return rk4(&mut self.rk4, law, step);
                }
                if hist.len > 0 && (step.dt - hist.h).abs() > STEP_TOLERANCE * hist.h {
                    hist.len = 0;
                }
                if hist.len == 3 {
                    abm4(&mut self.rk4, hist, law, step)
                } else {
                    hist.push(step.v, step.a, step.dt);
                    rk4(&mut self.rk4, law, step)
                }
            }
        }
    }
}

impl AdamsHistory {
    /// Stores `(v, a)` of the step's start as the newest point (the oldest falls out).
    fn push(&mut self, v: &DVector<f64>, a: &DVector<f64>, dt: f64) {
        self.v.rotate_right(1);
        self.a.rotate_right(1);
        self.v[0].copy_from(v);
        self.a[0].copy_from(a);
        self.len = (self.len + 1).min(3);
        self.h = dt;
    }
}

/// One classical RK4 step; `a` is the first stage.
fn rk4(st: &mut Rk4Stages, law: &mut impl AccelerationLaw, step: Step) -> Result<(), ClikError> {
    let Step { t, dt, q, v, a } = step;
    let h = 0.5 * dt;
    // k1 = a(t, q, v)
    st.k1.copy_from(a);
    // stage 2 at t + dt/2: q + h v, v2 = v + h k1
    st.q.copy_from(q);
    st.q.axpy(h, v, 1.0);
    st.v2.copy_from(v);
    st.v2.axpy(h, &st.k1, 1.0);
    law.eval(t + h, &st.q, &st.v2, &mut st.k2)?;
    // stage 3 at t + dt/2: q + h v2, v3 = v + h k2
    st.q.copy_from(q);
    st.q.axpy(h, &st.v2, 1.0);
    st.v3.copy_from(v);
    st.v3.axpy(h, &st.k2, 1.0);
    law.eval(t + h, &st.q, &st.v3, &mut st.k3)?;
    // stage 4 at t + dt: q + dt v3, v4 = v + dt k3
    st.q.copy_from(q);
    st.q.axpy(dt, &st.v3, 1.0);
    st.v4.copy_from(v);
    st.v4.axpy(dt, &st.k3, 1.0);
    law.eval(t + dt, &st.q, &st.v4, &mut st.k4)?;
    // q += dt/6 (v + 2 v2 + 2 v3 + v4), v += dt/6 (k1 + 2 k2 + 2 k3 + k4)
    let c = dt / 6.0;
    q.axpy(c, v, 1.0);
    q.axpy(2.0 * c, &st.v2, 1.0);
    q.axpy(2.0 * c, &st.v3, 1.0);
    q.axpy(c, &st.v4, 1.0);
    v.axpy(c, &st.k1, 1.0);
    v.axpy(2.0 * c, &st.k2, 1.0);
    v.axpy(2.0 * c, &st.k3, 1.0);
    v.axpy(c, &st.k4, 1.0);
    Ok(())
}

/// One Adams–Bashforth–Moulton step (PECE, order 4) on a full history of step `dt`:
///
/// ```text
/// predict  x* = x_n + dt/24 (55 f_n − 59 f_(n−1) + 37 f_(n−2) − 9 f_(n−3))
/// evaluate a* = a(t + dt, q*, v*)
/// correct  x_(n+1) = x_n + dt/24 (9 f* + 19 f_n − 5 f_(n−1) + f_(n−2))
/// ```
///
/// with `x = (q, v)`, `f = (v, a)` (Hairer, Nørsett, Wanner, *Solving ODEs I*, III.1). The
/// history then takes `(v_n, a_n)` as its newest point.
fn abm4(
    st: &mut Rk4Stages,
    hist: &mut AdamsHistory,
    law: &mut impl AccelerationLaw,
    step: Step,
) -> Result<(), ClikError> {
    let Step { t, dt, q, v, a } = step;
    let c = dt / 24.0;
    let n = q.len();
    let (q0, v0, a0) = first(n, [&*q, &*v, a]);
    let ((v1, v2, v3), (a1, a2, a3)) = (first(n, hist.v.each_ref()), first(n, hist.a.each_ref()));
    let (qp, vp) = (
        &mut st.q.as_mut_slice()[..n],
        &mut st.v2.as_mut_slice()[..n],
    );
    for k in 0..n {
        qp[k] = q0[k] + c * (55.0 * v0[k] - 59.0 * v1[k] + 37.0 * v2[k] - 9.0 * v3[k]);
        vp[k] = v0[k] + c * (55.0 * a0[k] - 59.0 * a1[k] + 37.0 * a2[k] - 9.0 * a3[k]);
    }
    law.eval(t + dt, &st.q, &st.v2, &mut st.k2)?;
    hist.push(v, a, dt);
    let ((v0, v1, v2), (a0, a1, a2)) = (first(n, hist.v.each_ref()), first(n, hist.a.each_ref()));
    let (vp, ap) = (&st.v2.as_slice()[..n], &st.k2.as_slice()[..n]);
    let (q, v) = (&mut q.as_mut_slice()[..n], &mut v.as_mut_slice()[..n]);
    for k in 0..n {
        q[k] += c * (9.0 * vp[k] + 19.0 * v0[k] - 5.0 * v1[k] + v2[k]);
        v[k] += c * (9.0 * ap[k] + 19.0 * a0[k] - 5.0 * a1[k] + a2[k]);
    }
    Ok(())
}

/// The first `n` entries of three vectors, as slices (the loops over them then check no
/// bounds). A tuple, not an array: `array::map` here cost 316 instructions per ABM4 step.
#[inline(always)]
fn first(n: usize, [x, y, z]: [&DVector<f64>; 3]) -> (&[f64], &[f64], &[f64]) {
    (&x.as_slice()[..n], &y.as_slice()[..n], &z.as_slice()[..n])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn step<'a>(
        t: f64,
        dt: f64,
        q: &'a mut DVector<f64>,
        v: &'a mut DVector<f64>,
        a: &'a DVector<f64>,
    ) -> Step<'a> {
        Step { t, dt, q, v, a }
    }

    /// `a = −ω² q` (a harmonic oscillator) with its exact solution `q = cos ωt`.
    struct Oscillator(f64);

    impl AccelerationLaw for Oscillator {
        fn eval(
            &mut self,
            _t: f64,
            q: &DVector<f64>,
            _v: &DVector<f64>,
            out: &mut DVector<f64>,
        ) -> Result<(), ClikError> {
            out.copy_from(&(q * -(self.0 * self.0)));
            Ok(())
        }
    }

    /// The largest error in `q` of `kind` over `steps` steps of `dt` from `q = 1`, `v = 0`.
    fn error(kind: Integrator, dt: f64, steps: usize) -> f64 {
        let w = 3.0;
        let mut law = Oscillator(w);
        let mut int = Integration::new(kind, 1);
        let (mut q, mut v, mut a) = (
            DVector::from_element(1, 1.0),
            DVector::zeros(1),
            DVector::zeros(1),
        );
        let (mut t, mut worst) = (0.0, 0.0_f64);
        law.eval(t, &q, &v, &mut a).unwrap();
        for _ in 0..steps {
            int.step(&mut law, || true, step(t, dt, &mut q, &mut v, &a))
                .unwrap();
            t += dt;
            law.eval(t, &q, &v, &mut a).unwrap();
            worst = worst.max((q[0] - (w * t).cos()).abs());
        }
        worst
    }

    /// The order of each method: halving the step divides the error by 2^p (p = 4, 4, 1).
    /// Measured (ω = 3, dt = 0.02 → 0.01, 2 s): ABM4 1.74e-6 → 1.05e-7 (4.05), RK4 5.25e-7 →
    /// 3.27e-8 (4.01): the Adams error constant is ≈ 3× RK4's, at a third of the evaluations.
    #[test]
    fn each_method_has_its_order() {
        for (kind, p) in [
            (Integrator::Abm4, 4.0),
            (Integrator::Rk4, 4.0),
            (Integrator::SemiImplicitEuler, 1.0),
        ] {
            let (e1, e2) = (error(kind, 0.02, 100), error(kind, 0.01, 200));
            let order = (e1 / e2).log2();
            assert!(
                (order - p).abs() < 0.15,
                "{kind:?}: order {order} ({e1:e}, {e2:e})"
            );
        }
    }

    /// The Adams steps start, and restart after a change of step or a break of the law, on
    /// RK4 steps: the number of stored points after each step (3: the next step is an Adams
    /// step).
    #[test]
    fn adams_history_restarts_when_the_step_changes_or_the_law_breaks() {
        let mut law = Oscillator(3.0);
        let mut int = Integration::new(Integrator::Abm4, 1);
        let (mut q, mut v, mut a) = (
            DVector::from_element(1, 1.0),
            DVector::zeros(1),
            DVector::from_element(1, -9.0),
        );
        let mut t = 0.0;
        let steps = [
            (0.01, true, 1),
            (0.01, true, 2),
            (0.01, true, 3),
            (0.01, true, 3),
            (0.02, true, 1),
            (0.02, true, 2),
            (0.02 * (1.0 + 1e-12), true, 3),
            (0.02, true, 3),
            (0.02, false, 0),
            (0.02, true, 1),
        ];
        for (k, (dt, smooth, stored)) in steps.into_iter().enumerate() {
            int.step(&mut law, || smooth, step(t, dt, &mut q, &mut v, &a))
                .unwrap();
            t += dt;
            law.eval(t, &q, &v, &mut a).unwrap();
            assert_eq!(int.adams.len, stored, "step {k}");
        }
        assert!((q[0] - (3.0 * t).cos()).abs() < 1e-6);
    }
}
