//! Forward kinematics: placements, velocities and bias accelerations of every body.

use nalgebra::{DVector, Matrix3, Vector3};

use super::axis::{compose, LocalAxis, PLANE};
use super::data::{KernelConstants, Workspace};
use super::permutation::SignedPermutation;
use super::Data;
use crate::model::{BodyRates, Frame, Joint, JointKind, RobotModel};

/// Local placements `li_r`, `li_p` of every body in its parent at `q` (n), and `li_cs` of the
/// [`LocalAxis::Aligned`] joints. (The origin of a body on a revolute joint is constant:
/// `li_p` holds it from [`Data::new`] on.)
#[inline]
pub(crate) fn update_local(model: &RobotModel, data: &mut Data, q: &DVector<f64>) {
    update_local_with::<true>(model, data, q);
}

/// [`update_local`], leaving `li_r` of the [`LocalAxis::Aligned`] joints untouched when
/// `ALIGNED_R` is false (for algorithms that rotate by `li_cs` alone). Nothing to do when
/// the placements already are those of this very `q` (bit for bit: `LocalQ` in `data.rs`):
/// a cycle of FK, CRBA and nonlinear effects at one `q` evaluates the joint transforms once.
#[inline]
pub(crate) fn update_local_with<const ALIGNED_R: bool>(
    model: &RobotModel,
    data: &mut Data,
    q: &DVector<f64>,
) {
    if data.work.local_q.holds(q, ALIGNED_R) {
        return;
    }
    local_placements::<ALIGNED_R>(model, data, q);
    data.work.local_q.set(q, ALIGNED_R);
    // The body motion of the last nonlinear effects was that of another q.
    data.work.motion_of_nle = false;
}

/// The joint transforms of [`update_local_with`], always evaluated.
#[inline]
fn local_placements<const ALIGNED_R: bool>(model: &RobotModel, data: &mut Data, q: &DVector<f64>) {
    debug_assert_eq!(model.nv(), data.consts.chain.joints.len());
    for (k, joint) in data.consts.chain.joints.iter().enumerate() {
        let i = k + 1;
        // The joint transform `X_J(q)` from the precomputed forms in `data` (a three-way
        // `LocalAxis` costs the CRBA 6 % more instructions than this two-level match).
        match joint.kind {
            JointKind::Revolute => {
                let (s, c) = q[k].sin_cos();
                match data.consts.local_axis[i] {
                    LocalAxis::Aligned(a) => {
                        // A plane rotation by ±θ in (e_{a+1}, e_{a+2}).
                        let s = s * data.consts.axis_sign[i];
                        data.work.li_cs[i] = (c, s);
                        if ALIGNED_R {
                            let (u, v) = PLANE[a];
                            let r = &mut data.li_r[i];
                            r[(u, u)] = c;
                            r[(v, v)] = c;
                            r[(v, u)] = s;
                            r[(u, v)] = -s;
                        }
                    }
                    // Rodrigues: R₀ R(a, θ) = R₀ + sin θ R₀[a]× + (1 − cos θ) R₀[a]×².
                    LocalAxis::General => {
                        data.li_r[i] = data.consts.chain.r0[i]
                            + data.consts.joint_r0_a[i] * s
                            + data.consts.joint_r0_aa[i] * (1.0 - c);
                    }
                }
            }
            JointKind::Prismatic => {
                let a = joint.axis.into_inner();
                data.li_r[i] = data.consts.chain.r0[i];
                data.li_p[i] =
                    joint.placement.translation.vector + data.consts.chain.r0[i] * (a * q[k]);
            }
        }
    }
}

/// Forward kinematics at `q` (n): fills `li_r, li_p` (local), `o_r, o_p` (bodies in the root
/// frame) and `of_r, of_p` (every frame in the root frame).
pub fn forward_kinematics(model: &RobotModel, data: &mut Data, q: &DVector<f64>) {
    update_local(model, data, q);
    place_bodies(data, model.nv());
    place_frames(model, data);
}

