//! The null-space velocity task of Eq. (23), below the stack `A` of the tasks above it
//! (m = n): `x = N_A q̇`, `J = N_A`, drift `Ṅ_A q̇`, `x_d = N_A ξ`, `ẋ_d = Ṅ_A ξ + N_A ξ̇`,
//! command `ẋ_d + K (x_d − x)`, error `e_N = N_A (ξ − q̇)`. Its rows depend on the stack
//! above, so the resolution builds them ([`NullSpaceVelocity::rows_from_stack`]) and then
//! resolves it as a PD level. Reference
//! [`Reference::NullSpaceVelocity`](crate::control::Reference::NullSpaceVelocity).

use nalgebra::{DMatrix, DVector};

use super::kind::{Evaluation, Kind, Placement, Rows, Shape};
use crate::control::config::{gain_diagonal, TaskKind};
use crate::control::inverse::InverseKind;
use crate::control::reference::ReferenceShape;
use crate::control::ControlError;
use crate::gain::GainSign;
use crate::model::RobotModel;

/// A null-space velocity task resolved against the model.
#[derive(Clone, Debug)]
pub(crate) struct NullSpaceVelocity {
    /// `K` (n), positive semi-definite diagonal.
    pub k: DVector<f64>,
}

impl Kind for NullSpaceVelocity {
    type Data = ();

    fn build(model: &RobotModel, index: usize, cfg: &TaskKind) -> Option<Result<Self, ControlError>> {
        let TaskKind::NullSpaceVelocity { k } = cfg else {
            return None;
        };
        let field = format!("tasks[{index}].k");
        Some(gain_diagonal(k, model.nv(), &field, GainSign::NonNegative).map(|k| Self { k }))
    }

    fn rows(&self, n: usize) -> usize {
        n
    }

    fn reference(&self) -> ReferenceShape {
        ReferenceShape::NullSpaceVelocity
    }

    fn data(&self, _m: usize, _n: usize) {}

    fn shape(&self) -> Shape {
        Shape::NullSpaceVelocity
    }

    fn check(&self, at: &Placement) -> Result<(), ControlError> {
        at.null_space_last()?;
        if at.inverse != Some(InverseKind::Pseudo) {
            return Err(ControlError::Unsupported(
                "the null-space velocity task (Eq. 23) is defined with the pseudo-inverse".into(),
            ));
        }
        Ok(())
    }

    fn evaluate(&self, _: &mut (), _: Rows, _: &mut Evaluation) -> Result<(), ControlError> {
        Ok(())
    }
}

impl NullSpaceVelocity {
    /// The rows of Eq. (23) from `N_A`, `Ṅ_A` (n×n) of the stack above, at `q̇`; `scratch`
    /// is two n-vectors. `rows.reference`: `x = ξ`, `v = ξ̇`.
    pub fn rows_from_stack(
        &self,
        rows: Rows,
        (na, na_dot): (&DMatrix<f64>, &DMatrix<f64>),
        qd: &DVector<f64>,
        (v1, v2): (&mut DVector<f64>, &mut DVector<f64>),
    ) {
        let r = rows.reference;
        rows.j.copy_from(na);
        rows.bias.gemv(1.0, na_dot, qd, 0.0);
        // v1 = ξ − q̇, error = N_A (ξ − q̇).
        v1.copy_from(&r.x);
        *v1 -= qd;
        rows.error.gemv(1.0, na, v1, 0.0);
        // ẋ_d = Ṅ_A ξ + N_A ξ̇.
        v2.gemv(1.0, na_dot, &r.x, 0.0);
        v2.gemv(1.0, na, &r.v, 1.0);
        for i in 0..self.k.len() {
            rows.command[i] = v2[i] + self.k[i] * rows.error[i];
        }
    }
}
