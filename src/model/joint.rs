//! A moving joint: its kind, placement, axis and limits, and everything that depends on the
//! kind — the motion subspace `S`, how a force projects on it, and what the joint adds to a
//! body's motion. This is the only place in the model and the dynamics kernels that matches
//! on [`JointKind`] (the kernels' compiled form of a joint, [`crate::dynamics`]'s
//! `LocalAxis`, classifies it once when a [`crate::dynamics::Data`] is built).
//!
//! Spatial vectors here are pairs of 3-vectors: a motion `(ω, v)` (angular velocity, velocity
//! of a reference point) and a force `(n, f)` (moment about that point, force), so that the
//! power is `nᵀω + fᵀv`. For a joint of axis `a` in its own frame
//!
//! | kind | `S = (S_ω, S_v)` | `Sᵀ (n, f)` |
//! |---|---|---|
//! | revolute | `(a, 0)` | `a · n` |
//! | prismatic | `(0, a)` | `a · f` |

use nalgebra::{Isometry3, Unit, Vector3};

use super::small::{dot3, mul3};
use super::Inertia;

/// Kind of a moving joint.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointKind {
    /// Rotation about `axis`, `q` in rad (URDF `revolute` and `continuous`).
    Revolute,
    /// Translation along `axis`, `q` in m.
    Prismatic,
}

/// Limits of a joint, from the URDF `<limit>`; a continuous joint has infinite position limits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointLimits {
    /// Lowest position (rad or m).
    pub lower: f64,
    /// Highest position (rad or m).
    pub upper: f64,
    /// Largest speed (rad/s or m/s); infinite when the URDF gives none.
    pub velocity: f64,
    /// Largest effort (N·m or N); infinite when the URDF gives none.
    pub effort: f64,
}

/// A moving joint of the chain and the body it moves.
#[derive(Clone, Debug)]
pub struct Joint {
    /// URDF joint name.
    pub name: String,
    /// Revolute or prismatic.
    pub kind: JointKind,
    /// Placement of the joint frame in the parent body's frame at `q = 0` (fixed joints
    /// between them folded in).
    pub placement: Isometry3<f64>,
    /// Unit axis in the joint frame.
    pub axis: Unit<Vector3<f64>>,
    /// Position, velocity and effort limits.
    pub limits: JointLimits,
    /// URDF `<dynamics damping friction>`: what the engine's joint loses (the controller's
    /// model leaves it out, as the paper's does).
    pub dynamics: JointDynamics,
}

/// A joint's URDF `<dynamics>`: viscous damping and Coulomb friction, acting in the engine
/// (inside Rapier's solver: the damping implicit, the friction a force-limited velocity
/// constraint; `docs/engine.md`, joint damping and friction) and compensated by the
/// controller unless `compensate_joint_losses = false` (`docs/controller.md`, joint losses).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct JointDynamics {
    /// Viscous damping `d` (N·m·s/rad or N·s/m): a torque `−d q̇`.
    pub damping: f64,
    /// Coulomb friction `f_c` (N·m or N): a torque `−f_c sign(q̇)` while the joint slides; at
    /// rest, whatever torque in `[−f_c, f_c]` keeps it there.
    pub friction: f64,
}

impl JointDynamics {
    /// Whether the joint loses nothing (no damping, no friction).
    pub fn is_none(&self) -> bool {
        self.damping == 0.0 && self.friction == 0.0
    }

    /// The torque on a joint sliding at `qd ≠ 0`: `−d q̇ − f_c sign(q̇)` (0 at `qd = 0`, where
    /// the friction torque is anything in `[−f_c, f_c]`: the engine's constraint picks it).
    ///
    /// ```
    /// use nullspace::model::JointDynamics;
    /// let d = JointDynamics { damping: 0.5, friction: 2.0 };
    /// assert_eq!(d.torque(0.0), 0.0);
    /// assert!((d.torque(1.0) - (-0.5 - 2.0)).abs() < 1e-12);
    /// assert!((d.torque(-1e-6) - (0.5e-6 + 2.0)).abs() < 1e-12);
    /// ```
    pub fn torque(&self, qd: f64) -> f64 {
        let sign = if qd == 0.0 { 0.0 } else { qd.signum() };
        -self.damping * qd - self.friction * sign
    }
}

/// Velocity and bias acceleration (at `q̈ = 0`) of a body in the root frame: angular
/// velocity `w`, velocity `v` of the body origin, `dw = ω̇` and the classical acceleration
/// `dv` of the body origin. Filled joint by joint by [`Joint::add_rates`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BodyRates {
    /// Angular velocity `ω` (rad/s).
    pub w: Vector3<f64>,
    /// Velocity of the body origin (m/s).
    pub v: Vector3<f64>,
    /// Angular acceleration `ω̇` at `q̈ = 0` (rad/s²).
    pub dw: Vector3<f64>,
    /// Classical acceleration of the body origin at `q̈ = 0` (m/s²).
    pub dv: Vector3<f64>,
}

