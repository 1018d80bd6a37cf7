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

/// Configuration of a time law: `{ shape = "quintic", duration = 6.0, delay = 0.0 }`.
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
}

/// A validated time law.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TimeLaw {
    pub shape: TimeLawShape,
    /// `T` (s), > 0.
    pub duration: f64,
    /// Start delay (s), ≥ 0.
    pub delay: f64,
}

impl TimeLawConfig {
    /// Validates the fields; `field` is the name of this table in error messages.
    pub fn build(&self, field: &str) -> Result<TimeLaw, ConfigError> {
        TimeLaw::new(
            self.shape,
            positive(&format!("{field}.duration"), self.duration)?,
            non_negative(&format!("{field}.delay"), self.delay)?,
        )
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
        })
    }

    /// The time at which `s` reaches 1 (s).
    pub fn end(&self) -> f64 {
        self.delay + self.duration
    }

    /// `s(t)`, `ṡ(t)`, `s̈(t)`. Allocation-free; NaN `t` gives NaN.
    pub fn eval(&self, t: f64) -> TimeLawSample {
        let big_t = self.duration;
        let tau = (t - self.delay) / big_t;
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
