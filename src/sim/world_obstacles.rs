//! Adding obstacles to a [`SimWorld`], driving them and reading them back.

use nalgebra::{Isometry3, Vector3};
use rapier3d_f64::prelude::{ColliderHandle, RigidBodyHandle};

use super::convert::{pose_to_na, to_glam, to_na};
use super::obstacle::ObstacleSpec;
use super::world::SimWorld;
use super::SimError;

/// Obstacles (`Obstacles`, `src/sim/obstacles.rs`): adding, driving, reading back.
impl SimWorld {
    /// Adds an obstacle ([`ObstacleSpec::validate`]): a rigid body at `spec.pose` with one
    /// collider per part, placed relative to the body as the part is in the obstacle frame;
    /// returns its index.
    pub fn add_obstacle(&mut self, spec: ObstacleSpec) -> Result<usize, SimError> {
        let friction = self.config.obstacle_friction;
        let (bodies, colliders) = (&mut self.world.bodies, &mut self.world.colliders);
        self.obstacles.add(spec, bodies, colliders, friction)
    }

    /// The Rapier colliders of obstacle `i`, one per part in the order of its spec's parts
    /// (their shapes and poses, in [`SimWorld::physics`]'s collider set, are what collides).
    pub fn obstacle_colliders(&self, i: usize) -> Result<&[ColliderHandle], SimError> {
        Ok(&self.obstacles.get(i)?.colliders)
    }

    /// The rigid body of obstacle `i` (its velocities are what [`Proximity`](super::Proximity)
    /// reads at the closest points).
    pub fn obstacle_body(&self, i: usize) -> Result<RigidBodyHandle, SimError> {
        Ok(self.obstacles.get(i)?.body)
    }

    /// Every collider of the robot with the index of the body it is fixed on (the URDF
    /// collision shapes the engine loaded, in the model's order).
    pub fn link_colliders(&self) -> &[(ColliderHandle, usize)] {
        &self.robot_colliders
    }

    /// Number of obstacles.
    pub fn num_obstacles(&self) -> usize {
        self.obstacles.len()
    }

    /// The spec obstacle `i` was made from.
    pub fn obstacle_spec(&self, i: usize) -> Result<&ObstacleSpec, SimError> {
        Ok(&self.obstacles.get(i)?.spec)
    }

    /// Sets the driver pose of obstacle `i` for the next step (world frame). The driver's
    /// velocity for the coupling's damping is the difference to the previous driver pose
    /// over `dt`. A virtual obstacle moves there exactly during the step.
    pub fn set_obstacle_driver(&mut self, i: usize, pose: &Isometry3<f64>) -> Result<(), SimError> {
        if pose.translation.vector.iter().any(|x| !x.is_finite())
            || !pose.rotation.coords.iter().all(|x| x.is_finite())
        {
            return Err(SimError::NotFinite("driver pose"));
        }
        self.obstacles.set_driver(i, pose, &mut self.world.bodies)
    }

    /// Sets the linear velocity (m/s, world frame) of obstacle `i`'s body, e.g. to throw a
    /// free body at the robot.
    pub fn set_obstacle_velocity(&mut self, i: usize, v: &Vector3<f64>) -> Result<(), SimError> {
        if v.iter().any(|x| !x.is_finite()) {
            return Err(SimError::NotFinite("obstacle velocity"));
        }
        let o = self.obstacles.get(i)?;
        self.world.bodies[o.body].set_linvel(to_glam(v), true);
        Ok(())
    }

    /// The linear velocity (m/s, world frame) of obstacle `i`'s centre of mass.
    pub fn obstacle_velocity(&self, i: usize) -> Result<Vector3<f64>, SimError> {
        let o = self.obstacles.get(i)?;
        Ok(to_na(self.world.bodies[o.body].linvel()))
    }

    /// The pose of obstacle `i`'s frame in the world.
    pub fn obstacle_pose(&self, i: usize) -> Result<Isometry3<f64>, SimError> {
        let o = self.obstacles.get(i)?;
        Ok(pose_to_na(self.world.bodies[o.body].position()))
    }

    /// The coupling force (N) and torque (N·m) applied to obstacle `i` at the last step
    /// (world frame, force at its centre of mass).
    pub fn obstacle_coupling(&self, i: usize) -> Result<(Vector3<f64>, Vector3<f64>), SimError> {
        let o = self.obstacles.get(i)?;
        Ok((o.force, o.torque))
    }

    /// The mass of obstacle `i` (kg).
    pub fn obstacle_mass(&self, i: usize) -> Result<f64, SimError> {
        let o = self.obstacles.get(i)?;
        Ok(self.world.bodies[o.body].mass())
    }
}
