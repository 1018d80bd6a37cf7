//! Contact forces on the robot's links, read back from Rapier's solver, and the joint
//! torque they cause.

use nalgebra::{DVector, Vector3};
use rapier3d_f64::prelude::ColliderHandle;

use super::convert::to_na;
use super::world::{SimWorld, MAX_CONTACTS};
use super::SimError;
use crate::dynamics::{forward_kinematics, point_jacobian};
use crate::model::LinkPoint;

/// One contact point on a robot link after a step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinkContact {
    /// Model body index of the link (0 = the fixed base).
    pub body: usize,
    /// The contact point in the world frame (m): the midpoint of the two surface points.
    pub point: Vector3<f64>,
    /// Force on the robot at `point` (N, world frame): normal and friction impulse of the
    /// step divided by `dt`.
    pub force: Vector3<f64>,
    /// Normal of the contact, pointing out of the robot's link (unit, world frame).
    pub normal: Vector3<f64>,
    /// The robot's collider.
    pub collider: ColliderHandle,
    /// The other collider.
    pub other: ColliderHandle,
    /// Index of the obstacle the other collider belongs to, if it is one.
    pub obstacle: Option<usize>,
}

/// Rotates `v` about the unit axis `d` by the angle `a` (Rodrigues; `v ⟂ d`).
#[inline]
fn rotate_in_plane(v: &Vector3<f64>, d: &Vector3<f64>, a: f64) -> Vector3<f64> {
    let (s, c) = a.sin_cos();
    v * c + d.cross(v) * s
}

impl SimWorld {
    /// Reads the contacts on the robot's colliders from the narrow phase after a step.
    ///
    /// Per solver contact: the accumulated normal impulse `λ_n` and friction impulse
    /// `(λ_1, λ_2)` (over every substep) divided by the step's `dt`. Rapier applies
    /// `−n λ_n + t_1 λ_1 + t_2 λ_2` to the pair's first body (`n` points from collider 1 to
    /// collider 2, `t_2 = −n × t_1`); the friction basis `t_1` is not stored, so it is
    /// recovered from the warm-start impulse, which Rapier stores in both the basis and the
    /// world frame.
    pub(crate) fn collect_contacts(&mut self) {
        self.contacts.clear();
        self.dropped_contacts = 0;
        let inv_dt = 1.0 / self.config.dt;
        for &(ch, body) in &self.robot_colliders {
            for pair in self.world.narrow_phase.contact_pairs_with(ch) {
                let robot_is_1 = pair.collider1 == ch;
                let other = if robot_is_1 {
                    pair.collider2
                } else {
                    pair.collider1
                };
                let obstacle = self
                    .obstacles
                    .iter()
                    .position(|o| o.colliders.contains(&other));
                for m in pair.solver_manifolds() {
                    let n = to_na(m.data.normal);
                    let d1 = -n; // force direction on body 1
                    for sc in &m.data.solver_contacts {
                        let id = (sc.contact_id[0] & 0x7fff_ffff) as usize;
                        let Some(pt) = m.points.get(id) else {
                            continue;
                        };
                        let cd = &pt.data;
                        let (lt, lw) = (cd.tangent_impulse, cd.warmstart_tangent_impulse);
                        let w_world = to_na(cd.warmstart_tangent_world);
                        let friction = if lt.norm() > 0.0 && w_world.norm() > 0.0 && lw.norm() > 0.0
                        {
                            // w_world = cos φ t1 + sin φ t2 (scaled), φ = atan2(lw.y, lw.x):
                            // the total friction impulse lies at atan2(lt.y, lt.x) in the basis.
                            let phi = lw.y.atan2(lw.x);
                            let theta = lt.y.atan2(lt.x);
                            rotate_in_plane(&w_world.normalize(), &d1, theta - phi) * lt.norm()
                        } else {
                            Vector3::zeros()
                        };
                        let on_body1 = (d1 * cd.impulse + friction) * inv_dt;
                        let force = if robot_is_1 { on_body1 } else { -on_body1 };
                        if force == Vector3::zeros() {
                            continue;
                        }
                        if self.contacts.len() == MAX_CONTACTS {
                            self.dropped_contacts += 1;
                            continue;
                        }
                        let (p1, p2) = m.data.solver_contact_world_points(sc, &self.world.bodies);
                        let point = 0.5 * (to_na(p1) + to_na(p2));
                        self.contacts.push(LinkContact {
                            body,
                            point,
                            force,
                            normal: if robot_is_1 { n } else { -n },
                            collider: ch,
                            other,
                            obstacle,
                        });
                    }
                }
            }
        }
    }

    /// The contacts on robot links after the last step.
    pub fn contacts(&self) -> &[LinkContact] {
        &self.contacts
    }

    /// Contacts left out of [`SimWorld::contacts`] at the last step because more than
    /// [`MAX_CONTACTS`] were found.
    pub fn dropped_contacts(&self) -> usize {
        self.dropped_contacts
    }

    /// Total contact force on the robot after the last step (N, world frame).
    pub fn total_contact_force(&self) -> Vector3<f64> {
        self.contacts.iter().map(|c| c.force).sum()
    }

    /// Joint torque of the last step's contacts, `τ_ext = −Σ_c J_c(p_c)ᵀ F_c` (n), Eq. (11)
    /// sign: `M q̈ + C q̇ + g + τ_ext = τ`. `J_c` is the linear part (3×n) of the point
    /// Jacobian of contact point `p_c` on its link, at the engine's current `q`.
    pub fn contact_joint_torque(&mut self, tau_ext: &mut DVector<f64>) -> Result<(), SimError> {
        if tau_ext.len() != self.nv() {
            return Err(SimError::WrongLength {
                what: "tau_ext",
                got: tau_ext.len(),
                expected: self.nv(),
            });
        }
        // Borrow the state buffers out (an empty DVector does not allocate).
        let mut q = std::mem::replace(&mut self.q, DVector::zeros(0));
        let mut qd = std::mem::replace(&mut self.qd, DVector::zeros(0));
        let r = self.read_state(&mut q, &mut qd);
        if r.is_ok() {
            forward_kinematics(&self.model, &mut self.data, &q);
        }
        self.q = q;
        self.qd = qd;
        r?;
        tau_ext.fill(0.0);
        for i in 0..self.contacts.len() {
            let c = self.contacts[i];
            self.add_point_torque(c.body, &c.point, &c.force, tau_ext);
        }
        Ok(())
    }

    /// `τ −= J_c(p)ᵀ F` for a force `F` at world point `p` of body `body`; needs
    /// `forward_kinematics` on `self.data` at the current `q`.
    pub(crate) fn add_point_torque(
        &mut self,
        body: usize,
        p: &Vector3<f64>,
        f: &Vector3<f64>,
        tau: &mut DVector<f64>,
    ) {
        let offset = self.data.o_r[body].transpose() * (p - self.data.o_p[body]);
        let point = LinkPoint { body, offset };
        point_jacobian(&self.model, &self.data, &point, &mut self.jac);
        for k in 0..tau.len() {
            let col = self.jac.fixed_view::<3, 1>(0, k);
            tau[k] -= col.dot(f);
        }
    }
}
