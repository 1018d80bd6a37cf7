//! Position of a point fixed on a link (m = 3): `x = p`, `J = J_p` (the linear rows of the
//! point Jacobian), drift `J̇_p q̇`, error `p_d − p`, command of Eq. (21); reference
//! [`Reference::Position`](crate::control::Reference::Position).

use nalgebra::Vector3;

use super::kind::{Evaluation, Kind, Rows};
use super::gains::PdGains;
use super::point::{evaluate_point, frame, position_error};
use crate::control::config::TaskKind;
use crate::control::reference::ReferenceShape;
use crate::control::ControlError;
use crate::model::{LinkPoint, RobotModel};

/// A position task resolved against the model.
#[derive(Clone, Debug)]
pub(crate) struct Position {
    /// The point (its body and its offset in the body's frame).
    pub point: LinkPoint,
    /// `K_P`, `K_D` (3).
    pub gains: PdGains,
}

impl Kind for Position {
    type Data = ();

    fn build(model: &RobotModel, index: usize, cfg: &TaskKind) -> Option<Result<Self, ControlError>> {
        let TaskKind::Position { frame: f, offset, kp, kd } = cfg else {
            return None;
        };
        Some((|| {
            let point = model.frame_point(frame(model, index, f)?, Vector3::from(*offset));
            let gains = PdGains::new(kp, kd, 3, index)?;
            Ok(Self { point, gains })
        })())
    }

    fn gains(&self) -> Option<&PdGains> {
        Some(&self.gains)
    }

    fn rows(&self, _n: usize) -> usize {
        3
    }

    fn reference(&self) -> ReferenceShape {
        ReferenceShape::Position
    }

    fn data(&self, _m: usize, _n: usize) {}

    fn point(&self) -> Option<LinkPoint> {
        Some(self.point)
    }

    fn evaluate(&self, _: &mut (), mut rows: Rows, ev: &mut Evaluation) -> Result<(), ControlError> {
        position_error(&mut rows, ev.data, &self.point, 0);
        evaluate_point(&mut rows, ev, &self.point, 0..3);
        Ok(())
    }
}
