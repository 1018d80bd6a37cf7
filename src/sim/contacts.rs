//! Contact forces on the robot's links, read back from Rapier's solver, and the joint
//! torque they cause.

use nalgebra::{DMatrix, DVector, Vector3};
use rapier3d_f64::prelude::{ColliderHandle, ContactData, ContactPair, PhysicsWorld};

use super::convert::to_na;
use super::obstacle_handle::ObstacleHandle;
use super::obstacle_set::Obstacles;
use crate::dynamics::{point_jacobian, Data};
use crate::model::{LinkPoint, RobotModel};

/// Largest number of link contacts kept per step; more are counted in
/// [`SimWorld::dropped_contacts`](super::SimWorld::dropped_contacts) and left out, so that
/// the read-back never allocates.
pub const MAX_CONTACTS: usize = 128;

/// One contact point on a robot link after a step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinkContact {
    /// Model body index of the link (0 = the fixed base).
    pub body: usize,
    /// The contact point in the world frame (m): the midpoint of the two surface points,
    /// at the end of the step (for drawing).
    pub point: Vector3<f64>,
    /// The solver's lever arm on the robot side (m, world frame): from the link's centre of
    /// mass at the start of the step to the point where Rapier applied `force`. Rapier
    /// freezes it in world space at the pair's last full narrow-phase update (its "anchor
    /// freezing") and builds the contact Jacobian from it at the start of the step, so it
    /// may differ from `point` by the motion since that update (up to
    /// [`CONTACT_RECYCLE_DISTANCE`](super::CONTACT_RECYCLE_DISTANCE)) and by the step's own
    /// motion.
    pub lever: Vector3<f64>,
    /// Force on the robot at `point` (N, world frame): normal and friction impulse of the
    /// step divided by `dt`.
    pub force: Vector3<f64>,
    /// Normal of the contact, pointing out of the robot's link (unit, world frame).
    pub normal: Vector3<f64>,
    /// The robot's collider.
    pub collider: ColliderHandle,
    /// The other collider.
    pub other: ColliderHandle,
    /// The obstacle the other collider belongs to, if it is one.
    pub obstacle: Option<ObstacleHandle>,
}

/// Rotates `v` about the unit axis `d` by the angle `a` (Rodrigues; `v ⟂ d`).
#[inline]
fn rotate_in_plane(v: &Vector3<f64>, d: &Vector3<f64>, a: f64) -> Vector3<f64> {
    let (s, c) = a.sin_cos();
    v * c + d.cross(v) * s
}

/// At most [`MAX_CONTACTS`] items of a step, the rest counted, so that reading contacts
/// never allocates.
#[derive(Clone, Debug)]
pub(crate) struct Bounded<T> {
    /// The items kept (capacity [`MAX_CONTACTS`]).
    pub(crate) list: Vec<T>,
    /// How many more were found and left out.
    pub(crate) dropped: usize,
}

impl<T> Default for Bounded<T> {
    fn default() -> Self {
        Self {
            list: Vec::with_capacity(MAX_CONTACTS),
            dropped: 0,
        }
    }
}

impl<T> Bounded<T> {
    /// Empties the list for a new step.
    pub(crate) fn clear(&mut self) {
        self.list.clear();
        self.dropped = 0;
    }

    /// Keeps `item`, or counts it when the list is full.
    pub(crate) fn push(&mut self, item: T) {
        if self.list.len() == MAX_CONTACTS {
            self.dropped += 1;
        } else {
            self.list.push(item);
        }
    }
}

/// One contact pair of a robot collider in the narrow phase.
pub(crate) struct RobotPair<'a> {
    /// The robot's collider and its model body index.
    pub(crate) collider: ColliderHandle,
    pub(crate) body: usize,
    /// The pair.
    pub(crate) pair: &'a ContactPair,
    /// Whether the robot's collider is the pair's collider 1.
    pub(crate) robot_is_1: bool,
    /// The other collider.
    pub(crate) other: ColliderHandle,
}

/// Every contact pair of the robot's colliders (`(collider, body)`) in `world`'s narrow phase.
pub(crate) fn robot_pairs<'a>(
    world: &'a PhysicsWorld,
    robot_colliders: &'a [(ColliderHandle, usize)],
) -> impl Iterator<Item = RobotPair<'a>> {
    robot_colliders.iter().flat_map(move |&(ch, body)| {
        world.narrow_phase.contact_pairs_with(ch).map(move |pair| {
            let robot_is_1 = pair.collider1 == ch;
            RobotPair {
                collider: ch,
                body,
                pair,
                robot_is_1,
                other: if robot_is_1 {
                    pair.collider2
                } else {
                    pair.collider1
                },
            }
        })
    })
}

