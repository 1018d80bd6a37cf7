//! The obstacles of a world: each a Rapier rigid body with one collider per part, its
//! driver pose and its coupling spring. The set owns its handles; the world's rigid-body
//! and collider sets are passed in.

use std::collections::HashMap;

use nalgebra::{Isometry3, Point3, Vector3};
use rapier3d_f64::prelude::{
    ActiveHooks, ColliderHandle, ColliderSet, InteractionGroups, RigidBodyBuilder, RigidBodyHandle,
    RigidBodySet,
};

use super::convert::{pose_to_glam, pose_to_na, to_glam, to_na};
use super::groups::obstacle_groups;
use super::obstacle::{Compliance, ObstacleMode, ObstacleSpec};
use super::obstacle_handle::ObstacleHandle;
use super::SimError;

/// An obstacle in the world.
#[derive(Clone, Debug)]
pub(crate) struct Obstacle {
    /// What it was made from (its parts are its colliders' shapes and placements).
    pub(crate) spec: ObstacleSpec,
    /// Its rigid body.
    pub(crate) body: RigidBodyHandle,
    /// One collider per part, in the order of `spec.parts`.
    pub(crate) colliders: Vec<ColliderHandle>,
    /// Driver pose and the one before (world).
    pub(crate) driver: Isometry3<f64>,
    driver_prev: Isometry3<f64>,
    /// Spring constants: translational `k`, `c`; rotational `k_r`, `c_r`.
    k: f64,
    c: f64,
    k_rot: f64,
    c_rot: f64,
    /// Coupling force (N) and torque (N·m) applied to the obstacle at the last step.
    pub(crate) force: Vector3<f64>,
    pub(crate) torque: Vector3<f64>,
}

/// The obstacles of a world, indexed from 0 in the order they were added.
#[derive(Clone, Debug, Default)]
pub(crate) struct Obstacles {
    list: Vec<Obstacle>,
    /// The obstacle of each obstacle collider, filled as they are added (the contact
    /// readers look every robot–obstacle pair up each step).
    by_collider: HashMap<ColliderHandle, ObstacleHandle>,
}

impl Obstacles {
    /// The handle of every obstacle, in the order they were added.
    pub(crate) fn handles(&self) -> impl Iterator<Item = ObstacleHandle> + use<> {
        (0..self.list.len()).map(ObstacleHandle)
    }

    /// Obstacle `h`.
    pub(crate) fn get(&self, h: ObstacleHandle) -> Result<&Obstacle, SimError> {
        self.list.get(h.0).ok_or(SimError::NoSuchObstacle(h.0))
    }

    /// Whether any obstacle has soft-tissue contact.
    pub(crate) fn any_compliant(&self) -> bool {
        self.list.iter().any(|o| o.spec.compliance.is_some())
    }

    /// The compliance of obstacle `h`, if it has soft-tissue contact.
    pub(crate) fn compliance(&self, h: ObstacleHandle) -> Option<Compliance> {
        self.list.get(h.0).and_then(|o| o.spec.compliance)
    }

    /// The obstacle collider `h` belongs to, if any.
    pub(crate) fn of_collider(&self, h: ColliderHandle) -> Option<ObstacleHandle> {
        self.by_collider.get(&h).copied()
    }

    /// Adds an obstacle ([`ObstacleSpec::validate`]): a rigid body at `spec.pose` with one
    /// collider per part (of `friction`), placed relative to the body as the part is in the
    /// obstacle frame; returns its handle.
    pub(crate) fn add(
        &mut self,
        spec: ObstacleSpec,
        bodies: &mut RigidBodySet,
        colliders: &mut ColliderSet,
        friction: f64,
    ) -> Result<ObstacleHandle, SimError> {
        spec.validate()?;
        let body = bodies.insert(obstacle_body(&spec));
        let groups = match spec.mode {
            ObstacleMode::Virtual => InteractionGroups::none(),
            _ => obstacle_groups(),
        };
        let mut handles = Vec::with_capacity(spec.parts.len());
        for part in &spec.parts {
            let mut col = part
                .collider()
                .density(spec.density)
                .friction(friction)
                .collision_groups(groups);
            if spec.compliance.is_some() {
                // Contacts still detected, not solved (the soft contact's penalty force acts
                // instead); a pair with hooks is never recycled, so its points are fresh.
                col = col
                    .solver_groups(InteractionGroups::none())
                    .active_hooks(ActiveHooks::FILTER_CONTACT_PAIRS);
            }
            let col = col.build();
            handles.push(colliders.insert_with_parent(col, body, bodies));
        }
        let rb = &mut bodies[body];
        rb.recompute_mass_properties_from_colliders(colliders);
        let m = rb.mass();
        let i_max = rb
            .mass_properties()
            .local_mprops
            .principal_inertia()
            .max_element();
        let (k, c, k_rot, c_rot) = coupling_constants(&spec.mode, m, i_max);
        let driver = spec.pose;
        let handle = ObstacleHandle(self.list.len());
        self.by_collider
            .extend(handles.iter().map(|&h| (h, handle)));
        self.list.push(Obstacle {
            spec,
            body,
            colliders: handles,
            driver,
            driver_prev: driver,
            k,
            c,
            k_rot,
            c_rot,
            force: Vector3::zeros(),
            torque: Vector3::zeros(),
        });
        Ok(handle)
    }

