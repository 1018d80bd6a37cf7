//! Orientation of a frame (m = 3, the angular rows of its Jacobian): unit-quaternion error
//! `Q_d Q⁻¹` (its vector part), command of Eq. (21); reference
//! [`Reference::Orientation`](crate::control::Reference::Orientation) in the base frame.

use nalgebra::Vector3;

use super::kind::{Evaluation, Kind, Rows};
use super::gains::PdGains;
use super::point::{evaluate_point, frame, orientation_error, set_quaternion_error};
use crate::control::config::TaskKind;
use crate::control::reference::ReferenceShape;
use crate::control::ControlError;
use crate::model::{FrameId, RobotModel};

/// An orientation task resolved against the model.
#[derive(Clone, Debug)]
pub(crate) struct Orientation {
    /// The frame.
    pub frame: FrameId,
    /// `K_P`, `K_D` (3).
    pub gains: PdGains,
}

impl Kind for Orientation {
    type Data = ();

    fn build(model: &RobotModel, index: usize, cfg: &TaskKind) -> Option<Result<Self, ControlError>> {
        let TaskKind::Orientation { frame: f, kp, kd } = cfg else {
            return None;
        };
        Some((|| {
            let frame = frame(model, index, f)?;
            let gains = PdGains::new(kp, kd, 3, index)?;
            Ok(Self { frame, gains })
        })())
    }

    fn gains(&self) -> Option<&PdGains> {
        Some(&self.gains)
    }

    fn rows(&self, _n: usize) -> usize {
        3
    }

    fn reference(&self) -> ReferenceShape {
        ReferenceShape::Orientation
    }

    fn data(&self, _m: usize, _n: usize) {}

    fn evaluate(&self, _: &mut (), mut rows: Rows, ev: &mut Evaluation) -> Result<(), ControlError> {
        let point = ev.model.frame_point(self.frame, Vector3::zeros());
        let qe = orientation_error(ev.data, self.frame, rows.reference.x.as_slice())?;
        set_quaternion_error(&mut rows, qe, 0);
        evaluate_point(&mut rows, ev, &point, 3..6);
        Ok(())
    }
}
