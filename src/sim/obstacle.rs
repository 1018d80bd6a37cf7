//! Obstacles made of Rapier rigid bodies (a human's forearm and hand, a torso), driven along
//! a path by a compliant coupling, and the paper's ideal spring contact.

use nalgebra::{Isometry3, Vector3};
use rapier3d_f64::prelude::{
    ColliderHandle, InteractionGroups, InteractionTestMode, RigidBodyBuilder, RigidBodyHandle,
};

use super::convert::{pose_to_glam, pose_to_na, to_glam, to_na};
use super::shape::{ObstaclePart, ObstacleShape};
use super::world::{SimWorld, OBSTACLE_GROUP, ROBOT_GROUP};
use super::SimError;
use crate::dynamics::{forward_kinematics, point_position};
use crate::model::LinkPoint;

/// The compliant coupling between an obstacle and its driver pose: a spring-damper pulling
/// the obstacle's centre of mass to where the driver pose puts it, and a rotational one of
/// the same natural frequency (`k_r = k · I_max / m`) on its orientation, applied as an
/// explicit force each step (stable while `√(k/m) · dt ≪ 1`: 0.03 for the forearm at 1 ms).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Coupling {
    /// Translational stiffness `k` (N/m); default 1000 (the paper's contact stiffness).
    pub stiffness: f64,
    /// Damping ratio `ζ` of both springs with the obstacle's mass / largest principal
    /// inertia: `c = 2ζ√(k m)`; default 1 (critical).
    pub damping_ratio: f64,
    /// Whether gravity acts on the obstacle; default `false` (a person holds up their arm).
    pub gravity: bool,
}

impl Default for Coupling {
    fn default() -> Self {
        Self {
            stiffness: 1000.0,
            damping_ratio: 1.0,
            gravity: false,
        }
    }
}

/// How an obstacle moves and meets the robot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ObstacleMode {
    /// A dynamic body pulled towards the driver pose by a [`Coupling`]; the engine
    /// resolves its contacts with the robot's links.
    Coupled(Coupling),
    /// A loose dynamic body under gravity (e.g. resting on a link).
    Free,
    /// A virtual body that follows the driver pose exactly and collides with nothing: the
    /// obstacle of the [`IdealContact`] model.
    Virtual,
}

/// Everything needed to create an obstacle: its named parts (the one definition of its
/// geometry, drawn as is by the recording), density, initial pose and mode.
///
/// # Examples
///
/// ```
/// use nalgebra::Isometry3;
/// use nullspace::sim::{ObstacleMode, ObstaclePart, ObstacleSpec};
///
/// let table = ObstacleSpec::new("table", ObstacleMode::Free)
///     .part(ObstaclePart::cuboid("top", 0.4, 0.3, 0.02).at(Isometry3::translation(0.0, 0.0, 0.7)))
///     .density(700.0)
///     .pose(Isometry3::translation(0.8, 0.0, 0.0));
/// assert_eq!(table.parts.len(), 1);
/// assert_eq!(table.density, 700.0);
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct ObstacleSpec {
    /// Name, for recording (an entity path part: no `/`).
    pub name: String,
    /// Its named shapes in the obstacle frame.
    pub parts: Vec<ObstaclePart>,
    /// Density of every part (kg/m³); default for the human parts 1000 (water).
    pub density: f64,
    /// Initial pose of the obstacle frame (and of its driver) in the world.
    pub pose: Isometry3<f64>,
    /// Dynamics and contact model.
    pub mode: ObstacleMode,
}

impl ObstacleSpec {
    /// An obstacle `name` without parts, density 1000 kg/m³, at the world origin.
    pub fn new(name: impl Into<String>, mode: ObstacleMode) -> Self {
        Self {
            name: name.into(),
            parts: Vec::new(),
            density: 1000.0,
            pose: Isometry3::identity(),
            mode,
        }
    }

    /// Adds a part.
    pub fn part(mut self, part: ObstaclePart) -> Self {
        self.parts.push(part);
        self
    }

    /// Sets the density of every part (kg/m³).
    pub fn density(mut self, density: f64) -> Self {
        self.density = density;
        self
    }

    /// Sets the initial pose of the obstacle frame in the world.
    pub fn pose(mut self, pose: Isometry3<f64>) -> Self {
        self.pose = pose;
        self
    }

