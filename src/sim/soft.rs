//! Soft-tissue contact: a penalty force on the contacts Rapier detects between a compliant
//! obstacle and the robot's links, with Rapier's rigid contact response off for that pair.
//!
//! Per contact manifold (one contact patch between a link collider and an obstacle part),
//! at the state of the step's start:
//!
//! - `δ` = the deepest penetration of the manifold's points, `δ_i = −(p₂ − p₁)·n`, with the
//!   points of the last narrow-phase update moved with the bodies to their current poses;
//! - `δ̇` = the normal approach speed of the two bodies at the patch centre `p` (the
//!   penetration-weighted mean of the points' midpoints);
//! - `F = max(0, k δ + c δ̇)` along the normal, applied at `p`: `+F n` pushes the obstacle out,
//!   `−F n` the link (no friction, no adhesion).
//!
//! `k` and `c` are the obstacle's [`Compliance`] (the user's numbers, e.g. the effective
//! spring constants of ISO/TS 15066 per body region). The force is explicit over the step
//! (constant over Rapier's substeps): stable while `√(k/μ)·dt ≪ 2` for the pair's reduced
//! mass `μ` (0.16 for a 1.6-kg forearm at 40 N/mm and 1 ms).
//!
//! Rapier's own contact softness (`IntegrationParameters::contact_softness`) is not used:
//! it softens the position correction (the bias) while the velocity constraint stays rigid,
//! so the force of a moving contact does not follow the penetration.

use nalgebra::Vector3;
use rapier3d_f64::math::Pose;
use rapier3d_f64::prelude::{ColliderHandle, ColliderSet, PhysicsWorld, RigidBodySet};

use super::contacts::{robot_pairs, Bounded, LinkContact, LinkContacts};
use super::convert::{to_glam, to_na};
use super::obstacle_set::Obstacles;

/// One soft contact patch of the step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SoftPatch {
    /// The contact on the link (force on the robot, point, lever arm from the link's centre of
    /// mass at the step's start).
    pub contact: LinkContact,
    /// Penetration `δ` (m), > 0.
    pub penetration: f64,
    /// Penetration rate `δ̇` (m/s).
    pub rate: f64,
    /// Contact-area estimate (m²): the cap a sphere of the pair's effective radius
    /// `R = (1/R₁ + 1/R₂)⁻¹` cuts off a plane at depth `δ`, `π δ (2R − δ)` (a geometric
    /// overlap, twice Hertz's `π R δ`); `R_i` is a ball's, capsule's or cylinder's radius, a
    /// box is flat (`1/R = 0`). `None` for two flat faces.
    pub area: Option<f64>,
    /// The area estimate at the static-equivalent depth `max(δ, F/k)` (m²), for the
    /// pressure: at first touch the damping force `c δ̇` acts on a vanishing `δ`.
    pub load_area: Option<f64>,
}

impl SoftPatch {
    /// Contact pressure (N/cm²): the force over [`SoftPatch::load_area`], if defined.
    ///
    /// With the linear spring and the cap area, `p ≈ k / (2π R)` once `δ ≪ R`: the model
    /// gives a pressure set by the stiffness and the curvatures, not by the force.
    pub fn pressure(&self) -> Option<f64> {
        let f = self.contact.force.norm();
        self.load_area.filter(|a| *a > 0.0).map(|a| f / (a * 1e4))
    }
}

/// The curvature radius of a collider's shape at a contact (m): a ball's, capsule's or
/// cylinder's radius; `None` for flat faces (boxes, anything else).
fn radius(colliders: &ColliderSet, h: ColliderHandle) -> Option<f64> {
    let shape = colliders[h].shape();
    shape
        .as_ball()
        .map(|b| b.radius)
        .or_else(|| shape.as_capsule().map(|c| c.radius))
        .or_else(|| shape.as_cylinder().map(|c| c.radius))
}

/// [`SoftPatch::area`] of colliders `h1`, `h2` at penetration `depth`.
fn contact_area(
    colliders: &ColliderSet,
    (h1, h2): (ColliderHandle, ColliderHandle),
    depth: f64,
) -> Option<f64> {
    let inv = |r: Option<f64>| r.map_or(0.0, |r| 1.0 / r);
    let k = inv(radius(colliders, h1)) + inv(radius(colliders, h2));
    (k > 0.0).then(|| {
        let r = 1.0 / k;
        let d = depth.min(r);
        std::f64::consts::PI * d * (2.0 * r - d)
    })
}

/// The soft contact patches of the step, computed before it and applied over it (at most
/// [`MAX_CONTACTS`](super::MAX_CONTACTS); more are counted and left out).
pub(crate) type SoftContacts = Bounded<SoftPatch>;

