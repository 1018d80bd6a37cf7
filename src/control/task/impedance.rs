//! The null-space impedance below every other task (Section 6), m = n:
//! `ẍ_c = q̈_d + M_d⁻¹ (B_d q̃̇ + K_d q̃ − τ_msr)` (Eq. 32; without `τ_msr`: Eq. 36, 39),
//! projected into the null space of the tasks above, or in the minimal coordinates of
//! Eq. (41) (`nullspace.rs`). Reference [`Reference::Joints`](crate::control::Reference::Joints):
//! `q_d`, `q̇_d`, `q̈_d` (n).

use nalgebra::DVector;

use super::joints::joint_indices;
use super::kind::{Evaluation, Kind, Placement, Rows, Shape};
use crate::control::config::{gain_diagonal, DesiredInertia, Gain, ImpedanceVariant, TaskKind};
use crate::control::inverse::InverseKind;
use crate::control::reference::ReferenceShape;
use crate::control::ControlError;
use crate::dynamics::{solve_mass_matrix, Data};
use crate::gain::GainSign;
use crate::model::RobotModel;

/// The gains of a null-space impedance (Eq. 32, 36, 39, 41), resolved.
#[derive(Clone, Debug)]
pub(crate) struct Impedance {
    /// Which law.
    pub variant: ImpedanceVariant,
    /// `M_d` diagonal (n), or `None` for `M_d = M`.
    pub md: Option<DVector<f64>>,
    /// `B_d` (n, or 1 / n − r for Eq. 41, sized at construction of the minimal basis).
    pub bd: DVector<f64>,
    /// `K_d` (n).
    pub kd: DVector<f64>,
    /// Eq. (41): pivot joints (0-based), if given.
    pub pivot: Option<Vec<usize>>,
}

impl Kind for Impedance {
    type Data = ();

    fn build(model: &RobotModel, index: usize, cfg: &TaskKind) -> Option<Result<Self, ControlError>> {
        let TaskKind::NullSpaceImpedance { variant, md, bd, kd, pivot } = cfg else {
            return None;
        };
        Some(Self::new(model, index, *variant, (md, bd, kd), pivot.as_deref()))
    }

    fn rows(&self, n: usize) -> usize {
        n
    }

    fn reference(&self) -> ReferenceShape {
        ReferenceShape::Joints
    }

    fn data(&self, _m: usize, _n: usize) {}

    fn shape(&self) -> Shape {
        Shape::Impedance(self.variant)
    }

    fn check(&self, at: &Placement) -> Result<(), ControlError> {
        at.null_space_last()?;
        let needs_dc = matches!(self.variant, ImpedanceVariant::Eq39 | ImpedanceVariant::Eq41);
        if needs_dc && at.inverse != Some(InverseKind::DynamicallyConsistent) {
            return Err(ControlError::Unsupported(
                "Eq. (39) and (41) need the dynamically consistent inverse".into(),
            ));
        }
        Ok(())
    }

    fn evaluate(&self, _: &mut (), _: Rows, _: &mut Evaluation) -> Result<(), ControlError> {
        Ok(())
    }
}

impl Impedance {
    /// The gains of task `index`: `M_d` (`None` for `M`), `B_d`, `K_d`, the pivot.
    fn new(
        model: &RobotModel,
        index: usize,
        variant: ImpedanceVariant,
        (md, bd, kd): (&DesiredInertia, &Gain, &Gain),
        pivot: Option<&[usize]>,
    ) -> Result<Self, ControlError> {
        let n = model.nv();
        let field = |name: &str| format!("tasks[{index}].{name}");
        let md = match (variant, md) {
            (ImpedanceVariant::Eq39 | ImpedanceVariant::Eq41, _) | (_, DesiredInertia::Model) => {
                None
            }
            (_, DesiredInertia::Diagonal(g)) => {
                Some(gain_diagonal(g, n, &field("md"), GainSign::Positive)?)
            }
        };
        // B_d of Eq. (41) is sized at the first step (n − r); keep the raw gain here.
        let bd = match (variant, bd) {
            (ImpedanceVariant::Eq41, Gain::Diagonal(v)) => DVector::from_vec(v.clone()),
            (ImpedanceVariant::Eq41, Gain::Scalar(s)) => DVector::from_element(1, *s),
            (_, g) => gain_diagonal(g, n, &field("bd"), GainSign::NonNegative)?,
        };
        if bd.iter().any(|b| !b.is_finite() || *b < 0.0) {
            return Err(ControlError::Field {
                field: field("bd"),
                message: "must be finite and non-negative".into(),
            });
        }
        Ok(Self {
            variant,
            md,
            bd,
            kd: gain_diagonal(kd, n, &field("kd"), GainSign::NonNegative)?,
            pivot: pivot.map(|p| joint_indices(n, index, p)).transpose()?,
        })
    }

    /// `ẍ_c = q̈_d + M_d⁻¹ (B_d q̃̇ + K_d q̃ − τ_msr)` (Eq. 32; `tau_msr = None`: Eq. 36, 39)
    /// into `rows.command` (n), `q̃ = q_d − q` into `rows.error`, `J = I`, no drift.
    /// `M_d = None` means `M_d = M` (solved with the Cholesky factor of `data`).
    pub fn command(
        &self,
        rows: Rows,
        tau_msr: Option<&DVector<f64>>,
        (q, qd): (&DVector<f64>, &DVector<f64>),
        data: &Data,
    ) {
        let (r, bd, kd) = (rows.reference, &self.bd, &self.kd);
        for i in 0..rows.error.len() {
            let e = r.x[i] - q[i];
            rows.error[i] = e;
            rows.command[i] =
                bd[i] * (r.v[i] - qd[i]) + kd[i] * e - tau_msr.map_or(0.0, |t| t[i]);
        }
        match &self.md {
            Some(md) => rows.command.component_div_assign(md),
            None => solve_mass_matrix(data, rows.command),
        }
        *rows.command += &r.a;
        rows.j.fill_with_identity();
        rows.bias.fill(0.0);
    }
}
