//! Joint trajectories `q_d(t)`, `q̇_d(t)`, `q̈_d(t)`: a constant configuration or the
//! second-order CLIK generator ([`Clik`]).

use nalgebra::DVector;
use serde::Deserialize;

use super::clik::{Clik, ClikConfig};
use super::error::{finite_list, ClikError, ConfigError};
use super::orientation::OrientationTrajectory;
use crate::model::RobotModel;

/// A joint trajectory, advanced once per control step with [`JointTrajectory::advance_to`].
#[derive(Clone, Debug)]
pub enum JointTrajectory {
    /// `q_d` constant, `q̇_d = q̈_d = 0`.
    Constant { q: DVector<f64>, zero: DVector<f64> },
    /// Second-order CLIK from a tool task and a constant configuration.
    Clik(Box<Clik>),
}

impl JointTrajectory {
    /// A constant `q_d`.
    pub fn constant(q: DVector<f64>) -> Self {
        let zero = DVector::zeros(q.len());
        JointTrajectory::Constant { q, zero }
    }

    /// Brings the trajectory to time `t` (integrates the CLIK state; nothing for a constant).
    /// Allocation-free.
    pub fn advance_to(&mut self, model: &RobotModel, t: f64) -> Result<(), ClikError> {
        match self {
            JointTrajectory::Constant { .. } => Ok(()),
            JointTrajectory::Clik(c) => c.advance_to(model, t),
        }
    }

    /// Evaluates a CLIK generator's task at its progress over the period being integrated
    /// ([`Clik::set_progress`]); nothing for a constant `q_d`.
    pub fn set_progress(&mut self, segment: Option<super::ProgressSegment>) {
        if let JointTrajectory::Clik(c) = self {
            c.set_progress(segment);
        }
    }

    /// The orientation trajectory a CLIK generator makes the tool follow (`None` for a
    /// constant `q_d`): for plotting the orientation error of a null-space reference.
    pub fn clik_orientation(&self) -> Option<OrientationTrajectory> {
        match self {
            JointTrajectory::Constant { .. } => None,
            JointTrajectory::Clik(c) => Some(c.task().orientation()),
        }
    }

    /// `q_d` (n).
    pub fn q(&self) -> &DVector<f64> {
        match self {
            JointTrajectory::Constant { q, .. } => q,
            JointTrajectory::Clik(c) => c.q(),
        }
    }

    /// `q̇_d` (n).
    pub fn qd(&self) -> &DVector<f64> {
        match self {
            JointTrajectory::Constant { zero, .. } => zero,
            JointTrajectory::Clik(c) => c.qd(),
        }
    }

    /// `q̈_d` (n).
    pub fn qdd(&self) -> &DVector<f64> {
        match self {
            JointTrajectory::Constant { zero, .. } => zero,
            JointTrajectory::Clik(c) => c.qdd(),
        }
    }
}

/// Configuration of a joint trajectory, `kind = "constant" | "clik"`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, tag = "kind", rename_all = "snake_case")]
pub enum JointTrajectoryConfig {
    /// `{ kind = "constant", q = [..] }`; without `q`, the start configuration.
    Constant { q: Option<Vec<f64>> },
    /// `{ kind = "clik", posture = [..], task = {..}, .. }`, see [`ClikConfig`].
    Clik(Box<ClikConfig>),
}

impl JointTrajectoryConfig {
    /// Validates and builds, starting at `(t0, q0)`.
    pub fn build(
        &self,
        field: &str,
        model: &RobotModel,
        q0: &DVector<f64>,
        t0: f64,
    ) -> Result<JointTrajectory, ConfigError> {
        match self {
            JointTrajectoryConfig::Constant { q } => {
                let q = match q {
                    Some(q) => {
                        finite_list(&format!("{field}.q"), q, model.nv())?;
                        DVector::from_column_slice(q)
                    }
                    None => {
                        finite_list(&format!("{field}.q0"), q0.as_slice(), model.nv())?;
                        q0.clone()
                    }
                };
                Ok(JointTrajectory::constant(q))
            }
            JointTrajectoryConfig::Clik(c) => Ok(JointTrajectory::Clik(Box::new(
                c.build(field, model, q0, t0)?,
            ))),
        }
    }
}
