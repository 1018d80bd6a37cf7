//! Joint bounds of the controller (`[controller.limits]`): position, velocity, torque and
//! acceleration bounds, turned each step into the constraint rows the bounded resolution
//! keeps (`bounded.rs`): a *viable* acceleration box `a_lo ≤ q̈ ≤ a_hi` (Del Prete, IEEE
//! RA-L 3(1), 2018) and the torque rows `τ_min − b ≤ M q̈ ≤ τ_max − b`, `b = h (+ τ_msr)`,
//! so that the torque actually sent, Eq. (18)/(35), is the one bounded.
//!
//! Row `r < n` of the constraint matrix is `e_rᵀ` (joint `r`'s acceleration), row `n + i`
//! is `M_i` (joint `i`'s torque).

use nalgebra::DVector;
use serde::Deserialize;

use super::ControlError;
use crate::model::RobotModel;

/// Share of the deceleration a joint reaches alone within the torque bounds that the
/// viability bound counts on (the rest is kept for the tasks and for the change of `M`, `h`
/// while the joint brakes).
pub const DECELERATION_SHARE: f64 = 0.5;

/// Largest deceleration (rad/s²) the viability bound assumes (joints without effort limit,
/// light joints whose effort alone would allow hundreds of rad/s²).
pub const DECELERATION_MAX: f64 = 50.0;

/// The torque rows keep `|τ| ≤ (1 − TORQUE_SHRINK) · effort`, so that the rounding of
/// `τ = M q̈ + b` never makes the actuator clamp a torque the solve put at its bound.
pub const TORQUE_SHRINK: f64 = 1e-9;

/// What `[controller.limits]` asks for. Absent: no bound handling (the paper's controller).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LimitsConfig {
    /// Keep `q` within `[lower + margin, upper − margin]` (URDF limits); default false.
    #[serde(default)]
    pub position: bool,
    /// Keep `|q̇|` within the URDF velocity limit; default false.
    #[serde(default)]
    pub velocity: bool,
    /// Keep `|τ|` within the URDF effort inside the solve (τ_msr included); default false.
    #[serde(default)]
    pub torque: bool,
    /// Margin inside the position limits (rad, m for prismatic joints); default 0.05.
    #[serde(default = "default_margin")]
    pub margin: f64,
    /// Optional `|q̈_i|` bound per joint (n, rad/s²); also the deceleration the viability
    /// bound counts on. Without it the deceleration comes from the torque bounds.
    #[serde(default)]
    pub acceleration: Option<Vec<f64>>,
}

fn default_margin() -> f64 {
    0.05
}

impl LimitsConfig {
    /// Every bound on, margin 0.05, no acceleration bound.
    ///
    /// ```
    /// let limits = nullspace::control::LimitsConfig::all();
    /// assert!(limits.position && limits.velocity && limits.torque);
    /// assert_eq!(limits.margin, 0.05);
    /// ```
    pub fn all() -> Self {
        Self {
            position: true,
            velocity: true,
            torque: true,
            margin: default_margin(),
            acceleration: None,
        }
    }
}

/// How the plant integrates one control period: its length and the engine's substeps,
/// each a semi-implicit Euler step (`v` first, then `q`) under the period's constant
/// torque. The bounds' position and braking rows follow that integration:
/// `q' = q + dt q̇ + c dt² q̈` with `c = (substeps + 1) / (2 substeps)` (1 for one Euler
/// step, ⅝ for 4 substeps), `q̇' = q̇ + dt q̈`.
///
/// ```
/// let p = nullspace::control::ControlPeriod::new(1e-3, 4).unwrap();
/// assert_eq!(p.position_factor(), 0.625);
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControlPeriod {
    /// Control period (s), > 0.
    pub dt: f64,
    /// Engine substeps per period, ≥ 1.
    pub substeps: usize,
}

impl ControlPeriod {
    /// A period of `dt` seconds integrated in `substeps` steps; errors unless `dt > 0` and
    /// `substeps ≥ 1`.
    pub fn new(dt: f64, substeps: usize) -> Result<Self, ControlError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(ControlError::Field {
                field: "engine.dt".into(),
                message: format!("must be > 0, got {dt}"),
            });
        }
        if substeps == 0 {
            return Err(ControlError::Field {
                field: "engine.substeps".into(),
                message: "must be ≥ 1".into(),
            });
        }
        Ok(Self { dt, substeps })
    }

    /// `c` of `q' = q + dt q̇ + c dt² q̈` over the substeps: `Σ_{j=1..s} j / s² = (s + 1)/(2s)`.
    pub fn position_factor(&self) -> f64 {
        let s = self.substeps as f64;
        (s + 1.0) / (2.0 * s)
    }
}