    /// A human forearm, named `forearm`, with its one part `forearm`: a capsule of radius
    /// 4 cm along z, its segment from `z = −0.26` to `z = −0.04` so that its surface ends at
    /// the wrist `z = 0` (the obstacle frame's origin; 30 cm with the caps); density
    /// 1000 kg/m³ (1.37 kg).
    pub fn forearm(pose: Isometry3<f64>, mode: ObstacleMode) -> Self {
        Self::new("forearm", mode)
            .part(
                ObstaclePart::capsule("forearm", 0.04, 0.11)
                    .at(Isometry3::translation(0.0, 0.0, -0.15)),
            )
            .pose(pose)
    }

    /// [`ObstacleSpec::forearm`] with a hand, the part `hand`: a 9 × 2.5 × 9 cm box beyond
    /// the wrist (0.20 kg).
    pub fn forearm_and_hand(pose: Isometry3<f64>, mode: ObstacleMode) -> Self {
        Self::forearm(pose, mode).part(
            ObstaclePart::cuboid("hand", 0.045, 0.0125, 0.045)
                .at(Isometry3::translation(0.0, 0.0, 0.045)),
        )
    }

    /// A human torso, named `torso`, with its one part `torso`: a capsule of radius 15 cm
    /// and cylinder length 40 cm along z, centred on the obstacle frame.
    pub fn torso(pose: Isometry3<f64>, mode: ObstacleMode) -> Self {
        Self::new("torso", mode)
            .part(ObstaclePart::capsule("torso", 0.15, 0.2))
            .pose(pose)
    }

    /// Checks the spec: at least one part, valid shapes, part names non-empty, without `/`
    /// and unique, density > 0, coupling constants ≥ 0.
    pub fn validate(&self) -> Result<(), SimError> {
        let bad = |what: String| Err(SimError::Obstacle(format!("{}: {what}", self.name)));
        if self.parts.is_empty() {
            return bad("has no part".into());
        }
        for (i, p) in self.parts.iter().enumerate() {
            if p.name.is_empty() || p.name.contains('/') {
                return bad(format!(
                    "parts[{i}].name {:?} must be non-empty, without '/'",
                    p.name
                ));
            }
            if self.parts[..i].iter().any(|q| q.name == p.name) {
                return bad(format!("parts[{i}].name {:?} is used twice", p.name));
            }
            if !p.shape.is_valid() {
                return bad(format!("parts[{i}] ({}): sizes must be > 0", p.name));
            }
        }
        if !(self.density.is_finite() && self.density > 0.0) {
            return bad("density must be > 0".into());
        }
        if let ObstacleMode::Coupled(c) = self.mode {
            let ok = |x: f64| x.is_finite() && x >= 0.0;
            if !(ok(c.stiffness) && ok(c.damping_ratio)) {
                return bad("coupling stiffness and damping ratio must be >= 0".into());
            }
        }
        Ok(())
    }
}

/// An obstacle in the world.
#[derive(Clone, Debug)]
pub(crate) struct Obstacle {
    pub(crate) spec: ObstacleSpec,
    pub(crate) body: RigidBodyHandle,
    pub(crate) colliders: Vec<ColliderHandle>,
    /// Driver pose and the one before (world).
    driver: Isometry3<f64>,
    driver_prev: Isometry3<f64>,
    /// Spring constants: translational `k`, `c`; rotational `k_r`, `c_r`.
    k: f64,
    c: f64,
    k_rot: f64,
    c_rot: f64,
    /// Coupling force (N) and torque (N·m) applied to the obstacle at the last step.
    force: Vector3<f64>,
    torque: Vector3<f64>,
}

/// The paper's ideal contact: a spring force `F = k · penetration` along the surface normal
/// between a (virtual) obstacle's capsule or sphere and one point of the robot, applied to
/// the robot at that point through [`SimWorld::add_link_force`] each step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IdealContact {
    /// Index of the obstacle (of [`ObstacleMode::Virtual`] normally).
    pub obstacle: usize,
    /// The robot point (e.g. the joint-4 origin: body 4, offset 0).
    pub point: LinkPoint,
    /// Contact stiffness `k` (N/m); the paper's 1000.
    pub stiffness: f64,
}

/// The ideal contact force of the last step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IdealContactState {
    /// The robot point in the world (m).
    pub point: Vector3<f64>,
    /// Force on the robot (N, world frame), zero without contact.
    pub force: Vector3<f64>,
    /// Penetration of the point into the obstacle (m), ≤ 0 without contact.
    pub penetration: f64,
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
/// `k_r = k · I_max / m`, both critically damped at `ζ = 1` (zeros when not coupled).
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

