//! The chain the kernels run on ([`KernelChain`], built once in [`super::Data::new`]): the
//! model's joints and body inertias with each body's frame turned, where that helps, by a
//! signed permutation.
//!
//! A modified-DH description (the Panda's) turns each joint frame by a quarter turn about
//! `x` before the joint rotates about `z`: `R_i = P_i R(e_z, θ_i)`, which would take the
//! general 3×3 products. Expressed in the *kernel frame* of each body, `B̃_i = B_i Q_i` with
//! `Q_i` a signed permutation chosen from the root down, every such joint is a plane
//! rotation about a coordinate axis: with `T = Q_{i−1}ᵀ P_i` and `Q_i = Tᵀ`,
//!
//! ```text
//! R̃_i = Q_{i−1}ᵀ R_i Q_i = T R(a, θ) Tᵀ = R(T a, θ),   T a = ±e_k.
//! ```
//!
//! The constants follow exactly (products by 0 and ±1): the joint's origin `Q_{i−1}ᵀ p_i`,
//! its axis `T a`, the body inertia `Q_iᵀ I_i Q_i`. Joint-space results (`τ`, `M`) do not
//! depend on the body frames; forward kinematics gives each body's rotation in the root
//! frame back as `R̃ Q_iᵀ`. A fixed rotation within [`PERMUTATION_TOLERANCE`] of a signed
//! permutation is read as that permutation: the stored `rpy = ±π/2` is a quarter turn up to
//! the rounding of `π/2` and of its quaternion (≈ 2e-16), so every result on such a robot
//! moves by that much (the LWR's joint frames are not turned: nothing changes for it). Any
//! other joint (a general fixed rotation, a prismatic joint) keeps `Q_i = I` below it.

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, Unit, UnitQuaternion};

use super::axis::coordinate_axis;
use super::permutation::{SignedPermutation, PERMUTATION_TOLERANCE};
use crate::model::{Inertia, Joint, RobotModel};

/// The model's chain in the kernel frames.
#[derive(Clone, Debug)]
pub(crate) struct KernelChain {
    /// Joint `i` (at `i − 1`, n) with its placement in body `i − 1`'s kernel frame and its
    /// axis in body `i`'s.
    pub(crate) joints: Vec<Joint>,
    /// The fixed rotation `Q_{i−1}ᵀ R₀` of joint `i` (nb, entry 0 unused), exact (the
    /// joints' stored placement is a quaternion).
    pub(crate) r0: Vec<Matrix3<f64>>,
    /// Inertia of body `i` in its kernel frame (nb).
    pub(crate) inertias: Vec<Inertia>,
    /// `Q_iᵀ`, from body `i`'s kernel frame back to its own: `None` where they coincide
    /// (nb).
    pub(crate) to_body: Vec<Option<SignedPermutation>>,
}

impl KernelChain {
    /// The chain of `model` in the kernel frames.
    pub(crate) fn new(model: &RobotModel) -> Self {
        let nb = model.nv() + 1;
        let mut joints = Vec::with_capacity(nb - 1);
        let mut r0 = vec![Matrix3::identity(); nb];
        let mut inertias = vec![model.bodies[0].inertia; nb];
        let mut to_body = vec![None; nb];
        // Q_{i−1}, the parent's kernel frame in its own.
        let mut q_parent = Matrix3::identity();
        for (k, joint) in model.joints.iter().enumerate() {
            let i = k + 1;
            let (kernel, turn);
            (kernel, r0[i], turn) = kernel_joint(joint, &q_parent);
            // Q_iᵀ = T; the identity where the frames coincide.
            to_body[i] = turn.filter(|t| !t.is_identity());
            // Untouched where the frames coincide (`rotated_by` would mirror the upper
            // triangle of an inertia that is not symmetric to the last bit).
            inertias[i] = match &to_body[i] {
                Some(t) => model.bodies[i].inertia.rotated_by(&t.matrix()),
                None => model.bodies[i].inertia,
            };
            joints.push(kernel);
            q_parent = turn.map_or(Matrix3::identity(), |t| t.matrix().transpose());
        }
        Self {
            joints,
            r0,
            inertias,
            to_body,
        }
    }
}

