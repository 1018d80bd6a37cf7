//! Composite rigid-body algorithm: the joint-space inertia matrix `M(q)`.

use nalgebra::{DVector, Vector3};

use super::kinematics::update_local;
use super::Data;
use crate::model::{JointKind, RobotModel};

/// `M(q)` (n×n, both triangles) into `data.m`.
///
/// Composite inertias `I^c_i = I_i + X_{i+1}ᵀ I^c_{i+1} X_{i+1}` are accumulated tip to root;
/// `M_ii = S_iᵀ I^c_i S_i` and `M_ji = S_jᵀ (X ... I^c_i S_i)` for `j < i`.
pub fn crba<'a>(
    model: &RobotModel,
    data: &'a mut Data,
    q: &DVector<f64>,
) -> &'a nalgebra::DMatrix<f64> {
    let n = model.nv();
    update_local(model, data, q);
    for i in 1..=n {
        data.ycrb[i] = model.bodies[i].inertia;
    }
    for i in (1..=n).rev() {
        let joint = &model.joints[i - 1];
        let a = joint.axis.into_inner();
        let ic = data.ycrb[i];
        // F = I^c_i S_i, a force in body i's frame.
        let (mut fnn, mut ff) = match joint.kind {
            JointKind::Revolute => ic.apply(&a, &Vector3::zeros()),
            JointKind::Prismatic => ic.apply(&Vector3::zeros(), &a),
        };
        let project = |kind: JointKind,
                       axis: &Vector3<f64>,
                       fnn: &Vector3<f64>,
                       ff: &Vector3<f64>| match kind {
            JointKind::Revolute => axis.dot(fnn),
            JointKind::Prismatic => axis.dot(ff),
        };
        data.m[(i - 1, i - 1)] = project(joint.kind, &a, &fnn, &ff);
        for j in (1..i).rev() {
            // Carry F from body j+1's frame into body j's.
            let r = data.li_r[j + 1];
            let p = data.li_p[j + 1];
            ff = r * ff;
            fnn = r * fnn + p.cross(&ff);
            let jj = &model.joints[j - 1];
            let mji = project(jj.kind, &jj.axis.into_inner(), &fnn, &ff);
            data.m[(j - 1, i - 1)] = mji;
            data.m[(i - 1, j - 1)] = mji;
        }
        if i > 1 {
            let carried = ic.transformed_by(&data.li_r[i], &data.li_p[i]);
            data.ycrb[i - 1].add(&carried);
        }
    }
    &data.m
}
