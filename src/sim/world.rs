//! The Rapier world of one robot: a multibody with a fixed base built from the
//! [`RobotModel`], its joint-torque interface and its per-step bookkeeping.

use nalgebra::{DMatrix, DVector, Isometry3, Matrix3, SymmetricEigen, UnitQuaternion, Vector3};
use rapier3d_f64::prelude::{
    ColliderBuilder, ColliderHandle, GenericJointBuilder, MassProperties, Multibody,
    MultibodyJointHandle, PhysicsWorld, RigidBodyBuilder, RigidBodyHandle,
};

use super::contacts::{add_point_torque, LinkContact, LinkContacts};
use super::convert::{pose_to_glam, pose_to_na, quat_to_glam, to_glam, to_na};
use super::groups::robot_groups;
use super::ideal::{ideal_force, IdealContact, IdealContactModel, IdealContactState};
use super::joint::{Effort, EngineJoint};
use super::mesh_collider::{mesh_collider, MeshCollision};
use super::obstacle::ObstacleSpec;
use super::obstacles::Obstacles;
use super::shape::ObstacleShape;
use super::soft::{SoftContacts, SoftPatch};
use super::stops::JointStops;
use super::{EngineConfig, SimError};
use crate::dynamics::{forward_kinematics, point_position, Data};
use crate::model::{Geometry, RobotModel};

/// Default relative motion (m) of a collider pair below which Rapier keeps its contact
/// points instead of recomputing them ("contact recycling";
/// [`EngineConfig::contact_recycle_distance`]). Rapier's default, 5 cm, would let an
/// obstacle sliding along a link press at points up to 5 cm stale; without recycling (or at
/// 2 mm and below) a box resting on a link rocks with growing amplitude (Rapier's frozen
/// lever arms are what keeps resting contacts stable). 5 mm keeps both right
/// (`tests/engine_contact.rs`). A pair first updated short of touching keeps the features of
/// that update until it has moved this far: see `docs/engine.md` (contact at first touch)
/// for when a smaller value is right.
pub const CONTACT_RECYCLE_DISTANCE: f64 = 0.005;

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
    world: PhysicsWorld,
    config: EngineConfig,
    model: RobotModel,
    /// Workspace of our own dynamics, for τ_ext and ideal-contact Jacobians.
    data: Data,
    /// 6×n Jacobian buffer.
    jac: DMatrix<f64>,
    /// Rigid body of every model body (`n + 1`, 0 = fixed root).
    bodies: Vec<RigidBodyHandle>,
    /// Collider and body index of every robot collider.
    robot_colliders: Vec<(ColliderHandle, usize)>,
    /// A handle to reach the multibody (the joint of body 1).
    mb_handle: MultibodyJointHandle,
    /// Multibody link id of every body (`n + 1`).
    link_ids: Vec<usize>,
    /// Generalized-coordinate index of every joint (`n`).
    dof: Vec<usize>,
    /// Displacement buffer for `apply_displacements` (n).
    disp: Vec<f64>,
    /// Joint state buffers (n).
    q: DVector<f64>,
    qd: DVector<f64>,
    /// Joint positions at the start of the last step (n): the configuration at which Rapier
    /// built that step's contact Jacobians.
    q_start: DVector<f64>,
    /// The clamped torque applied at the next step (n).
    tau: DVector<f64>,
    /// URDF joint damping and friction torque of the last step, at its start velocity (n).
    tau_dynamics: DVector<f64>,
    /// Which joints were saturated by the last `apply_joint_torques` (n).
    saturated: Vec<bool>,
    /// Steps in which each joint's torque was clamped (n).
    saturated_steps_joint: Vec<u64>,
    /// Steps in which any joint's torque was clamped.
    saturated_steps: u64,
    /// Which joints sit at a hard stop, and how often one was hit.
    stops: JointStops,
    /// External force accumulated on each body for the next step (world frame, n + 1).
    ext_force: Vec<Vector3<f64>>,
    /// External moment about the world origin accumulated on each body (n + 1).
    ext_moment: Vec<Vector3<f64>>,
    /// Contacts on robot links after the last step.
    contacts: LinkContacts,
    /// Soft-tissue contact patches of the last step (also in `contacts`).
    soft: SoftContacts,
    /// The obstacles (their bodies and colliders are in `world`).
    obstacles: Obstacles,
    /// The ideal contact model.
    ideal: IdealContactModel,
    time: f64,
    steps: u64,
    /// What the engine could not represent (mesh collision geometry, ...).
    warnings: Vec<String>,
}