/// Stage *place body* for bodies `1..=n` in turn: `o_r[i] = o_r[i−1] R_i`,
/// `o_p[i] = o_p[i−1] + o_r[i−1] p_i` from the local placements, through the kernel frames
/// (`chain.rs`: `ko_r[i] = ko_r[i−1] R̃_i`, `o_r[i] = ko_r[i] Q_iᵀ`), the parent's kernel
/// rotation and origin carried in locals over arrays sliced to the `n` bodies (no bounds
/// check in the loop).
#[inline]
pub(crate) fn place_bodies(data: &mut Data, n: usize) {
    let Data {
        consts,
        work,
        li_r,
        li_p,
        o_r,
        o_p,
        ..
    } = data;
    let KernelConstants {
        chain, local_axis, ..
    } = consts;
    let Workspace { li_cs, ko_r, .. } = work;
    let (mut parent, mut origin) = (ko_r[0], o_p[0]);
    let (axes, li_r, li_cs, li_p) = (
        &local_axis[1..=n],
        &li_r[1..=n],
        &li_cs[1..=n],
        &li_p[1..=n],
    );
    let to_body = &chain.to_body[1..=n];
    let (ko_r, o_r, o_p) = (&mut ko_r[1..=n], &mut o_r[1..=n], &mut o_p[1..=n]);
    for k in 0..n {
        let (r, r_body, p) = placement(
            (axes[k], &li_r[k], li_cs[k]),
            &li_p[k],
            &to_body[k],
            (&parent, &origin),
        );
        (ko_r[k], o_r[k], o_p[k]) = (r, r_body, p);
        (parent, origin) = (r, p);
    }
}

/// A body placed from its parent's kernel rotation and origin (`parent`) and its local
/// placement (rotation of kind `axis`, origin `p`; `to_body` its `Q_iᵀ`): its kernel rotation
/// `R̃ = R̃_{i−1} R_i`, its own rotation `R̃ Q_iᵀ` and its origin `o_{i−1} + R̃_{i−1} p`.
#[inline(always)]
fn placement(
    (axis, r, cs): (LocalAxis, &Matrix3<f64>, (f64, f64)),
    p: &Vector3<f64>,
    to_body: &Option<SignedPermutation>,
    (parent, origin): (&Matrix3<f64>, &Vector3<f64>),
) -> (Matrix3<f64>, Matrix3<f64>, Vector3<f64>) {
    let kernel = compose(axis, parent, r, cs);
    let own = match to_body {
        Some(t) => t.right_of(&kernel),
        None => kernel,
    };
    (kernel, own, origin + parent * p)
}

/// Stage *place frames*: [`place_frame`] of every frame, over arrays zipped (no bounds
/// check but the body's).
#[inline]
fn place_frames(model: &RobotModel, data: &mut Data) {
    let Data {
        consts,
        o_r,
        o_p,
        of_r,
        of_p,
        ..
    } = data;
    let KernelConstants {
        frame_r,
        frame_is_body,
        ..
    } = consts;
    let fixed = model
        .frames
        .iter()
        .zip(frame_r.iter())
        .zip(frame_is_body.iter());
    for (((frame, r), &is_body), (of_r, of_p)) in fixed.zip(of_r.iter_mut().zip(of_p.iter_mut())) {
        (*of_r, *of_p) = frame_placement(frame, r, is_body, (&o_r[frame.body], &o_p[frame.body]));
    }
}

/// Stage *place frame `f`*: `of_r[f]`, `of_p[f]` from its body's placement.
#[inline(always)]
pub(crate) fn place_frame(model: &RobotModel, data: &mut Data, f: usize) {
    let frame = &model.frames[f];
    let b = frame.body;
    (data.of_r[f], data.of_p[f]) = frame_placement(
        frame,
        &data.consts.frame_r[f],
        data.consts.frame_is_body[f],
        (&data.o_r[b], &data.o_p[b]),
    );
}

/// A frame's rotation and origin in the root frame from its body's (`body`), `r` its fixed
/// rotation in the body; a link's own frame is its body's (`is_body`: no product by the
/// identity).
#[inline(always)]
fn frame_placement(
    frame: &Frame,
    r: &Matrix3<f64>,
    is_body: bool,
    (o_r, o_p): (&Matrix3<f64>, &Vector3<f64>),
) -> (Matrix3<f64>, Vector3<f64>) {
    if is_body {
        (*o_r, *o_p)
    } else {
        (o_r * r, o_p + o_r * frame.placement.translation.vector)
    }
}

/// Velocities and bias accelerations (those at `q̈ = 0`) of every body in the root frame,
/// at the `q` of the last [`forward_kinematics`] and the given `q̇` (n): fills `ow`, `ov`
/// (angular velocity, velocity of the body origin) and `odw`, `odv` (`ω̇`, classical
/// acceleration of the body origin, both with `q̈ = 0`).
pub fn forward_kinematics_derivatives(model: &RobotModel, data: &mut Data, qd: &DVector<f64>) {
    carry_rates(model, data, qd, model.nv());
}

