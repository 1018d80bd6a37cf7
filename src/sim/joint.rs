//! The engine side of a joint: how a joint kind of the model maps onto Rapier's multibody
//! joint — which axes it frees, which of the link's joint coordinates is `q`, and whether its
//! effort is a torque or a force. The one place the engine looks at a joint's kind (the
//! dynamics' joint logic is `model::Joint`'s).

use rapier3d_f64::prelude::{JointAxesMask, JointAxis};

use crate::model::JointKind;

/// How a joint's effort `τ` acts on its two links.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Effort {
    /// `+τ·axis` torque on the child link, `−τ·axis` on the parent (revolute).
    Torque,
    /// `+τ·axis` force on the child link, `−τ·axis` on the parent, at one point (prismatic).
    Force,
}

/// A model joint as Rapier's multibody sees it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct EngineJoint {
    /// The axes the joint locks (all but the joint's own, in its local frame whose x is the
    /// joint axis).
    pub mask: JointAxesMask,
    /// Index of `q` among the multibody link's six joint coordinates
    /// (`MultibodyJoint::coords`: three translations, then three rotations).
    pub coordinate: usize,
    /// How `τ` is applied.
    pub effort: Effort,
    /// The free axis, the one a position limit (hard stop) acts on.
    pub axis: JointAxis,
}

impl EngineJoint {
    /// The engine's view of a joint of `kind`.
    pub(crate) fn of(kind: JointKind) -> Self {
        match kind {
            JointKind::Revolute => Self {
                mask: JointAxesMask::LOCKED_REVOLUTE_AXES,
                coordinate: 3,
                effort: Effort::Torque,
                axis: JointAxis::AngX,
            },
            JointKind::Prismatic => Self {
                mask: JointAxesMask::LOCKED_PRISMATIC_AXES,
                coordinate: 0,
                effort: Effort::Force,
                axis: JointAxis::LinX,
            },
        }
    }
}
