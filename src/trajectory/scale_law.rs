//! The law of the scale `σ = τ̇ ∈ [0, 1]` of a time-scaled reference ([`super::Progress`]):
//! jerk-limited, so that the reference's acceleration `ẍ_d = x'' σ² + x' σ̇` stays continuous.
//!
//! `|σ̇| ≤ A` and `|σ̈| ≤ J`, sized from a stopping time `T_s`: a full stop from `σ = 1`,
//! `σ̇ = 0` (jerk `−J` to `σ̇ = −A`, hold, jerk `+J` back to 0) takes exactly `T_s`, the jerk
//! phases `T_j = A/J = T_s/10` each: `A = 1/(T_s − T_j)`, `J = A/T_j`.
//!
//! Each control period the law picks a constant jerk ([`ScaleLaw::step`]):
//! - a goal `g ∈ [0, 1]` (the largest scale from which a stop fits in the time budget,
//!   [`ScaleLaw::allowed`]) is tracked critically damped, `σ̈ = ω² (g − σ) + 2ω (ġ − σ̇)`
//!   with `ω = 0.9 √J`, clamped to `|σ̈| ≤ J`, `|σ̇| ≤ A` and to the rates that come to
//!   rest at `σ = 0` and `σ = 1`;
//! - if the state after that period could not stop within the budget left
//!   ([`ScaleLaw::braking_time`]), the period brakes instead, on the time-optimal stop.
//!
//! A stop lands at `σ = 0`, `σ̇ = 0` (the last period's jerk is the one that lands there;
//! `σ̇` is set to 0 at `σ = 0`); the law comes to rest at `σ = 0` or 1 once within 1e-6 of it
//! with `|σ̇| < 1e-3` (its goal there), and a stop (the goal 0, or a braking period) ends at
//! rest within 1e-6 of `σ = 0` whatever its rate.

/// Jerk-limited law of the scale `σ`, its state `(σ, σ̇)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScaleLaw {
    /// `A`, the largest `|σ̇|` (1/s).
    pub max_rate: f64,
    /// `J`, the largest `|σ̈|` (1/s²).
    pub max_jerk: f64,
}

/// The state of the scale: `σ ∈ [0, 1]` and `σ̇` (1/s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScaleState {
    /// `σ`.
    pub scale: f64,
    /// `σ̇`.
    pub rate: f64,
}

/// Distance to an end (`σ = 0` or 1) and rate below which the law comes to rest there.
const SNAP: f64 = 1e-6;
const SNAP_RATE: f64 = 1e-3;

/// Share of the stopping time spent in each jerk phase.
const JERK_SHARE: f64 = 0.1;

impl ScaleLaw {
    /// The law whose full stop from `σ = 1` takes `stopping_time` (s, > 0).
    ///
    /// ```
    /// use nullspace::trajectory::{ScaleLaw, ScaleState};
    /// let law = ScaleLaw::with_stopping_time(0.3);
    /// let full = ScaleState { scale: 1.0, rate: 0.0 };
    /// assert!((law.braking_time(full) - 0.3).abs() < 1e-12);
    /// ```
    pub fn with_stopping_time(stopping_time: f64) -> Self {
        let t_j = JERK_SHARE * stopping_time;
        let max_rate = 1.0 / (stopping_time - t_j);
        Self {
            max_rate,
            max_jerk: max_rate / t_j,
        }
    }

    /// The lowest acceleration of the time-optimal stop from `x` (`≤ 0`, `≥ −A`).
    fn brake_floor(&self, x: ScaleState) -> f64 {
        let (a, j) = (self.max_rate, self.max_jerk);
        let peak = ((x.rate * x.rate + 2.0 * j * x.scale.max(0.0)) / 2.0).sqrt();
        -peak.min(a)
    }

    /// Time of the time-optimal stop from `x` to `σ = 0`, `σ̇ = 0` (s): jerk `−J` down to
    /// `σ̇ = −a_p`, hold (when `a_p = A`), jerk `+J` up to 0. With `σ̇ < 0` already too low to
    /// stop without passing 0, the release time `|σ̇|/J`. Zero when stopped.
    pub fn braking_time(&self, x: ScaleState) -> f64 {
        let j = self.max_jerk;
        if x.scale <= 0.0 && x.rate <= 0.0 {
            return 0.0;
        }
        if x.rate < 0.0 && x.scale < x.rate * x.rate / (2.0 * j) {
            return -x.rate / j;
        }
        let floor = self.brake_floor(x);
        let down = (x.rate - floor) / j;
        let up = -floor / j;
        // σ consumed by the ramps; the rest is at −A.
        let ramps = (x.rate * x.rate - floor * floor) / (2.0 * j) - floor * floor / (2.0 * j);
        let hold = ((x.scale + ramps) / -floor).max(0.0);
        let hold = if floor > -self.max_rate { 0.0 } else { hold };
        down + hold + up
    }

