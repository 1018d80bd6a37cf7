//! Soft-tissue contact: a penalty force on the contacts Rapier detects between a compliant
//! obstacle and the robot's links, with Rapier's rigid contact response off for that pair.
//!
//! **One force per contact region**, a (link, obstacle part) pair: every manifold point of
//! every collider of the link (the LWR's body 7 has `link_7` and `tool`; a convex
//! decomposition has several sub-shapes) against the part's collider, at the state of the
//! step's start, gives
//!
//! - `δ` = the deepest penetration of the region's points, `δ_i = −(p₂ − p₁)·n`, with the
//!   points of the last narrow-phase update moved with the bodies to their current poses
//!   (a gap, `δ < 0`, while the bodies are within Rapier's prediction distance);
//! - the patch centre `p` and normal `n`: the means of the points' midpoints and normals
//!   weighted by `max(δ_i, 0)` (the deepest point's while none penetrates), so that a
//!   collider or sub-shape that starts touching enters with zero weight: no jump;
//! - `δ̇` = the normal approach speed of the two bodies at `p`.
//!
//! **The normal force follows the substeps.** Rapier integrates `substeps` substeps of
//! `h = dt / substeps` with the external forces of the step held. The force applied over the
//! step is the mean of the law's force ([`Compliance::normal_force`]: Kelvin–Voigt or
//! Hunt–Crossley) at the start of each substep, `t_s = s h`, on the penetration's
//! second-order prediction `δ(t) = δ + δ̇ t + ½ δ̈ t²`, `δ̇(t) = δ̇ + δ̈ t`, with `δ̈` the
//! region's normal acceleration over the last step (`(δ̇ − δ̇_prev)/dt`; 0 at a region's first
//! step): the impulse a force recomputed at every substep would give, to the prediction's
//! order. A region that starts touching within the step gets the force of its touching
//! substeps only. At rest (`δ̇ = δ̈ = 0`) it is exactly the law's force.
//!
//! **Friction** (`μ > 0`): a tangential spring that slips (an elasto-plastic "bristle"):
//! `s`, the tangential displacement of the link relative to the obstacle at `p` since the
//! contact last stuck, gives `F_t = −k_t s − c_t v_t` ([`FRICTION_STIFFNESS`],
//! [`FRICTION_DAMPING`]); when `‖F_t‖ > μ F_n` the force is `μ F_n` along it and the spring is
//! reset to `k_t ‖s‖ = μ F_n` (slip). `s` is kept per region across steps, integrated with
//! the tangential velocity `v_t` and projected on the current tangent plane; it is reset when
//! the region leaves contact. A hold below `μ F_n` creeps by the spring's deflection
//! `‖F_t‖/k_t` only.
//!
//! **Separating patches are not contact**: a region whose force is 0 (`k δ + c δ̇ ≤ 0`, or
//! no penetration over the step) is not a patch and not in the contacts.
//!
//! The force is applied at `p`: `F = −F_n n + F_t` on the link, its opposite on the obstacle
//! (no adhesion). `k` and `c` are the obstacle's [`Compliance`] (the user's numbers, e.g. the
//! effective spring constants of ISO/TS 15066 per body region). The force is explicit over
//! the step: stable while `√(k/μ)·dt ≪ 2` for the pair's reduced mass `μ` (0.16 for a 1.6-kg
//! forearm at 40 N/mm and 1 ms) and while its damping does not reverse the approach within a
//! step, `c·dt/μ ≲ 1`, `μ` the effective mass at the contact with the rotation it causes; a
//! region that goes in and out of contact every step or two instead is reported
//! ([`SoftChatter`], `soft_chatter.rs`) and the run warns.
//!
//! Rapier's own contact softness (`IntegrationParameters::contact_softness`) is not used:
//! it softens the position correction (the bias) while the velocity constraint stays rigid,
//! so the force of a moving contact does not follow the penetration. Triangle-mesh link
//! colliders have no inside (no penetration depth): soft contact refuses them
//! ([`SimWorld::add_obstacle`](super::SimWorld::add_obstacle)).

use nalgebra::Vector3;
use rapier3d_f64::math::Pose;
use rapier3d_f64::prelude::{ColliderHandle, ColliderSet, PhysicsWorld, RigidBodySet};

use super::contacts::{robot_pairs, Bounded, LinkContact, LinkContacts, MAX_CONTACTS};
use super::convert::{to_glam, to_na};
use super::obstacle::{Compliance, FRICTION_DAMPING, FRICTION_STIFFNESS};
use super::obstacle_handle::ObstacleHandle;
use super::obstacle_set::Obstacles;
use super::soft_chatter::{Returns, SoftChatter};