/// The contacts on the robot's links after a step.
pub(crate) type LinkContacts = Bounded<LinkContact>;

/// The friction impulse (world frame) on body 1 of a solver contact: `(λ_1, λ_2)` in the
/// basis `t_1`, `t_2 = d_1 × t_1`, `t_1` recovered from the warm-start impulse, which Rapier
/// stores in both the basis and the world frame; `d_1` the normal force direction on body 1.
fn friction_impulse(cd: &ContactData, d1: &Vector3<f64>) -> Vector3<f64> {
    let (lt, lw) = (cd.tangent_impulse, cd.warmstart_tangent_impulse);
    let w_world = to_na(cd.warmstart_tangent_world);
    if lt.norm() > 0.0 && w_world.norm() > 0.0 && lw.norm() > 0.0 {
        // w_world = cos φ t1 + sin φ t2 (scaled), φ = atan2(lw.y, lw.x): the total friction
        // impulse lies at atan2(lt.y, lt.x) in the basis.
        let phi = lw.y.atan2(lw.x);
        let theta = lt.y.atan2(lt.x);
        rotate_in_plane(&w_world.normalize(), d1, theta - phi) * lt.norm()
    } else {
        Vector3::zeros()
    }
}

impl LinkContacts {
    /// Reads the contacts on the robot's colliders from the narrow phase after a step.
    ///
    /// Per solver contact: the accumulated normal impulse `λ_n` and friction impulse
    /// `(λ_1, λ_2)` (over every substep) divided by the step's `dt`. Rapier applies
    /// `−n λ_n + t_1 λ_1 + t_2 λ_2` to the pair's first body (`n` points from collider 1 to
    /// collider 2) at the lever arm it froze ([`LinkContact::lever`]).
    pub(crate) fn collect(
        &mut self,
        world: &PhysicsWorld,
        robot_colliders: &[(ColliderHandle, usize)],
        obstacles: &Obstacles,
        dt: f64,
    ) {
        self.clear();
        let inv_dt = 1.0 / dt;
        for rp in robot_pairs(world, robot_colliders) {
            let obstacle = obstacles.of_collider(rp.other);
            for m in rp.pair.solver_manifolds() {
                let n = to_na(m.data.normal);
                let d1 = -n; // force direction on body 1
                for sc in &m.data.solver_contacts {
                    let id = (sc.contact_id[0] & 0x7fff_ffff) as usize;
                    let Some(pt) = m.points.get(id) else {
                        continue;
                    };
                    let cd = &pt.data;
                    let on_body1 = (d1 * cd.impulse + friction_impulse(cd, &d1)) * inv_dt;
                    let force = if rp.robot_is_1 { on_body1 } else { -on_body1 };
                    if force == Vector3::zeros() {
                        continue;
                    }
                    let (p1, p2) = m.data.solver_contact_world_points(sc, &world.bodies);
                    let dp = if rp.robot_is_1 {
                        cd.solver_dp1
                    } else {
                        cd.solver_dp2
                    };
                    self.push(LinkContact {
                        body: rp.body,
                        point: 0.5 * (to_na(p1) + to_na(p2)),
                        lever: to_na(dp),
                        force,
                        normal: if rp.robot_is_1 { n } else { -n },
                        collider: rp.collider,
                        other: rp.other,
                        obstacle,
                    });
                }
            }
        }
    }
}

/// `τ −= J_c(p)ᵀ F` for a force `F` at world point `p` of body `body`, with `jac` (6×n) as
/// workspace; `data` holds the forward kinematics at the current `q`.
pub(crate) fn add_point_torque(
    (model, data, jac): (&RobotModel, &Data, &mut DMatrix<f64>),
    body: usize,
    p: &Vector3<f64>,
    f: &Vector3<f64>,
    tau: &mut DVector<f64>,
) {
    let offset = data.o_r[body].transpose() * (p - data.o_p[body]);
    let point = LinkPoint { body, offset };
    point_jacobian(model, data, &point, jac);
    for k in 0..tau.len() {
        let col = jac.fixed_view::<3, 1>(0, k);
        tau[k] -= col.dot(f);
    }
}