    /// The largest `σ` from which a stop at rest (`σ̇ = 0`) takes at most `budget` seconds:
    /// `J T²/4` on the triangle profile (`T ≤ 2A/J`), `A (T − A/J)` beyond; clamped to
    /// `[0, 1]`, 0 for a budget ≤ 0.
    ///
    /// ```
    /// use nullspace::trajectory::{ScaleLaw, ScaleState};
    /// let law = ScaleLaw::with_stopping_time(0.3);
    /// let s = law.allowed(0.2);
    /// assert!((law.braking_time(ScaleState { scale: s, rate: 0.0 }) - 0.2).abs() < 1e-12);
    /// assert_eq!(law.allowed(1.0), 1.0);
    /// ```
    pub fn allowed(&self, budget: f64) -> f64 {
        if budget.is_nan() || budget <= 0.0 {
            return 0.0;
        }
        let (a, j) = (self.max_rate, self.max_jerk);
        let s = if budget <= 2.0 * a / j {
            j * budget * budget / 4.0
        } else {
            a * (budget - a / j)
        };
        s.min(1.0)
    }

    /// `x` after `dt` seconds of jerk `jerk`.
    fn advance(x: ScaleState, jerk: f64, dt: f64) -> ScaleState {
        ScaleState {
            scale: x.scale + dt * (x.rate + 0.5 * dt * jerk),
            rate: x.rate + dt * jerk,
        }
    }

    /// The jerk of the critically damped approach of `goal` (falling at `goal_rate`) from
    /// `x`: `ω² (g − σ) + 2ω (ġ − σ̇)` with `ω = 0.9 √J` (a unit step starts at `0.81 J` and
    /// peaks at `σ̇ ≈ 0.33 ω`, within `A`), `ġ` taken only when the goal falls (a rising goal
    /// that stops is approached without overshoot). The rate it reaches stays within the
    /// release to rest at both ends at half the jerk, `−√(J σ) ≤ σ̇ ≤ √(J (1 − σ))` (so
    /// `σ̇ → 0` as `σ → 0` or `1`), and `|σ̇| ≤ A`; the jerk within `±J`.
    fn track(&self, x: ScaleState, (goal, goal_rate): (f64, f64), dt: f64) -> f64 {
        let (a, j) = (self.max_rate, self.max_jerk);
        let w = 0.9 * j.sqrt();
        let g_rate = goal_rate.clamp(-a, 0.0);
        let u = (w * w * (goal - x.scale) + 2.0 * w * (g_rate - x.rate)).clamp(-j, j);
        let next = Self::advance(x, u, dt);
        let low = -(j * next.scale.max(0.0)).sqrt().min(a);
        let high = (j * (1.0 - next.scale).max(0.0)).sqrt().min(a);
        let rate = next.rate.clamp(low, high);
        ((rate - x.rate) / dt).clamp(-j, j)
    }

    /// The jerk of one period of the time-optimal stop from `x`: `−J` until `σ̇` reaches the
    /// stop's floor, `+J` once the rest of `σ` is the release's `σ̇²/(2J)` (the period in
    /// which that happens ends on it: `b = J (h/2 − √(h²/4 + 2(σ + σ̇ h/2)/J))` is its end
    /// rate), the jerk that lands on `σ = 0` in the period that gets there.
    fn brake(&self, x: ScaleState, dt: f64) -> f64 {
        let j = self.max_jerk;
        if x.scale <= 0.0 {
            return 0.0;
        }
        let late = |y: ScaleState| y.rate < 0.0 && y.scale <= y.rate * y.rate / (2.0 * j);
        let landing = -2.0 * (x.scale + x.rate * dt) / (dt * dt);
        if late(x) && -x.rate <= j * dt {
            // The release ends within this period.
            return landing;
        }
        let mut jerk = if late(x) {
            j
        } else {
            let floor = self.brake_floor(x);
            let u = ((floor - x.rate) / dt).clamp(-j, j);
            if late(Self::advance(x, u, dt)) {
                let h = 0.5 * dt;
                let b = j * (h - (h * h + 2.0 * (x.scale + x.rate * h) / j).sqrt());
                ((b - x.rate) / dt).clamp(-j, j)
            } else {
                u
            }
        };
        // Landing: the jerk that ends the period at σ = 0.
        if Self::advance(x, jerk, dt).scale <= 0.0 {
            jerk = landing;
        }
        jerk
    }