/// The bounds resolved against the robot (model side: never written by a step).
#[derive(Clone, Debug)]
pub(crate) struct LimitsModel {
    /// Position bounds with the margin (n; ±∞ when off or unlimited).
    pub lower: DVector<f64>,
    /// Upper position bound with the margin (n).
    pub upper: DVector<f64>,
    /// Velocity limit (n; ∞ when off or unlimited).
    pub velocity: DVector<f64>,
    /// Effort limit (n; ∞ when off or unlimited).
    pub effort: DVector<f64>,
    /// Effort limit of the URDF, for the deceleration even when `torque` is off (n).
    pub urdf_effort: DVector<f64>,
    /// Acceleration bound (n; ∞ when none given).
    pub accel: DVector<f64>,
    /// Whether an acceleration bound was given (then it is the deceleration too).
    pub accel_given: bool,
    /// Control period (s).
    pub dt: f64,
    /// `c` of the position step, [`ControlPeriod::position_factor`].
    pub c: f64,
}

impl LimitsModel {
    /// Checks `cfg` (margin ≥ 0 and below half of every range, `n` positive acceleration
    /// bounds) and resolves it on `model` for `period`.
    pub fn new(
        model: &RobotModel,
        cfg: &LimitsConfig,
        period: ControlPeriod,
    ) -> Result<Self, ControlError> {
        let n = model.nv();
        let bad = |field: &str, message: String| ControlError::Field {
            field: format!("limits.{field}"),
            message,
        };
        if !(cfg.margin.is_finite() && cfg.margin >= 0.0) {
            return Err(bad("margin", format!("must be ≥ 0, got {}", cfg.margin)));
        }
        let accel = match &cfg.acceleration {
            Some(a) if a.len() != n => {
                return Err(bad(
                    "acceleration",
                    format!("expected {n} values, got {}", a.len()),
                ))
            }
            Some(a) if a.iter().any(|x| !(x.is_finite() && *x > 0.0)) => {
                return Err(bad("acceleration", "every bound must be > 0".into()))
            }
            Some(a) => DVector::from_column_slice(a),
            None => DVector::from_element(n, f64::INFINITY),
        };
        let mut lm = Self {
            lower: DVector::from_element(n, f64::NEG_INFINITY),
            upper: DVector::from_element(n, f64::INFINITY),
            velocity: DVector::from_element(n, f64::INFINITY),
            effort: DVector::from_element(n, f64::INFINITY),
            urdf_effort: DVector::from_element(n, f64::INFINITY),
            accel,
            accel_given: cfg.acceleration.is_some(),
            dt: period.dt,
            c: period.position_factor(),
        };
        for (i, j) in model.joints.iter().enumerate() {
            let l = &j.limits;
            if cfg.position && l.lower.is_finite() && l.upper.is_finite() {
                if 2.0 * cfg.margin >= l.upper - l.lower {
                    let msg = format!("{} leaves no range on joint {}", cfg.margin, i + 1);
                    return Err(bad("margin", msg));
                }
                lm.lower[i] = l.lower + cfg.margin;
                lm.upper[i] = l.upper - cfg.margin;
            }
            if cfg.velocity {
                lm.velocity[i] = l.velocity;
            }
            if cfg.torque {
                lm.effort[i] = l.effort;
            }
            lm.urdf_effort[i] = l.effort;
        }
        Ok(lm)
    }

    /// Joints `n`.
    pub fn n(&self) -> usize {
        self.lower.len()
    }
}

/// The constraint rows of one step: `lo ≤ C q̈ ≤ hi` with `C = [I; M]` (2n rows).
#[derive(Clone, Debug)]
pub(crate) struct Bounds {
    /// Lower bounds (2n): the acceleration box, then `τ_min − b`.
    pub lo: DVector<f64>,
    /// Upper bounds (2n).
    pub hi: DVector<f64>,
    /// The torque offset `b = h (+ τ_msr)` (n): `τ = M q̈ + b`.
    pub b: DVector<f64>,
    /// The deceleration the viability bound counted on (n).
    pub decel: DVector<f64>,
}

impl Bounds {
    /// Buffers for `n` joints.
    pub fn new(n: usize) -> Self {
        Self {
            lo: DVector::zeros(2 * n),
            hi: DVector::zeros(2 * n),
            b: DVector::zeros(n),
            decel: DVector::zeros(n),
        }
    }

    /// The rows at state `q, q̇` with mass matrix `m` and offset `b` (already in `self.b`).
    pub fn update(
        &mut self,
        lm: &LimitsModel,
        m: &nalgebra::DMatrix<f64>,
        q: &DVector<f64>,
        qd: &DVector<f64>,
    ) {
        let n = lm.n();
        for i in 0..n {
            self.decel[i] = deceleration(lm, m, &self.b, i);
            let (lo, hi) = viable_box(lm, i, q[i], qd[i], self.decel[i]);
            self.lo[i] = lo;
            self.hi[i] = hi;
            let e = lm.effort[i] * (1.0 - TORQUE_SHRINK);
            self.lo[n + i] = -e - self.b[i];
            self.hi[n + i] = e - self.b[i];
        }
    }
}

