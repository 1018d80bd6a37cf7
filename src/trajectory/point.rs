//! Cartesian point trajectories: `x_d(t)`, `ẋ_d(t)`, `ẍ_d(t)` (3-vectors, m, m/s, m/s²).

use nalgebra::Vector3;
use serde::Deserialize;

use super::error::{finite_list, ConfigError};
use super::time_law::{TimeLaw, TimeLawConfig};

/// Desired position, velocity and acceleration of a point at one time (base frame).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointSample {
    pub x: Vector3<f64>,
    pub dx: Vector3<f64>,
    pub ddx: Vector3<f64>,
}

/// A point trajectory.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PointTrajectory {
    /// `x_d = x`, `ẋ_d = ẍ_d = 0`.
    Constant(Vector3<f64>),
    /// The straight line `x_d = (1 − s(t)) x_i + s(t) x_f` (exactly `x_i`, `x_f` at the ends),
    /// `ẋ_d = ṡ(x_f − x_i)`, `ẍ_d = s̈(x_f − x_i)`.
    Line {
        from: Vector3<f64>,
        to: Vector3<f64>,
        law: TimeLaw,
    },
}

impl PointTrajectory {
    /// Whether the desired values lose smoothness in `(a, b]` ([`TimeLaw::breaks_in`]).
    pub fn breaks_in(&self, a: f64, b: f64) -> bool {
        match self {
            PointTrajectory::Constant(_) => false,
            PointTrajectory::Line { law, .. } => law.breaks_in(a, b),
        }
    }

    /// The desired values at `t`. Allocation-free.
    pub fn eval(&self, t: f64) -> PointSample {
        match *self {
            PointTrajectory::Constant(x) => PointSample {
                x,
                dx: Vector3::zeros(),
                ddx: Vector3::zeros(),
            },
            PointTrajectory::Line { from, to, law } => {
                let s = law.eval(t);
                let d = to - from;
                PointSample {
                    x: from * (1.0 - s.s) + to * s.s,
                    dx: d * s.ds,
                    ddx: d * s.dds,
                }
            }
        }
    }
}

/// Configuration of a point trajectory, `kind = "constant" | "line"`. A missing `position`
/// or `from` means the tool position at the start configuration.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, tag = "kind", rename_all = "snake_case")]
pub enum PointTrajectoryConfig {
    /// `{ kind = "constant", position = [x, y, z] }`.
    Constant { position: Option<Vec<f64>> },
    /// `{ kind = "line", from = [..], to = [..], time_law = { shape = "quintic", duration = 6 } }`.
    Line {
        from: Option<Vec<f64>>,
        to: Vec<f64>,
        time_law: TimeLawConfig,
    },
}

/// A validated 3-vector from a config list.
pub(crate) fn vector3(field: &str, v: &[f64]) -> Result<Vector3<f64>, ConfigError> {
    finite_list(field, v, 3)?;
    Ok(Vector3::new(v[0], v[1], v[2]))
}

impl PointTrajectoryConfig {
    /// Validates and builds; `field` names this table in errors, `start` is the tool
    /// position at the start configuration (used when `position`/`from` are missing).
    pub fn build(&self, field: &str, start: Vector3<f64>) -> Result<PointTrajectory, ConfigError> {
        let or_start = |name: &str, v: &Option<Vec<f64>>| match v {
            Some(v) => vector3(&format!("{field}.{name}"), v),
            None => Ok(start),
        };
        match self {
            PointTrajectoryConfig::Constant { position } => {
                Ok(PointTrajectory::Constant(or_start("position", position)?))
            }
            PointTrajectoryConfig::Line { from, to, time_law } => Ok(PointTrajectory::Line {
                from: or_start("from", from)?,
                to: vector3(&format!("{field}.to"), to)?,
                law: time_law.build(&format!("{field}.time_law"))?,
            }),
        }
    }
}