/// Rotation taking the x axis onto `a` (Rapier's revolute and prismatic multibody joints
/// move about / along their frame's x axis).
fn x_to_axis(a: &Vector3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::rotation_between(&Vector3::x(), a).unwrap_or_else(|| {
        // a = −x: half a turn about z.
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI)
    })
}

/// Rapier mass properties of a body from its URDF inertial: mass, centre of mass and the
/// principal axes of the inertia at the centre of mass (right-handed eigenvector frame).
pub(crate) fn mass_properties(
    mass: f64,
    com: &Vector3<f64>,
    i_c: &Matrix3<f64>,
) -> Result<MassProperties, SimError> {
    let eig = SymmetricEigen::new(*i_c);
    let mut v = eig.eigenvectors;
    if v.determinant() < 0.0 {
        v.column_mut(2).neg_mut();
    }
    let rot = UnitQuaternion::from_matrix(&v);
    let l = eig.eigenvalues;
    if l.iter().any(|x| !x.is_finite()) || !mass.is_finite() {
        return Err(SimError::NotFinite("inertia"));
    }
    Ok(MassProperties::with_principal_inertia_frame(
        to_glam(com),
        mass,
        to_glam(&Vector3::new(l[0].max(0.0), l[1].max(0.0), l[2].max(0.0))),
        quat_to_glam(&rot),
    ))
}

/// A Rapier collider builder for a URDF geometry: a mesh loaded by the model becomes the
/// collider `mesh` says ([`MeshCollision`]); `Ok(None)` for a mesh the model did not load;
/// an error message when parry cannot make a collider of the mesh.
pub(crate) fn collider_for(
    geometry: &Geometry,
    mesh: MeshCollision,
) -> Result<Option<ColliderBuilder>, String> {
    // Rapier's cylinders are along y, URDF's along z: turn y onto z.
    let y_to_z = Isometry3::rotation(Vector3::x() * std::f64::consts::FRAC_PI_2);
    Ok(Some(match geometry {
        Geometry::Box { size } => ColliderBuilder::cuboid(0.5 * size.x, 0.5 * size.y, 0.5 * size.z),
        Geometry::Sphere { radius } => ColliderBuilder::ball(*radius),
        Geometry::Capsule { radius, length } => ColliderBuilder::capsule_z(0.5 * length, *radius),
        Geometry::Cylinder { radius, length } => {
            ColliderBuilder::cylinder(0.5 * length, *radius).position(pose_to_glam(&y_to_z))
        }
        Geometry::Mesh {
            data: Some(data), ..
        } => mesh_collider(data, mesh)?,
        Geometry::Mesh { data: None, .. } => return Ok(None),
    }))
}

/// An empty Rapier world with the engine's gravity, step, solver iterations and contact
/// recycling distance ([`EngineConfig::contact_recycle_distance`]).
fn physics_world(config: &EngineConfig) -> PhysicsWorld {
    let mut world = PhysicsWorld::new();
    world.gravity = to_glam(&config.gravity);
    world.integration_parameters.dt = config.dt;
    world.integration_parameters.num_solver_iterations = config.substeps;
    world
        .integration_parameters
        .normalized_contact_recycle_distance = config.contact_recycle_distance;
    world
}

/// One rigid body per model body (`n + 1`) at its `q = 0` placement (`data`): the root
/// fixed, the links dynamic with their URDF mass properties, never sleeping.
fn insert_link_bodies(
    world: &mut PhysicsWorld,
    model: &RobotModel,
    data: &Data,
) -> Result<Vec<RigidBodyHandle>, SimError> {
    let n = model.nv();
    let mut bodies = Vec::with_capacity(n + 1);
    for i in 0..=n {
        let pose = pose_to_glam(&data.body_pose(i));
        let builder = if i == 0 {
            RigidBodyBuilder::fixed().pose(pose)
        } else {
            let inr = &model.bodies[i].inertia;
            let mp = mass_properties(inr.mass, &inr.com(), &inr.inertia_at_com())?;
            RigidBodyBuilder::dynamic()
                .pose(pose)
                .additional_mass_properties(mp)
                .can_sleep(false)
        };
        bodies.push(world.bodies.insert(builder));
    }
    Ok(bodies)
}

