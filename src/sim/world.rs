//! The Rapier world of one robot: a multibody with a fixed base built from the
//! [`RobotModel`], its joint-torque interface and its per-step bookkeeping.

use nalgebra::{DMatrix, DVector, Vector3};
use rapier3d_f64::prelude::{ColliderHandle, MultibodyJointHandle, PhysicsWorld, RigidBodyHandle};

use super::contacts::LinkContacts;
use super::ideal::IdealContactModel;
use super::joint::EngineJoint;
use super::joint_losses::JointLosses;
use super::multibody::{
    insert_link_bodies, insert_link_colliders, insert_multibody_joints, joint_state, multibody,
    multibody_indices, physics_world,
};
use super::obstacle_set::Obstacles;
use super::soft::SoftContacts;
use super::stops::JointStops;
use super::{EngineConfig, SimError};
use crate::dynamics::Data;
use crate::model::RobotModel;

/// A Rapier world holding one robot (a multibody with a fixed base, built from a
/// [`RobotModel`]) and the obstacles around it.
///
/// Conventions: body `i` of the model is multibody link `i`, its Rapier rigid body is placed
/// at the body frame (= the frame of joint `i`); joint-space vectors are in the model's joint
/// order and sign convention (`q_i` is the rotation about, or translation along,
/// `model.joints[i-1].axis`). One [`SimWorld::step`] advances time by `config.dt` with the
/// torque of the last [`SimWorld::apply_joint_torques`] held constant over the step.
///
/// # Examples
///
/// The LWR holding itself up against gravity for 0.1 s next to a ball it does not touch:
///
/// ```
/// use nalgebra::{DVector, Isometry3};
/// use nullspace::dynamics::{gravity_torque, Data};
/// use nullspace::model::RobotModel;
/// use nullspace::sim::{EngineConfig, ObstacleMode, ObstaclePart, ObstacleSpec, SimWorld};
///
/// let model = RobotModel::from_urdf_file("robots/lwr4.urdf", "tool")?;
/// let mut sim = SimWorld::new(&model, &EngineConfig::default())?;
/// let ball = ObstacleSpec::new("ball", ObstacleMode::Free)
///     .part(ObstaclePart::sphere("ball", 0.05))
///     .pose(Isometry3::translation(0.6, 0.6, 0.05));
/// let b = sim.add_obstacle(ball)?;
/// let q0 = DVector::from_element(7, 0.2);
/// sim.set_state(&q0, &DVector::zeros(7))?;
/// let (mut q, mut qd) = (q0.clone(), DVector::zeros(7));
/// let mut data = Data::new(&model);
/// for _ in 0..100 {
///     gravity_torque(&model, &mut data, &q);
///     sim.apply_joint_torques(&data.g)?;
///     sim.step()?;
///     sim.read_state(&mut q, &mut qd)?;
/// }
/// assert!((sim.time() - 0.1).abs() < 1e-12);
/// assert!((&q - &q0).amax() < 1e-2, "gravity compensated");
/// assert!(sim.contacts().is_empty());
/// assert_eq!(sim.obstacle_colliders(b)?.len(), 1);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub struct SimWorld {
    pub(super) world: PhysicsWorld,
    pub(super) config: EngineConfig,
    pub(super) model: RobotModel,
    /// Workspace of our own dynamics, for τ_ext and ideal-contact Jacobians.
    pub(super) data: Data,
    /// 6×n Jacobian buffer.
    pub(super) jac: DMatrix<f64>,
    /// Rigid body of every model body (`n + 1`, 0 = fixed root).
    pub(super) bodies: Vec<RigidBodyHandle>,
    /// Collider and body index of every robot collider.
    pub(super) robot_colliders: Vec<(ColliderHandle, usize)>,
    /// A handle to reach the multibody (the joint of body 1).
    pub(super) mb_handle: MultibodyJointHandle,
    /// Multibody link id of every body (`n + 1`).
    pub(super) link_ids: Vec<usize>,
    /// Generalized-coordinate index of every joint (`n`).
    pub(super) dof: Vec<usize>,
    /// The joint state buffers.
    pub(super) buf: JointBuffers,
    /// The torques applied and their clamp; the joints' damping and friction.
    pub(super) torque: Actuation,
    /// Which joints sit at a hard stop, and how often one was hit.
    pub(super) stops: JointStops,
    /// External forces accumulated on the bodies for the next step.
    pub(super) ext: LinkForces,
    /// Contacts on robot links after the last step.
    pub(super) contacts: LinkContacts,
    /// Soft-tissue contact patches of the last step (also in `contacts`).
    pub(super) soft: SoftContacts,
    /// The obstacles (their bodies and colliders are in `world`).
    pub(super) obstacles: Obstacles,
    /// The ideal contact model.
    pub(super) ideal: IdealContactModel,
    /// Simulated time (s) and steps taken.
    pub(super) clock: Clock,
    /// What the engine could not represent (mesh collision geometry, ...).
    pub(super) warnings: Vec<String>,
}