/// One soft contact patch of the step: the force of one contact region.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SoftPatch {
    /// The contact on the link (force on the robot, normal and friction; point; lever arm
    /// from the link's centre of mass at the step's start; the link's collider that
    /// penetrates deepest).
    pub contact: LinkContact,
    /// Penetration `δ` at the step's start (m): the region's deepest point; `≤ 0` when the
    /// bodies only touch later in the step.
    pub penetration: f64,
    /// Penetration rate `δ̇` (m/s).
    pub rate: f64,
    /// The normal force `F_n` applied over the step (N, > 0): the mean over the substeps.
    pub normal_force: f64,
    /// The friction force on the robot (N, world frame, in the tangent plane; zero without
    /// friction).
    pub friction_force: Vector3<f64>,
    /// Whether the friction slipped (`‖F_t‖ = μ F_n`) this step.
    pub slipping: bool,
    /// Contact-area estimate (m²): the cap a sphere of the pair's effective radius
    /// `R = (1/R₁ + 1/R₂)⁻¹` cuts off a plane at depth `δ`, `π δ (2R − δ)` (a geometric
    /// overlap, twice Hertz's `π R δ`); `R_i` is a ball's, capsule's or cylinder's radius, a
    /// box is flat (`1/R = 0`). `None` for two flat faces.
    pub area: Option<f64>,
    /// The area estimate at the static-equivalent depth `max(δ, δ_F)`, `δ_F` the depth at
    /// which the elastic force alone is `F_n` ([`Compliance::static_depth`]) (m²), for the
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

/// [`SoftPatch::area`] of colliders `h1`, `h2` at penetration `depth` (≥ 0).
fn contact_area(
    colliders: &ColliderSet,
    (h1, h2): (ColliderHandle, ColliderHandle),
    depth: f64,
) -> Option<f64> {
    let inv = |r: Option<f64>| r.map_or(0.0, |r| 1.0 / r);
    let k = inv(radius(colliders, h1)) + inv(radius(colliders, h2));
    (k > 0.0).then(|| {
        let r = 1.0 / k;
        let d = depth.clamp(0.0, r);
        std::f64::consts::PI * d * (2.0 * r - d)
    })
}

/// One contact region of the step, a (link, obstacle part) pair, as its manifolds' points
/// accumulate into it, and what it keeps for the next step.
#[derive(Clone, Copy, Debug)]
struct Region {
    /// Model body of the link and the obstacle part's collider: the region's key.
    body: usize,
    other: ColliderHandle,
    /// The obstacle.
    obstacle: ObstacleHandle,
    /// The link collider of the deepest point, and the pair's colliders (for the area).
    collider: ColliderHandle,
    pair: (ColliderHandle, ColliderHandle),
    /// The deepest point's penetration (m), midpoint and normal out of the link.
    deepest: f64,
    deep_point: Vector3<f64>,
    deep_normal: Vector3<f64>,
    /// `Σ max(δ_i, 0)`, `Σ max(δ_i, 0) p_i`, `Σ max(δ_i, 0) n_i`.
    wsum: f64,
    wpoint: Vector3<f64>,
    wnormal: Vector3<f64>,
    /// `δ̇` at the step's start (m/s), for the next step's `δ̈`.
    rate: f64,
    /// The friction spring's displacement `s` (m, world) at the next step's start.
    slip: Vector3<f64>,
    /// The region's returns to contact (`soft_chatter.rs`).
    returns: Returns,
}

impl Region {
    fn new(body: usize, other: ColliderHandle, obstacle: ObstacleHandle) -> Self {
        Self {
            body,
            other,
            obstacle,
            collider: other,
            pair: (other, other),
            deepest: f64::NEG_INFINITY,
            deep_point: Vector3::zeros(),
            deep_normal: Vector3::zeros(),
            wsum: 0.0,
            wpoint: Vector3::zeros(),
            wnormal: Vector3::zeros(),
            rate: 0.0,
            slip: Vector3::zeros(),
            returns: Returns::default(),
        }
    }

    /// The patch centre and unit normal (module doc).
    fn centre(&self) -> (Vector3<f64>, Vector3<f64>) {
        if self.wsum > 0.0 {
            let n = self.wnormal / self.wsum;
            let n = n.try_normalize(1e-12).unwrap_or(self.deep_normal);
            (self.wpoint / self.wsum, n)
        } else {
            (self.deep_point, self.deep_normal)
        }
    }
}

