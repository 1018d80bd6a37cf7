//! Typed task references: what the caller wants a task to do this step (`x_d`, `ẋ_d`, `ẍ_d`
//! of Eq. 21, `q_d`, `q̇_d`, `q̈_d` of Eq. 32–41, `ξ`, `ξ̇` of Eq. 23), one variant per kind
//! of task, and the buffers a task keeps them in.

use nalgebra::{DVector, UnitQuaternion, Vector3, Vector6};

use super::ControlError;

/// The desired motion of one task, set with
/// [`Controller::set_reference`](super::Controller::set_reference) before a step.
///
/// Which variant a task takes:
///
/// | task kind | variant |
/// |---|---|
/// | position | [`Reference::Position`] |
/// | orientation | [`Reference::Orientation`] |
/// | pose | [`Reference::Pose`] |
/// | joints, configuration, null-space impedance | [`Reference::Joints`] (one value per task row) |
/// | null-space velocity (Eq. 23) | [`Reference::NullSpaceVelocity`] |
///
/// Joint slices borrow the caller's storage, so setting a reference allocates nothing.
///
/// # Examples
///
/// ```
/// use nalgebra::{UnitQuaternion, Vector3};
/// use nullspace::control::Reference;
///
/// // Hold a point still; track a pose with a velocity; a joint posture.
/// let hold = Reference::position(Vector3::new(0.0, -0.39, 0.61));
/// let pose = Reference::pose(Vector3::zeros(), UnitQuaternion::identity());
/// let q_d = [0.0; 7];
/// let posture = Reference::joints(&q_d);
/// assert_eq!(hold.kind(), "position");
/// assert_eq!(pose.kind(), "pose");
/// assert_eq!(posture.kind(), "joints");
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Reference<'a> {
    /// A point: position `p_d`, velocity `ṗ_d`, acceleration `p̈_d` (base frame, m, m/s, m/s²).
    Position {
        /// `p_d`.
        p: Vector3<f64>,
        /// `ṗ_d`.
        v: Vector3<f64>,
        /// `p̈_d`.
        a: Vector3<f64>,
    },
    /// A frame's orientation `Q_d`, angular velocity `ω_d`, acceleration `ω̇_d` (base frame).
    Orientation {
        /// `Q_d`.
        q: UnitQuaternion<f64>,
        /// `ω_d` (rad/s).
        w: Vector3<f64>,
        /// `ω̇_d` (rad/s²).
        dw: Vector3<f64>,
    },
    /// Position and orientation; velocity and acceleration rows linear then angular.
    Pose {
        /// `p_d`.
        p: Vector3<f64>,
        /// `Q_d`.
        q: UnitQuaternion<f64>,
        /// `(ṗ_d, ω_d)`.
        v: Vector6<f64>,
        /// `(p̈_d, ω̇_d)`.
        a: Vector6<f64>,
    },
    /// Joint values `q_d`, `q̇_d`, `q̈_d`, one per task row (the task's joints in its order,
    /// or all n joints); `None` means zeros.
    Joints {
        /// `q_d`.
        q: &'a [f64],
        /// `q̇_d` (`None`: zeros).
        v: Option<&'a [f64]>,
        /// `q̈_d` (`None`: zeros).
        a: Option<&'a [f64]>,
    },
    /// The null-space velocity task of Eq. (23): `ξ` (n) and `ξ̇` (n; `None`: zeros).
    NullSpaceVelocity {
        /// `ξ`.
        xi: &'a [f64],
        /// `ξ̇` (`None`: zeros).
        xi_dot: Option<&'a [f64]>,
    },
}

impl<'a> Reference<'a> {
    /// Hold the point at `p` (zero velocity and acceleration).
    pub fn position(p: Vector3<f64>) -> Self {
        Reference::Position {
            p,
            v: Vector3::zeros(),
            a: Vector3::zeros(),
        }
    }

    /// Hold the orientation `q`.
    pub fn orientation(q: UnitQuaternion<f64>) -> Self {
        Reference::Orientation {
            q,
            w: Vector3::zeros(),
            dw: Vector3::zeros(),
        }
    }

