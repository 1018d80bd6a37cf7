//! The gains `K_P`, `K_D` of Eq. (21) of a PD task and its command
//! `ẍ_c = ẍ_d + K_D (ẋ_d − ẋ) + K_P e`.

use nalgebra::DVector;

use crate::control::config::gain_diagonal;
use crate::control::reference::ReferenceBuffers;
use crate::control::{ControlError, Gain};
use crate::gain::GainSign;

/// The gains `K_P`, `K_D` of Eq. (21) on `m` rows (m each), checked non-negative.
#[derive(Clone, Debug)]
pub(crate) struct PdGains {
    /// `K_P` (m).
    pub kp: DVector<f64>,
    /// `K_D` (m).
    pub kd: DVector<f64>,
}

impl PdGains {
    /// No gains (a kind without Eq. 21).
    pub fn none() -> Self {
        Self {
            kp: DVector::zeros(0),
            kd: DVector::zeros(0),
        }
    }

    /// `kp`, `kd` of task `index` as `m` diagonal entries; errors name `tasks[index].kp`/`.kd`.
    pub fn new(kp: &Gain, kd: &Gain, m: usize, index: usize) -> Result<Self, ControlError> {
        let field = |name: &str| format!("tasks[{index}].{name}");
        Ok(Self {
            kp: gain_diagonal(kp, m, &field("kp"), GainSign::NonNegative)?,
            kd: gain_diagonal(kd, m, &field("kd"), GainSign::NonNegative)?,
        })
    }

    /// `ẍ_c = ẍ_d + K_D (ẋ_d − ẋ) + K_P e`, Eq. (21), into `command` for the rows of
    /// `xdot` (`r` the reference, `error` = `e`).
    pub fn command(
        &self,
        r: &ReferenceBuffers,
        (error, command): (&DVector<f64>, &mut DVector<f64>),
        xdot: &[f64],
    ) {
        for (i, &v) in xdot.iter().enumerate() {
            command[i] = r.a[i] + self.kd[i] * (r.v[i] - v) + self.kp[i] * error[i];
        }
    }
}