/// The soft contact patches of the step, computed before it and applied over it (at most
/// [`MAX_CONTACTS`] regions; more are counted and left out), and the regions of the last
/// step (their `δ̇` and friction springs).
#[derive(Debug)]
pub(crate) struct SoftContacts {
    /// The patches of the step (regions in contact).
    pub(crate) patches: Bounded<SoftPatch>,
    /// The regions of this step (capacity [`MAX_CONTACTS`]).
    regions: Vec<Region>,
    /// The regions of the last step.
    previous: Vec<Region>,
    /// The regions found chattering at this step ([`SoftChatter`]).
    pub(crate) chatter: Bounded<SoftChatter>,
}

impl Default for SoftContacts {
    fn default() -> Self {
        Self {
            patches: Bounded::default(),
            regions: Vec::with_capacity(MAX_CONTACTS),
            previous: Vec::with_capacity(MAX_CONTACTS),
            chatter: Bounded::default(),
        }
    }
}

/// The step's timing as the soft force sees it: `dt` and Rapier's substeps.
#[derive(Clone, Copy, Debug)]
pub(crate) struct StepTiming {
    /// Step length (s).
    pub(crate) dt: f64,
    /// Solver substeps per step.
    pub(crate) substeps: usize,
}

/// The mean over the substeps `t_s = s h` of `c`'s force on the prediction
/// `δ + δ̇ t + ½ δ̈ t²` (module doc).
fn substep_mean_force(c: &Compliance, (delta, rate, accel): (f64, f64, f64), t: StepTiming) -> f64 {
    let n = t.substeps.max(1);
    let h = t.dt / n as f64;
    let mut sum = 0.0;
    for s in 0..n {
        let ts = s as f64 * h;
        let d = delta + rate * ts + 0.5 * accel * ts * ts;
        sum += c.normal_force(d, rate + accel * ts);
    }
    sum / n as f64
}

/// The friction force on the link and the spring's displacement at the next step
/// (module doc): `slip` the displacement carried from the last step, `v` the link's velocity
/// relative to the obstacle at the patch, `n` the normal, `limit = μ F_n`.
fn friction(
    slip: &Vector3<f64>,
    v: &Vector3<f64>,
    n: &Vector3<f64>,
    limit: f64,
    dt: f64,
) -> (Vector3<f64>, Vector3<f64>, bool) {
    if limit <= 0.0 {
        return (Vector3::zeros(), Vector3::zeros(), false);
    }
    let s = slip - n * n.dot(slip);
    let vt = v - n * n.dot(v);
    let trial = -s * FRICTION_STIFFNESS - vt * FRICTION_DAMPING;
    let norm = trial.norm();
    let (force, s, slipping) = if norm > limit {
        let f = trial * (limit / norm);
        (f, -f / FRICTION_STIFFNESS, true)
    } else {
        (trial, s, false)
    };
    (force, s + vt * dt, slipping)
}

impl SoftContacts {
    /// The patches of the step.
    pub(crate) fn list(&self) -> &[SoftPatch] {
        &self.patches.list
    }

    /// Appends the soft-tissue patches of the step to the robot's contacts (their forces were
    /// not solver impulses).
    pub(crate) fn append_to(&self, contacts: &mut LinkContacts) {
        contacts.dropped += self.patches.dropped;
        for s in &self.patches.list {
            contacts.push(s.contact);
        }
    }

    /// The region of `(body, other)`, added if new; `None` when [`MAX_CONTACTS`] are full.
    fn region(
        &mut self,
        body: usize,
        other: ColliderHandle,
        obstacle: ObstacleHandle,
    ) -> Option<&mut Region> {
        let i = match self
            .regions
            .iter()
            .position(|r| r.body == body && r.other == other)
        {
            Some(i) => i,
            None if self.regions.len() < MAX_CONTACTS => {
                self.regions.push(Region::new(body, other, obstacle));
                self.regions.len() - 1
            }
            None => {
                self.patches.dropped += 1;
                return None;
            }
        };
        self.regions.get_mut(i)
    }

    /// Gathers every manifold point between the robot's colliders and the compliant
    /// obstacles into its region.
    fn gather(
        &mut self,
        world: &PhysicsWorld,
        robot_colliders: &[(ColliderHandle, usize)],
        obstacles: &Obstacles,
    ) {
        let colliders = &world.colliders;
        for rp in robot_pairs(world, robot_colliders) {
            let Some(i) = obstacles.of_collider(rp.other) else {
                continue;
            };
            if obstacles.compliance(i).is_none() {
                continue;
            }
            let (h1, h2) = (rp.pair.collider1, rp.pair.collider2);
            let (pos1, pos2) = (colliders[h1].position(), colliders[h2].position());
            let robot_is_1 = rp.robot_is_1;
            let Some(region) = self.region(rp.body, rp.other, i) else {
                continue;
            };
            for m in rp.pair.manifolds() {
                let w1 = m.subshape_pos1().map_or(*pos1, |s| *pos1 * *s);
                let w2 = m.subshape_pos2().map_or(*pos2, |s| *pos2 * *s);
                add_points(region, m, (&w1, &w2), robot_is_1, (rp.collider, (h1, h2)));
            }
        }
    }

