//! The joint-torque interface of a [`SimWorld`] (the clamp to the URDF efforts, the joint
//! damping's per-step update, link forces) and the stages of its step that apply them.

use nalgebra::{DVector, Isometry3, Vector3};

use super::convert::{pose_to_na, to_glam, to_na};
use super::joint::{Effort, EngineJoint};
use super::soft::StepTiming;
use super::world::SimWorld;
use super::SimError;

impl SimWorld {
    /// Sets the joint torques `τ` (n) of the next step, clamped to the URDF effort limits
    /// (`|τ_i| ≤ effort_i`, the actuator's saturation; not with `clamp_torques = false`);
    /// returns how many joints were clamped. The clamped torque is what
    /// [`SimWorld::applied_torques`] returns and what the step applies.
    pub fn apply_joint_torques(&mut self, tau: &DVector<f64>) -> Result<usize, SimError> {
        self.check_len("tau", tau)?;
        let mut count = 0;
        for (k, joint) in self.model.joints.iter().enumerate() {
            let lim = if self.config.clamp_torques {
                joint.limits.effort
            } else {
                f64::INFINITY
            };
            let t = tau[k].clamp(-lim, lim);
            self.torque.saturated[k] = t != tau[k];
            count += usize::from(self.torque.saturated[k]);
            self.torque.tau[k] = t;
        }
        Ok(count)
    }

    /// Each damped joint's implicit-damping diagonal at the step's start `q`
    /// (`JointLosses::update`).
    pub(super) fn update_joint_losses(&mut self) -> Result<(), SimError> {
        if !self.torque.losses.any_damped() {
            return Ok(());
        }
        let (mb, _) = self
            .world
            .multibody_joints
            .get_mut(self.mb_handle)
            .ok_or(SimError::Engine("multibody missing"))?;
        let (model, data, q) = (&self.model, &mut self.data, &self.buf.q_start);
        self.torque.losses.update(model, data, q, mb, &self.dof)
    }

    /// The clamped torque applied at the next (or last) step (n).
    pub fn applied_torques(&self) -> &DVector<f64> {
        &self.torque.tau
    }

    /// Steps in which at least one joint torque was clamped.
    pub fn saturated_steps(&self) -> u64 {
        self.torque.saturated_steps
    }

    /// Steps in which each joint's torque was clamped (n).
    pub fn saturated_steps_per_joint(&self) -> &[u64] {
        &self.torque.saturated_steps_joint
    }

    /// Which joints sit at a hard stop after the last step (n; all `false` without
    /// `joint_limits`), within [`STOP_TOLERANCE`](super::STOP_TOLERANCE) of the limit.
    pub fn at_stop(&self) -> &[bool] {
        &self.stops.at_stop
    }

    /// Times any joint arrived at a hard stop.
    pub fn stop_hits(&self) -> u64 {
        self.stops.hits.iter().sum()
    }

    /// Adds an external force `force` (N, world frame) at the world point `point` (m) of
    /// body `body` for the next step only (forces accumulate until the step).
    pub fn add_link_force(
        &mut self,
        body: usize,
        point: &Vector3<f64>,
        force: &Vector3<f64>,
    ) -> Result<(), SimError> {
        if body >= self.bodies.len() {
            return Err(SimError::NoSuchBody {
                body,
                last: self.nv(),
            });
        }
        if point.iter().chain(force.iter()).any(|x| !x.is_finite()) {
            return Err(SimError::NotFinite("link force"));
        }
        self.ext.ext_force[body] += force;
        self.ext.ext_moment[body] += point.cross(force);
        Ok(())
    }

    /// Pose of model body `body` in the world (= robot base) frame: its body frame.
    pub fn link_pose(&self, body: usize) -> Result<Isometry3<f64>, SimError> {
        let h = self.body_handle(body)?;
        Ok(pose_to_na(self.world.bodies[h].position()))
    }

    /// The soft-tissue contact patches at the step's start and their forces on link and
    /// obstacle (the mean over the step's substeps, `soft.rs`), held over the step.
    pub(super) fn apply_soft_contacts(&mut self) {
        let timing = StepTiming {
            dt: self.config.dt,
            substeps: self.config.substeps,
        };
        self.soft
            .compute(&self.world, &self.robot_colliders, &self.obstacles, timing);
        self.soft
            .apply(&mut self.world.bodies, &self.world.colliders);
    }

    /// Counts the step as saturated (and each clamped joint's) if the last
    /// [`SimWorld::apply_joint_torques`] clamped a torque.
    pub(super) fn count_saturation(&mut self) {
        if self.torque.saturated.iter().any(|s| *s) {
            self.torque.saturated_steps += 1;
        }
        for (k, s) in self.torque.saturated.iter().enumerate() {
            if *s {
                self.torque.saturated_steps_joint[k] += 1;
            }
        }
    }

    /// The clamped joint torque of each joint on its two bodies: a torque `±τ·axis` (revolute), or equal and opposite forces at the joint
    /// (prismatic: a pure joint force).
    pub(super) fn apply_joint_efforts(&mut self) {
        for (k, joint) in self.model.joints.iter().enumerate() {
            let (child, parent) = (self.bodies[k + 1], self.bodies[k]);
            let pose = *self.world.bodies[child].position();
            let axis = pose.rotation * to_glam(&joint.axis.into_inner());
            let t = self.torque.tau[k];
            match EngineJoint::of(joint.kind).effort {
                Effort::Torque => {
                    self.world.bodies[child].add_torque(axis * t, false);
                    self.world.bodies[parent].add_torque(axis * (-t), false);
                }
                Effort::Force => {
                    let p = pose.translation;
                    self.world.bodies[child].add_force_at_point(axis * t, p, false);
                    self.world.bodies[parent].add_force_at_point(axis * (-t), p, false);
                }
            }
        }
    }

    /// The link forces accumulated by [`SimWorld::add_link_force`]: the force at the body's
    /// centre of mass plus the moment that makes the total moment about the origin right;
    /// the accumulators are cleared.
    pub(super) fn apply_link_forces(&mut self) {
        for (b, h) in self.bodies.iter().enumerate() {
            let f = self.ext.ext_force[b];
            if f == Vector3::zeros() && self.ext.ext_moment[b] == Vector3::zeros() {
                continue;
            }
            let rb = &mut self.world.bodies[*h];
            let c = to_na(rb.center_of_mass());
            let m = self.ext.ext_moment[b] - c.cross(&f);
            rb.add_force(to_glam(&f), false);
            rb.add_torque(to_glam(&m), false);
            self.ext.ext_force[b] = Vector3::zeros();
            self.ext.ext_moment[b] = Vector3::zeros();
        }
    }

    /// Clears the forces and torques of the step on the links and the obstacles.
    pub(super) fn reset_forces(&mut self) {
        for h in &self.bodies {
            let rb = &mut self.world.bodies[*h];
            rb.reset_forces(false);
            rb.reset_torques(false);
        }
        self.obstacles.reset_forces(&mut self.world.bodies);
    }

    /// The contacts on the robot's links after Rapier's step, the soft patches included.
    pub(super) fn read_contacts(&mut self) {
        let (world, colliders) = (&self.world, &self.robot_colliders);
        self.contacts
            .collect(world, colliders, &self.obstacles, self.config.dt);
        self.soft.append_to(&mut self.contacts);
    }

    /// Which joints sit at a hard stop after the step (from `q` in the state buffer, which
    /// `check_state` has just read).
    pub(super) fn update_stops(&mut self) {
        if self.stops.enabled {
            self.stops.update(&self.model, self.buf.q.as_slice());
        }
    }
}
