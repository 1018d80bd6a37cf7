//! Adding obstacles to a [`SimWorld`], driving them and reading them back.

use nalgebra::{Isometry3, Vector3};
use rapier3d_f64::prelude::{ColliderHandle, RigidBodyHandle};

use super::convert::{pose_to_na, to_glam, to_na};
use super::obstacle::ObstacleSpec;
use super::obstacle_handle::ObstacleHandle;
use super::world::SimWorld;
use super::SimError;

/// Obstacles (`Obstacles`, `src/sim/obstacle_set.rs`): adding, driving, reading back, each
/// by its [`ObstacleHandle`].
impl SimWorld {
    /// Adds an obstacle ([`ObstacleSpec::validate`]): a rigid body at `spec.pose` with one
    /// collider per part, placed relative to the body as the part is in the obstacle frame;
    /// returns its handle.
    ///
    /// Soft contact ([`ObstacleSpec::compliance`]) needs solid link colliders: an error when
    /// a link's collider is a triangle mesh (`MeshCollision::Trimesh`, which has no inside).
    pub fn add_obstacle(&mut self, spec: ObstacleSpec) -> Result<ObstacleHandle, SimError> {
        if spec.compliance.is_some() {
            self.check_solid_links(&spec.name)?;
        }
        let friction = self.config.obstacle_friction;
        let (bodies, colliders) = (&mut self.world.bodies, &mut self.world.colliders);
        self.obstacles.add(spec, bodies, colliders, friction)
    }

    /// An error naming the first link whose collider is a triangle mesh, for the soft
    /// obstacle `name`.
    fn check_solid_links(&self, name: &str) -> Result<(), SimError> {
        let colliders = &self.world.colliders;
        let mesh = self
            .robot_colliders
            .iter()
            .find(|(h, _)| colliders[*h].shape().as_trimesh().is_some());
        match mesh {
            Some(&(_, body)) => Err(SimError::Obstacle(format!(
                "{name}: soft contact needs solid link colliders, but link {:?} is a triangle \
                 mesh (engine.mesh_collision = \"trimesh\"); use \"convex_hull\" or \
                 \"decomposition\"",
                self.model.bodies[body].name
            ))),
            None => Ok(()),
        }
    }

    /// The Rapier colliders of obstacle `h`, one per part in the order of its spec's parts
    /// (their shapes and poses, in [`SimWorld::physics`]'s collider set, are what collides).
    pub fn obstacle_colliders(&self, h: ObstacleHandle) -> Result<&[ColliderHandle], SimError> {
        Ok(&self.obstacles.get(h)?.colliders)
    }

    /// The rigid body of obstacle `h` (its velocities are what [`Proximity`](super::Proximity)
    /// reads at the closest points).
    pub fn obstacle_body(&self, h: ObstacleHandle) -> Result<RigidBodyHandle, SimError> {
        Ok(self.obstacles.get(h)?.body)
    }

    /// Every collider of the robot with the index of the body it is fixed on (the URDF
    /// collision shapes the engine loaded, in the model's order).
    pub fn link_colliders(&self) -> &[(ColliderHandle, usize)] {
        &self.robot_colliders
    }

    /// The handle of every obstacle, in the order they were added (the iterator does not
    /// borrow the world).
    pub fn obstacle_handles(&self) -> impl Iterator<Item = ObstacleHandle> + use<> {
        self.obstacles.handles()
    }

    /// The obstacle added `index`-th (from 0), if there is one: the handle of an obstacle
    /// numbered by its order, as the controller's avoidance pairs number them.
    pub fn obstacle_handle(&self, index: usize) -> Option<ObstacleHandle> {
        self.obstacles.handles().nth(index)
    }

    /// The first obstacle whose spec is named `name`, if any.
    pub fn obstacle_named(&self, name: &str) -> Option<ObstacleHandle> {
        let named = |h: &ObstacleHandle| self.obstacles.get(*h).is_ok_and(|o| o.spec.name == name);
        self.obstacles.handles().find(named)
    }

    /// The spec obstacle `h` was made from.
    pub fn obstacle_spec(&self, h: ObstacleHandle) -> Result<&ObstacleSpec, SimError> {
        Ok(&self.obstacles.get(h)?.spec)
    }

    /// Sets the driver pose of obstacle `h` for the next step (world frame). The driver's
    /// velocity for the coupling's damping is the difference to the previous driver pose
    /// over `dt`. A virtual obstacle moves there exactly during the step.
    pub fn set_obstacle_driver(
        &mut self,
        h: ObstacleHandle,
        pose: &Isometry3<f64>,
    ) -> Result<(), SimError> {
        if pose.translation.vector.iter().any(|x| !x.is_finite())
            || !pose.rotation.coords.iter().all(|x| x.is_finite())
        {
            return Err(SimError::NotFinite("driver pose"));
        }
        self.obstacles.set_driver(h, pose, &mut self.world.bodies)
    }

    /// Sets the linear velocity (m/s, world frame) of obstacle `h`'s body, e.g. to throw a
    /// free body at the robot.
    pub fn set_obstacle_velocity(
        &mut self,
        h: ObstacleHandle,
        v: &Vector3<f64>,
    ) -> Result<(), SimError> {
        if v.iter().any(|x| !x.is_finite()) {
            return Err(SimError::NotFinite("obstacle velocity"));
        }
        let o = self.obstacles.get(h)?;
        self.world.bodies[o.body].set_linvel(to_glam(v), true);
        Ok(())
    }

    /// The linear velocity (m/s, world frame) of obstacle `h`'s centre of mass.
    pub fn obstacle_velocity(&self, h: ObstacleHandle) -> Result<Vector3<f64>, SimError> {
        let o = self.obstacles.get(h)?;
        Ok(to_na(self.world.bodies[o.body].linvel()))
    }

    /// The pose of obstacle `h`'s frame in the world.
    pub fn obstacle_pose(&self, h: ObstacleHandle) -> Result<Isometry3<f64>, SimError> {
        let o = self.obstacles.get(h)?;
        Ok(pose_to_na(self.world.bodies[o.body].position()))
    }

    /// The coupling force (N) and torque (N·m) applied to obstacle `h` at the last step
    /// (world frame, force at its centre of mass).
    pub fn obstacle_coupling(
        &self,
        h: ObstacleHandle,
    ) -> Result<(Vector3<f64>, Vector3<f64>), SimError> {
        let o = self.obstacles.get(h)?;
        Ok((o.force, o.torque))
    }

    /// The mass of obstacle `h` (kg).
    pub fn obstacle_mass(&self, h: ObstacleHandle) -> Result<f64, SimError> {
        let o = self.obstacles.get(h)?;
        Ok(self.world.bodies[o.body].mass())
    }
}
