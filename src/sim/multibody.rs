//! Building the Rapier multibody of a [`RobotModel`]: its link bodies with the URDF mass
//! properties, their colliders, the multibody joints, and reading its joint state.

use nalgebra::{DVector, Isometry3, Matrix3, SymmetricEigen, UnitQuaternion, Vector3};
use rapier3d_f64::prelude::{
    ColliderBuilder, ColliderHandle, GenericJointBuilder, MassProperties, Multibody,
    MultibodyJointHandle, PhysicsWorld, RigidBodyBuilder, RigidBodyHandle,
};

use super::convert::{pose_to_glam, quat_to_glam, to_glam};
use super::groups::robot_groups;
use super::joint::EngineJoint;
use super::mesh_collider::{mesh_collider, MeshCollision};
use super::{CoriolisIntegration, EngineConfig, SimError};
use crate::dynamics::Data;
use crate::model::{Geometry, RobotModel};

/// Rotation taking the x axis onto `a` (Rapier's revolute and prismatic multibody joints
/// move about / along their frame's x axis).
pub(super) fn x_to_axis(a: &Vector3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::rotation_between(&Vector3::x(), a).unwrap_or_else(|| {
        // a = −x: half a turn about z.
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI)
    })
}

/// Rapier mass properties of a body from its URDF inertial: mass, centre of mass and the
/// principal axes of the inertia at the centre of mass (right-handed eigenvector frame).
pub(super) fn mass_properties(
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
pub(super) fn collider_for(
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
pub(super) fn physics_world(config: &EngineConfig) -> PhysicsWorld {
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
pub(super) fn insert_link_bodies(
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
pub(super) fn insert_link_colliders(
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
pub(super) fn insert_multibody_joints(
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
/// joint), self-contacts off unless `config.self_collision` (adjacent links never collide:
/// their joints disable contacts), and the Coriolis forces integrated as `config.coriolis`.
pub(super) fn multibody_indices(
    world: &mut PhysicsWorld,
    mb_handle: MultibodyJointHandle,
    bodies: &[RigidBodyHandle],
    n: usize,
    config: &EngineConfig,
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
    mb.set_self_contacts_enabled(config.self_collision);
    mb.set_implicit_coriolis(config.coriolis == CoriolisIntegration::Implicit);
    mb.forward_kinematics(&world.bodies, true);
    mb.update_rigid_bodies(&mut world.bodies, true);
    if mb.ndofs() != n {
        return Err(SimError::Model(format!(
            "the multibody has {} DoFs, the model {n}",
            mb.ndofs()
        )));
    }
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
pub(super) fn multibody(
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
pub(super) fn joint_state(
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