    /// Hold the pose `(p, q)`.
    pub fn pose(p: Vector3<f64>, q: UnitQuaternion<f64>) -> Self {
        Reference::Pose {
            p,
            q,
            v: Vector6::zeros(),
            a: Vector6::zeros(),
        }
    }

    /// Hold the joint values `q` (zero velocity and acceleration).
    pub fn joints(q: &'a [f64]) -> Self {
        Reference::Joints {
            q,
            v: None,
            a: None,
        }
    }

    /// The variant's name, as error messages print it.
    pub fn kind(&self) -> &'static str {
        match self {
            Reference::Position { .. } => "position",
            Reference::Orientation { .. } => "orientation",
            Reference::Pose { .. } => "pose",
            Reference::Joints { .. } => "joints",
            Reference::NullSpaceVelocity { .. } => "null_space_velocity",
        }
    }
}

/// Which [`Reference`] variant a task kind takes, and the layout of its buffers: a task kind
/// names its shape (`task/*.rs`), the buffers and checks follow from it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ReferenceShape {
    /// [`Reference::Position`]: `x_d` 3 values.
    Position,
    /// [`Reference::Orientation`]: `x_d` the quaternion `(w, x, y, z)`.
    Orientation,
    /// [`Reference::Pose`]: `x_d = (p, w, x, y, z)`.
    Pose,
    /// [`Reference::Joints`]: one value per task row.
    Joints,
    /// [`Reference::NullSpaceVelocity`]: `ξ` (n).
    NullSpaceVelocity,
    /// No reference (avoidance): the task reads its geometry instead.
    None,
}

impl ReferenceShape {
    /// The variant's name, as [`Reference::kind`] gives it; `"none (avoidance)"` for none.
    pub fn kind(self) -> &'static str {
        match self {
            ReferenceShape::Position => "position",
            ReferenceShape::Orientation => "orientation",
            ReferenceShape::Pose => "pose",
            ReferenceShape::Joints => "joints",
            ReferenceShape::NullSpaceVelocity => "null_space_velocity",
            ReferenceShape::None => "none (avoidance)",
        }
    }

    /// Length of `x_d` for a task of `m` rows: 4 for a quaternion, 7 for a pose, else m.
    pub fn len(self, m: usize) -> usize {
        match self {
            ReferenceShape::Orientation => 4,
            ReferenceShape::Pose => 7,
            _ => m,
        }
    }

    /// The reference of this shape from the flat layout (`x`: [`len`](Self::len) values,
    /// `v`, `a`: m), for generic code that fills every task alike; `k` numbers the task in
    /// errors. The quaternion is taken as given (the step normalises it).
    pub fn from_slices<'a>(
        self,
        k: usize,
        m: usize,
        (x, v, a): (&'a [f64], &'a [f64], &'a [f64]),
    ) -> Result<Reference<'a>, ControlError> {
        for (what, len, src) in [("x_d", self.len(m), x), ("ẋ_d", m, v), ("ẍ_d", m, a)] {
            check(k, what, len, src)?;
        }
        let v3 = |s: &[f64]| Vector3::from_column_slice(&s[..3]);
        let quat = |s: &[f64]| {
            UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(s[0], s[1], s[2], s[3]))
        };
        Ok(match self {
            ReferenceShape::Position => Reference::Position {
                p: v3(x),
                v: v3(v),
                a: v3(a),
            },
            ReferenceShape::Orientation => Reference::Orientation {
                q: quat(x),
                w: v3(v),
                dw: v3(a),
            },
            ReferenceShape::Pose => Reference::Pose {
                p: v3(x),
                q: quat(&x[3..]),
                v: Vector6::from_column_slice(v),
                a: Vector6::from_column_slice(a),
            },
            ReferenceShape::NullSpaceVelocity => Reference::NullSpaceVelocity {
                xi: x,
                xi_dot: Some(v),
            },
            ReferenceShape::Joints | ReferenceShape::None => Reference::Joints {
                q: x,
                v: Some(v),
                a: Some(a),
            },
        })
    }
}