impl Joint {
    /// The motion subspace `S = (S_ω, S_v)` in the joint's body frame: the motion of the body
    /// per unit `q̇` (`(a, 0)` revolute, `(0, a)` prismatic).
    ///
    /// ```
    /// # use nalgebra::{Isometry3, Vector3};
    /// # use nullspace::model::{Joint, JointKind, JointLimits};
    /// let joint = Joint {
    ///     name: "slide".into(),
    ///     kind: JointKind::Prismatic,
    ///     placement: Isometry3::identity(),
    ///     axis: Vector3::z_axis(),
    ///     limits: JointLimits { lower: -1.0, upper: 1.0, velocity: 1.0, effort: 10.0 },
    ///     dynamics: Default::default(),
    /// };
    /// assert_eq!(joint.motion_subspace(), (Vector3::zeros(), Vector3::z()));
    /// ```
    #[inline(always)]
    pub fn motion_subspace(&self) -> (Vector3<f64>, Vector3<f64>) {
        let a = self.axis.into_inner();
        match self.kind {
            JointKind::Revolute => (a, Vector3::zeros()),
            JointKind::Prismatic => (Vector3::zeros(), a),
        }
    }

    /// `Sᵀ F`: the generalised force of a force `F = (n, f)` given in the joint's body frame
    /// (`a · n` revolute, `a · f` prismatic).
    #[inline(always)]
    pub fn project(&self, n: &Vector3<f64>, f: &Vector3<f64>) -> f64 {
        match self.kind {
            JointKind::Revolute => dot3(&self.axis, n),
            JointKind::Prismatic => dot3(&self.axis, f),
        }
    }

    /// `I S` as a force `(n, f)`, `y` an inertia in the joint's body frame:
    /// `(I_O a, a × h)` revolute, `(h × a, m a)` prismatic (the zero half of `S` skipped).
    #[inline(always)]
    pub fn inertia_times_subspace(&self, y: &Inertia) -> (Vector3<f64>, Vector3<f64>) {
        let a = self.axis.into_inner();
        match self.kind {
            JointKind::Revolute => (mul3(&y.i_o, &a), a.cross(&y.h)),
            JointKind::Prismatic => (y.h.cross(&a), a * y.mass),
        }
    }

    /// `S` in the root frame as a spatial motion `(ω, v)` with `v` the velocity of the point
    /// at the root origin: `(z, o × z)` revolute, `(0, z)` prismatic, where `z` is the joint
    /// axis in the root frame and `o` the origin of the joint's body.
    #[inline(always)]
    pub fn spatial_axis(&self, z: &Vector3<f64>, o: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
        match self.kind {
            JointKind::Revolute => (*z, o.cross(z)),
            JointKind::Prismatic => (Vector3::zeros(), *z),
        }
    }

    /// The motion `(ṗ, ω)` of a point `p` moved by the joint, per unit `q̇` (a column of a
    /// geometric Jacobian, linear part first): `(z × (p − o), z)` revolute, `(z, 0)` prismatic,
    /// `z` the axis and `o` the body origin, all in the root frame.
    #[inline(always)]
    pub fn point_motion(
        &self,
        z: &Vector3<f64>,
        o: &Vector3<f64>,
        p: &Vector3<f64>,
    ) -> (Vector3<f64>, Vector3<f64>) {
        match self.kind {
            JointKind::Revolute => (z.cross(&(p - o)), *z),
            JointKind::Prismatic => (*z, Vector3::zeros()),
        }
    }

    /// The time derivative of [`Joint::point_motion`] (a column of `J̇`): with `ż = ω × z`
    /// (`ω` the body's angular velocity), `(ż × (p − o) + z × (ṗ − ȯ), ż)` revolute,
    /// `(ż, 0)` prismatic; `od` and `pd` are the velocities of `o` and `p`.
    #[inline(always)]
    pub fn point_motion_rate(
        &self,
        (z, zd): (&Vector3<f64>, &Vector3<f64>),
        (o, od): (&Vector3<f64>, &Vector3<f64>),
        (p, pd): (&Vector3<f64>, &Vector3<f64>),
    ) -> (Vector3<f64>, Vector3<f64>) {
        match self.kind {
            JointKind::Revolute => (zd.cross(&(p - o)) + z.cross(&(pd - od)), *zd),
            JointKind::Prismatic => (*zd, Vector3::zeros()),
        }
    }

    /// Adds the joint's own motion to the rates of its body (root frame, `q̈ = 0`): `rates`
    /// holds the parent's motion carried to this body's origin, `z` is the joint axis in the
    /// root frame, `w_parent` the parent's angular velocity and `qd` the joint speed.
    /// Revolute: `ω += z q̇`, `ω̇ += (ω_p × z) q̇`; prismatic: `v += z q̇`,
    /// `v̇ += (ω_p × z) 2q̇` (the Coriolis term of a sliding joint).
    #[inline(always)]
    pub fn add_rates(
        &self,
        z: &Vector3<f64>,
        w_parent: &Vector3<f64>,
        qd: f64,
        rates: &mut BodyRates,
    ) {
        match self.kind {
            JointKind::Revolute => {
                rates.w += z * qd;
                rates.dw += w_parent.cross(z) * qd;
            }
            JointKind::Prismatic => {
                rates.v += z * qd;
                rates.dv += w_parent.cross(z) * (2.0 * qd);
            }
        }
    }
}
