//! A subset of joints (m = their number): `J` selects them, no drift, `e = q_d − q`, command
//! of Eq. (21) per row; reference [`Reference::Joints`](crate::control::Reference::Joints),
//! one value per listed joint in the task's order.

use super::kind::{Evaluation, Kind, Rows};
use super::gains::PdGains;
use crate::control::config::TaskKind;
use crate::control::reference::ReferenceShape;
use crate::control::ControlError;
use crate::model::RobotModel;

/// A joint task resolved against the model.
#[derive(Clone, Debug)]
pub(crate) struct Joints {
    /// The task's joints (0-based), in its row order.
    pub joints: Vec<usize>,
    /// `K_P`, `K_D` (m).
    pub gains: PdGains,
}

impl Kind for Joints {
    type Data = ();

    fn build(model: &RobotModel, index: usize, cfg: &TaskKind) -> Option<Result<Self, ControlError>> {
        let TaskKind::Joints { joints, kp, kd } = cfg else {
            return None;
        };
        Some((|| {
            if joints.is_empty() {
                return Err(ControlError::NoJoints { task: index });
            }
            let joints = joint_indices(model.nv(), index, joints)?;
            let gains = PdGains::new(kp, kd, joints.len(), index)?;
            Ok(Self { joints, gains })
        })())
    }

    fn gains(&self) -> Option<&PdGains> {
        Some(&self.gains)
    }

    fn rows(&self, _n: usize) -> usize {
        self.joints.len()
    }

    fn reference(&self) -> ReferenceShape {
        ReferenceShape::Joints
    }

    fn data(&self, _m: usize, _n: usize) {}

    fn evaluate(&self, _: &mut (), mut rows: Rows, ev: &mut Evaluation) -> Result<(), ControlError> {
        joint_rows(&mut rows, self.joints.iter().copied(), ev);
        Ok(())
    }
}

/// Joint rows: `J` selects `joints`, no drift, `e = q_d − q`, Eq. (21) per row.
pub(crate) fn joint_rows(
    rows: &mut Rows,
    joints: impl Iterator<Item = usize>,
    ev: &Evaluation,
) {
    rows.j.fill(0.0);
    rows.bias.fill(0.0);
    let (r, gains) = (rows.reference, rows.gains);
    for (row, i) in joints.enumerate() {
        rows.j[(row, i)] = 1.0;
        rows.error[row] = r.x[row] - ev.q[i];
        rows.command[row] = r.a[row]
            + gains.kd[row] * (r.v[row] - ev.qd[i])
            + gains.kp[row] * rows.error[row];
    }
}

/// Checks 0-based joint numbers against `n`.
pub(crate) fn joint_indices(
    n: usize,
    task: usize,
    joints: &[usize],
) -> Result<Vec<usize>, ControlError> {
    match joints.iter().find(|&&j| j >= n) {
        Some(&joint) => Err(ControlError::BadJoint { task, joint, n }),
        None => Ok(joints.to_vec()),
    }
}
