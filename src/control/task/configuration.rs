//! The whole configuration `x = q` (m = n): `J = I`, no drift, `e = q_d − q`, command of
//! Eq. (21); reference [`Reference::Joints`](crate::control::Reference::Joints) (n values).

use super::joints::joint_rows;
use super::kind::{Evaluation, Kind, Rows};
use super::gains::PdGains;
use crate::control::config::TaskKind;
use crate::control::reference::ReferenceShape;
use crate::control::ControlError;
use crate::model::RobotModel;

/// A configuration task resolved against the model.
#[derive(Clone, Debug)]
pub(crate) struct Configuration {
    /// `K_P`, `K_D` (n).
    pub gains: PdGains,
}

impl Kind for Configuration {
    type Data = ();

    fn build(model: &RobotModel, index: usize, cfg: &TaskKind) -> Option<Result<Self, ControlError>> {
        let TaskKind::Configuration { kp, kd } = cfg else {
            return None;
        };
        Some(PdGains::new(kp, kd, model.nv(), index).map(|gains| Self { gains }))
    }

    fn gains(&self) -> Option<&PdGains> {
        Some(&self.gains)
    }

    fn rows(&self, n: usize) -> usize {
        n
    }

    fn reference(&self) -> ReferenceShape {
        ReferenceShape::Joints
    }

    fn data(&self, _m: usize, _n: usize) {}

    fn evaluate(&self, _: &mut (), mut rows: Rows, ev: &mut Evaluation) -> Result<(), ControlError> {
        let n = rows.j.nrows();
        joint_rows(&mut rows, 0..n, ev);
        Ok(())
    }
}