/// The joint state buffers of a [`SimWorld`] (n each).
pub(super) struct JointBuffers {
    /// Displacement buffer for `apply_displacements`.
    pub(super) disp: Vec<f64>,
    /// Joint positions and velocities read from the multibody.
    pub(super) q: DVector<f64>,
    pub(super) qd: DVector<f64>,
    /// Joint positions at the start of the last step: the configuration at which Rapier
    /// built that step's contact Jacobians.
    pub(super) q_start: DVector<f64>,
}

/// The joint torques of a [`SimWorld`] and their clamp to the URDF efforts (n each), and
/// what the joints lose (their URDF damping and friction, inside Rapier's solver).
pub(super) struct Actuation {
    /// The clamped torque applied at the next step.
    pub(super) tau: DVector<f64>,
    /// Which joints were saturated by the last `apply_joint_torques`.
    pub(super) saturated: Vec<bool>,
    /// Steps in which each joint's torque was clamped.
    pub(super) saturated_steps_joint: Vec<u64>,
    /// Steps in which any joint's torque was clamped.
    pub(super) saturated_steps: u64,
    /// The joints' URDF damping and friction.
    pub(super) losses: JointLosses,
}

/// External forces accumulated on the bodies of a [`SimWorld`] for the next step (n + 1).
pub(super) struct LinkForces {
    /// The force on each body (world frame).
    pub(super) ext_force: Vec<Vector3<f64>>,
    /// The moment about the world origin on each body.
    pub(super) ext_moment: Vec<Vector3<f64>>,
}

/// The clock of a [`SimWorld`].
pub(super) struct Clock {
    /// Simulated time (s).
    pub(super) time: f64,
    /// Steps taken.
    pub(super) steps: u64,
}

impl SimWorld {
    /// Builds the world: one rigid body per moving link with the URDF mass properties set
    /// exactly (colliders have zero density), collision shapes from the URDF collision
    /// geometry (loaded meshes as `config.mesh_collision` says, meshes the model did not
    /// load skipped with a warning), multibody joints with the URDF `<dynamics>` as Rapier's
    /// implicit damping and dry friction (`joint_losses.rs`), adjacent links
    /// never in contact, self-contacts off unless `config.self_collision`, sleeping
    /// disabled, contact points recomputed after `config.contact_recycle_distance` of
    /// relative motion (default 5 mm, [`CONTACT_RECYCLE_DISTANCE`]); with
    /// `config.joint_limits`, the URDF position limits as hard stops.
    pub fn new(model: &RobotModel, config: &EngineConfig) -> Result<Self, SimError> {
        config.validate()?;
        let n = model.nv();
        if n == 0 {
            return Err(SimError::Model("the robot has no moving joint".into()));
        }
        let mut world = physics_world(config);
        let mut data = Data::new(model);
        crate::dynamics::forward_kinematics(model, &mut data, &DVector::zeros(n));
        let bodies = insert_link_bodies(&mut world, model, &data)?;
        let (robot_colliders, warnings) =
            insert_link_colliders(&mut world, model, &bodies, config)?;
        let mb_handle = insert_multibody_joints(&mut world, model, &bodies, config.joint_limits)?;
        let (link_ids, dof) = multibody_indices(&mut world, mb_handle, &bodies, n, config)?;
        let losses = JointLosses::in_world(&mut world, mb_handle, model, &dof, config)?;
        let nb = n + 1;
        Ok(Self {
            world,
            config: config.clone(),
            model: model.clone(),
            data,
            jac: DMatrix::zeros(6, n),
            bodies,
            robot_colliders,
            mb_handle,
            link_ids,
            dof,
            buf: JointBuffers {
                disp: vec![0.0; n],
                q: DVector::zeros(n),
                qd: DVector::zeros(n),
                q_start: DVector::zeros(n),
            },
            torque: Actuation {
                tau: DVector::zeros(n),
                saturated: vec![false; n],
                saturated_steps_joint: vec![0; n],
                saturated_steps: 0,
                losses,
            },
            stops: JointStops::new(n, config.joint_limits),
            ext: LinkForces {
                ext_force: vec![Vector3::zeros(); nb],
                ext_moment: vec![Vector3::zeros(); nb],
            },
            contacts: LinkContacts::default(),
            soft: SoftContacts::default(),
            obstacles: Obstacles::default(),
            ideal: IdealContactModel::new(n),
            clock: Clock {
                time: 0.0,
                steps: 0,
            },
            warnings,
        })
    }

