//! Time laws `s(t) ∈ [0, 1]` with `ṡ`, `s̈`: the progress along a path.
//!
//! With `τ = (t − delay)/T` clamped to `[0, 1]`:
//!
//! | shape | `s(τ)` | `ṡ` at the ends | `s̈` at the ends |
//! |---|---|---|---|
//! | linear | `τ` | `1/T` (jumps) | 0 |
//! | cosine | `½(1 − cos πτ)` | 0 | `±π²/(2T²)` (jumps) |
//! | quintic | `10τ³ − 15τ⁴ + 6τ⁵` | 0 | 0 |
//!
//! Before `delay` the law holds `s = 0`, after `delay + T` it holds `s = 1`; there `ṡ = s̈ = 0`.
//!
//! With a `period` `P ≥ 2T` the law goes back and forth for ever: forward (`s` from 0 to 1)
//! over `T` from `delay + kP`, back (`s = 1 − s_fwd`) over `T` from `delay + kP + P/2`, holding
//! in between (`k = 0, 1, 2, …`). It is as smooth at every turn as the shape is at its ends.

use std::f64::consts::PI;

use serde::Deserialize;

use super::error::{non_negative, positive, ConfigError};

/// The shape of a time law.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TimeLawShape {
    /// `s = τ`: constant speed, the speed jumps at both ends.
    Linear,
    /// `s = ½(1 − cos πτ)`: zero speed at both ends, the acceleration jumps.
    Cosine,
    /// `s = 10τ³ − 15τ⁴ + 6τ⁵`: zero speed and acceleration at both ends.
    Quintic,
}

/// `s`, `ṡ` (1/s), `s̈` (1/s²) at one time.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TimeLawSample {
    pub s: f64,
    pub ds: f64,
    pub dds: f64,
}

/// Configuration of a time law: `{ shape = "quintic", duration = 6.0, delay = 0.0 }`, or
/// back and forth: `{ shape = "quintic", duration = 6.0, period = 30.0 }`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimeLawConfig {
    /// `linear`, `cosine` or `quintic`.
    pub shape: TimeLawShape,
    /// Duration `T` of the motion (s), > 0.
    pub duration: f64,
    /// Time before the motion starts (s), ≥ 0; default 0.
    #[serde(default)]
    pub delay: f64,
    /// Back and forth with this period `P` (s), `P ≥ 2T`: forward from `delay + kP`, back
    /// from `delay + kP + P/2`. Default: none (one forward motion, then hold).
    #[serde(default)]
    pub period: Option<f64>,
}

/// A validated time law.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TimeLaw {
    pub shape: TimeLawShape,
    /// `T` (s), > 0.
    pub duration: f64,
    /// Start delay (s), ≥ 0.
    pub delay: f64,
    /// Back-and-forth period (s), ≥ `2·duration`; `None`: one forward motion.
    pub period: Option<f64>,
}

impl TimeLawConfig {
    /// Validates the fields; `field` is the name of this table in error messages.
    pub fn build(&self, field: &str) -> Result<TimeLaw, ConfigError> {
        let law = TimeLaw::new(
            self.shape,
            positive(&format!("{field}.duration"), self.duration)?,
            non_negative(&format!("{field}.delay"), self.delay)?,
        )?;
        match self.period {
            None => Ok(law),
            Some(p) => law.with_period_named(&format!("{field}.period"), p),
        }
    }
}

impl TimeLaw {
    /// A time law of duration `duration > 0` starting at `delay ≥ 0`.
    pub fn new(shape: TimeLawShape, duration: f64, delay: f64) -> Result<Self, ConfigError> {
        positive("duration", duration)?;
        non_negative("delay", delay)?;
        Ok(Self {
            shape,
            duration,
            delay,
            period: None,
        })
    }

    /// The same law back and forth with period `period ≥ 2·duration` (s).
    pub fn with_period(self, period: f64) -> Result<Self, ConfigError> {
        self.with_period_named("period", period)
    }

    fn with_period_named(mut self, field: &str, period: f64) -> Result<Self, ConfigError> {
        positive(field, period)?;
        if period < 2.0 * self.duration {
            return Err(ConfigError::Invalid {
                field: field.to_string(),
                reason: format!(
                    "must be at least twice the duration (forward and back), got {period} for a duration of {}",
                    self.duration
                ),
            });
        }
        self.period = Some(period);
        Ok(self)
    }

