//! Recursive Newton–Euler: inverse dynamics `τ = M(q) q̈ + C(q, q̇) q̇ + g(q)`, Eq. (11)
//! with `τ_ext = 0`.

use nalgebra::{DVector, Matrix3, Vector3};

use super::axis::{rotate, LocalAxis};
use super::data::{KernelConstants, Workspace};
use super::kinematics::update_local_with;
use super::Data;
use crate::model::{Inertia, Joint, JointKind, RobotModel};

/// Velocity `(ω, v)` and acceleration `(ω̇, v̇)` of a body in its own frame.
struct Motion {
    w: Vector3<f64>,
    v: Vector3<f64>,
    aw: Vector3<f64>,
    av: Vector3<f64>,
}

/// Adds the joint's own motion to the parent's (`m`, carried into the body's frame):
/// `v_i += S q̇`, `a_i += S q̈ + v_i × S q̇`. A revolute joint's `S` has no linear part: its
/// zero terms are skipped.
#[inline(always)]
fn add_joint_motion(joint: &Joint, mut m: Motion, qd: f64, qdd: f64) -> Motion {
    let (sw, sv) = joint.motion_subspace();
    match joint.kind {
        JointKind::Revolute => {
            m.w += sw * qd;
            m.aw += sw * qdd;
            m.aw += m.w.cross(&sw) * qd;
            m.av += m.v.cross(&sw) * qd;
        }
        JointKind::Prismatic => {
            m.w += sw * qd;
            m.v += sv * qd;
            m.aw += sw * qdd;
            m.aw += m.w.cross(&sw) * qd;
            m.av += sv * qdd;
            m.av += (m.w.cross(&sv) + m.v.cross(&sw)) * qd;
        }
    }
    m
}

/// The forward pass of RNEA over body frames: each body's velocity and acceleration
/// (`v_w`, `v_v`, `a_w`, `a_v`) and the force it needs (`f_n`, `f_f`), in its own frame.
/// `qd = None` and `qdd = None` mean zero.
fn forward(
    model: &RobotModel,
    data: &mut Data,
    qd: Option<&DVector<f64>>,
    qdd: Option<&DVector<f64>>,
    with_gravity: bool,
) {
    let n = model.nv();
    let root = root_motion(model, with_gravity);
    let Data {
        consts,
        work,
        li_r,
        li_p,
        ..
    } = data;
    let KernelConstants {
        chain, local_axis, ..
    } = consts;
    let Workspace {
        li_cs,
        v_w,
        v_v,
        a_w,
        a_v,
        f_n,
        f_f,
        ..
    } = work;
    (v_w[0], v_v[0], a_w[0], a_v[0]) = (root.w, root.v, root.aw, root.av);
    // Every array sliced to the n moving bodies first: no bounds check in the loop.
    let (joints, inertias) = (&chain.joints[..n], &chain.inertias[1..=n]);
    let (axes, li_r, li_cs, li_p) = (
        &local_axis[1..=n],
        &li_r[1..=n],
        &li_cs[1..=n],
        &li_p[1..=n],
    );
    let (qd, qdd) = (
        qd.map(|v| &v.as_slice()[..n]),
        qdd.map(|v| &v.as_slice()[..n]),
    );
    let (v_w, v_v) = (&mut v_w[1..=n], &mut v_v[1..=n]);
    let (a_w, a_v) = (&mut a_w[1..=n], &mut a_v[1..=n]);
    let (f_n, f_f) = (&mut f_n[1..=n], &mut f_f[1..=n]);
    let mut parent = root;
    for k in 0..n {
        let carried = carry_motion((axes[k], &li_r[k], li_cs[k]), &li_p[k], &parent);
        let (qdk, qddk) = (qd.map_or(0.0, |v| v[k]), qdd.map_or(0.0, |v| v[k]));
        let m = add_joint_motion(&joints[k], carried, qdk, qddk);
        (f_n[k], f_f[k]) = body_force(&inertias[k], &m);
        (v_w[k], v_v[k], a_w[k], a_v[k]) = (m.w, m.v, m.aw, m.av);
        parent = m;
    }
}

/// The root's motion: at rest, with gravity (`with_gravity`) as a fictitious upward
/// acceleration.
#[inline]
fn root_motion(model: &RobotModel, with_gravity: bool) -> Motion {
    Motion {
        w: Vector3::zeros(),
        v: Vector3::zeros(),
        aw: Vector3::zeros(),
        av: if with_gravity {
            -model.gravity
        } else {
            Vector3::zeros()
        },
    }
}

/// The parent's motion carried into the body's frame: `Rᵀ` of the velocity and acceleration
/// moved to the body's origin `p` (a plane rotation by −θ for a joint about a coordinate
/// axis, rotation `(axis, r, (c, s))` of the body in its parent).
#[inline(always)]
fn carry_motion(
    (axis, r, (c, s)): (LocalAxis, &Matrix3<f64>, (f64, f64)),
    p: &Vector3<f64>,
    parent: &Motion,
) -> Motion {
    let rt = |x: &Vector3<f64>| match axis {
        LocalAxis::General => r.transpose() * x,
        aligned => rotate(aligned, r, (c, -s), x),
    };
    let Motion { w, v, aw, av } = parent;
    Motion {
        w: rt(w),
        v: rt(&(v + w.cross(p))),
        aw: rt(aw),
        av: rt(&(av + aw.cross(p))),
    }
}

