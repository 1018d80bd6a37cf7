//! What the bounds cost over a run: the summary's limit figures, accumulated step by step
//! from `q`, `q̇`, the commanded `τ` and the URDF limits.

use nalgebra::DVector;

use super::trace::LimitStatus;
use crate::model::RobotModel;

/// The limit figures of one run (every run has them; the summary shows them when the scene
/// has `[controller.limits]` or a hard stop was hit, [`LimitFigures::shown`]).
#[derive(Clone, Debug, PartialEq)]
pub struct LimitFigures {
    /// Smallest distance of any joint to its position limit over the run (rad or m; negative
    /// beyond it; `∞` when no joint has position limits).
    pub position_margin_min: f64,
    /// Largest `|q̇_i| / v_max,i` over the run (joints with a velocity limit).
    pub velocity_ratio_max: f64,
    /// Largest `|τ_i| / effort_i` of the controller's torque (before the actuator clamps it).
    pub torque_ratio_max: f64,
    /// Times a joint arrived at a hard stop of the engine.
    pub stops_hit: u64,
    /// Control steps on which the actuator clamped at least one torque.
    pub steps_clamped: usize,
    /// Control steps on which the controller held at least one joint at a bound.
    pub steps_limited: usize,
    /// Control steps on which the bounds could not all be met (the box rows relaxed).
    pub steps_infeasible: usize,
    /// Whether the summary shows these figures (the scene has `[controller.limits]` or a
    /// hard stop was hit); they are figures of every run all the same.
    pub shown: bool,
}

impl Default for LimitFigures {
    fn default() -> Self {
        Self {
            position_margin_min: f64::INFINITY,
            velocity_ratio_max: 0.0,
            torque_ratio_max: 0.0,
            stops_hit: 0,
            steps_clamped: 0,
            steps_limited: 0,
            steps_infeasible: 0,
            shown: false,
        }
    }
}

impl LimitFigures {
    /// Adds one step: joint positions `q`, velocities `qd`, commanded torque `tau` (n each),
    /// and the controller's bounds on it (whether it held a joint at a bound, whether the
    /// bounds could all be met), if it has bounds.
    pub fn push(
        &mut self,
        model: &RobotModel,
        q: &DVector<f64>,
        qd: &DVector<f64>,
        tau: &DVector<f64>,
        bounds: Option<&LimitStatus>,
    ) {
        for (i, j) in model.joints.iter().enumerate() {
            let l = &j.limits;
            let margin = (q[i] - l.lower).min(l.upper - q[i]);
            self.position_margin_min = self.position_margin_min.min(margin);
            if l.velocity.is_finite() {
                self.velocity_ratio_max = self.velocity_ratio_max.max(qd[i].abs() / l.velocity);
            }
            if l.effort.is_finite() {
                self.torque_ratio_max = self.torque_ratio_max.max(tau[i].abs() / l.effort);
            }
        }
        self.steps_limited += usize::from(bounds.is_some_and(|b| b.active > 0));
        self.steps_infeasible += usize::from(bounds.is_some_and(|b| b.infeasible));
    }

    /// The summary rows of these figures.
    pub(crate) fn rows(&self) -> Vec<(String, String)> {
        vec![
            (
                "min distance to a position limit".into(),
                format!("{:.4} rad", self.position_margin_min),
            ),
            (
                "max |q̇|/limit".into(),
                format!("{:.3}", self.velocity_ratio_max),
            ),
            (
                "max |τ|/effort (commanded)".into(),
                format!("{:.3}", self.torque_ratio_max),
            ),
            ("hard stops hit".into(), format!("{}", self.stops_hit)),
            ("steps clamped".into(), format!("{}", self.steps_clamped)),
            (
                "steps with a bound active".into(),
                format!("{}", self.steps_limited),
            ),
            (
                "steps with infeasible bounds".into(),
                format!("{}", self.steps_infeasible),
            ),
        ]
    }
}