/// Stage *rates of body* for bodies `1..=n` in turn (after [`place_bodies`] of them): `ow`,
/// `ov`, `odw`, `odv` of each body from its parent's and its joint's speed about its world
/// axis, the parent's rates carried in locals over arrays sliced to the `n` bodies (no
/// bounds check in the loop).
#[inline]
pub(crate) fn carry_rates(model: &RobotModel, data: &mut Data, qd: &DVector<f64>, n: usize) {
    let (joints, qd) = (&model.joints[..n], &qd.as_slice()[..n]);
    let axes = &data.consts.joint_axis[..n];
    let (o_r, o_p) = (&data.o_r[..=n], &data.o_p[..=n]);
    let (ow, ov) = (&mut data.ow[..=n], &mut data.ov[..=n]);
    let (odw, odv) = (&mut data.odw[..=n], &mut data.odv[..=n]);
    let mut parent = BodyRates {
        w: ow[0],
        v: ov[0],
        dw: odw[0],
        dv: odv[0],
    };
    for k in 0..n {
        let i = k + 1;
        let z = world_axis(&joints[k], axes[k], &o_r[i]);
        let rates = rates_from(&joints[k], &parent, &(o_p[i] - o_p[k]), &z, qd[k]);
        (ow[i], ov[i], odw[i], odv[i]) = (rates.w, rates.v, rates.dw, rates.dv);
        parent = rates;
    }
}

/// The axis `z = o_R a` of a joint in the root frame, `o_r` its body's rotation there
/// (after [`place_bodies`]); `axis` its `(k, ±1)` (`Data::joint_axis`) when `a = ±e_k`:
/// then `±` column `k` of `o_r`, picked out (the same values as the product, up to the sign
/// of a zero).
#[inline(always)]
pub(crate) fn world_axis(
    joint: &Joint,
    axis: Option<(usize, f64)>,
    o_r: &Matrix3<f64>,
) -> Vector3<f64> {
    match axis {
        Some((k, sign)) => {
            let c = &o_r.as_slice()[3 * k..3 * k + 3];
            Vector3::new(c[0] * sign, c[1] * sign, c[2] * sign)
        }
        None => o_r * joint.axis.into_inner(),
    }
}

/// The rates of a body from its parent's, the lever arm `r` from the parent's origin to the
/// body's (root frame) and its joint's world axis `z` and speed `qd`.
#[inline(always)]
fn rates_from(
    joint: &Joint,
    parent: &BodyRates,
    r: &Vector3<f64>,
    z: &Vector3<f64>,
    qd: f64,
) -> BodyRates {
    let (w0, v0, dw0, dv0) = (parent.w, parent.v, parent.dw, parent.dv);
    // The joint axis is fixed in the parent: its world direction z, and r the lever arm
    // from the parent origin to this body's origin.
    let mut rates = BodyRates {
        w: w0,
        v: v0 + w0.cross(r),
        dw: dw0,
        dv: dv0 + dw0.cross(r) + w0.cross(&w0.cross(r)),
    };
    joint.add_rates(z, &w0, qd, &mut rates);
    rates
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::{crba, rnea};

    fn lwr() -> RobotModel {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/robots/lwr4.urdf");
        RobotModel::from_urdf_file(path, "tool").expect("LWR URDF loads")
    }

    /// The placements remembered for one `q` are never those of another, and the CRBA's
    /// (without the aligned `li_r`) never stand in for forward kinematics' (with them).
    #[test]
    fn remembered_placements_are_those_of_the_q_asked_for() {
        let model = lwr();
        let q1 = DVector::from_vec(vec![0.3, -0.7, 1.1, -1.4, 0.5, 0.9, -2.0]);
        let q2 = q1.add_scalar(1e-3);
        let qd = DVector::from_element(7, 0.4);
        let mut fresh = Data::new(&model);
        forward_kinematics(&model, &mut fresh, &q1);
        let m1 = crba(&model, &mut Data::new(&model), &q1).clone();
        let tau2 = rnea(&model, &mut Data::new(&model), &q2, &qd, &qd).clone();

        let mut data = Data::new(&model);
        crba(&model, &mut data, &q1);
        forward_kinematics(&model, &mut data, &q1);
        assert_eq!(data.li_r, fresh.li_r);
        assert_eq!(data.o_r, fresh.o_r);
        assert_eq!(data.of_p, fresh.of_p);
        assert_eq!(rnea(&model, &mut data, &q2, &qd, &qd), &tau2);
        assert_eq!(crba(&model, &mut data, &q1), &m1);
        // -0.0 and 0.0 are different configurations bit for bit: evaluated again.
        let (mut z1, mut z2) = (q1.clone(), q1.clone());
        (z1[0], z2[0]) = (0.0, -0.0);
        forward_kinematics(&model, &mut data, &z1);
        forward_kinematics(&model, &mut data, &z2);
        assert_eq!(data.work.li_cs[1].1.to_bits(), (-0.0f64).to_bits());
    }
}