/// The deceleration joint `i` can count on: the given acceleration bound, else
/// [`DECELERATION_SHARE`] × the largest `|q̈_i|` it reaches alone (`q̈_j = 0`, `j ≠ i`)
/// with every torque within the URDF effort: `min_j (e_j − |b_j|)₊ / |M_ji|`.
fn deceleration(lm: &LimitsModel, m: &nalgebra::DMatrix<f64>, b: &DVector<f64>, i: usize) -> f64 {
    if lm.accel_given {
        return lm.accel[i];
    }
    let mut a = DECELERATION_MAX;
    for j in 0..lm.n() {
        let mji = m[(j, i)].abs();
        if lm.urdf_effort[j].is_finite() && mji > 0.0 {
            a = a.min((lm.urdf_effort[j] - b[j].abs()).max(0.0) / mji);
        }
    }
    (DECELERATION_SHARE * a).max(1e-6)
}

/// The viable acceleration interval of joint `i` at `(q, v)` (Del Prete 2018), over the
/// plant's integration of one period ([`ControlPeriod`]: `v' = v + dt a`,
/// `q' = q + dt v + c dt² a`): `v'` within the velocity bound, `q'` within the position
/// bounds, and `v'` small enough to still brake at `a_dec` before the bound,
/// `v'² ≤ 2 a_dec (q_max − q')` (symmetrically below); then the acceleration bound.
///
/// A state that cannot meet its position rows at the deceleration `a_dec` — past its bound
/// (after an impact, a model error, a start outside) or too fast to stop before it — gets a
/// bounded deceleration as its bound (past it: `q̈ ≤ −½ a_dec` above, `q̈ ≥ ½ a_dec` below;
/// too fast: `∓a_dec`): the joint comes back, or brakes, at a bounded deceleration instead of
/// a one-step return
/// (`a = −δ/(c dt²)`, thousands of rad/s² for millimetres). The interval can still be empty
/// (a velocity or acceleration bound against the position rows): the bounded resolution then
/// relaxes the box rows (`bounded.rs`).
///
/// With `c` of the engine's own substeps, a joint held at its bound (`q' = q_max`) gets
/// `v' = v (1 − 1/c) + (q_max − q)/(c dt)`: at rest in one step for one Euler step (`c = 1`),
/// a residual that shrinks by `1 − 1/c` (−0.6 for 4 substeps) otherwise.
pub(crate) fn viable_box(lm: &LimitsModel, i: usize, q: f64, v: f64, a_dec: f64) -> (f64, f64) {
    let (dt, c) = (lm.dt, lm.c);
    let (qmin, qmax, vmax, amax) = (lm.lower[i], lm.upper[i], lm.velocity[i], lm.accel[i]);
    let mut hi = amax.min((vmax - v) / dt);
    let mut lo = (-amax).max((-vmax - v) / dt);
    if qmax.is_finite() {
        hi = hi.min(position_bound(qmax - q, v, dt, c, a_dec));
    }
    if qmin.is_finite() {
        lo = lo.max(-position_bound(q - qmin, -v, dt, c, a_dec));
    }
    (lo, hi)
}

/// The upper acceleration bound of a joint `d` before its position bound (`d < 0`: past it)
/// moving at `v` towards it: the position row and the braking row, but never a deceleration
/// beyond `a_dec` — `−a_dec` for a joint too fast to stop in time, `−½ a_dec` for one already
/// past its bound (it comes back at half the braking it counts on).
fn position_bound(d: f64, v: f64, dt: f64, c: f64, a_dec: f64) -> f64 {
    let pos = (d - dt * v) / (c * dt * dt);
    let floor = if d < 0.0 { -0.5 * a_dec } else { -a_dec };
    pos.min(brake_bound(d, v, dt, c, a_dec)).max(floor)
}