impl SoftContacts {
    /// Appends the soft-tissue patches of the step to the robot's contacts (their forces were
    /// not solver impulses).
    pub(crate) fn append_to(&self, contacts: &mut LinkContacts) {
        contacts.dropped += self.dropped;
        for s in &self.list {
            contacts.push(s.contact);
        }
    }
}

/// What one manifold's geometry gives: patch centre, normal out of collider 1, penetration.
fn patch_geometry(
    m: &rapier3d_f64::prelude::ContactManifold,
    pos1: &Pose,
    pos2: &Pose,
) -> Option<(Vector3<f64>, Vector3<f64>, f64)> {
    let w1 = m.subshape_pos1().map_or(*pos1, |s| *pos1 * *s);
    let w2 = m.subshape_pos2().map_or(*pos2, |s| *pos2 * *s);
    let n = to_na(w1.rotation * m.local_n1);
    let (mut deepest, mut wsum, mut centre) = (0.0_f64, 0.0, Vector3::zeros());
    for pt in &m.points {
        let (p1, p2) = (to_na(w1 * pt.local_p1), to_na(w2 * pt.local_p2));
        let depth = -(p2 - p1).dot(&n);
        if depth > 0.0 {
            deepest = deepest.max(depth);
            wsum += depth;
            centre += (p1 + p2) * (0.5 * depth);
        }
    }
    (deepest > 0.0).then(|| (centre / wsum, n, deepest))
}

impl SoftContacts {
    /// Computes the patches between the robot's colliders and the compliant obstacles at the
    /// current state (before the step).
    pub(crate) fn compute(
        &mut self,
        world: &PhysicsWorld,
        robot_colliders: &[(ColliderHandle, usize)],
        obstacles: &Obstacles,
    ) {
        self.clear();
        if !obstacles.any_compliant() {
            return;
        }
        let (bodies, colliders) = (&world.bodies, &world.colliders);
        for rp in robot_pairs(world, robot_colliders) {
            let Some(i) = obstacles.of_collider(rp.other) else {
                continue;
            };
            let Some(c) = obstacles.compliance(i) else {
                continue;
            };
            let (h1, h2) = (rp.pair.collider1, rp.pair.collider2);
            let (pos1, pos2) = (colliders[h1].position(), colliders[h2].position());
            for m in rp.pair.manifolds() {
                let Some((p, n1, depth)) = patch_geometry(m, pos1, pos2) else {
                    continue;
                };
                let rate = approach_rate(bodies, colliders, (h1, h2), &p, &n1);
                let f = (c.stiffness * depth + c.damping * rate).max(0.0);
                // n1 points out of collider 1: the robot is pushed along −n if it is 1.
                let normal = if rp.robot_is_1 { n1 } else { -n1 };
                let contact = LinkContact {
                    body: rp.body,
                    point: p,
                    lever: p - com_of(bodies, colliders, rp.collider),
                    force: -normal * f,
                    normal,
                    collider: rp.collider,
                    other: rp.other,
                    obstacle: Some(i),
                };
                self.push(SoftPatch {
                    contact,
                    penetration: depth,
                    rate,
                    area: contact_area(colliders, (h1, h2), depth),
                    load_area: contact_area(colliders, (h1, h2), depth.max(f / c.stiffness)),
                });
            }
        }
    }

    /// Adds each patch's force to the link (`F`) and the obstacle (`−F`) for the step.
    pub(crate) fn apply(&self, bodies: &mut RigidBodySet, colliders: &ColliderSet) {
        for s in &self.list {
            let c = &s.contact;
            let p = to_glam(&c.point);
            for (h, f) in [(c.collider, c.force), (c.other, -c.force)] {
                if let Some(b) = colliders[h].parent() {
                    bodies[b].add_force_at_point(to_glam(&f), p, true);
                }
            }
        }
    }
}

/// The normal approach speed `δ̇ = (v₁ − v₂)·n` at `p` of the bodies of colliders `h1`, `h2`.
fn approach_rate(
    bodies: &RigidBodySet,
    colliders: &ColliderSet,
    (h1, h2): (ColliderHandle, ColliderHandle),
    p: &Vector3<f64>,
    n1: &Vector3<f64>,
) -> f64 {
    let v = |h: ColliderHandle| {
        colliders[h].parent().map_or(Vector3::zeros(), |b| {
            to_na(bodies[b].velocity_at_point(to_glam(p)))
        })
    };
    (v(h1) - v(h2)).dot(n1)
}

/// The world centre of mass of the body of collider `h` (its position without a body).
fn com_of(bodies: &RigidBodySet, colliders: &ColliderSet, h: ColliderHandle) -> Vector3<f64> {
    colliders[h].parent().map_or_else(
        || to_na(colliders[h].position().translation),
        |b| to_na(bodies[b].center_of_mass()),
    )
}