/// Joint `i` in the kernel frames, below a parent whose kernel frame is `Q_{i−1}`
/// (`q_parent`): the joint, its fixed rotation `R̃₀` (exact) and `T = Q_iᵀ` where its frame
/// is turned (`None`: `Q_i = I`).
fn kernel_joint(
    joint: &Joint,
    q_parent: &Matrix3<f64>,
) -> (Joint, Matrix3<f64>, Option<SignedPermutation>) {
    let turned = q_parent.transpose() * joint.placement.rotation.to_rotation_matrix().matrix();
    let p = q_parent.transpose() * joint.placement.translation.vector;
    let mut kernel = joint.clone();
    let turn = coordinate_axis(joint)
        .and_then(|_| SignedPermutation::near(&turned, PERMUTATION_TOLERANCE));
    match turn {
        // R̃ = R(T a, θ): an aligned joint, in a frame Q_i = Tᵀ.
        Some(t) => {
            kernel.axis = Unit::new_unchecked(t.matrix() * joint.axis.into_inner());
            kernel.placement = Isometry3::from_parts(p.into(), UnitQuaternion::identity());
            (kernel, Matrix3::identity(), Some(t))
        }
        // Q_i = I; below a turned frame, the fixed rotation and origin in the parent's
        // kernel frame (the quaternion for the classification, `R̃₀` exact for the kernels).
        None => {
            if *q_parent != Matrix3::identity() {
                let rotation = Rotation3::from_matrix_unchecked(turned);
                kernel.placement = Isometry3::from_parts(
                    Translation3::from(p),
                    UnitQuaternion::from_rotation_matrix(&rotation),
                );
            }
            (kernel, turned, None)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::{axis::LocalAxis, Data};
    use crate::model::RobotModel;

    fn load(file: &str, tip: &str) -> Data {
        let path = format!("{}/{file}", env!("CARGO_MANIFEST_DIR"));
        Data::new(&RobotModel::from_urdf_file(path, tip).expect("loads"))
    }

    /// Every Panda joint is a plane rotation in the kernel frames; bodies 2, 4, 6 and 7
    /// have turned frames (3 and 5 turn back: `Rx(−π/2) Rx(π/2) = I`).
    #[test]
    fn the_pandas_joints_are_plane_rotations_in_kernel_frames() {
        let urdf = "robots/panda/example-robot-data/robots/panda_description/urdf/panda.urdf";
        let data = load(urdf, "panda_hand_tcp");
        assert!(data.consts.local_axis[1..]
            .iter()
            .all(|a| matches!(a, LocalAxis::Aligned(_))));
        let turned: Vec<usize> = (1..=7)
            .filter(|&i| data.consts.chain.to_body[i].is_some())
            .collect();
        assert_eq!(turned, [2, 4, 6, 7]);
    }

    /// The turned test arm: the prismatic joint 3 and the tilted joint 5 below turned frames
    /// take the general path (their bodies' kernel frames are their own), the quarter and
    /// half turns of joints 2, 4 and 6 are aligned.
    #[test]
    fn joints_below_turned_frames_keep_their_own() {
        let data = load("tests/fixtures/turned_arm.urdf", "tool");
        let aligned: Vec<bool> = (1..=6)
            .map(|i| matches!(data.consts.local_axis[i], LocalAxis::Aligned(_)))
            .collect();
        assert_eq!(aligned, [true, true, false, true, false, true]);
        let turned: Vec<bool> = (1..=6)
            .map(|i| data.consts.chain.to_body[i].is_some())
            .collect();
        assert_eq!(turned, [false, true, false, true, false, true]);
        assert_ne!(data.consts.chain.r0[3], nalgebra::Matrix3::identity());
    }
}
