//! The Case I and Case II controllers of the benches (Section 7 of the paper, on the LWR),
//! shared by `benches/controller.rs` and `examples/profile_bounded.rs`.

use std::f64::consts::PI;

use nalgebra::DVector;
use nullspace::control::*;
use nullspace::model::RobotModel;

/// The engine's period: 1 ms in 4 substeps (the scenes' default).
pub const PERIOD: ControlPeriod = ControlPeriod {
    dt: 1e-3,
    substeps: 4,
};

/// The LWR of `robots/lwr4.urdf`, tip `tool`.
pub fn lwr() -> RobotModel {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/lwr4.urdf");
    RobotModel::from_urdf_file(path, "tool").expect("LWR URDF loads")
}

/// Case I's start pose.
pub fn q0() -> DVector<f64> {
    DVector::from_column_slice(&[
        PI / 2.0 - 0.4,
        0.0,
        0.4,
        -PI / 2.0,
        0.0,
        PI / 2.0,
        2.0 * PI / 3.0,
    ])
}

/// An active, unnamed task of `kind`.
pub fn task(kind: TaskKind) -> TaskConfig {
    TaskConfig {
        name: String::new(),
        kind,
        active: true,
    }
}

/// Case I: position, orientation, joint 3, Eq. (30) damped on task 3 with the posture
/// term, pseudo-inverse.
pub fn case1() -> ControllerConfig {
    ControllerConfig {
        tasks: vec![
            task(TaskKind::Position {
                frame: "tool".into(),
                offset: [0.0; 3],
                kp: Gain::Scalar(100.0),
                kd: Gain::Scalar(20.0),
            }),
            task(TaskKind::Orientation {
                frame: "tool".into(),
                kp: Gain::Scalar(100.0),
                kd: Gain::Scalar(20.0),
            }),
            task(TaskKind::Joints {
                joints: vec![2],
                kp: Gain::Scalar(81.0),
                kd: Gain::Scalar(18.0),
            }),
        ],
        controller: ControllerKind::Priority {
            inverse: InverseKind::Pseudo,
            singular: SingularTreatment::Damped {
                task: 2,
                epsilon: 0.01,
                lambda_max: 0.2,
                b: Gain::Scalar(2.0),
                k: 10.0,
                stiffness: Gain::Scalar(2.0),
                q_ds: Some(vec![PI / 4.0, -PI / 4.0, 0.0, PI / 2.0, 0.0, PI / 2.0, 0.0]),
            },
        },
        rank_tolerance: 1e-9,
        compensate_tau_msr: true,
        implicit_damping_dt: None,
        compensate_joint_losses: true,
    }
}

/// Case II: position and a null-space impedance, Eq. (32).
pub fn case2() -> ControllerConfig {
    ControllerConfig {
        tasks: vec![
            task(TaskKind::Position {
                frame: "tool".into(),
                offset: [0.0; 3],
                kp: Gain::Scalar(100.0),
                kd: Gain::Scalar(20.0),
            }),
            task(TaskKind::NullSpaceImpedance {
                variant: ImpedanceVariant::Eq32,
                md: DesiredInertia::Diagonal(Gain::Scalar(3.0)),
                bd: Gain::Scalar(8.0),
                kd: Gain::Scalar(4.0),
                pivot: None,
            }),
        ],
        controller: ControllerKind::Priority {
            inverse: InverseKind::Pseudo,
            singular: SingularTreatment::None,
        },
        rank_tolerance: 1e-9,
        compensate_tau_msr: true,
        implicit_damping_dt: None,
        compensate_joint_losses: true,
    }
}