    /// The time at which `s` first reaches 1 (s).
    pub fn end(&self) -> f64 {
        self.delay + self.duration
    }

    /// Whether a time where a derivative of `s` jumps lies in `(a, b]`: a motion's start and
    /// end (`s⃛` jumps for the quintic law, `s̈` for the cosine, `ṡ` for the linear), four per
    /// period for a back-and-forth law. Multistep integrators restart there
    /// ([`super::Integrator::Abm4`]).
    ///
    /// ```
    /// use nullspace::trajectory::{TimeLaw, TimeLawShape};
    /// let law = TimeLaw::new(TimeLawShape::Quintic, 6.0, 0.5).unwrap();
    /// assert!(law.breaks_in(0.499, 0.5) && law.breaks_in(6.4995, 6.5005));
    /// assert!(!law.breaks_in(0.5, 0.501) && !law.breaks_in(3.0, 3.001));
    /// ```
    pub fn breaks_in(&self, a: f64, b: f64) -> bool {
        let big_t = self.duration;
        let inside =
            |start: f64| (a < start && start <= b) || (a < start + big_t && start + big_t <= b);
        let Some(period) = self.period else {
            return inside(self.delay);
        };
        if b - a >= period {
            return true;
        }
        let first = ((a - self.delay - big_t) / period).floor().max(0.0);
        let mut k = first;
        while self.delay + k * period <= b {
            let start = self.delay + k * period;
            if inside(start) || inside(start + 0.5 * period) {
                return true;
            }
            k += 1.0;
        }
        false
    }

    /// `s(t)`, `ṡ(t)`, `s̈(t)`. Allocation-free; NaN `t` gives NaN.
    pub fn eval(&self, t: f64) -> TimeLawSample {
        let Some(period) = self.period else {
            return self.forward(t - self.delay);
        };
        let u = t - self.delay;
        if u.is_nan() || u <= 0.0 {
            // Before the delay (or NaN, which stays NaN).
            return self.forward(u);
        }
        let u = u.rem_euclid(period);
        let half = 0.5 * period;
        if u < half {
            self.forward(u)
        } else {
            let f = self.forward(u - half);
            TimeLawSample {
                s: 1.0 - f.s,
                ds: -f.ds,
                dds: -f.dds,
            }
        }
    }

