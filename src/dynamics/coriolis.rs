//! The Coriolis matrix `C(q, q̇)` in Christoffel form.
//!
//! With world-frame spatial quantities (angular; linear at the root origin), body Jacobians
//! `J_i`, inertias `I_i` and velocities `v_i = J_i q̇`,
//!
//! `C = Σ_i J_iᵀ (I_i J̇_i + B_i J_i)`,  `B_i = ½ [(v_i×*) I_i − I_i (v_i×) + (I_i v_i)×̄*]`
//!
//! (Echeandia & Wensing, 2021). It gives `C q̇` of RNEA, `Ṁ − 2C` skew-symmetric and
//! `C(q, x) y = C(q, y) x`, which together make it the unique Christoffel form.
//! Cost O(n²) with composite sums `Σ_{i≥j} I_i`, `Σ_{i≥j} B_i`.

use nalgebra::{DVector, Matrix3, Matrix6, Vector3, Vector6};

use super::kinematics::forward_kinematics;
use super::Data;
use crate::model::skew;
use crate::model::RobotModel;

#[inline]
fn ang(v: &Vector6<f64>) -> Vector3<f64> {
    Vector3::new(v[0], v[1], v[2])
}

#[inline]
fn lin(v: &Vector6<f64>) -> Vector3<f64> {
    Vector3::new(v[3], v[4], v[5])
}

#[inline]
fn six(a: Vector3<f64>, b: Vector3<f64>) -> Vector6<f64> {
    Vector6::new(a.x, a.y, a.z, b.x, b.y, b.z)
}

/// Spatial motion cross product `v × m`.
#[inline]
fn cross_motion(v: &Vector6<f64>, m: &Vector6<f64>) -> Vector6<f64> {
    let (w, u) = (ang(v), lin(v));
    six(w.cross(&ang(m)), w.cross(&lin(m)) + u.cross(&ang(m)))
}

fn blocks(a: Matrix3<f64>, b: Matrix3<f64>, c: Matrix3<f64>, d: Matrix3<f64>) -> Matrix6<f64> {
    let mut m = Matrix6::zeros();
    m.fixed_view_mut::<3, 3>(0, 0).copy_from(&a);
    m.fixed_view_mut::<3, 3>(0, 3).copy_from(&b);
    m.fixed_view_mut::<3, 3>(3, 0).copy_from(&c);
    m.fixed_view_mut::<3, 3>(3, 3).copy_from(&d);
    m
}

/// `C(q, q̇)` (n×n) into `data.c`. Runs `forward_kinematics` at `q` itself.
pub fn coriolis_matrix<'a>(
    model: &RobotModel,
    data: &'a mut Data,
    q: &DVector<f64>,
    qd: &DVector<f64>,
) -> &'a nalgebra::DMatrix<f64> {
    let n = model.nv();
    forward_kinematics(model, data, q);
    let z3 = Matrix3::zeros();
    data.work.c_ic[n + 1] = Matrix6::zeros();
    data.work.c_bc[n + 1] = Matrix6::zeros();
    let mut v = Vector6::zeros();
    for i in 1..=n {
        let joint = &model.joints[i - 1];
        let z = data.o_r[i] * joint.axis.into_inner();
        let (s_w, s_v) = joint.spatial_axis(&z, &data.o_p[i]);
        let s = six(s_w, s_v);
        v += s * qd[i - 1];
        data.work.cs[i] = s;
        data.work.cv[i] = v;
        data.work.cds[i] = cross_motion(&v, &s);
    }
    for i in (1..=n).rev() {
        let y = model.bodies[i]
            .inertia
            .transformed_by(&data.o_r[i], &data.o_p[i]);
        let hx = skew(&y.h);
        let inertia = blocks(y.i_o, hx, -hx, Matrix3::identity() * y.mass);
        let vi = data.work.cv[i];
        let (w, u) = (skew(&ang(&vi)), skew(&lin(&vi)));
        let vx = blocks(w, z3, u, w);
        let vxf = blocks(w, u, z3, w);
        let f = inertia * vi;
        let fbar = blocks(-skew(&ang(&f)), -skew(&lin(&f)), -skew(&lin(&f)), z3);
        let b = (vxf * inertia - inertia * vx + fbar) * 0.5;
        data.work.c_ic[i] = data.work.c_ic[i + 1] + inertia;
        data.work.c_bc[i] = data.work.c_bc[i + 1] + b;
    }
    for j in 1..=n {
        let sj = data.work.cs[j];
        for k in 1..=n {
            let m = j.max(k);
            let f = data.work.c_ic[m] * data.work.cds[k] + data.work.c_bc[m] * data.work.cs[k];
            data.c[(j - 1, k - 1)] = sj.dot(&f);
        }
    }
    &data.c
}
