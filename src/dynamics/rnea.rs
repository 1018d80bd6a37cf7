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

/// The two passes of RNEA over body frames, writing the joint torques into `out`.
/// `qd = None` and `qdd = None` mean zero.
fn passes(
    model: &RobotModel,
    data: &mut Data,
    qd: Option<&DVector<f64>>,
    qdd: Option<&DVector<f64>>,
    with_gravity: bool,
) {
    let n = model.nv();
    // Gravity as a fictitious upward acceleration of the root.
    data.v_w[0] = Vector3::zeros();
    data.v_v[0] = Vector3::zeros();
    data.a_w[0] = Vector3::zeros();
    data.a_v[0] = if with_gravity {
        -model.gravity
    } else {
        Vector3::zeros()
    };
    for i in 1..=n {
        let joint = &data.chain.joints[i - 1];
        let qdi = qd.map_or(0.0, |v| v[i - 1]);
        let qddi = qdd.map_or(0.0, |v| v[i - 1]);
        // Parent to body: Rᵀ x (a plane rotation by −θ for a joint about a coordinate axis).
        let (ax, r, (c, s)) = (data.local_axis[i], &data.li_r[i], data.li_cs[i]);
        let rt = |x: &Vector3<f64>| match ax {
            LocalAxis::General => r.transpose() * x,
            aligned => rotate(aligned, r, (c, -s), x),
        };
        let p = data.li_p[i];
        let (wp, vp, awp, avp) = (
            data.v_w[i - 1],
            data.v_v[i - 1],
            data.a_w[i - 1],
            data.a_v[i - 1],
        );
        let carried = Motion {
            w: rt(&wp),
            v: rt(&(vp + wp.cross(&p))),
            aw: rt(&awp),
            av: rt(&(avp + awp.cross(&p))),
        };
        let Motion { w, v, aw, av } = add_joint_motion(joint, carried, qdi, qddi);
        // f_i = I a_i + v_i ×* (I v_i)
        let inertia = &data.chain.inertias[i];
        let (hn, hf) = inertia.apply(&w, &v);
        let (mut fnn, mut ff) = inertia.apply(&aw, &av);
        fnn += w.cross(&hn) + v.cross(&hf);
        ff += w.cross(&hf);
        data.v_w[i] = w;
        data.v_v[i] = v;
        data.a_w[i] = aw;
        data.a_v[i] = av;
        data.f_n[i] = fnn;
        data.f_f[i] = ff;
    }
}

/// Backward pass: `τ_i = Sᵀ f_i`, and each body's force added to its parent's.
fn backward(model: &RobotModel, data: &mut Data) {
    let n = model.nv();
    for i in (1..=n).rev() {
        let joint = &data.chain.joints[i - 1];
        data.tau[i - 1] = joint.project(&data.f_n[i], &data.f_f[i]);
        if i > 1 {
            let (ax, r, cs) = (data.local_axis[i], &data.li_r[i], data.li_cs[i]);
            let ff = rotate(ax, r, cs, &data.f_f[i]);
            let fnn = rotate(ax, r, cs, &data.f_n[i]) + data.li_p[i].cross(&ff);
            data.f_f[i - 1] += ff;
            data.f_n[i - 1] += fnn;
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
