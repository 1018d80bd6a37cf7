//! The paper's ideal spring contact: `F = k · penetration` along the outward normal of a
//! (virtual) obstacle's nearest capsule or sphere part, at one robot point.

use nalgebra::{DVector, Isometry3, Vector3};

use super::obstacle_handle::ObstacleHandle;
use super::obstacle_set::Obstacle;
use super::shape::ObstacleShape;
use crate::model::LinkPoint;

/// The paper's ideal contact: a spring force `F = k · penetration` along the surface normal
/// between a (virtual) obstacle's capsule or sphere and one point of the robot, applied to
/// the robot at that point as a link force each step
/// ([`SimWorld::set_ideal_contact`](super::SimWorld::set_ideal_contact)).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IdealContact {
    /// The obstacle (of [`ObstacleMode::Virtual`](super::ObstacleMode::Virtual) normally).
    pub obstacle: ObstacleHandle,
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

/// The ideal contact model of a world: its configuration, the force of the last step and
/// the joint torque that force causes.
#[derive(Clone, Debug)]
pub(crate) struct IdealContactModel {
    /// The contact, if the model is set.
    pub(crate) contact: Option<IdealContact>,
    /// The force of the last step (`None` before the first step with the model).
    pub(crate) state: Option<IdealContactState>,
    /// `τ_ext = −J_c(p)ᵀ F` of the last step's force (n).
    pub(crate) tau: DVector<f64>,
}

impl IdealContactModel {
    /// No ideal contact, for a robot of `n` joints.
    pub(crate) fn new(n: usize) -> Self {
        Self {
            contact: None,
            state: None,
            tau: DVector::zeros(n),
        }
    }

    /// Sets (or removes) the contact and forgets the last force.
    pub(crate) fn set(&mut self, contact: Option<IdealContact>) {
        self.contact = contact;
        self.state = None;
    }
}

/// The deepest penetration of the world point `p` into a capsule or sphere part of `o`
/// (placed at its driver pose), with the outward normal there; boxes and hulls are not parts of an
/// ideal contact's obstacle. The state of the contact at `p` for stiffness `k`.
pub(crate) fn ideal_force(o: &Obstacle, p: &Vector3<f64>, k: f64) -> IdealContactState {
    let mut best = (f64::NEG_INFINITY, Vector3::zeros());
    for part in &o.spec.parts {
        let pose = o.driver * part.placement;
        let (pen, n) = match part.shape {
            ObstacleShape::Capsule {
                radius,
                half_length,
            } => capsule_penetration(&pose, half_length, radius, p),
            ObstacleShape::Sphere { radius } => capsule_penetration(&pose, 0.0, radius, p),
            ObstacleShape::Box { .. } | ObstacleShape::Hull { .. } => continue,
        };
        if pen > best.0 {
            best = (pen, n);
        }
    }
    let (pen, n) = best;
    IdealContactState {
        point: *p,
        force: if pen > 0.0 {
            n * (k * pen)
        } else {
            Vector3::zeros()
        },
        penetration: pen,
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
