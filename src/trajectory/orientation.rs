//! Orientation trajectories `R_d(t)`, `ω_d(t)`, `ω̇_d(t)` (base frame) and the
//! unit-quaternion orientation error.

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};
use serde::Deserialize;

use super::error::{finite_list, ConfigError};
use super::time_law::{TimeLaw, TimeLawConfig};

/// Desired orientation, angular velocity and angular acceleration at one time (base frame).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OrientationSample {
    /// `R_d` (3×3).
    pub r: Rotation3<f64>,
    /// `ω_d` (rad/s).
    pub w: Vector3<f64>,
    /// `ω̇_d` (rad/s²).
    pub dw: Vector3<f64>,
}

/// An orientation trajectory.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum OrientationTrajectory {
    /// `R_d` constant, `ω_d = ω̇_d = 0`.
    Constant(Rotation3<f64>),
    /// Slerp `R_d = R_i Exp(s(t) θ a)` with `Exp(θ a) = R_iᵀ R_f` (`θ ∈ [0, π]`): a rotation
    /// about the fixed base-frame axis `R_i a`, so `ω_d = ṡ θ R_i a` and `ω̇_d = s̈ θ R_i a`.
    Slerp {
        from: Rotation3<f64>,
        /// `θ a`, the rotation from `R_i` to `R_f` in `R_i`'s frame.
        scaled_axis: Vector3<f64>,
        law: TimeLaw,
    },
}

impl OrientationTrajectory {
    /// Slerp from `from` to `to` with the time law `law`.
    pub fn slerp(from: Rotation3<f64>, to: Rotation3<f64>, law: TimeLaw) -> Self {
        OrientationTrajectory::Slerp {
            from,
            scaled_axis: (from.inverse() * to).scaled_axis(),
            law,
        }
    }

    /// Whether the desired values lose smoothness in `(a, b]` ([`TimeLaw::breaks_in`]).
    pub fn breaks_in(&self, a: f64, b: f64) -> bool {
        match self {
            OrientationTrajectory::Constant(_) => false,
            OrientationTrajectory::Slerp { law, .. } => law.breaks_in(a, b),
        }
    }

    /// The desired values at `t`. Allocation-free.
    pub fn eval(&self, t: f64) -> OrientationSample {
        match *self {
            OrientationTrajectory::Constant(r) => OrientationSample {
                r,
                w: Vector3::zeros(),
                dw: Vector3::zeros(),
            },
            OrientationTrajectory::Slerp {
                from,
                scaled_axis,
                law,
            } => {
                let s = law.eval(t);
                let axis = from * scaled_axis;
                OrientationSample {
                    r: from * Rotation3::from_scaled_axis(scaled_axis * s.s),
                    w: axis * s.ds,
                    dw: axis * s.dds,
                }
            }
        }
    }
}

/// The orientation error between `R_d` and `R` as the unit quaternion `(η, ε)` of
/// `R_d Rᵀ` (base frame), sign chosen so that `η ≥ 0`. `ε = sin(θ/2) u` for the rotation by
/// `θ ∈ [0, π]` about the base-frame axis `u` that takes `R` to `R_d`; it equals Siciliano's
/// `e_O = η ε_d − η_d ε − [ε_d]× ε`. Zero exactly when `R = R_d`.
pub fn quaternion_error(r_d: &Rotation3<f64>, r: &Rotation3<f64>) -> (f64, Vector3<f64>) {
    let q = UnitQuaternion::from_rotation_matrix(&(r_d * r.inverse()));
    let (w, v) = (q.scalar(), q.vector().into_owned());
    if w < 0.0 {
        (-w, -v)
    } else {
        (w, v)
    }
}

/// Configuration of an orientation trajectory, `kind = "constant" | "slerp"`. Rotations are
/// 3×3 matrices given as three rows; a missing `rotation`/`from` means the tool orientation at
/// the start configuration.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, tag = "kind", rename_all = "snake_case")]
pub enum OrientationTrajectoryConfig {
    /// `{ kind = "constant", rotation = [[..], [..], [..]] }`.
    Constant { rotation: Option<Vec<Vec<f64>>> },
    /// `{ kind = "slerp", from = [[..]..], to = [[..]..], time_law = {..} }`.
    Slerp {
        from: Option<Vec<Vec<f64>>>,
        to: Vec<Vec<f64>>,
        time_law: TimeLawConfig,
    },
}

/// Largest `‖RᵀR − I‖` (max entry) accepted for a configured rotation. Matrices printed with
/// three digits, like the paper's `R_i` (error ≈ 4e-5), pass; the accepted matrix is replaced
/// by the nearest rotation (polar factor `U Vᵀ` of its SVD).
pub const ROTATION_TOLERANCE: f64 = 1e-3;

/// A validated rotation from three rows, projected onto SO(3).
pub fn rotation_from_rows(field: &str, rows: &[Vec<f64>]) -> Result<Rotation3<f64>, ConfigError> {
    if rows.len() != 3 {
        return Err(ConfigError::Length {
            field: field.to_string(),
            expected: 3,
            got: rows.len(),
        });
    }
    let mut m = Matrix3::zeros();
    for (i, row) in rows.iter().enumerate() {
        finite_list(&format!("{field}[{i}]"), row, 3)?;
        for j in 0..3 {
            m[(i, j)] = row[j];
        }
    }
    let ortho = (m.transpose() * m - Matrix3::identity()).amax();
    if ortho > ROTATION_TOLERANCE {
        return Err(ConfigError::NotRotation {
            field: field.to_string(),
            reason: format!("max |RᵀR − I| = {ortho:.2e} > {ROTATION_TOLERANCE:e}"),
        });
    }
    if m.determinant() <= 0.0 {
        return Err(ConfigError::NotRotation {
            field: field.to_string(),
            reason: "determinant is not positive (a reflection)".to_string(),
        });
    }
    let svd = m.svd(true, true);
    match (svd.u, svd.v_t) {
        (Some(u), Some(v_t)) => Ok(Rotation3::from_matrix_unchecked(u * v_t)),
        _ => Err(ConfigError::NotRotation {
            field: field.to_string(),
            reason: "SVD failed".to_string(),
        }),
    }
}

impl OrientationTrajectoryConfig {
    /// Validates and builds; `start` is the tool orientation at the start configuration.
    pub fn build(
        &self,
        field: &str,
        start: Rotation3<f64>,
    ) -> Result<OrientationTrajectory, ConfigError> {
        let or_start = |name: &str, v: &Option<Vec<Vec<f64>>>| match v {
            Some(v) => rotation_from_rows(&format!("{field}.{name}"), v),
            None => Ok(start),
        };
        match self {
            OrientationTrajectoryConfig::Constant { rotation } => Ok(
                OrientationTrajectory::Constant(or_start("rotation", rotation)?),
            ),
            OrientationTrajectoryConfig::Slerp { from, to, time_law } => {
                Ok(OrientationTrajectory::slerp(
                    or_start("from", from)?,
                    rotation_from_rows(&format!("{field}.to"), to)?,
                    time_law.build(&format!("{field}.time_law"))?,
                ))
            }
        }
    }
}