/// Every robot collider with the model body it is on.
type LinkColliders = Vec<(ColliderHandle, usize)>;

/// The URDF collision shapes as massless colliders of the robot's group on their bodies
/// (meeting each other too when `config.self_collision`); returns each collider with its
/// body index, and a warning per mesh the model did not load. A mesh parry cannot make a
/// collider of is an error naming its link.
fn insert_link_colliders(
    world: &mut PhysicsWorld,
    model: &RobotModel,
    bodies: &[RigidBodyHandle],
    config: &EngineConfig,
) -> Result<(LinkColliders, Vec<String>), SimError> {
    let mut warnings = Vec::new();
    let mut robot_colliders = Vec::new();
    let groups = robot_groups(config.self_collision);
    for shape in &model.collisions {
        let builder = collider_for(&shape.geometry, config.mesh_collision)
            .map_err(|e| SimError::Model(format!("collision mesh of link {}: {e}", shape.link)))?;
        let Some(builder) = builder else {
            warnings.push(format!(
                "collision mesh of link {} not loaded by the engine",
                shape.link
            ));
            continue;
        };
        let local = pose_to_glam(&shape.placement) * builder.position;
        let collider = builder
            .position(local)
            .density(0.0)
            .collision_groups(groups)
            .build();
        let parent = bodies[shape.body];
        let h = world
            .colliders
            .insert_with_parent(collider, parent, &mut world.bodies);
        robot_colliders.push((h, shape.body));
    }
    for h in &bodies[1..] {
        world.bodies[*h].recompute_mass_properties_from_colliders(&world.colliders);
    }
    Ok((robot_colliders, warnings))
}

/// The multibody joints: frame 1 = joint placement · R_a on the parent, frame 2 = R_a on
/// the child, R_a taking x onto the joint axis, so the child sits at placement · R(axis, q)
/// exactly as in our model. Returns the handle of joint 1 (to reach the multibody).
fn insert_multibody_joints(
    world: &mut PhysicsWorld,
    model: &RobotModel,
    bodies: &[RigidBodyHandle],
    joint_limits: bool,
) -> Result<MultibodyJointHandle, SimError> {
    let mut mb_handle = None;
    for (k, joint) in model.joints.iter().enumerate() {
        let ra = x_to_axis(&joint.axis);
        let frame2 = Isometry3::from_parts(Default::default(), ra);
        let frame1 = joint.placement * frame2;
        let ej = EngineJoint::of(joint.kind);
        let mut builder = GenericJointBuilder::new(ej.mask)
            .local_frame1(pose_to_glam(&frame1))
            .local_frame2(pose_to_glam(&frame2))
            .contacts_enabled(false);
        let l = &joint.limits;
        if joint_limits && l.lower.is_finite() && l.upper.is_finite() {
            // A hard stop: Rapier's limit constraint acts only past the limit.
            builder = builder.limits(ej.axis, [l.lower, l.upper]);
        }
        let gj = builder.build();
        let h = world
            .multibody_joints
            .insert(bodies[k], bodies[k + 1], gj, true)
            .ok_or_else(|| SimError::Model(format!("joint {} not accepted", joint.name)))?;
        mb_handle.get_or_insert(h);
    }
    mb_handle.ok_or_else(|| SimError::Model("no joint".into()))
}

