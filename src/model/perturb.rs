//! Model error: the controller's model with every body's mass, centre of mass and rotational
//! inertia perturbed, each perturbed inertia still physical.
//!
//! Each moving body `i` (a URDF link with the links fixed to it lumped in) gets factors
//! `k_m` (mass), `k_c ∈ ℝ³` (centre of mass, per body axis) and `k_I ∈ ℝ³` (second moments
//! about the centre of mass, per body axis):
//!
//! ```text
//! m' = k_m m,     c' = diag(k_c) c,     Σ' = D Σ D,  D = diag(√k_I),     I' = tr(Σ') 1 − Σ'
//! ```
//!
//! with `Σ = ½ tr(I_c) 1 − I_c` the second moment of the mass about the centre of mass
//! (`I_c = tr(Σ) 1 − Σ`). In the pseudo-inertia about the centre of mass `J = [[Σ, 0],
//! [0, m]]` this is the congruence `J' = E J E`, `E = diag(√k_I, √k_m)`: in the log-Cholesky
//! coordinates of `J = U Uᵀ` (Rucker & Wensing, *IEEE RA-L* 7(2), 2022) it moves the
//! log-diagonal entries by `½ ln k` and scales the rows of `U`, and any such step keeps
//! `J ≻ 0`, i.e. `m' > 0`, `Σ' ≻ 0` and `I'` positive definite with its principal moments
//! satisfying the triangle inequalities — for every positive factor. With equal `k_I` on
//! the three axes, `I' = k_I I_c` exactly.
//!
//! The factors are given (`mass`, `com`, `inertia`: one number, or one per body) and, with
//! `percent = p`, each is multiplied by its own `1 + (p/100) u`, `u` uniform in `[−1, 1]`,
//! drawn per body from a ChaCha8 stream seeded by `seed` in the order `k_m, k_c, k_I`.

use nalgebra::{Matrix3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Deserialize;

use super::{Inertia, RobotModel};
use crate::gain::Gain;

/// The scene's `[robot.model_error]`: factors and a random percentage (all default to no
/// error).
///
/// ```toml
/// [robot.model_error]
/// mass = 1.1            # every body 10 % heavier (or one factor per body)
/// inertia = [1, 1, 1, 1, 1, 1, 0.9]
/// percent = 10          # then each factor × (1 ± 10 %), uniformly at random
/// seed = 2
/// ```
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InertialPerturbation {
    /// Mass factor `k_m` (> 0): one number, or one per moving body.
    pub mass: Option<Gain>,
    /// Centre-of-mass factor (> 0) on each coordinate in the body frame.
    pub com: Option<Gain>,
    /// Rotational-inertia factor `k_I` (> 0) about the centre of mass.
    pub inertia: Option<Gain>,
    /// Random error: every factor times `1 + (percent/100)·u`, `u ~ U[−1, 1]`; in `[0, 100)`.
    #[serde(default)]
    pub percent: f64,
    /// Seed of the random error (ChaCha8); default 0.
    #[serde(default)]
    pub seed: u64,
}

/// The factors of one body: mass, centre of mass and second moments (per body axis).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BodyFactors {
    /// `k_m`.
    pub mass: f64,
    /// `k_c` (x, y, z of the body frame).
    pub com: Vector3<f64>,
    /// `k_I` (second moments along x, y, z about the centre of mass).
    pub inertia: Vector3<f64>,
}

/// A model-error value that cannot be used, naming its field (below `model_error.`).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{field}: {message}")]
pub struct PerturbationError {
    /// The field, e.g. `mass[3]`.
    pub field: String,
    /// What is wrong.
    pub message: String,
}

/// `g` as `n` positive factors (1 when absent).
fn factors(g: &Option<Gain>, field: &str, n: usize) -> Result<Vec<f64>, PerturbationError> {
    let bad = |field: String, message: String| PerturbationError { field, message };
    let values = match g {
        None => return Ok(vec![1.0; n]),
        Some(Gain::Scalar(v)) => vec![*v; n],
        Some(Gain::Diagonal(v)) if v.len() == n => v.clone(),
        Some(Gain::Diagonal(v)) => {
            let msg = format!("expected {n} values (one per moving body), got {}", v.len());
            return Err(bad(field.into(), msg));
        }
    };
    for (i, v) in values.iter().enumerate() {
        if !(v.is_finite() && *v > 0.0) {
            let at = match g {
                Some(Gain::Diagonal(_)) => format!("{field}[{i}]"),
                _ => field.to_string(),
            };
            return Err(bad(at, format!("must be a factor > 0, got {v}")));
        }
    }
    Ok(values)
}