    /// Sets the driver pose of obstacle `h` for the next step; a virtual obstacle's body
    /// moves there exactly during the step.
    pub(crate) fn set_driver(
        &mut self,
        h: ObstacleHandle,
        pose: &Isometry3<f64>,
        bodies: &mut RigidBodySet,
    ) -> Result<(), SimError> {
        let o = self
            .list
            .get_mut(h.0)
            .ok_or(SimError::NoSuchObstacle(h.0))?;
        o.driver_prev = o.driver;
        o.driver = *pose;
        if o.spec.mode == ObstacleMode::Virtual {
            bodies[o.body].set_next_kinematic_position(pose_to_glam(pose));
        }
        Ok(())
    }

    /// Adds each coupled obstacle's spring-damper force and torque towards its driver
    /// (explicit, at the state before the step; velocities of the driver from its last two
    /// poses over `dt`).
    pub(crate) fn apply_couplings(&mut self, bodies: &mut RigidBodySet, dt: f64) {
        for o in &mut self.list {
            if !matches!(o.spec.mode, ObstacleMode::Coupled(_)) {
                continue;
            }
            let rb = &mut bodies[o.body];
            let pose = pose_to_na(rb.position());
            let (v, w) = (to_na(rb.linvel()), to_na(rb.angvel()));
            // The spring acts at the centre of mass, between where it is and where the
            // driver puts it.
            let c_local: Point3<f64> = to_na(rb.mass_properties().local_mprops.local_com).into();
            let com = to_na(rb.center_of_mass());
            let target = (o.driver * c_local).coords;
            let vd = (target - (o.driver_prev * c_local).coords) / dt;
            let wd = (o.driver.rotation * o.driver_prev.rotation.inverse()).scaled_axis() / dt;
            let f = (target - com) * o.k + (vd - v) * o.c;
            let rot_err = (o.driver.rotation * pose.rotation.inverse()).scaled_axis();
            let t = rot_err * o.k_rot + (wd - w) * o.c_rot;
            rb.add_force(to_glam(&f), false);
            rb.add_torque(to_glam(&t), false);
            o.force = f;
            o.torque = t;
            // The driver holds still unless it is set again.
            o.driver_prev = o.driver;
        }
    }

    /// Clears the forces added to the obstacles for the last step.
    pub(crate) fn reset_forces(&self, bodies: &mut RigidBodySet) {
        for o in &self.list {
            let rb = &mut bodies[o.body];
            rb.reset_forces(false);
            rb.reset_torques(false);
        }
    }
}

/// The rigid body of an obstacle at `spec.pose`: dynamic for a coupled (gravity as its
/// coupling says) or free one, kinematic for a virtual one.
fn obstacle_body(spec: &ObstacleSpec) -> RigidBodyBuilder {
    let pose = pose_to_glam(&spec.pose);
    match spec.mode {
        ObstacleMode::Coupled(c) => RigidBodyBuilder::dynamic()
            .pose(pose)
            .can_sleep(false)
            .gravity_scale(if c.gravity { 1.0 } else { 0.0 }),
        ObstacleMode::Free => RigidBodyBuilder::dynamic().pose(pose).can_sleep(false),
        ObstacleMode::Virtual => RigidBodyBuilder::kinematic_position_based().pose(pose),
    }
}

/// The coupling's spring constants `(k, c, k_r, c_r)` for a body of mass `m` and largest
/// principal inertia `i_max`: the rotational spring of the same natural frequency,
/// `k_r = k · I_max / m`, both damped at the coupling's ratio (zeros when not coupled).
fn coupling_constants(mode: &ObstacleMode, m: f64, i_max: f64) -> (f64, f64, f64, f64) {
    match mode {
        ObstacleMode::Coupled(cp) if m > 0.0 => {
            let k_rot = cp.stiffness * i_max / m;
            (
                cp.stiffness,
                2.0 * cp.damping_ratio * (cp.stiffness * m).sqrt(),
                k_rot,
                2.0 * cp.damping_ratio * (k_rot * i_max).sqrt(),
            )
        }
        _ => (0.0, 0.0, 0.0, 0.0),
    }
}