/// Signed penetration of `p` into a capsule (segment ±h along z of `pose`, radius r) and the
/// outward normal at the closest surface point.
fn capsule_penetration(
    pose: &Isometry3<f64>,
    h: f64,
    r: f64,
    p: &Vector3<f64>,
) -> (f64, Vector3<f64>) {
    let local = pose.inverse_transform_point(&(*p).into()).coords;
    let z = local.z.clamp(-h, h);
    let d = local - Vector3::new(0.0, 0.0, z);
    let dist = d.norm();
    let n_local = if dist > 0.0 { d / dist } else { Vector3::x() };
    (r - dist, pose.rotation * n_local)
}

impl SimWorld {
    /// Adds an obstacle ([`ObstacleSpec::validate`]): a rigid body at `spec.pose` with one
    /// collider per part, placed relative to the body as the part is in the obstacle frame;
    /// returns its index.
    pub fn add_obstacle(&mut self, spec: ObstacleSpec) -> Result<usize, SimError> {
        spec.validate()?;
        let body = self.world.bodies.insert(obstacle_body(&spec));
        let groups = match spec.mode {
            ObstacleMode::Virtual => InteractionGroups::none(),
            _ => InteractionGroups::new(OBSTACLE_GROUP, ROBOT_GROUP, InteractionTestMode::And),
        };
        let mut colliders = Vec::with_capacity(spec.parts.len());
        for part in &spec.parts {
            let col = part
                .collider()
                .density(spec.density)
                .friction(self.config.obstacle_friction)
                .collision_groups(groups)
                .build();
            colliders.push(self.world.colliders.insert_with_parent(
                col,
                body,
                &mut self.world.bodies,
            ));
        }
        let rb = &mut self.world.bodies[body];
        rb.recompute_mass_properties_from_colliders(&self.world.colliders);
        let m = rb.mass();
        let i_max = rb
            .mass_properties()
            .local_mprops
            .principal_inertia()
            .max_element();
        let (k, c, k_rot, c_rot) = coupling_constants(&spec.mode, m, i_max);
        let driver = spec.pose;
        self.obstacles.push(Obstacle {
            spec,
            body,
            colliders,
            driver,
            driver_prev: driver,
            k,
            c,
            k_rot,
            c_rot,
            force: Vector3::zeros(),
            torque: Vector3::zeros(),
        });
        Ok(self.obstacles.len() - 1)
    }

    /// The Rapier colliders of obstacle `i`, one per part in the order of its spec's parts
    /// (their shapes and poses, in [`SimWorld::physics`]'s collider set, are what collides).
    pub fn obstacle_colliders(&self, i: usize) -> Result<&[ColliderHandle], SimError> {
        Ok(&self.obstacle(i)?.colliders)
    }

    /// Number of obstacles.
    pub fn num_obstacles(&self) -> usize {
        self.obstacles.len()
    }

    fn obstacle(&self, i: usize) -> Result<&Obstacle, SimError> {
        self.obstacles.get(i).ok_or(SimError::NoSuchObstacle(i))
    }

    /// The spec obstacle `i` was made from.
    pub fn obstacle_spec(&self, i: usize) -> Result<&ObstacleSpec, SimError> {
        Ok(&self.obstacle(i)?.spec)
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
        let o = self
            .obstacles
            .get_mut(i)
            .ok_or(SimError::NoSuchObstacle(i))?;
        o.driver_prev = o.driver;
        o.driver = *pose;
        if o.spec.mode == ObstacleMode::Virtual {
            self.world.bodies[o.body].set_next_kinematic_position(pose_to_glam(pose));
        }
        Ok(())
    }

    /// The driver pose of obstacle `i`.
    pub fn obstacle_driver_pose(&self, i: usize) -> Result<Isometry3<f64>, SimError> {
        Ok(self.obstacle(i)?.driver)
    }

    /// The pose of obstacle `i`'s frame in the world.
    pub fn obstacle_pose(&self, i: usize) -> Result<Isometry3<f64>, SimError> {
        let o = self.obstacle(i)?;
        Ok(pose_to_na(self.world.bodies[o.body].position()))
    }

    /// The coupling force (N) and torque (N·m) applied to obstacle `i` at the last step
    /// (world frame, force at its centre of mass).
    pub fn obstacle_coupling(&self, i: usize) -> Result<(Vector3<f64>, Vector3<f64>), SimError> {
        let o = self.obstacle(i)?;
        Ok((o.force, o.torque))
    }

