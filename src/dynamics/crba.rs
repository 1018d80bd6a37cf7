//! Composite rigid-body algorithm: the joint-space inertia matrix `M(q)`.

use nalgebra::{DMatrix, DVector};

use super::axis::{rotate, transform_inertia};
use super::kinematics::update_local_with;
use super::Data;
use crate::model::RobotModel;

/// `M(q)` (n×n, both triangles) into `data.m`.
///
/// Composite inertias `I^c_i = I_i + X_{i+1}ᵀ I^c_{i+1} X_{i+1}` are accumulated tip to root;
/// `M_ii = S_iᵀ I^c_i S_i` and `M_ji = S_jᵀ (X ... I^c_i S_i)` for `j < i`, the force
/// `I^c_i S_i` carried from frame to frame as a rotation and a moment shift (never a 6×6
/// transform; a plane rotation for a joint about a coordinate axis).
///
/// # Examples
///
/// `M(q)` is symmetric positive definite, and its Cholesky factor solves `M x = b`:
///
/// ```
/// use nalgebra::DVector;
/// use nullspace::dynamics::{crba, factor_mass_matrix, solve_mass_matrix, Data};
/// use nullspace::model::RobotModel;
///
/// let path = concat!(env!("CARGO_MANIFEST_DIR"), "/robots/lwr4.urdf");
/// let model = RobotModel::from_urdf_file(path, "tool")?;
/// let mut data = Data::new(&model);
/// let q = DVector::from_vec(vec![1.17, 0.1, 0.4, -1.57, 0.2, 1.57, 2.09]);
/// let m = crba(&model, &mut data, &q).clone();
/// assert_eq!(m, m.transpose());
/// factor_mass_matrix(&mut data).expect("M is positive definite");
/// let b = DVector::from_element(7, 1.0);
/// let mut x = b.clone();
/// solve_mass_matrix(&data, &mut x);
/// assert!((&m * x - b).amax() < 1e-10);
/// # Ok::<(), nullspace::model::ModelError>(())
/// ```
pub fn crba<'a>(model: &RobotModel, data: &'a mut Data, q: &DVector<f64>) -> &'a DMatrix<f64> {
    let n = model.nv();
    // li_r of the aligned joints is not needed: their rotations go by li_cs.
    update_local_with::<false>(model, data, q);
    let Data {
        li_r,
        li_p,
        li_cs,
        local_axis,
        m,
        ..
    } = data;
    let m = m.as_mut_slice();
    // I^c_i of the serial chain, carried from the tip.
    let mut ic = model.bodies[n].inertia;
    for i in (1..n + 1).rev() {
        let joint = &model.joints[i - 1];
        // F = I^c_i S_i in body i's frame.
        let (mut fnn, mut ff) = joint.inertia_times_subspace(&ic);
        let c = i - 1;
        m[c * n + c] = joint.project(&fnn, &ff);
        // j = i−1 down to 1: carry F from body j+1's frame into body j's, then project.
        // (Equal-length slices: index j is joint j+1 and the body j+2 it carries from.)
        let (r, p) = (&li_r[2..=i], &li_p[2..=i]);
        let (cs, ax) = (&li_cs[2..=i], &local_axis[2..=i]);
        let joints = &model.joints[..c];
        for j in (0..c).rev() {
            ff = rotate(ax[j], &r[j], cs[j], &ff);
            fnn = rotate(ax[j], &r[j], cs[j], &fnn) + p[j].cross(&ff);
            let mji = joints[j].project(&fnn, &ff);
            m[c * n + j] = mji;
            m[j * n + c] = mji;
        }
        if i > 1 {
            ic = transform_inertia(&ic, local_axis[i], &li_r[i], li_cs[i], &li_p[i]);
            ic.add(&model.bodies[i - 1].inertia);
        }
    }
    &data.m
}
