//! Recursive Newton–Euler: inverse dynamics `τ = M(q) q̈ + C(q, q̇) q̇ + g(q)`, Eq. (11)
//! with `τ_ext = 0`.

use nalgebra::{DVector, Vector3};

use super::kinematics::update_local;
use super::Data;
use crate::model::{JointKind, RobotModel};

/// Motion subspace `S = (S_ω, S_v)` of a joint in its own frame.
#[inline]
fn subspace(kind: JointKind, axis: Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    match kind {
        JointKind::Revolute => (axis, Vector3::zeros()),
        JointKind::Prismatic => (Vector3::zeros(), axis),
    }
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
        let joint = &model.joints[i - 1];
        let (sw, sv) = subspace(joint.kind, joint.axis.into_inner());
        let qdi = qd.map_or(0.0, |v| v[i - 1]);
        let qddi = qdd.map_or(0.0, |v| v[i - 1]);
        let rt = data.li_r[i].transpose();
        let p = data.li_p[i];
        let (wp, vp, awp, avp) = (
            data.v_w[i - 1],
            data.v_v[i - 1],
            data.a_w[i - 1],
            data.a_v[i - 1],
        );
        let w = rt * wp + sw * qdi;
        let v = rt * (vp + wp.cross(&p)) + sv * qdi;
        // a_i = X a_p + S q̈ + v_i × S q̇
        let aw = rt * awp + sw * qddi + w.cross(&sw) * qdi;
        let av = rt * (avp + awp.cross(&p)) + sv * qddi + (w.cross(&sv) + v.cross(&sw)) * qdi;
        // f_i = I a_i + v_i ×* (I v_i)
        let inertia = &model.bodies[i].inertia;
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
        let joint = &model.joints[i - 1];
        let a = joint.axis.into_inner();
        let t = match joint.kind {
            JointKind::Revolute => a.dot(&data.f_n[i]),
            JointKind::Prismatic => a.dot(&data.f_f[i]),
        };
        data.tau[i - 1] = t;
        if i > 1 {
            let r = data.li_r[i];
            let ff = r * data.f_f[i];
            let fnn = r * data.f_n[i] + data.li_p[i].cross(&ff);
            data.f_f[i - 1] += ff;
            data.f_n[i - 1] += fnn;
        }
    }
}

/// Inverse dynamics by RNEA: `τ = M(q) q̈ + C(q, q̇) q̇ + g(q)` (n) into `data.tau`.
pub fn rnea<'a>(
    model: &RobotModel,
    data: &'a mut Data,
    q: &DVector<f64>,
    qd: &DVector<f64>,
    qdd: &DVector<f64>,
) -> &'a DVector<f64> {
    update_local(model, data, q);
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
    update_local(model, data, q);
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
    update_local(model, data, q);
    passes(model, data, None, None, true);
    backward(model, data);
    data.g.copy_from(&data.tau);
    &data.g
}
