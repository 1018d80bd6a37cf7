//! The workspace of the algorithms: every output and intermediate, preallocated.

use nalgebra::{
    DMatrix, DVector, Isometry3, Matrix3, Matrix6, Rotation3, Translation3, UnitQuaternion,
    Vector3, Vector6,
};

use super::axis::LocalAxis;
use super::chain::KernelChain;
use super::offset::LocalOffset;
use crate::model::RobotModel;

/// Everything the algorithms compute for one [`RobotModel`], allocated once by [`Data::new`]
/// (Pinocchio's `Data`, documented like MuJoCo's `mjData`: each array with its meaning and
/// size).
///
/// Sizes: `n` = [`Data::nv`] degrees of freedom, `nb = n + 1` bodies (index `i` of a
/// per-body array is body `i`: 0 = the fixed root, 1..=n the moving bodies, body `i` moved by
/// joint `i`, stored at `model.joints[i - 1]`), `nf` = `model.frames.len()` frames. Entry 0
/// of a per-joint constant is unused (identity or zero). The public arrays are outputs, to
/// read after the algorithm named in their description; the rest is workspace.
///
/// # Examples
///
/// ```
/// use nalgebra::DVector;
/// use nullspace::dynamics::{forward_kinematics, Data};
/// use nullspace::model::RobotModel;
///
/// let path = concat!(env!("CARGO_MANIFEST_DIR"), "/robots/lwr4.urdf");
/// let model = RobotModel::from_urdf_file(path, "tool").unwrap();
/// let mut data = Data::new(&model);
/// assert_eq!(data.nv(), 7);
/// forward_kinematics(&model, &mut data, &DVector::zeros(7));
/// // Stretched upright, the tool frame is straight above the base.
/// let tool = data.frame_pose(model.tip).translation.vector;
/// assert!(tool.x.abs() < 1e-12 && tool.y.abs() < 1e-12 && tool.z > 1.0);
/// ```
#[derive(Clone, Debug)]
pub struct Data {
    /// Number of degrees of freedom `n` (read it with [`Data::nv`]).
    nv: usize,
    /// The model's constants in the kernel frames, in the forms the algorithms read
    /// ([`KernelConstants`]; set by [`Data::new`], never written after).
    pub(crate) consts: KernelConstants,
    /// The algorithms' intermediates ([`Workspace`]).
    pub(crate) work: Workspace,
    // --- forward kinematics (after forward_kinematics) ---
    /// Rotation of body `i`'s kernel frame in its parent's (nb × 3×3; the body's own frame
    /// in its parent's unless a joint frame above is turned by a quarter turn, see
    /// `chain.rs`), at the `q` of the last forward kinematics (CRBA and RNEA update only
    /// those of joints off the coordinate axes).
    pub li_r: Vec<Matrix3<f64>>,
    /// Origin of body `i` in its parent's kernel frame (nb × 3), at the last `q`.
    pub li_p: Vec<Vector3<f64>>,
    /// Rotation of body `i` in the root frame (nb × 3×3).
    pub o_r: Vec<Matrix3<f64>>,
    /// Origin of body `i` in the root frame (nb × 3).
    pub o_p: Vec<Vector3<f64>>,
    /// Rotation of each frame in the root frame (nf × 3×3), indexed like `model.frames`.
    pub of_r: Vec<Matrix3<f64>>,
    /// Origin of each frame in the root frame (nf × 3).
    pub of_p: Vec<Vector3<f64>>,
    // --- kinematic derivatives (root frame, q̈ = 0), after forward_kinematics_derivatives ---
    /// Angular velocity `ω_i` of body `i` (nb × 3).
    pub ow: Vec<Vector3<f64>>,
    /// Velocity of the origin of body `i` (nb × 3).
    pub ov: Vec<Vector3<f64>>,
    /// Angular bias acceleration `ω̇_i` at `q̈ = 0` (nb × 3).
    pub odw: Vec<Vector3<f64>>,
    /// Classical bias acceleration of the origin of body `i` at `q̈ = 0` (nb × 3).
    pub odv: Vec<Vector3<f64>>,
    // --- RNEA ---
    /// Joint torques of the last [`rnea`](fn@super::rnea) (n).
    pub tau: DVector<f64>,
    /// `C(q, q̇) q̇ + g(q)` of the last [`nonlinear_effects`](super::nonlinear_effects) (n).
    pub nle: DVector<f64>,
    /// `g(q)` of the last [`gravity_torque`](super::gravity_torque) (n).
    pub g: DVector<f64>,
    // --- CRBA ---
    /// Joint-space inertia matrix `M(q)` (n×n, symmetric, both triangles filled), Eq. (11).
    pub m: DMatrix<f64>,
    /// Lower Cholesky factor `L` of `M = L Lᵀ` (n×n) after [`factor_mass_matrix`](super::factor_mass_matrix).
    pub m_chol: DMatrix<f64>,
    // --- Coriolis matrix ---
    /// Coriolis matrix `C(q, q̇)` (n×n) in Christoffel form: `Ṁ − 2C` skew-symmetric.
    pub c: DMatrix<f64>,
}