    /// The forward motion `u` seconds after its start.
    fn forward(&self, u: f64) -> TimeLawSample {
        let big_t = self.duration;
        let tau = u / big_t;
        if tau <= 0.0 {
            return TimeLawSample::default();
        }
        if tau >= 1.0 {
            return TimeLawSample {
                s: 1.0,
                ds: 0.0,
                dds: 0.0,
            };
        }
        match self.shape {
            TimeLawShape::Linear => TimeLawSample {
                s: tau,
                ds: 1.0 / big_t,
                dds: 0.0,
            },
            TimeLawShape::Cosine => {
                let (sin, cos) = (PI * tau).sin_cos();
                TimeLawSample {
                    s: 0.5 * (1.0 - cos),
                    ds: 0.5 * PI / big_t * sin,
                    dds: 0.5 * PI * PI / (big_t * big_t) * cos,
                }
            }
            TimeLawShape::Quintic => {
                let (t2, t3) = (tau * tau, tau * tau * tau);
                TimeLawSample {
                    s: t3 * (10.0 - 15.0 * tau + 6.0 * t2),
                    ds: 30.0 * t2 * (1.0 - tau) * (1.0 - tau) / big_t,
                    dds: 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / (big_t * big_t),
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SHAPES: [TimeLawShape; 3] = [
        TimeLawShape::Linear,
        TimeLawShape::Cosine,
        TimeLawShape::Quintic,
    ];

    /// Back and forth: 0 before the delay, forward over T from delay + kP, 1 until
    /// delay + kP + P/2, back over T, 0 until the next period; derivatives against central
    /// differences (h = 1e-5 s, tolerance 1e-7) inside the motions.
    #[test]
    fn a_periodic_law_goes_back_and_forth() {
        let (big_t, delay, period, h) = (2.0, 0.5, 6.0, 1e-5);
        for shape in SHAPES {
            let once = TimeLaw::new(shape, big_t, delay).unwrap();
            let law = once.with_period(period).unwrap();
            assert_eq!(law.eval(0.2), TimeLawSample::default());
            for k in 0..5 {
                let t0 = delay + period * k as f64;
                for u in [0.3, 1.0, 1.7] {
                    let (f, b) = (law.eval(t0 + u), law.eval(t0 + 0.5 * period + u));
                    let s = once.eval(delay + u);
                    assert!((f.s - s.s).abs() < 1e-12, "{shape:?} forward at {k}, {u}");
                    assert!(
                        (b.s - (1.0 - s.s)).abs() < 1e-12,
                        "{shape:?} back at {k}, {u}"
                    );
                    assert!((b.ds + s.ds).abs() < 1e-9 && (b.dds + s.dds).abs() < 1e-9);
                    for t in [t0 + u, t0 + 0.5 * period + u] {
                        let (a, m, c) = (law.eval(t - h), law.eval(t), law.eval(t + h));
                        assert!((m.ds - (c.s - a.s) / (2.0 * h)).abs() < 1e-7, "{shape:?} ṡ");
                        assert!(
                            (m.dds - (c.ds - a.ds) / (2.0 * h)).abs() < 1e-7,
                            "{shape:?} s̈"
                        );
                    }
                }
                assert_eq!(law.eval(t0 + 2.5).s, 1.0, "holds at 1");
                assert_eq!(law.eval(t0 + 5.5).s, 0.0, "holds at 0");
                // continuous at the turns (s for every shape)
                for edge in [t0, t0 + big_t, t0 + 3.0, t0 + 3.0 + big_t] {
                    let (a, b) = (law.eval(edge - 1e-9), law.eval(edge + 1e-9));
                    assert!((a.s - b.s).abs() < 1e-6, "{shape:?}: s jumps at {edge}");
                    if shape == TimeLawShape::Quintic {
                        assert!((a.ds - b.ds).abs() < 1e-6 && (a.dds - b.dds).abs() < 1e-6);
                    }
                }
            }
            assert!(law.eval(f64::NAN).s.is_nan());
        }
    }

    /// The breaks of a law are its motions' starts and ends, and nothing else: checked
    /// against the brute force of stepping through 40 s at 1 ms (and at 0.7 s, several breaks
    /// per step).
    #[test]
    fn breaks_are_the_motions_starts_and_ends() {
        let (big_t, delay, period) = (2.0, 0.5, 6.0);
        let once = TimeLaw::new(TimeLawShape::Cosine, big_t, delay).unwrap();
        let back_and_forth = once.with_period(period).unwrap();
        let once_breaks = vec![delay, delay + big_t];
        let periodic_breaks: Vec<f64> = (0..7)
            .flat_map(|k| {
                let s = delay + period * k as f64;
                [s, s + big_t, s + 0.5 * period, s + 0.5 * period + big_t]
            })
            .collect();
        for (law, breaks) in [(once, once_breaks), (back_and_forth, periodic_breaks)] {
            for dt in [1e-3, 0.7] {
                let mut found = 0;
                let steps = (40.0 / dt) as usize;
                for k in 0..steps {
                    let (a, b) = (k as f64 * dt, (k + 1) as f64 * dt);
                    let expect = breaks.iter().any(|&x| a < x && x <= b);
                    assert_eq!(law.breaks_in(a, b), expect, "({a}, {b}]");
                    found += usize::from(expect);
                }
                assert!(found > 0);
            }
        }
    }

    #[test]
    fn a_period_shorter_than_there_and_back_is_an_error() {
        let cfg = |period: f64| TimeLawConfig {
            shape: TimeLawShape::Quintic,
            duration: 6.0,
            delay: 0.0,
            period: Some(period),
        };
        assert!(cfg(12.0).build("tasks[0].reference.time_law").is_ok());
        for bad in [11.9, 0.0, -30.0, f64::NAN] {
            let e = cfg(bad)
                .build("tasks[0].reference.time_law")
                .unwrap_err()
                .to_string();
            assert!(e.starts_with("tasks[0].reference.time_law.period: "), "{e}");
        }
    }
}
