//! Signed permutation matrices: the fixed rotations of joint frames turned by quarter and
//! half turns about coordinate axes (the `rpy = (±π/2, 0, 0)` of modified-DH descriptions
//! such as the Panda's). A product by one moves entries and flips signs: no multiply-add,
//! and the values are those of the product with the exact matrix.

use nalgebra::{Matrix3, Vector3};

/// The plane `(k+1, k+2)` (mod 3) of a rotation about `e_k`, counter-clockwise.
pub(crate) const PLANE: [(usize, usize); 3] = [(1, 2), (2, 0), (0, 1)];

/// How far (entry-wise) a joint's fixed rotation may be from a signed permutation and still
/// be read as one: the rounding of `π/2` and of the quaternion it is stored as leaves
/// ≈ 2.2e-16 (`rpy = 1.5707963267948966`); a truncated `1.5708` (3.7e-6 off) is a real
/// rotation and stays one.
pub(crate) const PERMUTATION_TOLERANCE: f64 = 1e-12;

/// A signed permutation matrix `P`: column `m` is `sign[m] e_{row[m]}`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct SignedPermutation {
    row: [usize; 3],
    sign: [f64; 3],
}

impl SignedPermutation {
    /// The signed permutation within `tol` of `r` in every entry, if there is one.
    pub(crate) fn near(r: &Matrix3<f64>, tol: f64) -> Option<Self> {
        let mut row = [0; 3];
        let mut sign = [1.0; 3];
        for m in 0..3 {
            let col = r.column(m);
            let k = col.iamax();
            let unit = Vector3::ith(k, col[k].signum());
            if (col - unit).amax() > tol {
                return None;
            }
            (row[m], sign[m]) = (k, col[k].signum());
        }
        let distinct = row[0] != row[1] && row[1] != row[2] && row[0] != row[2];
        distinct.then_some(Self { row, sign })
    }

    /// Whether `P = I`.
    pub(crate) fn is_identity(&self) -> bool {
        self.row == [0, 1, 2] && self.sign == [1.0; 3]
    }

    /// `A P`: column `m` is `sign[m]` times column `row[m]` of `A`.
    #[inline(always)]
    pub(crate) fn right_of(&self, a: &Matrix3<f64>) -> Matrix3<f64> {
        Matrix3::from_columns(&[
            a.column(self.row[0]) * self.sign[0],
            a.column(self.row[1]) * self.sign[1],
            a.column(self.row[2]) * self.sign[2],
        ])
    }

    /// `P` as a matrix (exact: entries 0 and ±1).
    pub(crate) fn matrix(&self) -> Matrix3<f64> {
        self.right_of(&Matrix3::identity())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Rotation3, UnitQuaternion};

    /// Every one of the 24 rotations among the signed permutations, given as URDF `rpy` in
    /// multiples of π/2, is recognised through its stored quaternion; its products are
    /// those of the exact matrix.
    #[test]
    fn quarter_turns_are_recognised_and_exact() {
        let half_pi = std::f64::consts::FRAC_PI_2;
        let a = *Rotation3::from_euler_angles(0.3, -1.2, 2.0).matrix();
        let mut seen = Vec::new();
        for code in 0..64 {
            let (r, p, y) = (code % 4, (code / 4) % 4, code / 16);
            let angle = |k: i32| k as f64 * half_pi;
            let stored = UnitQuaternion::from_euler_angles(angle(r), angle(p), angle(y));
            let m = *stored.to_rotation_matrix().matrix();
            let perm = SignedPermutation::near(&m, PERMUTATION_TOLERANCE).expect("a quarter turn");
            let exact = perm.matrix();
            assert!((exact - m).amax() < 1e-15, "{code}");
            assert_eq!(exact.determinant(), 1.0);
            assert_eq!(perm.right_of(&a), a * exact);
            assert_eq!(perm.is_identity(), exact == Matrix3::identity());
            if !seen.contains(&exact) {
                seen.push(exact);
            }
        }
        assert_eq!(seen.len(), 24);
    }

    /// A rotation off a quarter turn by more than the rounding is not one.
    #[test]
    fn a_real_rotation_is_not_a_permutation() {
        // π/2 written as 1.5708 and as 1.570796, and a plain rotation.
        let half_pi = std::f64::consts::FRAC_PI_2;
        for angle in [half_pi + 3.67e-6, half_pi - 3.27e-7, 0.3] {
            let m = *Rotation3::from_euler_angles(angle, 0.0, 0.0).matrix();
            assert_eq!(
                SignedPermutation::near(&m, PERMUTATION_TOLERANCE),
                None,
                "{angle}"
            );
        }
        let doubled = Matrix3::new(1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0);
        assert_eq!(SignedPermutation::near(&doubled, 0.0), None);
    }
}