/// The largest `a` with which a joint `d` before its bound moving at `v` towards it can
/// still brake at `a_dec` after one period: `v' ≤ 0` or `v'² ≤ 2 a_dec (d − dt v − c dt² a)`,
/// `v' = v + dt a` (the larger root of that quadratic in `a`, or `−v/dt` if larger; `−∞`
/// when no `a` keeps it, the caller then bounds the deceleration).
fn brake_bound(d: f64, v: f64, dt: f64, c: f64, a_dec: f64) -> f64 {
    let stop = -v / dt;
    let (qa, qb) = (dt * dt, 2.0 * v * dt + 2.0 * a_dec * c * dt * dt);
    let qc = v * v - 2.0 * a_dec * (d - dt * v);
    let disc = qb * qb - 4.0 * qa * qc;
    if disc < 0.0 {
        return stop;
    }
    ((-qb + disc.sqrt()) / (2.0 * qa)).max(stop)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model(dt: f64, substeps: usize) -> LimitsModel {
        LimitsModel {
            lower: DVector::from_element(1, -1.0),
            upper: DVector::from_element(1, 1.0),
            velocity: DVector::from_element(1, 2.0),
            effort: DVector::from_element(1, f64::INFINITY),
            urdf_effort: DVector::from_element(1, f64::INFINITY),
            accel: DVector::from_element(1, 10.0),
            accel_given: true,
            dt,
            c: ControlPeriod::new(dt, substeps).unwrap().position_factor(),
        }
    }

    /// Braking at the bound from any viable state keeps the joint inside: simulate the
    /// worst case (always the largest admissible acceleration, integrated as the engine
    /// does: `v` first, then `q`) and check it never passes the position or velocity bound,
    /// and the box stays non-empty.
    #[test]
    fn the_box_is_viable_under_the_worst_admissible_acceleration() {
        for substeps in [1, 4] {
            let lm = model(1e-3, substeps);
            let c = lm.c;
            for v0 in [-2.0, -1.0, 0.0, 1.0, 2.0] {
                let (mut q, mut v) = (0.0, v0);
                for _ in 0..5000 {
                    let (lo, hi) = viable_box(&lm, 0, q, v, 10.0);
                    assert!(lo <= hi + 1e-12, "empty box at q = {q}, v = {v}");
                    let a = hi;
                    q += 1e-3 * v + c * 1e-6 * a;
                    v += 1e-3 * a;
                    assert!(
                        q <= 1.0 + 1e-12,
                        "passed the bound: {q} ({substeps} substeps)"
                    );
                    assert!(v.abs() <= 2.0 + 1e-9, "too fast: {v}");
                }
                assert!(q > 0.99, "the joint reaches the bound ({q})");
            }
        }
    }

    /// A joint past its bound (5 mrad, at rest) or too fast to stop before it comes back at
    /// a bounded deceleration: its box asks for `−½ a_dec`, not the one-step return
    /// (`−δ/(c dt²)` = −8000 rad/s² here), and integrating the box's upper end brings it
    /// back within the bound with `|a| ≤ a_dec` at every step.
    #[test]
    fn a_joint_past_its_bound_comes_back_at_the_bounded_deceleration() {
        let lm = model(1e-3, 4);
        let (lo, hi) = viable_box(&lm, 0, 1.005, 0.0, 10.0);
        assert!((hi + 5.0).abs() < 1e-12 && lo <= hi, "[{lo}, {hi}]");
        let (mut q, mut v) = (1.005, 0.3);
        for _ in 0..2000 {
            let (lo, hi) = viable_box(&lm, 0, q, v, 10.0);
            assert!(lo <= hi, "empty box at q = {q}, v = {v}");
            assert!(hi >= -10.0 - 1e-9, "deceleration {hi} beyond a_dec");
            q += 1e-3 * v + lm.c * 1e-6 * hi;
            v += 1e-3 * hi;
        }
        assert!(q <= 1.0 + 1e-9, "not back within the bound: {q}");
    }

    /// A joint pushed against its bound (always the largest admissible acceleration)
    /// comes to rest there, under one Euler step and under the engine's 4 substeps
    /// (`q' = q + dt v + ⅝dt² a`), each with the rows of its own integration.
    #[test]
    fn a_joint_held_at_its_bound_comes_to_rest() {
        for substeps in [1, 4] {
            let lm = model(1e-3, substeps);
            let c = lm.c;
            let (mut q, mut v) = (0.99, 1.0);
            for _ in 0..2000 {
                let a = viable_box(&lm, 0, q, v, 10.0).1;
                q += 1e-3 * v + c * 1e-6 * a;
                v += 1e-3 * a;
            }
            assert!(
                v.abs() < 1e-9,
                "still moving at the bound: v = {v} (c = {c})"
            );
            assert!((q - 1.0).abs() < 1e-9, "not at the bound: {q} (c = {c})");
        }
    }

    /// The braking bound is the larger root: at it, `v'² = 2 a_dec (d − dt v')`.
    #[test]
    fn the_brake_bound_solves_its_quadratic() {
        let (d, v, dt, ad) = (0.1, 1.5, 1e-3, 8.0);
        for c in [1.0, 0.625] {
            let a = brake_bound(d, v, dt, c, ad);
            let v1 = v + dt * a;
            let lhs = v1 * v1;
            let rhs = 2.0 * ad * (d - dt * v - c * dt * dt * a);
            assert!((lhs - rhs).abs() < 1e-9, "{lhs} vs {rhs}");
        }
    }
}