    /// One period of `dt` from `x`: the jerk of the period and the state at its end. The law
    /// tracks `goal` (clamped to `[0, 1]`; `goal_rate` its rate of change, 1/s) unless the state after the period would need
    /// more than `budget` seconds to stop, then it brakes. The state stays in `[0, 1]`; at
    /// `σ = 0` its rate is set to 0.
    ///
    /// ```
    /// use nullspace::trajectory::{ScaleLaw, ScaleState};
    /// let law = ScaleLaw::with_stopping_time(0.3);
    /// let mut x = ScaleState { scale: 1.0, rate: 0.0 };
    /// let mut steps = 0;
    /// while x.scale > 0.0 {                      // no time left: a full stop
    ///     x = law.step(x, (0.0, 0.0), 0.0, 1e-3).1;
    ///     steps += 1;
    /// }
    /// assert!((steps as f64 * 1e-3 - 0.3).abs() < 2e-3, "{steps}");
    /// ```
    pub fn step(
        &self,
        x: ScaleState,
        (goal, goal_rate): (f64, f64),
        budget: f64,
        dt: f64,
    ) -> (f64, ScaleState) {
        let goal = goal.clamp(0.0, 1.0);
        let tracked = self.track(x, (goal, goal_rate), dt);
        let next = Self::advance(x, tracked, dt);
        let ok = next.scale >= 0.0 && self.braking_time(next) <= budget;
        let jerk = if ok { tracked } else { self.brake(x, dt) };
        let mut next = Self::advance(x, jerk, dt);
        // At rest at the upper end (to 1e-6, with |σ̇| < 1e-3): there exactly.
        let resting = next.rate.abs() < SNAP_RATE;
        // A landing ends on 0 to rounding.
        let landed = next.scale <= 1e-12;
        // A stop (the goal is 0, or the law brakes) ends within 1e-6 of σ = 0 whatever its
        // rate: below about `J dt³` the landing jerk of one period can overshoot, and the
        // state then bounces about a tiny σ with σ̇ alternating in sign, never resting.
        let stopping = goal == 0.0 || !ok;
        if landed || (stopping && next.scale < SNAP) {
            next = ScaleState {
                scale: 0.0,
                rate: 0.0,
            };
        } else if next.scale > 1.0 || (goal == 1.0 && 1.0 - next.scale < SNAP && resting) {
            next.scale = 1.0;
            next.rate = 0.0;
        }
        (jerk, next)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A stop from a tiny scale ends at `σ = 0`, at rest, in one period: the discrete landing
    /// once bounced about `σ ≈ 3e-8` with `σ̇ = ±2.7e-3` from `σ = 1.39e-6` at rest (the state
    /// a scene's stop reached), creeping on inside the protective distance.
    #[test]
    fn a_stop_from_a_tiny_scale_lands_at_rest() {
        let law = ScaleLaw::with_stopping_time(0.3);
        for &scale in &[1.3866509826385003e-6, 9.9e-7, 3e-8, 1e-10] {
            for &rate in &[0.0, 2.7e-3, -2.7e-3] {
                // No time left: the law brakes (with time left it tracks the goal down),
                // towards a goal of 0 or, braking all the same, of 0.5.
                for (budget, goal) in [(-0.5, 0.0), (0.0, 0.0), (-0.5, 0.5), (0.0, 0.5)] {
                    let x = ScaleState { scale, rate };
                    let (_, next) = law.step(x, (goal, 0.0), budget, 1e-3);
                    assert_eq!((next.scale, next.rate), (0.0, 0.0), "{x:?} {budget} {goal}");
                }
            }
        }
    }

    /// The braking time is what stepping the stop takes, from states across the range
    /// (to two periods), and the stop keeps |σ̇| ≤ A, |σ̈| ≤ J (to the landing period).
    #[test]
    fn braking_time_is_the_time_of_the_stop() {
        let law = ScaleLaw::with_stopping_time(0.3);
        let dt = 1e-4;
        for &scale in &[1.0, 0.8, 0.4, 0.1, 0.02, 0.003] {
            for &rate in &[-2.0, -0.5, 0.0, 0.5, 2.0] {
                let x0 = ScaleState { scale, rate };
                let reach = rate * rate / (2.0 * law.max_jerk);
                // Not states of the law: past a release, or bound to overshoot σ = 1.
                if (rate < 0.0 && scale < reach) || (rate > 0.0 && scale + reach > 1.0) {
                    continue;
                }
                let predicted = law.braking_time(x0);
                let mut x = x0;
                let mut t = 0.0;
                while x.scale > 0.0 && t < 2.0 {
                    let (jerk, next) = law.step(x, (0.0, 0.0), -1.0, dt);
                    if next.scale > 0.0 {
                        assert!(
                            jerk.abs() <= law.max_jerk * (1.0 + 1e-12),
                            "{jerk} at {x:?} from {x0:?}, t {t}"
                        );
                        assert!(next.rate.abs() <= law.max_rate + 1e-9 + rate.abs());
                    }
                    x = next;
                    t += dt;
                }
                assert!(
                    (t - predicted).abs() < 2.5e-3,
                    "({scale}, {rate}): {t} vs {predicted}"
                );
            }
        }
    }

    /// With an ample budget the law reaches its goal and stays there (no chatter), and
    /// it goes back up after a stop.
    #[test]
    fn the_law_tracks_its_goal_without_chatter() {
        let law = ScaleLaw::with_stopping_time(0.3);
        let dt = 1e-3;
        let mut x = ScaleState {
            scale: 0.0,
            rate: 0.0,
        };
        for _ in 0..2000 {
            x = law.step(x, (0.6, 0.0), 10.0, dt).1;
        }
        assert!((x.scale - 0.6).abs() < 1e-6 && x.rate.abs() < 1e-4, "{x:?}");
        let mut jerks = Vec::new();
        for _ in 0..500 {
            let (j, nx) = law.step(x, (0.6, 0.0), 10.0, dt);
            jerks.push(j);
            x = nx;
        }
        assert!(jerks.iter().all(|j| j.abs() < 1.0), "{jerks:?}");
    }
}