/// The model's constants in the kernel frames, in the forms the algorithms read (part of a
/// [`Data`]; sizes as there: `nb` bodies, `nf` frames, `n` joints).
#[derive(Clone, Debug)]
pub(crate) struct KernelConstants {
    /// The model's chain in the kernel frames (`chain.rs`): the joints and inertias that
    /// forward kinematics, RNEA and CRBA run on.
    pub(crate) chain: KernelChain,
    // --- model constants copied in matrix form for speed (nb each), in the kernel frames ---
    // (The fixed rotation `R₀` of joint `i`'s frame is `chain.r0[i]`, its origin `p₀` the
    // translation of `chain.joints[i − 1]`.)
    /// `R₀ [a]×` of joint `i` (3×3): Rodrigues' `R₀ R(a, θ)` is then
    /// `R₀ + sin θ · R₀[a]× + (1 − cos θ) · R₀[a]×²`, no matrix product at run time.
    pub(crate) joint_r0_a: Vec<Matrix3<f64>>,
    /// `R₀ [a]×²` of joint `i` (3×3), the other Rodrigues term.
    pub(crate) joint_r0_aa: Vec<Matrix3<f64>>,
    /// Fixed rotation of each frame in its body (nf × 3×3), indexed like `model.frames`.
    pub(crate) frame_r: Vec<Matrix3<f64>>,
    /// Whether a frame is its body's own (identity placement: no product in FK) (nf).
    pub(crate) frame_is_body: Vec<bool>,
    /// Which joints rotate about a coordinate axis (closed-form products).
    pub(crate) local_axis: Vec<LocalAxis>,
    /// Sign `±1` of an aligned joint's axis (`+1` otherwise).
    pub(crate) axis_sign: Vec<f64>,
    /// `Some((k, ±1))` for a joint revolute about `±e_k` of its own frame, whatever its
    /// fixed rotation (see `axis::coordinate_axis`); `None` otherwise (nb).
    pub(crate) coordinate_axis: Vec<Option<(usize, f64)>>,
    /// `Some((k, ±1))` for a joint of `model.joints` revolute about `±e_k` of its body's
    /// frame: its world axis is then `±` column `k` of the body's rotation `o_r` (n, indexed
    /// like `model.joints`).
    pub(crate) joint_axis: Vec<Option<(usize, f64)>>,
    /// Which bodies' origins in their parent are zero or on a coordinate axis (closed-form
    /// moment and parallel-axis shifts) (nb).
    pub(crate) local_offset: Vec<LocalOffset>,
}

