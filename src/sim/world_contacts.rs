//! The contact read-out of a [`SimWorld`]: the contacts on the robot's links after a step and
//! the joint torque `τ_ext` they cause.

use nalgebra::{DVector, Vector3};

use super::contacts::{add_point_torque, LinkContact};
use super::soft::SoftPatch;
use super::soft_chatter::SoftChatter;
use super::world::SimWorld;
use super::SimError;
use crate::dynamics::forward_kinematics;

/// Contacts on the robot's links (`LinkContacts`, `src/sim/contacts.rs`) and the joint torque
/// they cause.
impl SimWorld {
    /// The contacts on robot links after the last step.
    pub fn contacts(&self) -> &[LinkContact] {
        &self.contacts.list
    }

    /// The soft-tissue contact patches of the last step (obstacles with a
    /// [`Compliance`](super::Compliance)), one per contact region (a link and an obstacle
    /// part) in contact: their force is computed at the step's start as the mean over the
    /// step's substeps and held over it; they are also in [`SimWorld::contacts`].
    pub fn soft_contacts(&self) -> &[SoftPatch] {
        self.soft.list()
    }

    /// The soft contact regions found chattering at the last step ([`SoftChatter`]: each
    /// reported once, when its returns to contact reach
    /// [`CHATTER_RETURNS`](super::CHATTER_RETURNS)); empty at most steps.
    pub fn soft_chatter(&self) -> &[SoftChatter] {
        &self.soft.chatter.list
    }

    /// Contacts left out of [`SimWorld::contacts`] at the last step because more than
    /// [`MAX_CONTACTS`](super::MAX_CONTACTS) were found.
    pub fn dropped_contacts(&self) -> usize {
        self.contacts.dropped
    }

    /// Total contact force on the robot after the last step (N, world frame).
    pub fn total_contact_force(&self) -> Vector3<f64> {
        self.contacts.list.iter().map(|c| c.force).sum()
    }

    /// Joint torque of the last step's contacts, `τ_ext = −Σ_c J_c(p_c)ᵀ F_c` (n), Eq. (11)
    /// sign: `M q̈ + C q̇ + g + τ_ext = τ`: the generalized force the engine applied.
    ///
    /// `J_c` is the linear part (3×n) of the point Jacobian of `p_c` on its link where Rapier
    /// built it: at the `q` of the step's start, `p_c` = the link's centre of mass there plus
    /// the solver's frozen lever arm ([`LinkContact::lever`]). `F_c` is the impulse summed
    /// over the substeps divided by `dt`.
    pub fn contact_joint_torque(&mut self, tau_ext: &mut DVector<f64>) -> Result<(), SimError> {
        if tau_ext.len() != self.nv() {
            return Err(SimError::WrongLength {
                what: "tau_ext",
                got: tau_ext.len(),
                expected: self.nv(),
            });
        }
        forward_kinematics(&self.model, &mut self.data, &self.buf.q_start);
        tau_ext.fill(0.0);
        let (model, data, jac) = (&self.model, &self.data, &mut self.jac);
        for c in &self.contacts.list {
            let com = data.o_p[c.body] + data.o_r[c.body] * model.bodies[c.body].inertia.com();
            let p = com + c.lever;
            add_point_torque((model, data, &mut *jac), c.body, &p, &c.force, tau_ext);
        }
        Ok(())
    }

    /// Keeps `q` at the start of the step ([`SimWorld::contact_joint_torque`] needs it).
    pub(super) fn save_step_start(&mut self) -> Result<(), SimError> {
        self.read_state_buffers()?;
        self.buf.q_start.copy_from(&self.buf.q);
        Ok(())
    }

    /// Our forward kinematics (`self.data`) at the engine's current `q`.
    pub(super) fn kinematics_at_engine_state(&mut self) -> Result<(), SimError> {
        self.read_state_buffers()?;
        forward_kinematics(&self.model, &mut self.data, &self.buf.q);
        Ok(())
    }
}
