//! Recursive Newton–Euler: inverse dynamics `τ = M(q) q̈ + C(q, q̇) q̇ + g(q)`, Eq. (11)
//! with `τ_ext = 0`.

use nalgebra::{DVector, Vector3};

use super::axis::{rotate, LocalAxis};
use super::kinematics::update_local_with;
use super::Data;
use crate::model::{Joint, JointKind, RobotModel};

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

/// The forward pass of RNEA over the bodies (in their kernel frames), leaving each body's
/// force in `f_n`, `f_f`; [`backward`] then projects and accumulates them. `qd = None` and
/// `qdd = None` mean zero. The parent's motion is carried in locals and every array is
/// sliced to the `n` bodies first (no bounds check in the loop).
fn passes(
    model: &RobotModel,
    data: &mut Data,
    qd: Option<&DVector<f64>>,
    qdd: Option<&DVector<f64>>,
    with_gravity: bool,
) {
    let n = model.nv();
    // Gravity as a fictitious upward acceleration of the root.
    let root = Motion {
        w: Vector3::zeros(),
        v: Vector3::zeros(),
        aw: Vector3::zeros(),
        av: if with_gravity {
            -model.gravity
        } else {
            Vector3::zeros()
        },
    };
    (data.v_w[0], data.v_v[0], data.a_w[0], data.a_v[0]) = (root.w, root.v, root.aw, root.av);
    let Data {
        chain,
        local_axis,
        li_r,
        li_cs,
        li_p,
        v_w,
        v_v,
        a_w,
        a_v,
        f_n,
        f_f,
        ..
    } = data;
    let (joints, inertias) = (&chain.joints[..n], &chain.inertias[1..=n]);
    let (axes, li_r, li_cs, li_p) = (
        &local_axis[1..=n],
        &li_r[1..=n],
        &li_cs[1..=n],
        &li_p[1..=n],
    );
    let (v_w, v_v, a_w, a_v) = (
        &mut v_w[1..=n],
        &mut v_v[1..=n],
        &mut a_w[1..=n],
        &mut a_v[1..=n],
    );
    let (f_n, f_f) = (&mut f_n[1..=n], &mut f_f[1..=n]);
    let (qd, qdd) = (
        qd.map(|v| &v.as_slice()[..n]),
        qdd.map(|v| &v.as_slice()[..n]),
    );
    let mut parent = root;
    for k in 0..n {
        let qdk = qd.map_or(0.0, |v| v[k]);
        let qddk = qdd.map_or(0.0, |v| v[k]);
        // Parent to body: Rᵀ x (a plane rotation by −θ for a joint about a coordinate axis).
        let (ax, r, (c, s)) = (axes[k], &li_r[k], li_cs[k]);
        let rt = |x: &Vector3<f64>| match ax {
            LocalAxis::General => r.transpose() * x,
            aligned => rotate(aligned, r, (c, -s), x),
        };
        let p = li_p[k];
        let Motion {
            w: wp,
            v: vp,
            aw: awp,
            av: avp,
        } = parent;
        let carried = Motion {
            w: rt(&wp),
            v: rt(&(vp + wp.cross(&p))),
            aw: rt(&awp),
            av: rt(&(avp + awp.cross(&p))),
        };
        let Motion { w, v, aw, av } = add_joint_motion(&joints[k], carried, qdk, qddk);
        // f_i = I a_i + v_i ×* (I v_i)
        let inertia = &inertias[k];
        let (hn, hf) = inertia.apply(&w, &v);
        let (mut fnn, mut ff) = inertia.apply(&aw, &av);
        fnn += w.cross(&hn) + v.cross(&hf);
        ff += w.cross(&hf);
        (v_w[k], v_v[k], a_w[k], a_v[k]) = (w, v, aw, av);
        (f_n[k], f_f[k]) = (fnn, ff);
        parent = Motion { w, v, aw, av };
    }
}

/// Backward pass: `τ_i = Sᵀ f_i`, and each body's force added to its parent's (the child's
/// force carried in locals, the arrays sliced to the `n` bodies first).
fn backward(model: &RobotModel, data: &mut Data) {
    let n = model.nv();
    let Data {
        chain,
        local_axis,
        li_r,
        li_cs,
        li_p,
        f_n,
        f_f,
        tau,
        ..
    } = data;
    let (joints, tau) = (&chain.joints[..n], &mut tau.as_mut_slice()[..n]);
    let (axes, li_r, li_cs, li_p) = (
        &local_axis[1..=n],
        &li_r[1..=n],
        &li_cs[1..=n],
        &li_p[1..=n],
    );
    let (f_n, f_f) = (&mut f_n[1..=n], &mut f_f[1..=n]);
    // The force of the child, carried into this body's frame.
    let mut child: Option<(Vector3<f64>, Vector3<f64>)> = None;
    for k in (0..n).rev() {
        if let Some((cn, cf)) = child {
            f_f[k] += cf;
            f_n[k] += cn;
        }
        tau[k] = joints[k].project(&f_n[k], &f_f[k]);
        if k > 0 {
            let (ax, r, cs) = (axes[k], &li_r[k], li_cs[k]);
            let ff = rotate(ax, r, cs, &f_f[k]);
            let fnn = rotate(ax, r, cs, &f_n[k]) + li_p[k].cross(&ff);
            child = Some((fnn, ff));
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
    passes(model, data, Some(qd), Some(qdd), true);
    backward(model, data);
    &data.tau
}

/// Nonlinear effects `h = C(q, q̇) q̇ + g(q)` (n) into `data.nle` (RNEA with `q̈ = 0`).
pub fn nonlinear_effects<'a>(
    model: &RobotModel,
    data: &'a mut Data,
    q: &DVector<f64>,
    qd: &DVector<f64>,
) -> &'a DVector<f64> {
    update_local_with::<false>(model, data, q);
    passes(model, data, Some(qd), None, true);
    backward(model, data);
    data.nle.copy_from(&data.tau);
    &data.nle
}

/// Gravity torque `g(q)` (n) into `data.g` (RNEA with `q̇ = q̈ = 0`).
pub fn gravity_torque<'a>(
    model: &RobotModel,
    data: &'a mut Data,
    q: &DVector<f64>,
) -> &'a DVector<f64> {
    update_local_with::<false>(model, data, q);
    passes(model, data, None, None, true);
    backward(model, data);
    data.g.copy_from(&data.tau);
    &data.g
}