impl InertialPerturbation {
    /// The factors of the `n` moving bodies (body `i + 1` at index `i`), validated.
    pub fn body_factors(&self, n: usize) -> Result<Vec<BodyFactors>, PerturbationError> {
        let p = self.percent;
        if !(p.is_finite() && (0.0..100.0).contains(&p)) {
            return Err(PerturbationError {
                field: "percent".into(),
                message: format!("must be in [0, 100), got {p}"),
            });
        }
        let (m, c, i) = (
            factors(&self.mass, "mass", n)?,
            factors(&self.com, "com", n)?,
            factors(&self.inertia, "inertia", n)?,
        );
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        let mut draw = || match p > 0.0 {
            true => 1.0 + p / 100.0 * rng.random_range(-1.0..=1.0),
            false => 1.0,
        };
        Ok((0..n)
            .map(|b| BodyFactors {
                mass: m[b] * draw(),
                com: Vector3::new(draw(), draw(), draw()) * c[b],
                inertia: Vector3::new(draw(), draw(), draw()) * i[b],
            })
            .collect())
    }

    /// `model` with every moving body's inertia perturbed ([`perturb_inertia`]); the
    /// kinematics, geometry and limits are unchanged.
    pub fn apply(&self, model: &RobotModel) -> Result<RobotModel, PerturbationError> {
        let mut out = model.clone();
        for (body, f) in out.bodies[1..]
            .iter_mut()
            .zip(self.body_factors(model.nv())?)
        {
            body.inertia = perturb_inertia(&body.inertia, &f);
        }
        Ok(out)
    }
}

/// The inertia `x` with factors `f` (module doc): `m' = k_m m`, `c' = diag(k_c) c`,
/// `Σ' = D Σ D`. A massless inertia is returned unchanged.
pub fn perturb_inertia(x: &Inertia, f: &BodyFactors) -> Inertia {
    if x.mass <= 0.0 {
        return *x;
    }
    let i_c = x.inertia_at_com();
    let sigma = Matrix3::identity() * (0.5 * i_c.trace()) - i_c;
    let d = Matrix3::from_diagonal(&f.inertia.map(f64::sqrt));
    let sigma = d * sigma * d;
    let i_c = Matrix3::identity() * sigma.trace() - sigma;
    Inertia::from_com(x.mass * f.mass, x.com().component_mul(&f.com), i_c)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::validate_inertial;

    fn body() -> Inertia {
        let i_c = Matrix3::new(0.3, 0.01, 0.02, 0.01, 0.4, 0.03, 0.02, 0.03, 0.5);
        Inertia::from_com(2.0, Vector3::new(0.1, -0.2, 0.3), i_c)
    }

    #[test]
    fn equal_factors_scale_mass_com_and_inertia_exactly() {
        let x = body();
        let f = BodyFactors {
            mass: 1.1,
            com: Vector3::repeat(0.9),
            inertia: Vector3::repeat(1.2),
        };
        let y = perturb_inertia(&x, &f);
        assert!((y.mass - 2.2).abs() < 1e-15);
        assert!((y.com() - x.com() * 0.9).norm() < 1e-15);
        assert!((y.inertia_at_com() - x.inertia_at_com() * 1.2).norm() < 1e-14);
    }

    /// A thin rod (principal moments 0, 1, 1: the triangle inequality's edge) stretched
    /// along one axis and squeezed along another stays physical.
    #[test]
    fn extreme_factors_keep_the_inertia_physical() {
        let rod = Inertia::from_com(
            1.0,
            Vector3::zeros(),
            Matrix3::from_diagonal(&Vector3::new(1e-9, 1.0, 1.0)),
        );
        for k in [Vector3::new(0.01, 50.0, 1.0), Vector3::new(50.0, 0.01, 0.3)] {
            let f = BodyFactors {
                mass: 0.5,
                com: Vector3::repeat(1.0),
                inertia: k,
            };
            let y = perturb_inertia(&rod, &f);
            assert_eq!(validate_inertial(y.mass, &y.inertia_at_com()), Ok(()));
        }
    }

    #[test]
    fn bad_factors_name_their_field() {
        let p: InertialPerturbation = toml::from_str("mass = [1, 0.5, -1]").unwrap();
        assert_eq!(p.body_factors(3).unwrap_err().field, "mass[2]");
        let p: InertialPerturbation = toml::from_str("percent = 100").unwrap();
        assert_eq!(p.body_factors(3).unwrap_err().field, "percent");
        let p: InertialPerturbation = toml::from_str("inertia = [1, 1]").unwrap();
        assert_eq!(p.body_factors(3).unwrap_err().field, "inertia");
    }
}