/// A task's reference as the step reads it: `x` (`x_d`: 3, 4 = `(w, x, y, z)`, 7 =
/// `(p, w, x, y, z)`, or m joint values), `v` (`ẋ_d`, m) and `a` (`ẍ_d`, m).
#[derive(Clone, Debug)]
pub struct ReferenceBuffers {
    /// Desired value `x_d`.
    pub x: DVector<f64>,
    /// Desired velocity `ẋ_d` (m).
    pub v: DVector<f64>,
    /// Desired acceleration `ẍ_d` (m).
    pub a: DVector<f64>,
}

impl ReferenceBuffers {
    /// Zero references of `shape` for a task of `m` rows (identity orientation).
    pub(crate) fn new(shape: ReferenceShape, m: usize) -> Self {
        let mut x = DVector::zeros(shape.len(m));
        match shape {
            ReferenceShape::Orientation => x[0] = 1.0,
            ReferenceShape::Pose => x[3] = 1.0,
            _ => {}
        }
        Self {
            x,
            v: DVector::zeros(m),
            a: DVector::zeros(m),
        }
    }

    /// Stores `r` for a task of `shape` (number `k`, for errors): checks its variant,
    /// lengths and values.
    pub(crate) fn set(
        &mut self,
        shape: ReferenceShape,
        k: usize,
        r: &Reference,
    ) -> Result<(), ControlError> {
        let expected = shape.kind();
        if r.kind() != expected {
            return Err(ControlError::ReferenceKind {
                task: k,
                expected,
                got: r.kind(),
            });
        }
        match *r {
            Reference::Position { p, v, a } => {
                self.copy(k, p.as_slice(), v.as_slice(), a.as_slice())
            }
            Reference::Orientation { q, w, dw } => {
                self.copy(k, &[q.w, q.i, q.j, q.k], w.as_slice(), dw.as_slice())
            }
            Reference::Pose { p, q, v, a } => {
                let x = [p.x, p.y, p.z, q.w, q.i, q.j, q.k];
                self.copy(k, &x, v.as_slice(), a.as_slice())
            }
            Reference::Joints { q, v, a } => self.copy_joints(k, q, v, a),
            Reference::NullSpaceVelocity { xi, xi_dot } => self.copy_joints(k, xi, xi_dot, None),
        }
    }

    /// Joint-valued references; `None` derivatives are zeros.
    fn copy_joints(
        &mut self,
        k: usize,
        x: &[f64],
        v: Option<&[f64]>,
        a: Option<&[f64]>,
    ) -> Result<(), ControlError> {
        check(k, "x_d", self.x.len(), x)?;
        for (what, dst, src) in [("ẋ_d", &mut self.v, v), ("ẍ_d", &mut self.a, a)] {
            match src {
                Some(s) => {
                    check(k, what, dst.len(), s)?;
                    dst.copy_from_slice(s);
                }
                None => dst.fill(0.0),
            }
        }
        self.x.copy_from_slice(x);
        Ok(())
    }

    fn copy(&mut self, k: usize, x: &[f64], v: &[f64], a: &[f64]) -> Result<(), ControlError> {
        for (what, len, src) in [("x_d", self.x.len(), x), ("ẋ_d", self.v.len(), v)] {
            check(k, what, len, src)?;
        }
        check(k, "ẍ_d", self.a.len(), a)?;
        self.x.copy_from_slice(x);
        self.v.copy_from_slice(v);
        self.a.copy_from_slice(a);
        Ok(())
    }
}

/// `src` has `len` finite values.
fn check(k: usize, what: &'static str, len: usize, src: &[f64]) -> Result<(), ControlError> {
    if src.len() != len {
        return Err(ControlError::ReferenceLength {
            task: k,
            what,
            expected: len,
            got: src.len(),
        });
    }
    if src.iter().any(|s| !s.is_finite()) {
        return Err(ControlError::NonFinite("task reference"));
    }
    Ok(())
}