    /// Number of joints `n`.
    pub fn nv(&self) -> usize {
        self.dof.len()
    }

    /// The engine parameters.
    pub fn config(&self) -> &EngineConfig {
        &self.config
    }

    /// The model the world was built from.
    pub fn model(&self) -> &RobotModel {
        &self.model
    }

    /// Simulated time (s): `steps() · dt`.
    pub fn time(&self) -> f64 {
        self.clock.time
    }

    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.clock.steps
    }

    /// What the engine could not represent from the model (e.g. mesh collisions).
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    /// The URDF link names of the moving bodies that have no collider at all (obstacles go
    /// through them), in body order.
    pub fn bodies_without_collider(&self) -> Vec<&str> {
        (1..=self.nv())
            .filter(|&b| !self.robot_colliders.iter().any(|&(_, body)| body == b))
            .map(|b| self.model.bodies[b].name.as_str())
            .collect()
    }

    /// Every robot collider's Rapier handle and model body index (what the engine collides).
    pub fn robot_colliders(&self) -> &[(ColliderHandle, usize)] {
        &self.robot_colliders
    }

    /// Direct access to the Rapier state, for what this type does not wrap (read-only).
    pub fn physics(&self) -> &PhysicsWorld {
        &self.world
    }

    /// The rigid-body handle of model body `body` (0 = fixed root).
    pub fn body_handle(&self, body: usize) -> Result<RigidBodyHandle, SimError> {
        self.bodies.get(body).copied().ok_or(SimError::NoSuchBody {
            body,
            last: self.nv(),
        })
    }

    pub(super) fn check_len(&self, what: &'static str, v: &DVector<f64>) -> Result<(), SimError> {
        if v.len() != self.nv() {
            return Err(SimError::WrongLength {
                what,
                got: v.len(),
                expected: self.nv(),
            });
        }
        if v.iter().any(|x| !x.is_finite()) {
            return Err(SimError::NotFinite(what));
        }
        Ok(())
    }

    /// Sets the joint positions `q` (n) and velocities `q̇` (n), and moves the link bodies
    /// there (forward kinematics).
    pub fn set_state(&mut self, q: &DVector<f64>, qd: &DVector<f64>) -> Result<(), SimError> {
        self.check_len("q", q)?;
        self.check_len("qd", qd)?;
        let (mb, _) = self
            .world
            .multibody_joints
            .get_mut(self.mb_handle)
            .ok_or(SimError::Engine("multibody missing"))?;
        for (k, (id, dof)) in self.link_ids[1..].iter().zip(&self.dof).enumerate() {
            let Some(link) = mb.link(*id) else {
                return Err(SimError::Engine("multibody link missing"));
            };
            let c = link.joint().coords();
            let now = c[EngineJoint::of(self.model.joints[k].kind).coordinate];
            self.buf.disp[*dof] = q[k] - now;
        }
        mb.apply_displacements(&self.buf.disp);
        {
            let mut v = mb.generalized_velocity_mut();
            for (k, dof) in self.dof.iter().enumerate() {
                v[*dof] = qd[k];
            }
        }
        mb.forward_kinematics(&self.world.bodies, false);
        mb.update_rigid_bodies(&mut self.world.bodies, true);
        Ok(())
    }

    /// Reads `q` (n) and `q̇` (n) in the model's joint order and sign convention.
    pub fn read_state(&self, q: &mut DVector<f64>, qd: &mut DVector<f64>) -> Result<(), SimError> {
        for (what, v) in [("q", &*q), ("qd", &*qd)] {
            if v.len() != self.nv() {
                return Err(SimError::WrongLength {
                    what,
                    got: v.len(),
                    expected: self.nv(),
                });
            }
        }
        let mb = multibody(&self.world, self.mb_handle)?;
        joint_state(mb, &self.link_ids, &self.dof, &self.model, q, qd)
    }

    /// Reads the engine's `q`, `q̇` after a step into the state buffers; they are finite, else
    /// [`SimError::NotFinite`]: e.g. an explicit-Coriolis passive swing that diverged
    /// (`docs/engine.md`).
    fn check_state(&mut self) -> Result<(), SimError> {
        const STATE: &str = "the engine's state after the step";
        self.read_state_buffers()?;
        self.check_len(STATE, &self.buf.q)?;
        self.check_len(STATE, &self.buf.qd)
    }

    /// Reads the engine's `q`, `q̇` into the state buffers `self.buf.q`, `self.buf.qd` (what the
    /// step's stages compute with).
    pub(super) fn read_state_buffers(&mut self) -> Result<(), SimError> {
        let mb = multibody(&self.world, self.mb_handle)?;
        let (q, qd) = (&mut self.buf.q, &mut self.buf.qd);
        joint_state(mb, &self.link_ids, &self.dof, &self.model, q, qd)
    }

    /// Advances the world by `dt`, as a list of named stages:
    ///
    /// 1. `count_saturation`: the steps in which the torque of [`SimWorld::apply_joint_torques`]
    ///    was clamped;
    /// 2. `apply_ideal_contact`: the ideal contact force at the step's start, as a link force;
    /// 3. `save_step_start`: `q` at the step's start (where Rapier builds the contact Jacobians);
    /// 4. `apply_soft_contacts`: the soft-tissue contact forces (`SoftContacts`) at the
    ///    step's start;
    /// 5. the obstacle couplings (spring-damper to each obstacle's driver);
    /// 6. `update_joint_losses`: each damped joint's implicit-damping diagonal from its
    ///    inertia at the step's start (the URDF damping and friction act inside Rapier's
    ///    solver, `joint_losses.rs`);
    /// 7. `apply_joint_efforts`: `+τ·axis` on each child link, `−τ·axis` on its parent;
    /// 8. `apply_link_forces`: the accumulated link forces (then cleared);
    /// 9. Rapier's step;
    /// 10. `reset_forces`: every force of the step cleared;
    /// 11. `read_contacts`: the contacts on the links ([`SimWorld::contacts`]);
    /// 12. `check_state`: the engine's `q`, `q̇` into the state buffers, finite (a diverged
    ///     simulation is an error, [`SimError::NotFinite`], not a NaN state);
    /// 13. `update_stops`: which joints sit at a hard stop; the clock advances.
    ///
    /// After a `check_state` error the world has stepped but the clock and the stops have
    /// not: the world is not meant to be stepped further.
    pub fn step(&mut self) -> Result<(), SimError> {
        self.count_saturation();
        self.apply_ideal_contact()?;
        self.save_step_start()?;
        self.apply_soft_contacts();
        self.obstacles
            .apply_couplings(&mut self.world.bodies, self.config.dt);
        self.update_joint_losses()?;
        self.apply_joint_efforts();
        self.apply_link_forces();
        self.world.step();
        self.reset_forces();
        self.read_contacts();
        self.check_state()?;
        self.update_stops();
        self.clock.time += self.config.dt;
        self.clock.steps += 1;
        Ok(())
    }
}