/// The force `f_i = I a_i + v_i ×* (I v_i)` on a body of inertia `inertia` in motion `m`,
/// as `(moment, force)` in its frame.
#[inline(always)]
fn body_force(inertia: &Inertia, m: &Motion) -> (Vector3<f64>, Vector3<f64>) {
    let (hn, hf) = inertia.apply(&m.w, &m.v);
    let (mut fnn, mut ff) = inertia.apply(&m.aw, &m.av);
    fnn += m.w.cross(&hn) + m.v.cross(&hf);
    ff += m.w.cross(&hf);
    (fnn, ff)
}

/// Backward pass: `τ_i = Sᵀ f_i`, and each body's force added to its parent's. The child's
/// force, carried into the parent's frame, is held in locals over sliced arrays; it starts
/// at `−0`, the exact identity of `+` (so the tip's force is kept bit for bit, `−0` too).
fn backward(model: &RobotModel, data: &mut Data) {
    let n = model.nv();
    let Data {
        consts,
        work,
        li_r,
        li_p,
        tau,
        ..
    } = data;
    let KernelConstants {
        chain, local_axis, ..
    } = consts;
    let Workspace {
        li_cs, f_n, f_f, ..
    } = work;
    let joints = &chain.joints[..n];
    let (axes, li_r, li_cs, li_p) = (
        &local_axis[1..=n],
        &li_r[1..=n],
        &li_cs[1..=n],
        &li_p[1..=n],
    );
    let (f_n, f_f, tau) = (
        &mut f_n[1..=n],
        &mut f_f[1..=n],
        &mut tau.as_mut_slice()[..n],
    );
    let (mut child_n, mut child_f) = (Vector3::repeat(-0.0), Vector3::repeat(-0.0));
    for k in (0..n).rev() {
        let (fnn, ff) = (f_n[k] + child_n, f_f[k] + child_f);
        (f_n[k], f_f[k]) = (fnn, ff);
        tau[k] = joints[k].project(&fnn, &ff);
        if k > 0 {
            let (ax, r, cs) = (axes[k], &li_r[k], li_cs[k]);
            child_f = rotate(ax, r, cs, &ff);
            child_n = rotate(ax, r, cs, &fnn) + li_p[k].cross(&child_f);
        }
    }
}

/// Inverse dynamics by RNEA: `τ = M(q) q̈ + C(q, q̇) q̇ + g(q)` (n) into `data.tau`
/// (Eq. (11) with `τ_ext = 0`).
///
/// # Examples
///
/// At rest (`q̇ = q̈ = 0`) the torque is the gravity torque, and it splits as
/// `τ = M q̈ + h`:
///
/// ```
/// use nalgebra::DVector;
/// use nullspace::dynamics::{crba, gravity_torque, nonlinear_effects, rnea, Data};
/// use nullspace::model::RobotModel;
///
/// let path = concat!(env!("CARGO_MANIFEST_DIR"), "/robots/lwr4.urdf");
/// let model = RobotModel::from_urdf_file(path, "tool")?;
/// let mut data = Data::new(&model);
/// let q = DVector::from_vec(vec![0.1, 0.5, -0.3, -1.2, 0.2, 0.8, 0.0]);
/// let zero = DVector::zeros(7);
/// let g = gravity_torque(&model, &mut data, &q).clone();
/// assert!((rnea(&model, &mut data, &q, &zero, &zero) - &g).amax() < 1e-12);
///
/// let qd = DVector::from_element(7, 0.5);
/// let qdd = DVector::from_element(7, -1.0);
/// let tau = rnea(&model, &mut data, &q, &qd, &qdd).clone();
/// let h = nonlinear_effects(&model, &mut data, &q, &qd).clone();
/// let m = crba(&model, &mut data, &q);
/// assert!((tau - (m * &qdd + h)).amax() < 1e-10);
/// # Ok::<(), nullspace::model::ModelError>(())
/// ```
pub fn rnea<'a>(
    model: &RobotModel,
    data: &'a mut Data,
    q: &DVector<f64>,
    qd: &DVector<f64>,
    qdd: &DVector<f64>,
) -> &'a DVector<f64> {
    update_local_with::<false>(model, data, q);
    forward(model, data, Some(qd), Some(qdd), true);
    backward(model, data);
    data.work.motion_of_nle = false;
    &data.tau
}

/// Nonlinear effects `h = C(q, q̇) q̇ + g(q)` (n) into `data.nle` (RNEA with `q̈ = 0`).
///
/// Its forward pass leaves every body's velocity and acceleration at `q̈ = 0` in `data` (body
/// frames, gravity as an upward acceleration of the root): after [`forward_kinematics`] at
/// the same `q`, [`point_bias_acceleration_from_nle`] reads a point's `J̇ q̇` from them
/// without [`forward_kinematics_derivatives`].
///
/// [`forward_kinematics`]: super::forward_kinematics
/// [`forward_kinematics_derivatives`]: super::forward_kinematics_derivatives
/// [`point_bias_acceleration_from_nle`]: super::point_bias_acceleration_from_nle
pub fn nonlinear_effects<'a>(
    model: &RobotModel,
    data: &'a mut Data,
    q: &DVector<f64>,
    qd: &DVector<f64>,
) -> &'a DVector<f64> {
    update_local_with::<false>(model, data, q);
    forward(model, data, Some(qd), None, true);
    backward(model, data);
    data.nle.copy_from(&data.tau);
    data.work.motion_of_nle = true;
    &data.nle
}

/// Gravity torque `g(q)` (n) into `data.g` (RNEA with `q̇ = q̈ = 0`).
pub fn gravity_torque<'a>(
    model: &RobotModel,
    data: &'a mut Data,
    q: &DVector<f64>,
) -> &'a DVector<f64> {
    update_local_with::<false>(model, data, q);
    forward(model, data, None, None, true);
    backward(model, data);
    data.g.copy_from(&data.tau);
    data.work.motion_of_nle = false;
    &data.g
}