    /// The mass of obstacle `i` (kg).
    pub fn obstacle_mass(&self, i: usize) -> Result<f64, SimError> {
        let o = self.obstacle(i)?;
        Ok(self.world.bodies[o.body].mass())
    }

    /// Sets (or with `None` removes) the ideal contact model. Its obstacle's parts must
    /// be capsules or spheres.
    pub fn set_ideal_contact(&mut self, ideal: Option<IdealContact>) -> Result<(), SimError> {
        if let Some(ic) = &ideal {
            let o = self.obstacle(ic.obstacle)?;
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
        self.ideal = ideal;
        self.ideal_state = None;
        Ok(())
    }

    /// The ideal contact force of the last step, if the model is set.
    pub fn ideal_contact(&self) -> Option<IdealContactState> {
        self.ideal_state
    }

    /// Joint torque of the last step's ideal contact force, `τ_ext = −J_c(p)ᵀ F` (n, Eq. 11
    /// sign), at the engine's `q` before that step; zero without the ideal model.
    pub fn ideal_joint_torque(&self, tau_ext: &mut nalgebra::DVector<f64>) -> Result<(), SimError> {
        if tau_ext.len() != self.nv() {
            return Err(SimError::WrongLength {
                what: "tau_ext",
                got: tau_ext.len(),
                expected: self.nv(),
            });
        }
        if self.ideal_state.is_some() {
            tau_ext.copy_from(&self.ideal_tau);
        } else {
            tau_ext.fill(0.0);
        }
        Ok(())
    }

    /// Computes the ideal contact force at the current state and adds it as a link force.
    pub(crate) fn apply_ideal_contact(&mut self) -> Result<(), SimError> {
        let Some(ic) = self.ideal else {
            return Ok(());
        };
        let mut q = std::mem::replace(&mut self.q, nalgebra::DVector::zeros(0));
        let mut qd = std::mem::replace(&mut self.qd, nalgebra::DVector::zeros(0));
        let r = self.read_state(&mut q, &mut qd);
        if r.is_ok() {
            forward_kinematics(&self.model, &mut self.data, &q);
        }
        self.q = q;
        self.qd = qd;
        r?;
        let p = point_position(&self.data, &ic.point);
        let o = self.obstacle(ic.obstacle)?;
        let mut best = (f64::NEG_INFINITY, Vector3::zeros());
        for part in &o.spec.parts {
            let pose = o.driver * part.placement;
            let (pen, n) = match part.shape {
                ObstacleShape::Capsule {
                    radius,
                    half_length,
                } => capsule_penetration(&pose, half_length, radius, &p),
                ObstacleShape::Sphere { radius } => capsule_penetration(&pose, 0.0, radius, &p),
                ObstacleShape::Box { .. } => continue,
            };
            if pen > best.0 {
                best = (pen, n);
            }
        }
        let (pen, n) = best;
        let force = if pen > 0.0 {
            n * (ic.stiffness * pen)
        } else {
            Vector3::zeros()
        };
        self.ideal_state = Some(IdealContactState {
            point: p,
            force,
            penetration: pen,
        });
        let mut tau = std::mem::replace(&mut self.ideal_tau, nalgebra::DVector::zeros(0));
        tau.fill(0.0);
        if pen > 0.0 {
            self.add_point_torque(ic.point.body, &p, &force, &mut tau);
        }
        self.ideal_tau = tau;
        if pen > 0.0 {
            self.add_link_force(ic.point.body, &p, &force)?;
        }
        Ok(())
    }

    /// Adds each coupled obstacle's spring-damper force towards its driver.
    pub(crate) fn apply_obstacle_couplings(&mut self) {
        let dt = self.config.dt;
        for o in &mut self.obstacles {
            if !matches!(o.spec.mode, ObstacleMode::Coupled(_)) {
                continue;
            }
            let rb = &mut self.world.bodies[o.body];
            let pose = pose_to_na(rb.position());
            let (v, w) = (to_na(rb.linvel()), to_na(rb.angvel()));
            // The spring acts at the centre of mass, between where it is and where the
            // driver puts it.
            let c_local: nalgebra::Point3<f64> =
                to_na(rb.mass_properties().local_mprops.local_com).into();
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

    /// Clears the forces added to obstacles for the last step.
    pub(crate) fn reset_obstacle_forces(&mut self) {
        for o in &self.obstacles {
            let rb = &mut self.world.bodies[o.body];
            rb.reset_forces(false);
            rb.reset_torques(false);
        }
    }
}