/// The intermediates of the algorithms (part of a [`Data`]; sizes as there), each written
/// by the algorithm its section names and read by the ones after it.
#[derive(Clone, Debug)]
pub(crate) struct Workspace {
    // --- forward kinematics workspace ---
    /// The `q` of the local placements `li_r`, `li_p`, `li_cs` (see [`LocalQ`]).
    pub(crate) local_q: LocalQ,
    /// `(cos θ, ±sin θ)` of each [`LocalAxis::Aligned`] joint (nb; the sign of its axis).
    pub(crate) li_cs: Vec<(f64, f64)>,
    /// Rotation of body `i`'s kernel frame in the root frame (nb × 3×3).
    pub(crate) ko_r: Vec<Matrix3<f64>>,
    // --- RNEA workspace (body frames, nb × 3 each) ---
    /// Angular velocity of body `i` in its own frame.
    pub(crate) v_w: Vec<Vector3<f64>>,
    /// Velocity of body `i`'s origin in its own frame.
    pub(crate) v_v: Vec<Vector3<f64>>,
    /// Angular acceleration of body `i` (gravity as an upward root acceleration).
    pub(crate) a_w: Vec<Vector3<f64>>,
    /// Spatial linear acceleration of body `i`.
    pub(crate) a_v: Vec<Vector3<f64>>,
    /// Whether `v_w`, `v_v`, `a_w`, `a_v` are those of the last
    /// [`nonlinear_effects`](super::nonlinear_effects) at the `q` of the local placements
    /// (`q̈ = 0`; `rnea` and `gravity_torque` leave other motions, new placements another
    /// `q`), as [`point_bias_acceleration_from_nle`](super::point_bias_acceleration_from_nle)
    /// needs (checked in debug builds).
    pub(crate) motion_of_nle: bool,
    /// Moment of the force transmitted through joint `i` (after the backward pass).
    pub(crate) f_n: Vec<Vector3<f64>>,
    /// Force transmitted through joint `i` (after the backward pass).
    pub(crate) f_f: Vec<Vector3<f64>>,
    // --- CRBA workspace ---
    /// Moments `n_k` of the forces `F_k = I^c_k S_k` of the columns of `M` being carried to
    /// the root, each in the frame the sweep has reached (nb × 3).
    pub(crate) crba_f_n: Vec<Vector3<f64>>,
    /// Forces `f_k` of the same (nb × 3).
    pub(crate) crba_f_f: Vec<Vector3<f64>>,
    // --- Coriolis matrix workspace (root frame, spatial (angular; linear at the origin)) ---
    /// Motion subspace `S_i` of joint `i` (nb × 6).
    pub(crate) cs: Vec<Vector6<f64>>,
    /// Its rate `Ṡ_i = v_i × S_i` (nb × 6).
    pub(crate) cds: Vec<Vector6<f64>>,
    /// Spatial velocity `v_i` of body `i` (nb × 6).
    pub(crate) cv: Vec<Vector6<f64>>,
    /// Composite inertias `Σ_{k≥i} I_k` ((nb + 1) × 6×6; entry nb is zero).
    pub(crate) c_ic: Vec<Matrix6<f64>>,
    /// Composite `Σ_{k≥i} B_k` ((nb + 1) × 6×6; entry nb is zero).
    pub(crate) c_bc: Vec<Matrix6<f64>>,
}

/// The configuration `q` (n) the local placements of a [`Data`] were evaluated at, so that
/// algorithms called one after the other at the same `q` (forward kinematics, CRBA, RNEA)
/// evaluate the joint transforms (sines, cosines, rotations) once. Compared bit for bit:
/// any other `q` evaluates them again.
#[derive(Clone, Debug)]
pub(crate) struct LocalQ {
    /// The `q` of the placements (n; meaningless while `state` is `Stale`).
    q: DVector<f64>,
    /// How much of the placements belongs to `q`.
    state: LocalState,
}

/// See [`LocalQ`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum LocalState {
    /// No placements yet.
    Stale,
    /// All but `li_r` of the joints about a coordinate axis (CRBA, RNEA).
    NoAlignedR,
    /// Every placement (forward kinematics).
    Full,
}

impl LocalQ {
    /// Whether the placements are those of `q`, including every `li_r` if `aligned_r`.
    #[inline]
    pub(crate) fn holds(&self, q: &DVector<f64>, aligned_r: bool) -> bool {
        let state_ok = match self.state {
            LocalState::Stale => false,
            LocalState::NoAlignedR => !aligned_r,
            LocalState::Full => true,
        };
        state_ok
            && q.len() == self.q.len()
            && (q.as_slice().iter().zip(self.q.as_slice())).all(|(a, b)| a.to_bits() == b.to_bits())
    }

    /// Records that the placements were just evaluated at `q` (every `li_r` if `aligned_r`).
    #[inline]
    pub(crate) fn set(&mut self, q: &DVector<f64>, aligned_r: bool) {
        if q.len() != self.q.len() {
            self.state = LocalState::Stale;
            return;
        }
        self.q.as_mut_slice().copy_from_slice(q.as_slice());
        self.state = if aligned_r {
            LocalState::Full
        } else {
            LocalState::NoAlignedR
        };
    }
}