    /// Computes the patches between the robot's colliders and the compliant obstacles at the
    /// current state (before the step).
    pub(crate) fn compute(
        &mut self,
        world: &PhysicsWorld,
        robot_colliders: &[(ColliderHandle, usize)],
        obstacles: &Obstacles,
        timing: StepTiming,
    ) {
        self.patches.clear();
        self.chatter.clear();
        std::mem::swap(&mut self.regions, &mut self.previous);
        self.regions.clear();
        if !obstacles.any_compliant() {
            return;
        }
        self.gather(world, robot_colliders, obstacles);
        for k in 0..self.regions.len() {
            let r = self.regions[k];
            if r.deepest == f64::NEG_INFINITY {
                continue;
            }
            if let Some(c) = obstacles.compliance(r.obstacle) {
                self.resolve(k, &c, world, timing);
            }
        }
    }

    /// The force of region `k` (touching, of compliance `c`): the law's normal force over the
    /// step, the friction spring; a patch if it pushes (separating regions are not contact).
    fn resolve(&mut self, k: usize, c: &Compliance, world: &PhysicsWorld, timing: StepTiming) {
        let (bodies, colliders) = (&world.bodies, &world.colliders);
        let r = self.regions[k];
        let (p, n) = r.centre();
        // The link's velocity relative to the obstacle at p; δ̇ = its part along n.
        let v = velocity_at(bodies, colliders, r.collider, &p)
            - velocity_at(bodies, colliders, r.other, &p);
        let rate = v.dot(&n);
        let prev = self
            .previous
            .iter()
            .find(|q| q.body == r.body && q.other == r.other);
        let accel = prev.map_or(0.0, |q| (rate - q.rate) / timing.dt);
        let f_n = substep_mean_force(c, (r.deepest, rate, accel), timing);
        let carried = prev.map_or(Vector3::zeros(), |q| q.slip);
        let (returns, chatters) = prev
            .map_or(Returns::default(), |q| q.returns)
            .step(f_n > 0.0);
        self.regions[k].rate = rate;
        self.regions[k].returns = returns;
        if chatters {
            self.chatter
                .push(chatter(&r, c, (p, n, f_n), world, timing.dt));
        }
        if f_n <= 0.0 {
            // Separating or not yet touching: not contact; the friction spring resets.
            self.regions[k].slip = Vector3::zeros();
            return;
        }
        let (f_t, slip, slipping) = friction(&carried, &v, &n, c.friction * f_n, timing.dt);
        self.regions[k].slip = slip;
        let depth = r.deepest.max(0.0);
        let contact = LinkContact {
            body: r.body,
            point: p,
            lever: p - com_of(bodies, colliders, r.collider),
            force: -n * f_n + f_t,
            normal: n,
            collider: r.collider,
            other: r.other,
            obstacle: Some(r.obstacle),
        };
        self.patches.push(SoftPatch {
            contact,
            penetration: r.deepest,
            rate,
            normal_force: f_n,
            friction_force: f_t,
            slipping,
            area: contact_area(colliders, r.pair, depth),
            load_area: contact_area(colliders, r.pair, depth.max(c.static_depth(f_n))),
        });
    }

