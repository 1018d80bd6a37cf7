//! Hard stops: which joints sit at a URDF position limit after an engine step, and how often
//! a stop was hit. With `EngineConfig::joint_limits` the limits are Rapier multibody joint
//! limits (a velocity constraint that only acts once the coordinate is past the limit), so a
//! joint reaching its stop rests within a fraction of a milliradian of it.

use crate::model::RobotModel;

/// A joint counts as "at its stop" within this distance of the limit (rad, or m for a
/// prismatic joint): Rapier lets the coordinate pass the limit by about one step's motion
/// before its limit constraint pushes it back.
pub const STOP_TOLERANCE: f64 = 1e-4;

/// Per-joint stop state and counters (n each).
#[derive(Clone, Debug)]
pub(crate) struct JointStops {
    /// Whether the engine enforces the limits at all.
    pub enabled: bool,
    /// Whether joint `i` is at a stop after the last step (n).
    pub at_stop: Vec<bool>,
    /// Times joint `i` arrived at a stop (n).
    pub hits: Vec<u64>,
}

impl JointStops {
    /// No joint at a stop, no hit, for `n` joints.
    pub fn new(n: usize, enabled: bool) -> Self {
        Self {
            enabled,
            at_stop: vec![false; n],
            hits: vec![0; n],
        }
    }

    /// Updates the state from the joint positions `q` (n) after a step; a joint arriving at
    /// either limit is a hit.
    pub fn update(&mut self, model: &RobotModel, q: &[f64]) {
        if !self.enabled {
            return;
        }
        for (i, j) in model.joints.iter().enumerate() {
            let l = &j.limits;
            let at = q[i] <= l.lower + STOP_TOLERANCE || q[i] >= l.upper - STOP_TOLERANCE;
            if at && !self.at_stop[i] {
                self.hits[i] += 1;
            }
            self.at_stop[i] = at;
        }
    }
}
