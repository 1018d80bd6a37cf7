//! Position and orientation of a frame's point (m = 6, linear rows then angular): the errors
//! of [`position`](super::position) and [`orientation`](super::orientation) stacked, command
//! of Eq. (21); reference [`Reference::Pose`](crate::control::Reference::Pose).

use nalgebra::Vector3;

use super::kind::{Evaluation, Kind, Rows};
use super::gains::PdGains;
use super::point::{
    evaluate_point, frame, orientation_error, position_error, set_quaternion_error,
};
use crate::control::config::TaskKind;
use crate::control::reference::ReferenceShape;
use crate::control::ControlError;
use crate::model::{FrameId, LinkPoint, RobotModel};

/// A pose task resolved against the model.
#[derive(Clone, Debug)]
pub(crate) struct Pose {
    /// The point (the frame's origin plus the offset).
    pub point: LinkPoint,
    /// The frame whose orientation is controlled.
    pub frame: FrameId,
    /// `K_P`, `K_D` (6).
    pub gains: PdGains,
}

impl Kind for Pose {
    type Data = ();

    fn build(model: &RobotModel, index: usize, cfg: &TaskKind) -> Option<Result<Self, ControlError>> {
        let TaskKind::Pose { frame: f, offset, kp, kd } = cfg else {
            return None;
        };
        Some((|| {
            let frame = frame(model, index, f)?;
            let point = model.frame_point(frame, Vector3::from(*offset));
            let gains = PdGains::new(kp, kd, 6, index)?;
            Ok(Self { point, frame, gains })
        })())
    }

    fn gains(&self) -> Option<&PdGains> {
        Some(&self.gains)
    }

    fn rows(&self, _n: usize) -> usize {
        6
    }

    fn reference(&self) -> ReferenceShape {
        ReferenceShape::Pose
    }

    fn data(&self, _m: usize, _n: usize) {}

    fn point(&self) -> Option<LinkPoint> {
        Some(self.point)
    }

    fn evaluate(&self, _: &mut (), mut rows: Rows, ev: &mut Evaluation) -> Result<(), ControlError> {
        position_error(&mut rows, ev.data, &self.point, 0);
        let qe = orientation_error(ev.data, self.frame, &rows.reference.x.as_slice()[3..7])?;
        set_quaternion_error(&mut rows, qe, 3);
        evaluate_point(&mut rows, ev, &self.point, 0..6);
        Ok(())
    }
}