impl KernelConstants {
    /// The constants of `model`.
    fn new(model: &RobotModel) -> Self {
        let nb = model.nv() + 1;
        let mut joint_r0_a = vec![Matrix3::zeros(); nb];
        let mut joint_r0_aa = vec![Matrix3::zeros(); nb];
        let mut local_axis = vec![LocalAxis::General; nb];
        let mut axis_sign = vec![1.0; nb];
        let mut local_offset = vec![LocalOffset::Zero; nb];
        let mut coordinate_axis = vec![None; nb];
        let chain = KernelChain::new(model);
        for (i, j) in chain.joints.iter().enumerate() {
            let r0 = chain.r0[i + 1];
            let ax = crate::model::skew(&j.axis.into_inner());
            joint_r0_a[i + 1] = r0 * ax;
            joint_r0_aa[i + 1] = r0 * ax * ax;
            (local_axis[i + 1], axis_sign[i + 1]) = LocalAxis::of(j);
            local_offset[i + 1] = LocalOffset::of(j);
            coordinate_axis[i + 1] = super::axis::coordinate_axis(j);
        }
        let frame_r: Vec<Matrix3<f64>> = (model.frames.iter())
            .map(|f| *f.placement.rotation.to_rotation_matrix().matrix())
            .collect();
        let frame_is_body = (model.frames.iter().zip(&frame_r))
            .map(|(f, r)| {
                *r == Matrix3::identity() && f.placement.translation.vector == Vector3::zeros()
            })
            .collect();
        let joint_axis = model
            .joints
            .iter()
            .map(super::axis::coordinate_axis)
            .collect();
        Self {
            chain,
            joint_r0_a,
            joint_r0_aa,
            frame_r,
            frame_is_body,
            local_axis,
            axis_sign,
            coordinate_axis,
            joint_axis,
            local_offset,
        }
    }
}

impl Workspace {
    /// The intermediates of a model of `n` joints, zero (the placements stale).
    fn new(n: usize) -> Self {
        let nb = n + 1;
        let z3 = vec![Vector3::zeros(); nb];
        Self {
            local_q: LocalQ {
                q: DVector::zeros(n),
                state: LocalState::Stale,
            },
            li_cs: vec![(1.0, 0.0); nb],
            ko_r: vec![Matrix3::identity(); nb],
            v_w: z3.clone(),
            v_v: z3.clone(),
            a_w: z3.clone(),
            a_v: z3.clone(),
            motion_of_nle: false,
            f_n: z3.clone(),
            f_f: z3.clone(),
            crba_f_n: z3.clone(),
            crba_f_f: z3,
            cs: vec![Vector6::zeros(); nb],
            cds: vec![Vector6::zeros(); nb],
            cv: vec![Vector6::zeros(); nb],
            c_ic: vec![Matrix6::zeros(); nb + 1],
            c_bc: vec![Matrix6::zeros(); nb + 1],
        }
    }
}

impl Data {
    /// Allocates the workspace of `model`.
    pub fn new(model: &RobotModel) -> Self {
        let n = model.nv();
        let nb = n + 1;
        let nf = model.frames.len();
        let consts = KernelConstants::new(model);
        let li_p = std::iter::once(Vector3::zeros())
            .chain(
                consts
                    .chain
                    .joints
                    .iter()
                    .map(|j| j.placement.translation.vector),
            )
            .collect();
        let z3 = vec![Vector3::zeros(); nb];
        Self {
            nv: n,
            consts,
            work: Workspace::new(n),
            // The entries of an aligned joint's li_r off its plane are those of the identity.
            li_r: vec![Matrix3::identity(); nb],
            li_p,
            o_r: vec![Matrix3::identity(); nb],
            o_p: z3.clone(),
            of_r: vec![Matrix3::identity(); nf],
            of_p: vec![Vector3::zeros(); nf],
            ow: z3.clone(),
            ov: z3.clone(),
            odw: z3.clone(),
            odv: z3,
            tau: DVector::zeros(n),
            nle: DVector::zeros(n),
            g: DVector::zeros(n),
            m: DMatrix::zeros(n, n),
            m_chol: DMatrix::zeros(n, n),
            c: DMatrix::zeros(n, n),
        }
    }

    /// Number of degrees of freedom `n`: the length of every joint-space vector.
    pub fn nv(&self) -> usize {
        self.nv
    }

    /// Placement of frame `f` in the root frame, after [`forward_kinematics`](super::forward_kinematics).
    pub fn frame_pose(&self, f: usize) -> Isometry3<f64> {
        let p = self.of_p[f];
        Isometry3::from_parts(
            Translation3::new(p.x, p.y, p.z),
            UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(self.of_r[f])),
        )
    }

    /// Placement of body `i` in the root frame, after [`forward_kinematics`](super::forward_kinematics).
    pub fn body_pose(&self, i: usize) -> Isometry3<f64> {
        let p = self.o_p[i];
        Isometry3::from_parts(
            Translation3::new(p.x, p.y, p.z),
            UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(self.o_r[i])),
        )
    }
}
