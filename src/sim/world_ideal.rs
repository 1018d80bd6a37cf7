//! The ideal contact of a [`SimWorld`]: the paper's spring at one robot point, applied as a
//! link force at each step's start.

use nalgebra::DVector;

use super::contacts::add_point_torque;
use super::ideal::{ideal_force, IdealContact, IdealContactState};
use super::shape::ObstacleShape;
use super::world::SimWorld;
use super::SimError;
use crate::dynamics::point_position;

/// The ideal contact (`IdealContactModel`, `src/sim/ideal.rs`).
impl SimWorld {
    /// Sets (or with `None` removes) the ideal contact model. Its obstacle's parts must
    /// be capsules or spheres.
    pub fn set_ideal_contact(&mut self, ideal: Option<IdealContact>) -> Result<(), SimError> {
        if let Some(ic) = &ideal {
            let o = self.obstacles.get(ic.obstacle)?;
            if o.spec.parts.iter().any(|p| {
                !matches!(
                    p.shape,
                    ObstacleShape::Capsule { .. } | ObstacleShape::Sphere { .. }
                )
            }) {
                return Err(SimError::Obstacle(
                    "the ideal contact needs capsule or sphere parts".into(),
                ));
            }
            if ic.point.body > self.nv() || ic.point.body == 0 {
                return Err(SimError::NoSuchBody {
                    body: ic.point.body,
                    last: self.nv(),
                });
            }
            if !(ic.stiffness.is_finite() && ic.stiffness >= 0.0) {
                return Err(SimError::Obstacle("stiffness must be >= 0".into()));
            }
        }
        self.ideal.set(ideal);
        Ok(())
    }

    /// The ideal contact force of the last step, if the model is set.
    pub fn ideal_contact(&self) -> Option<IdealContactState> {
        self.ideal.state
    }

    /// Joint torque of the last step's ideal contact force, `τ_ext = −J_c(p)ᵀ F` (n, Eq. 11
    /// sign), at the engine's `q` before that step; zero without the ideal model.
    pub fn ideal_joint_torque(&self, tau_ext: &mut DVector<f64>) -> Result<(), SimError> {
        if tau_ext.len() != self.nv() {
            return Err(SimError::WrongLength {
                what: "tau_ext",
                got: tau_ext.len(),
                expected: self.nv(),
            });
        }
        if self.ideal.state.is_some() {
            tau_ext.copy_from(&self.ideal.tau);
        } else {
            tau_ext.fill(0.0);
        }
        Ok(())
    }

    /// Computes the ideal contact force at the current state ([`ideal_force`]), its joint
    /// torque, and adds it as a link force for the step.
    pub(super) fn apply_ideal_contact(&mut self) -> Result<(), SimError> {
        let Some(ic) = self.ideal.contact else {
            return Ok(());
        };
        self.kinematics_at_engine_state()?;
        let p = point_position(&self.data, &ic.point);
        let state = ideal_force(self.obstacles.get(ic.obstacle)?, &p, ic.stiffness);
        self.ideal.state = Some(state);
        self.ideal.tau.fill(0.0);
        if state.penetration > 0.0 {
            let ws = (&self.model, &self.data, &mut self.jac);
            let tau = &mut self.ideal.tau;
            add_point_torque(ws, ic.point.body, &p, &state.force, tau);
            self.add_link_force(ic.point.body, &p, &state.force)?;
        }
        Ok(())
    }
}