/// The multibody's link id of every body (`n + 1`) and generalized-coordinate index of
/// every joint (`n`), after its first forward kinematics (which turns the root into a fixed
/// joint) with joint damping and armature off, and self-contacts off unless
/// `self_collision` (adjacent links never collide: their joints disable contacts).
fn multibody_indices(
    world: &mut PhysicsWorld,
    mb_handle: MultibodyJointHandle,
    bodies: &[RigidBodyHandle],
    n: usize,
    self_collision: bool,
) -> Result<(Vec<usize>, Vec<usize>), SimError> {
    let mut link_ids = Vec::with_capacity(n + 1);
    for h in bodies {
        let link = world
            .multibody_joints
            .rigid_body_link(*h)
            .ok_or_else(|| SimError::Model("link missing from the multibody".into()))?;
        link_ids.push(link.id);
    }
    let (mb, _) = world
        .multibody_joints
        .get_mut(mb_handle)
        .ok_or_else(|| SimError::Model("multibody missing".into()))?;
    mb.set_self_contacts_enabled(self_collision);
    mb.forward_kinematics(&world.bodies, true);
    mb.update_rigid_bodies(&mut world.bodies, true);
    if mb.ndofs() != n {
        return Err(SimError::Model(format!(
            "the multibody has {} DoFs, the model {n}",
            mb.ndofs()
        )));
    }
    mb.damping_mut().fill(0.0);
    mb.armature_mut().fill(0.0);
    let mut dof = Vec::with_capacity(n);
    for id in &link_ids[1..] {
        let link = mb
            .link(*id)
            .ok_or_else(|| SimError::Model("multibody link missing".into()))?;
        dof.push(link.assembly_id());
    }
    Ok((link_ids, dof))
}

/// The robot's Rapier multibody in `world` (`mb_handle`: the handle of one of its joints).
fn multibody(
    world: &PhysicsWorld,
    mb_handle: MultibodyJointHandle,
) -> Result<&Multibody, SimError> {
    let (mb, _) = world
        .multibody_joints
        .get(mb_handle)
        .ok_or(SimError::Engine("multibody missing"))?;
    Ok(mb)
}

/// `q` and `q̇` of the multibody `mb` (n each, lengths checked by the caller) in the model's
/// joint order and sign convention: joint `k` is multibody link `link_ids[k + 1]`, its
/// velocity the generalized coordinate `dof[k]`.
fn joint_state(
    mb: &Multibody,
    link_ids: &[usize],
    dof: &[usize],
    model: &RobotModel,
    q: &mut DVector<f64>,
    qd: &mut DVector<f64>,
) -> Result<(), SimError> {
    let v = mb.generalized_velocity();
    for (k, (id, d)) in link_ids[1..].iter().zip(dof).enumerate() {
        let Some(link) = mb.link(*id) else {
            return Err(SimError::Engine("multibody link missing"));
        };
        let c = link.joint().coords();
        q[k] = c[EngineJoint::of(model.joints[k].kind).coordinate];
        qd[k] = v[*d];
    }
    Ok(())
}

