//! Rigid-body inertia: mass, centre of mass and rotational inertia.

use nalgebra::{Isometry3, Matrix3, SymmetricEigen, Vector3};

/// Inertia of a rigid body, expressed in the frame of the body it belongs to.
///
/// Stored about the body frame's origin, in the form the spatial algorithms use:
/// `m`, the first moment `h = m·c` (3) and the rotational inertia about the origin
/// `I_O = I_c + m (|c|² 1 − c cᵀ)` (3×3). As a 6×6 spatial inertia acting on a motion
/// `(ω, v)` it is `[[I_O, h×], [−h×, m 1]]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inertia {
    /// Mass `m` (kg).
    pub mass: f64,
    /// First moment of mass `h = m c` (kg·m), `c` the centre of mass in the body frame.
    pub h: Vector3<f64>,
    /// Rotational inertia about the body frame's origin (kg·m², 3×3 symmetric).
    pub i_o: Matrix3<f64>,
}

/// `S(d) = |d|² 1 − d dᵀ`: the parallel-axis term per unit mass.
#[inline]
fn parallel_axis(d: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::identity() * d.norm_squared() - d * d.transpose()
}

impl Inertia {
    /// No mass at all.
    pub fn zero() -> Self {
        Self {
            mass: 0.0,
            h: Vector3::zeros(),
            i_o: Matrix3::zeros(),
        }
    }

    /// From mass, centre of mass `c` and rotational inertia `i_c` about the centre of mass,
    /// all in the body frame.
    pub fn from_com(mass: f64, com: Vector3<f64>, i_c: Matrix3<f64>) -> Self {
        Self {
            mass,
            h: com * mass,
            i_o: i_c + parallel_axis(&com) * mass,
        }
    }

    /// Centre of mass in the body frame (the origin for a massless body).
    pub fn com(&self) -> Vector3<f64> {
        if self.mass > 0.0 {
            self.h / self.mass
        } else {
            Vector3::zeros()
        }
    }

    /// Rotational inertia about the centre of mass (3×3).
    pub fn inertia_at_com(&self) -> Matrix3<f64> {
        if self.mass > 0.0 {
            self.i_o - parallel_axis(&self.com()) * self.mass
        } else {
            self.i_o
        }
    }

    /// The same inertia expressed in the parent frame, `x` being the placement of this body's
    /// frame in the parent (rotation `R`, origin `p`).
    pub fn transformed(&self, x: &Isometry3<f64>) -> Self {
        let r = x.rotation.to_rotation_matrix();
        self.transformed_by(r.matrix(), &x.translation.vector)
    }

    /// As [`Inertia::transformed`], with the placement given as rotation matrix `r` (3×3)
    /// and origin `p` (3).
    #[inline]
    pub fn transformed_by(&self, r: &Matrix3<f64>, p: &Vector3<f64>) -> Self {
        self.rotated_by(r).translated_by(p)
    }

    /// This inertia in a frame rotated by `r` (3×3) about the same origin: `R I_O Rᵀ`
    /// (its six distinct entries) and `R h`.
    #[inline]
    pub fn rotated_by(&self, r: &Matrix3<f64>) -> Self {
        let t = r * self.i_o;
        let rt = |a: usize, b: usize| {
            t[(a, 0)] * r[(b, 0)] + t[(a, 1)] * r[(b, 1)] + t[(a, 2)] * r[(b, 2)]
        };
        let (xx, yy, zz) = (rt(0, 0), rt(1, 1), rt(2, 2));
        let (xy, xz, yz) = (rt(0, 1), rt(0, 2), rt(1, 2));
        Self {
            mass: self.mass,
            h: r * self.h,
            i_o: Matrix3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz),
        }
    }

    /// This inertia (already in the parent's orientation) expressed about the parent's
    /// origin, this body's origin being at `p`: `h' = h + m p`,
    /// `I'_O = I_O + 2(u·p) 1 − (u pᵀ + p uᵀ)` with `u = h + m p / 2` (symmetric by
    /// construction: the six distinct entries only).
    #[inline]
    pub fn translated_by(&self, p: &Vector3<f64>) -> Self {
        let m = self.mass;
        let u = self.h + p * (0.5 * m);
        let d = 2.0 * (u.x * p.x + u.y * p.y + u.z * p.z);
        let i = &self.i_o;
        let xx = i[(0, 0)] + d - 2.0 * u.x * p.x;
        let yy = i[(1, 1)] + d - 2.0 * u.y * p.y;
        let zz = i[(2, 2)] + d - 2.0 * u.z * p.z;
        let xy = i[(0, 1)] - (u.x * p.y + p.x * u.y);
        let xz = i[(0, 2)] - (u.x * p.z + p.x * u.z);
        let yz = i[(1, 2)] - (u.y * p.z + p.y * u.z);
        Self {
            mass: m,
            h: self.h + p * m,
            i_o: Matrix3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz),
        }
    }

    /// Adds another inertia expressed in the same frame.
    pub fn add(&mut self, other: &Inertia) {
        self.mass += other.mass;
        self.h += other.h;
        self.i_o += other.i_o;
    }

    /// Spatial momentum `I v` of the motion `(ω, v)` as a force `(n, f)`.
    #[inline]
    pub fn apply(&self, w: &Vector3<f64>, v: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
        (
            self.i_o * w + self.h.cross(v),
            v * self.mass - self.h.cross(w),
        )
    }
}

