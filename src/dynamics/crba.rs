//! Composite rigid-body algorithm: the joint-space inertia matrix `M(q)`.

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

use super::axis::{rotate_k, transform_inertia, LocalAxis, PLANE};
use super::data::{KernelConstants, Workspace};
use super::kinematics::update_local_with;
use super::offset::{add_axis_cross, LocalOffset};
use super::Data;
use crate::model::{mul3, Inertia, Joint, RobotModel};

/// `M(q)` (n×n, both triangles) into `data.m`.
///
/// Composite inertias `I^c_i = I_i + X_{i+1}ᵀ I^c_{i+1} X_{i+1}` are accumulated tip to root;
/// `M_ii = S_iᵀ I^c_i S_i` and `M_ji = S_jᵀ (X ... I^c_i S_i)` for `j < i`, the force
/// `I^c_i S_i` carried from frame to frame as a rotation and a moment shift (never a 6×6
/// transform; a plane rotation for a joint about a coordinate axis). Every column's force is
/// carried one frame per step of the tip-to-root sweep, all columns at once: the carries of
/// one step are independent of each other (the same operations, in the same order, as
/// carrying one column at a time to the root).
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
        consts,
        work,
        li_r,
        li_p,
        m,
        ..
    } = data;
    let KernelConstants {
        chain,
        local_axis,
        coordinate_axis,
        local_offset,
        ..
    } = consts;
    let Workspace {
        li_cs,
        crba_f_n: f_n,
        crba_f_f: f_f,
        ..
    } = work;
    let m = m.as_mut_slice();
    // I^c_i of the serial chain, carried from the tip.
    let mut ic = chain.inertias[n];
    for i in (1..n + 1).rev() {
        let joint = &chain.joints[i - 1];
        // Column c = i − 1: F_c = I^c_i S_i in body i's frame. The columns k > c hold their
        // F_k carried into body i's frame by the previous iterations: project them all.
        let c = i - 1;
        (f_n[c], f_f[c]) = inertia_times_axis(joint, coordinate_axis[i], &ic);
        // Column c of M from row c down (contiguous), then row c mirrored from it (stride n).
        let (left, right) = m.split_at_mut(c * n + n);
        let column = &mut left[c * n + c..];
        project(joint, coordinate_axis[i], &f_n[c..n], &f_f[c..n], column);
        for (mck, mkc) in right.iter_mut().skip(c).step_by(n).zip(&column[1..]) {
            *mck = *mkc;
        }
        if i > 1 {
            let (ax, r, cs) = (local_axis[i], &li_r[i], li_cs[i]);
            let offset = (local_offset[i], &li_p[i]);
            carry(ax, r, cs, offset, &mut f_n[c..n], &mut f_f[c..n]);
            ic = transform_inertia(&ic, ax, r, cs, offset);
            ic.add(&chain.inertias[i - 1]);
        }
    }
    &data.m
}

/// `I S` of the joint (`axis` its `(k, ±1)` when it turns about `±e_k`), `y` an inertia
/// in its body's frame: for `±e_k`, `(±I_O e_k, ±e_k × h)` picked out (the same values as
/// the products with `±e_k`), [`Joint::inertia_times_subspace`] otherwise.
#[inline(always)]
fn inertia_times_axis(
    joint: &Joint,
    axis: Option<(usize, f64)>,
    y: &Inertia,
) -> (Vector3<f64>, Vector3<f64>) {
    match axis {
        Some((k, sign)) => {
            let (u, v) = PLANE[k];
            let mut exh = Vector3::zeros();
            exh[u] = -(sign * y.h[v]);
            exh[v] = sign * y.h[u];
            (y.i_o.column(k) * sign, exh)
        }
        None => joint.inertia_times_subspace(y),
    }
}

/// `m_k = S_iᵀ F_k` of every force `(n_k, f_k)` in body i's frame (`axis` its joint's
/// `(k, ±1)` when it turns about `±e_k`): `±n_k` along that axis (the same value as the dot
/// product with `±e_k`), `Sᵀ F` otherwise.
#[inline(always)]
fn project(
    joint: &Joint,
    axis: Option<(usize, f64)>,
    f_n: &[Vector3<f64>],
    f_f: &[Vector3<f64>],
    m: &mut [f64],
) {
    match axis {
        Some((k, sign)) => {
            for (mk, nk) in m.iter_mut().zip(f_n) {
                *mk = sign * nk[k];
            }
        }
        None => {
            for ((mk, nk), fk) in m.iter_mut().zip(f_n).zip(f_f) {
                *mk = joint.project(nk, fk);
            }
        }
    }
}

/// Carries the forces `(n_k, f_k)` from a body's frame into its parent's: `f ← R f`,
/// `n ← R n + p × f` (`R`, `p` the body's rotation of kind `axis` and origin of kind `off`
/// in its parent). The columns are independent: one loop per kind of rotation and origin,
/// no dependency between iterations.
#[inline(always)]
fn carry(
    axis: LocalAxis,
    r: &Matrix3<f64>,
    (c, s): (f64, f64),
    (off, p): (LocalOffset, &Vector3<f64>),
    f_n: &mut [Vector3<f64>],
    f_f: &mut [Vector3<f64>],
) {
    match axis {
        LocalAxis::Aligned(0) => carry_by(|v| rotate_k::<0>(c, s, v), off, p, f_n, f_f),
        LocalAxis::Aligned(1) => carry_by(|v| rotate_k::<1>(c, s, v), off, p, f_n, f_f),
        LocalAxis::Aligned(_) => carry_by(|v| rotate_k::<2>(c, s, v), off, p, f_n, f_f),
        LocalAxis::General => carry_by(|v| mul3(r, v), off, p, f_n, f_f),
    }
}

/// [`carry`] with the rotation `rot`, one loop per kind of origin (`p × f` skipped for a
/// zero origin, two products for one on a coordinate axis).
#[inline(always)]
fn carry_by(
    rot: impl Fn(&Vector3<f64>) -> Vector3<f64>,
    off: LocalOffset,
    p: &Vector3<f64>,
    f_n: &mut [Vector3<f64>],
    f_f: &mut [Vector3<f64>],
) {
    #[inline(always)]
    fn each(
        rot: impl Fn(&Vector3<f64>) -> Vector3<f64>,
        shift: impl Fn(&mut Vector3<f64>, &Vector3<f64>),
        f_n: &mut [Vector3<f64>],
        f_f: &mut [Vector3<f64>],
    ) {
        for (n, f) in f_n.iter_mut().zip(f_f.iter_mut()) {
            *f = rot(f);
            *n = rot(n);
            shift(n, f);
        }
    }
    match off {
        LocalOffset::Zero => each(rot, |_, _| {}, f_n, f_f),
        LocalOffset::Axis(0) => each(rot, |n, f| *n = add_axis_cross::<0>(n, p[0], f), f_n, f_f),
        LocalOffset::Axis(1) => each(rot, |n, f| *n = add_axis_cross::<1>(n, p[1], f), f_n, f_f),
        LocalOffset::Axis(_) => each(rot, |n, f| *n = add_axis_cross::<2>(n, p[2], f), f_n, f_f),
        LocalOffset::General => each(rot, |n, f| *n += p.cross(f), f_n, f_f),
    }
}
