//! The true interaction of a step: `τ_ext` and the total contact force on the robot, read
//! from the engine by the scene's contact model.

use nalgebra::{DVector, Vector3};

use super::schema::{ContactModel, MsrSource};
use crate::estimation::{MomentumObserver, ObserverError};
use crate::model::RobotModel;
use crate::sensing::Sensors;
use crate::sim::SimWorld;

/// Where `τ_msr` comes from in a step: the scene's source, the sensors of `[sensing]` (with
/// the true state's kinematics), the observer (with whether to update it: not at the first
/// step).
pub(super) type MsrInput<'a> = (
    MsrSource,
    &'a mut Option<(Sensors, crate::dynamics::Data)>,
    Option<(&'a mut MomentumObserver, bool)>,
);

/// `τ_msr` of step `k` into `torques`: zero, the true `τ_ext` of step `k−1` (ideal sensor,
/// through the joint-torque sensor of `[sensing]` when there is one), or the observer's
/// residual after its update with the torque commanded at step `k−1` (the controller's
/// `τ_{k−1}`, before the torque delay and the actuator's clamp: what a real observer knows)
/// at the measured `q_k, q̇_k` (`q`, `qd`: the true state).
pub(super) fn measure_tau_msr(
    (source, sensing, observer): MsrInput<'_>,
    torques: &mut Torques,
    (model, q, qd): (&RobotModel, &DVector<f64>, &DVector<f64>),
    dt: f64,
) -> Result<(), ObserverError> {
    match source {
        MsrSource::None => torques.tau_msr.fill(0.0),
        MsrSource::Ideal => match sensing.as_mut() {
            Some((sensors, _)) => {
                sensors.measure_tau(&torques.tau_ext_prev);
                torques.tau_msr.copy_from(sensors.tau_msr());
            }
            None => torques.tau_msr.copy_from(&torques.tau_ext_prev),
        },
        MsrSource::Observer => {
            if let Some((obs, update)) = observer {
                if update {
                    let (q, qd) = super::setup::measured(sensing, q, qd);
                    obs.update(model, q, qd, &torques.tau_prev, dt)?;
                }
                torques.tau_msr.copy_from(obs.residual());
            }
        }
    }
    Ok(())
}

/// The contact of one step: the total force on the robot (N, world) and whether any acts.
pub(super) struct Contact {
    pub(super) force: Vector3<f64>,
    pub(super) active: bool,
}

/// The joint torques a step reads and writes besides the controller's (n each).
pub(super) struct Torques {
    /// The true interaction torque of the last step.
    pub(super) tau_ext: DVector<f64>,
    /// `τ_ext` kept for the ideal sensor of the next step.
    pub(super) tau_ext_prev: DVector<f64>,
    /// What the controller is given as `τ_msr` this step.
    pub(super) tau_msr: DVector<f64>,
    /// The torque the controller commanded at the last step (before the torque delay and
    /// the clamp), for the observer: a delay or a saturation appears to it as external
    /// torque, as on a real robot.
    pub(super) tau_prev: DVector<f64>,
}

impl Torques {
    /// All zero, for `n` joints.
    pub(super) fn zeros(n: usize) -> Self {
        Self {
            tau_ext: DVector::zeros(n),
            tau_ext_prev: DVector::zeros(n),
            tau_msr: DVector::zeros(n),
            tau_prev: DVector::zeros(n),
        }
    }
}

/// The true interaction of the step just taken under `model`: `τ_ext` (kept in
/// `tau_ext_prev` for the ideal sensor of the next step, with the controller's `commanded`
/// torque of the step in `tau_prev` for the observer); returns the contact force.
pub(super) fn true_interaction(
    sim: &mut SimWorld,
    model: ContactModel,
    torques: &mut Torques,
    commanded: &DVector<f64>,
) -> Contact {
    let tau_ext = &mut torques.tau_ext;
    let contact = match model {
        ContactModel::Ideal => {
            let _ = sim.ideal_joint_torque(tau_ext);
            let f = sim.ideal_contact().map_or(Vector3::zeros(), |c| c.force);
            Contact {
                force: f,
                active: f.norm() > 0.0,
            }
        }
        ContactModel::Engine => {
            let _ = sim.contact_joint_torque(tau_ext);
            Contact {
                force: sim.total_contact_force(),
                active: !sim.contacts().is_empty(),
            }
        }
        ContactModel::None => {
            tau_ext.fill(0.0);
            Contact {
                force: Vector3::zeros(),
                active: false,
            }
        }
    };
    torques.tau_ext_prev.copy_from(&torques.tau_ext);
    torques.tau_prev.copy_from(commanded);
    contact
}