/// Why an inertia is not physical.
#[derive(Clone, Debug, PartialEq)]
pub enum InertiaDefect {
    /// A number is NaN or infinite.
    NotFinite,
    /// Mass ≤ 0 on a body that needs one, or mass < 0 anywhere.
    Mass(f64),
    /// The tensor is not symmetric positive definite (smallest eigenvalue given).
    NotPositiveDefinite(f64),
    /// Principal moments violate `I_a + I_b ≥ I_c`.
    TriangleInequality([f64; 3]),
}

impl std::error::Error for InertiaDefect {}

impl std::fmt::Display for InertiaDefect {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::NotFinite => write!(f, "inertial has a non-finite number"),
            Self::Mass(m) => write!(f, "mass must be > 0, got {m}"),
            Self::NotPositiveDefinite(l) => write!(
                f,
                "inertia tensor is not positive definite (smallest eigenvalue {l:e})"
            ),
            Self::TriangleInequality(l) => write!(
                f,
                "principal moments {:e}, {:e}, {:e} violate the triangle inequality",
                l[0], l[1], l[2]
            ),
        }
    }
}

/// Checks a URDF inertial: mass `m` and the inertia tensor `i_c` about the centre of mass.
///
/// A body without any inertial (`m = 0`, `i_c = 0`) is accepted as massless; otherwise
/// `m > 0`, `i_c` symmetric positive definite and its principal moments satisfy the
/// triangle inequality (within a relative tolerance of 1e-9).
pub fn validate_inertial(mass: f64, i_c: &Matrix3<f64>) -> Result<(), InertiaDefect> {
    if !mass.is_finite() || i_c.iter().any(|x| !x.is_finite()) {
        return Err(InertiaDefect::NotFinite);
    }
    if mass == 0.0 && i_c.iter().all(|x| *x == 0.0) {
        return Ok(());
    }
    if mass <= 0.0 {
        return Err(InertiaDefect::Mass(mass));
    }
    let scale = i_c.abs().max().max(f64::MIN_POSITIVE);
    if (i_c - i_c.transpose()).abs().max() > 1e-12 * scale {
        return Err(InertiaDefect::NotPositiveDefinite(f64::NAN));
    }
    let eig = SymmetricEigen::new(*i_c).eigenvalues;
    let mut l = [eig[0], eig[1], eig[2]];
    l.sort_by(|a, b| a.total_cmp(b));
    if l[0] <= 0.0 {
        return Err(InertiaDefect::NotPositiveDefinite(l[0]));
    }
    if l[0] + l[1] < l[2] * (1.0 - 1e-9) {
        return Err(InertiaDefect::TriangleInequality(l));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion};

    #[test]
    fn transform_matches_parallel_axis_theorem() {
        let i_c = Matrix3::new(0.3, 0.01, 0.02, 0.01, 0.4, 0.03, 0.02, 0.03, 0.5);
        let c = Vector3::new(0.1, -0.2, 0.3);
        let a = Inertia::from_com(2.0, c, i_c);
        let x = Isometry3::from_parts(
            Translation3::new(0.5, 0.1, -0.4),
            UnitQuaternion::from_euler_angles(0.3, -0.7, 1.1),
        );
        let b = a.transformed(&x);
        let r = x.rotation.to_rotation_matrix();
        let expect = Inertia::from_com(
            2.0,
            (x * nalgebra::Point3::from(c)).coords,
            r.matrix() * i_c * r.matrix().transpose(),
        );
        assert!((b.h - expect.h).norm() < 1e-14);
        assert!((b.i_o - expect.i_o).norm() < 1e-14);
        assert!((b.com() - expect.com()).norm() < 1e-14);
        assert!((b.inertia_at_com() - expect.inertia_at_com()).norm() < 1e-14);
    }

    #[test]
    fn defects_are_detected() {
        let good = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, 1.5));
        assert!(validate_inertial(1.0, &good).is_ok());
        assert!(validate_inertial(0.0, &Matrix3::zeros()).is_ok());
        assert_eq!(
            validate_inertial(-1.0, &good),
            Err(InertiaDefect::Mass(-1.0))
        );
        assert_eq!(validate_inertial(0.0, &good), Err(InertiaDefect::Mass(0.0)));
        assert!(matches!(
            validate_inertial(1.0, &Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, 1.0))),
            Err(InertiaDefect::NotPositiveDefinite(_))
        ));
        assert!(matches!(
            validate_inertial(1.0, &Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, 3.0))),
            Err(InertiaDefect::TriangleInequality(_))
        ));
        assert_eq!(
            validate_inertial(f64::NAN, &good),
            Err(InertiaDefect::NotFinite)
        );
    }
}