    /// Adds each patch's force to the link (`F`) and the obstacle (`−F`) for the step.
    pub(crate) fn apply(&self, bodies: &mut RigidBodySet, colliders: &ColliderSet) {
        for s in &self.patches.list {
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

/// The report of region `r` found chattering ([`SoftChatter`]): the obstacle's effective
/// mass along `n` at `p`, `1/m = 1/M + (r × n)ᵀ I⁻¹ (r × n)` (`r` from its centre of mass),
/// and `c·dt/m` with the law's damping slope at the static-equivalent depth of its force `f`.
fn chatter(
    r: &Region,
    c: &Compliance,
    (p, n, f): (Vector3<f64>, Vector3<f64>, f64),
    world: &PhysicsWorld,
    dt: f64,
) -> SoftChatter {
    let body = world.colliders[r.other]
        .parent()
        .map(|b| &world.bodies[b])
        .filter(|b| b.is_dynamic());
    let effective_mass = body.map(|b| {
        let props = b.mass_properties();
        let lever = p - to_na(props.world_com);
        let rn = to_glam(&lever.cross(&n));
        let inv_inertia = props.local_mprops.world_inv_inertia(b.rotation());
        let w = props.local_mprops.inv_mass + rn.dot(inv_inertia * rn);
        1.0 / w
    });
    let depth = r.deepest.max(c.static_depth(f));
    SoftChatter {
        body: r.body,
        obstacle: r.obstacle,
        effective_mass,
        damping_number: effective_mass.map_or(0.0, |m| c.damping_slope(depth) * dt / m),
    }
}

/// Adds the points of manifold `m` (its sub-shapes at world poses `w1`, `w2`) to `region`:
/// `robot_is_1` whether the link is the pair's collider 1; `collider` the link's collider,
/// `pair` the pair's two.
fn add_points(
    region: &mut Region,
    m: &rapier3d_f64::prelude::ContactManifold,
    (w1, w2): (&Pose, &Pose),
    robot_is_1: bool,
    (collider, pair): (ColliderHandle, (ColliderHandle, ColliderHandle)),
) {
    let n1 = to_na(w1.rotation * m.local_n1);
    // Out of the link: the robot is pushed along −n.
    let n = if robot_is_1 { n1 } else { -n1 };
    for pt in &m.points {
        let (p1, p2) = (to_na(*w1 * pt.local_p1), to_na(*w2 * pt.local_p2));
        let depth = -(p2 - p1).dot(&n1);
        let mid = (p1 + p2) * 0.5;
        if depth > region.deepest {
            region.deepest = depth;
            region.deep_point = mid;
            region.deep_normal = n;
            region.collider = collider;
            region.pair = pair;
        }
        if depth > 0.0 {
            region.wsum += depth;
            region.wpoint += mid * depth;
            region.wnormal += n * depth;
        }
    }
}

/// The world velocity at `p` of the body of collider `h` (zero without a body).
fn velocity_at(
    bodies: &RigidBodySet,
    colliders: &ColliderSet,
    h: ColliderHandle,
    p: &Vector3<f64>,
) -> Vector3<f64> {
    colliders[h].parent().map_or(Vector3::zeros(), |b| {
        to_na(bodies[b].velocity_at_point(to_glam(p)))
    })
}

/// The world centre of mass of the body of collider `h` (its position without a body).
fn com_of(bodies: &RigidBodySet, colliders: &ColliderSet, h: ColliderHandle) -> Vector3<f64> {
    colliders[h].parent().map_or_else(
        || to_na(colliders[h].position().translation),
        |b| to_na(bodies[b].center_of_mass()),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_substep_mean_is_the_law_at_rest_and_counts_only_touching_substeps() {
        let c = Compliance::new(40_000.0, 200.0);
        let t = StepTiming {
            dt: 1e-3,
            substeps: 4,
        };
        let f = substep_mean_force(&c, (1e-3, 0.0, 0.0), t);
        assert!((f - 40.0).abs() < 1e-12);
        // Touching at t = 0.5 ms at 1 m/s: substeps 2 and 3 (δ = 0, 0.25 mm; δ̇ = 1 m/s).
        let f = substep_mean_force(&c, (-5e-4, 1.0, 0.0), t);
        let expect = (0.0 + 40_000.0 * 2.5e-4 + 200.0) / 4.0;
        assert!((f - expect).abs() < 1e-9, "{f} vs {expect}");
    }

    #[test]
    fn friction_sticks_below_the_limit_and_slips_at_it() {
        let n = Vector3::z();
        let v = Vector3::new(0.1, 0.0, 0.0);
        // Sticking: the spring and the damper.
        let s = Vector3::new(1e-4, 0.0, 0.0);
        let (f, s1, slip) = friction(&s, &v, &n, 100.0, 1e-3);
        let expect = -FRICTION_STIFFNESS * 1e-4 - FRICTION_DAMPING * 0.1;
        assert!(!slip && (f.x - expect).abs() < 1e-12 && f.y == 0.0 && f.z == 0.0);
        assert!((s1.x - (1e-4 + 1e-4)).abs() < 1e-15);
        // Slipping: μ F_n against the motion, the spring at the limit.
        let (f, s1, slip) = friction(&s, &v, &n, 2.0, 1e-3);
        assert!(slip && (f.norm() - 2.0).abs() < 1e-12 && f.x < 0.0);
        assert!((s1.x - (2.0 / FRICTION_STIFFNESS + 1e-4)).abs() < 1e-15);
        // The normal parts of the displacement and velocity do nothing.
        let (f, _, _) = friction(&Vector3::z(), &Vector3::z(), &n, 5.0, 1e-3);
        assert_eq!(f, Vector3::zeros());
    }
}