impl SimWorld {
    /// Builds the world: one rigid body per moving link with the URDF mass properties set
    /// exactly (colliders have zero density), collision shapes from the URDF collision
    /// geometry (loaded meshes as `config.mesh_collision` says, meshes the model did not
    /// load skipped with a warning), multibody joints with zero damping, adjacent links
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
        let (link_ids, dof) =
            multibody_indices(&mut world, mb_handle, &bodies, n, config.self_collision)?;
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
            disp: vec![0.0; n],
            q: DVector::zeros(n),
            qd: DVector::zeros(n),
            q_start: DVector::zeros(n),
            tau: DVector::zeros(n),
            tau_dynamics: DVector::zeros(n),
            saturated: vec![false; n],
            saturated_steps_joint: vec![0; n],
            saturated_steps: 0,
            stops: JointStops::new(n, config.joint_limits),
            ext_force: vec![Vector3::zeros(); nb],
            ext_moment: vec![Vector3::zeros(); nb],
            contacts: LinkContacts::default(),
            soft: SoftContacts::default(),
            obstacles: Obstacles::default(),
            ideal: IdealContactModel::new(n),
            time: 0.0,
            steps: 0,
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
        self.time
    }

    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.steps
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

    fn check_len(&self, what: &'static str, v: &DVector<f64>) -> Result<(), SimError> {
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
            self.disp[*dof] = q[k] - now;
        }
        mb.apply_displacements(&self.disp);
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

    /// Reads the engine's `q`, `q̇` into the state buffers `self.q`, `self.qd` (what the
    /// step's stages compute with).
    fn read_state_buffers(&mut self) -> Result<(), SimError> {
        let mb = multibody(&self.world, self.mb_handle)?;
        let (q, qd) = (&mut self.q, &mut self.qd);
        joint_state(mb, &self.link_ids, &self.dof, &self.model, q, qd)
    }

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
            self.saturated[k] = t != tau[k];
            count += usize::from(self.saturated[k]);
            self.tau[k] = t;
        }
        Ok(count)
    }

    /// The URDF joint damping and friction torque of the last step (n), at the velocity at
    /// its start ([`JointDynamics::torque`](crate::model::JointDynamics::torque)); zero for
    /// joints without `<dynamics>`.
    pub fn joint_dynamics_torques_applied(&self) -> &DVector<f64> {
        &self.tau_dynamics
    }

    /// Fills `tau_dynamics` from the multibody's velocity (explicit: held over the step).
    fn joint_dynamics_torques(&mut self) -> Result<(), SimError> {
        if self.model.joints.iter().all(|j| j.dynamics.is_none()) {
            return Ok(());
        }
        let mb = multibody(&self.world, self.mb_handle)?;
        let v = mb.generalized_velocity();
        for (k, joint) in self.model.joints.iter().enumerate() {
            self.tau_dynamics[k] = joint.dynamics.torque(v[self.dof[k]]);
        }
        Ok(())
    }

    /// The clamped torque applied at the next (or last) step (n).
    pub fn applied_torques(&self) -> &DVector<f64> {
        &self.tau
    }

    /// Steps in which at least one joint torque was clamped.
    pub fn saturated_steps(&self) -> u64 {
        self.saturated_steps
    }

    /// Steps in which each joint's torque was clamped (n).
    pub fn saturated_steps_per_joint(&self) -> &[u64] {
        &self.saturated_steps_joint
    }

    /// Which joints sit at a hard stop after the last step (n; all `false` without
    /// `joint_limits`), within [`STOP_TOLERANCE`](super::STOP_TOLERANCE) of the limit.
    pub fn at_stop(&self) -> &[bool] {
        &self.stops.at_stop
    }

    /// Times each joint arrived at a hard stop (n).
    pub fn stop_hits_per_joint(&self) -> &[u64] {
        &self.stops.hits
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
        self.ext_force[body] += force;
        self.ext_moment[body] += point.cross(force);
        Ok(())
    }

    /// Pose of model body `body` in the world (= robot base) frame: its body frame.
    pub fn link_pose(&self, body: usize) -> Result<Isometry3<f64>, SimError> {
        let h = self.body_handle(body)?;
        Ok(pose_to_na(self.world.bodies[h].position()))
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
    /// 6. `joint_dynamics_torques`: URDF damping and friction at the step's start velocity;
    /// 7. `apply_joint_efforts`: `+τ·axis` on each child link, `−τ·axis` on its parent;
    /// 8. `apply_link_forces`: the accumulated link forces (then cleared);
    /// 9. Rapier's step;
    /// 10. `reset_forces`: every force of the step cleared;
    /// 11. `read_contacts`: the contacts on the links ([`SimWorld::contacts`]);
    /// 12. `update_stops`: which joints sit at a hard stop; the clock advances.
    pub fn step(&mut self) -> Result<(), SimError> {
        self.count_saturation();
        self.apply_ideal_contact()?;
        self.save_step_start()?;
        self.apply_soft_contacts();
        self.obstacles
            .apply_couplings(&mut self.world.bodies, self.config.dt);
        self.joint_dynamics_torques()?;
        self.apply_joint_efforts();
        self.apply_link_forces();
        self.world.step();
        self.reset_forces();
        self.read_contacts();
        self.update_stops()?;
        self.time += self.config.dt;
        self.steps += 1;
        Ok(())
    }

    /// The soft-tissue contact patches at the step's start and their forces on link and
    /// obstacle, held over the step.
    fn apply_soft_contacts(&mut self) {
        self.soft
            .compute(&self.world, &self.robot_colliders, &self.obstacles);
        self.soft
            .apply(&mut self.world.bodies, &self.world.colliders);
    }

    /// Counts the step as saturated (and each clamped joint's) if the last
    /// [`SimWorld::apply_joint_torques`] clamped a torque.
    fn count_saturation(&mut self) {
        if self.saturated.iter().any(|s| *s) {
            self.saturated_steps += 1;
        }
        for (k, s) in self.saturated.iter().enumerate() {
            if *s {
                self.saturated_steps_joint[k] += 1;
            }
        }
    }

    /// The clamped joint torque plus the URDF damping and friction of each joint, on its two
    /// bodies: a torque `±τ·axis` (revolute), or equal and opposite forces at the joint
    /// (prismatic: a pure joint force).
    fn apply_joint_efforts(&mut self) {
        for (k, joint) in self.model.joints.iter().enumerate() {
            let (child, parent) = (self.bodies[k + 1], self.bodies[k]);
            let pose = *self.world.bodies[child].position();
            let axis = pose.rotation * to_glam(&joint.axis.into_inner());
            let t = self.tau[k] + self.tau_dynamics[k];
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
    fn apply_link_forces(&mut self) {
        for (b, h) in self.bodies.iter().enumerate() {
            let f = self.ext_force[b];
            if f == Vector3::zeros() && self.ext_moment[b] == Vector3::zeros() {
                continue;
            }
            let rb = &mut self.world.bodies[*h];
            let c = to_na(rb.center_of_mass());
            let m = self.ext_moment[b] - c.cross(&f);
            rb.add_force(to_glam(&f), false);
            rb.add_torque(to_glam(&m), false);
            self.ext_force[b] = Vector3::zeros();
            self.ext_moment[b] = Vector3::zeros();
        }
    }

    /// Clears the forces and torques of the step on the links and the obstacles.
    fn reset_forces(&mut self) {
        for h in &self.bodies {
            let rb = &mut self.world.bodies[*h];
            rb.reset_forces(false);
            rb.reset_torques(false);
        }
        self.obstacles.reset_forces(&mut self.world.bodies);
    }

    /// The contacts on the robot's links after Rapier's step, the soft patches included.
    fn read_contacts(&mut self) {
        let (world, colliders) = (&self.world, &self.robot_colliders);
        self.contacts
            .collect(world, colliders, &self.obstacles, self.config.dt);
        self.contacts.extend_soft(&self.soft);
    }

    /// Which joints sit at a hard stop after the step (reads `q` into the state buffer).
    fn update_stops(&mut self) -> Result<(), SimError> {
        if !self.stops.enabled {
            return Ok(());
        }
        self.read_state_buffers()?;
        self.stops.update(&self.model, self.q.as_slice());
        Ok(())
    }
}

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

    /// The driver pose of obstacle `i`.
    pub fn obstacle_driver_pose(&self, i: usize) -> Result<Isometry3<f64>, SimError> {
        Ok(self.obstacles.get(i)?.driver)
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

/// Contacts on the robot's links (`LinkContacts`, `src/sim/contacts.rs`) and the joint torque
/// they cause.
impl SimWorld {
    /// The contacts on robot links after the last step.
    pub fn contacts(&self) -> &[LinkContact] {
        &self.contacts.list
    }

    /// The soft-tissue contact patches of the last step (obstacles with a
    /// [`Compliance`](super::Compliance)): their force is computed at the step's start and
    /// held over it; they are also in [`SimWorld::contacts`].
    pub fn soft_contacts(&self) -> &[SoftPatch] {
        &self.soft.list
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
        forward_kinematics(&self.model, &mut self.data, &self.q_start);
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
    fn save_step_start(&mut self) -> Result<(), SimError> {
        self.read_state_buffers()?;
        self.q_start.copy_from(&self.q);
        Ok(())
    }

    /// Our forward kinematics (`self.data`) at the engine's current `q`.
    fn kinematics_at_engine_state(&mut self) -> Result<(), SimError> {
        self.read_state_buffers()?;
        forward_kinematics(&self.model, &mut self.data, &self.q);
        Ok(())
    }
}

/// The ideal contact (`IdealContactModel`, `src/sim/ideal.rs`).
impl SimWorld {
    /// Sets (or with `None` removes) the ideal contact model. Its obstacle's parts must
    /// be capsules or spheres.
    pub fn set_ideal_contact(&mut self, ideal: Option<IdealContact>) -> Result<(), SimError> {
        if let Some(ic) = &ideal {
            let o = self.obstacles.get(ic.obstacle)?;
            if o.spec
                .parts
                .iter()
                .any(|p| matches!(p.shape, ObstacleShape::Box { .. }))
            {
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
    fn apply_ideal_contact(&mut self) -> Result<(), SimError> {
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
