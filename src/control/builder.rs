//! Builders for the configurations users write by hand:
//! `TaskConfig::position("tool").kp(100.0).kd(20.0)`,
//! `ControllerConfig::pseudo_inverse(tasks).singular(SingularTreatment::dls(2, 0.01, 0.2))`.

use super::config::{
    ControllerConfig, ControllerKind, DesiredInertia, Gain, ImpedanceVariant, SingularTreatment,
    TaskConfig, TaskKind,
};
use super::inverse::InverseKind;

impl TaskConfig {
    fn of(kind: TaskKind) -> Self {
        Self {
            name: String::new(),
            kind,
            active: true,
        }
    }

    /// Position of `frame`'s origin (m = 3), zero gains until [`kp`](Self::kp)/[`kd`](Self::kd).
    ///
    /// ```
    /// use nullspace::control::{Gain, TaskConfig, TaskKind};
    ///
    /// let t = TaskConfig::position("tool").kp(100.0).kd(20.0).name("tool position");
    /// assert!(matches!(t.kind, TaskKind::Position { kp: Gain::Scalar(k), .. } if k == 100.0));
    /// ```
    pub fn position(frame: &str) -> Self {
        Self::of(TaskKind::Position {
            frame: frame.into(),
            offset: [0.0; 3],
            kp: Gain::Scalar(0.0),
            kd: Gain::Scalar(0.0),
        })
    }

    /// Orientation of `frame` (m = 3).
    pub fn orientation(frame: &str) -> Self {
        Self::of(TaskKind::Orientation {
            frame: frame.into(),
            kp: Gain::Scalar(0.0),
            kd: Gain::Scalar(0.0),
        })
    }

    /// Position and orientation of `frame` (m = 6).
    pub fn pose(frame: &str) -> Self {
        Self::of(TaskKind::Pose {
            frame: frame.into(),
            offset: [0.0; 3],
            kp: Gain::Scalar(0.0),
            kd: Gain::Scalar(0.0),
        })
    }

    /// The joints `joints` (0-based), m = their number.
    pub fn joints(joints: &[usize]) -> Self {
        Self::of(TaskKind::Joints {
            joints: joints.to_vec(),
            kp: Gain::Scalar(0.0),
            kd: Gain::Scalar(0.0),
        })
    }

    /// The whole configuration `x = q` (m = n).
    pub fn configuration() -> Self {
        Self::of(TaskKind::Configuration {
            kp: Gain::Scalar(0.0),
            kd: Gain::Scalar(0.0),
        })
    }

    /// The null-space velocity task of Eq. (23) with gain `K`, last in the stack.
    pub fn null_space_velocity(k: impl Into<Gain>) -> Self {
        Self::of(TaskKind::NullSpaceVelocity { k: k.into() })
    }

    /// A null-space impedance (Eq. 32, 36, 39, 41) with damping `B_d` and stiffness `K_d`,
    /// `M_d = M` until [`md`](Self::md); last in the stack.
    pub fn null_space_impedance(
        variant: ImpedanceVariant,
        bd: impl Into<Gain>,
        kd: impl Into<Gain>,
    ) -> Self {
        Self::of(TaskKind::NullSpaceImpedance {
            variant,
            md: DesiredInertia::Model,
            bd: bd.into(),
            kd: kd.into(),
            pivot: None,
        })
    }

    /// Collision avoidance against `obstacles` for every link with a collision shape:
    /// inactive beyond `activation` (m), keeping `safety` (m), with `k_P = kp`, `k_D = kd`.
    ///
    /// ```
    /// use nullspace::control::{TaskConfig, TaskKind};
    ///
    /// let t = TaskConfig::avoidance(&["forearm"], 0.15, 0.05, 100.0, 20.0).links(&["link_4"]);
    /// assert!(matches!(t.kind, TaskKind::Avoidance { ref links, .. } if links == &["link_4"]));
    /// ```
    pub fn avoidance(obstacles: &[&str], activation: f64, safety: f64, kp: f64, kd: f64) -> Self {
        Self::of(TaskKind::Avoidance {
            links: Vec::new(),
            obstacles: obstacles.iter().map(|s| s.to_string()).collect(),
            self_collision: false,
            pairs: Vec::new(),
            activation,
            safety,
            kp,
            kd,
            damping: None,
        })
    }

    /// The links of an avoidance task (URDF link names).
    pub fn links(mut self, names: &[&str]) -> Self {
        if let TaskKind::Avoidance { links, .. } = &mut self.kind {
            *links = names.iter().map(|s| s.to_string()).collect();
        }
        self
    }

    /// Self-collision avoidance of an avoidance task: every pair of non-adjacent links whose
    /// colliders can meet (`pairs` empty), or these link pairs only.
    ///
    /// ```
    /// use nullspace::control::{TaskConfig, TaskKind};
    ///
    /// let t = TaskConfig::avoidance(&[], 0.1, 0.04, 100.0, 20.0).self_collision(&[("link_2", "link_5")]);
    /// assert!(matches!(t.kind, TaskKind::Avoidance { ref pairs, .. } if pairs[0] == ["link_2", "link_5"]));
    /// ```
    pub fn self_collision(mut self, names: &[(&str, &str)]) -> Self {
        if let TaskKind::Avoidance {
            self_collision,
            pairs,
            ..
        } = &mut self.kind
        {
            *self_collision = names.is_empty();
            *pairs = names
                .iter()
                .map(|(a, b)| [a.to_string(), b.to_string()])
                .collect();
        }
        self
    }

    /// Not in the stack at the start: the controller reserves its buffers, and
    /// [`Controller::insert`](super::Controller::insert) brings it in later.
    pub fn inactive(mut self) -> Self {
        self.active = false;
        self
    }

    /// The name shown in reports (and that scene events use).
    pub fn name(mut self, name: &str) -> Self {
        self.name = name.into();
        self
    }

    /// `K_P` of Eq. (21) of a PD task (no effect on null-space tasks, whose gains are
    /// arguments of their constructors).
    pub fn kp(mut self, gain: impl Into<Gain>) -> Self {
        if let Some((kp, _)) = self.pd_gains() {
            *kp = gain.into();
        }
        self
    }

    /// `K_D` of Eq. (21) of a PD task (no effect on null-space tasks).
    pub fn kd(mut self, gain: impl Into<Gain>) -> Self {
        if let Some((_, kd)) = self.pd_gains() {
            *kd = gain.into();
        }
        self
    }

    /// The point's offset in the frame's axes (m), for position and pose tasks.
    pub fn offset(mut self, offset: [f64; 3]) -> Self {
        if let TaskKind::Position { offset: o, .. } | TaskKind::Pose { offset: o, .. } =
            &mut self.kind
        {
            *o = offset;
        }
        self
    }

    /// A constant diagonal `M_d` for a null-space impedance of Eq. (32) or (36).
    pub fn md(mut self, md: impl Into<Gain>) -> Self {
        if let TaskKind::NullSpaceImpedance { md: m, .. } = &mut self.kind {
            *m = DesiredInertia::Diagonal(md.into());
        }
        self
    }

    fn pd_gains(&mut self) -> Option<(&mut Gain, &mut Gain)> {
        match &mut self.kind {
            TaskKind::Position { kp, kd, .. }
            | TaskKind::Orientation { kp, kd, .. }
            | TaskKind::Pose { kp, kd, .. }
            | TaskKind::Joints { kp, kd, .. }
            | TaskKind::Configuration { kp, kd } => Some((kp, kd)),
            TaskKind::NullSpaceVelocity { .. }
            | TaskKind::NullSpaceImpedance { .. }
            | TaskKind::Avoidance { .. } => None,
        }
    }
}

impl ControllerConfig {
    /// Acceleration-level priorities (Eq. 14–17) with inverse `inverse`, no singular
    /// treatment, rank tolerance 1e-9, `τ_msr` added (Eq. 18), explicit damping, the joints'
    /// losses compensated.
    pub fn priority(inverse: InverseKind, tasks: Vec<TaskConfig>) -> Self {
        Self {
            tasks,
            controller: ControllerKind::Priority {
                inverse,
                singular: SingularTreatment::None,
            },
            rank_tolerance: 1e-9,
            compensate_tau_msr: true,
            implicit_damping_dt: None,
            compensate_joint_losses: true,
        }
    }

    /// [`priority`](Self::priority) with the Moore–Penrose inverse `†`.
    ///
    /// ```
    /// use nullspace::control::{ControllerConfig, SingularTreatment, TaskConfig};
    ///
    /// let config = ControllerConfig::pseudo_inverse(vec![
    ///     TaskConfig::position("tool").kp(100.0).kd(20.0),
    ///     TaskConfig::orientation("tool").kp(100.0).kd(20.0),
    ///     TaskConfig::joints(&[2]).kp(81.0).kd(18.0),
    /// ])
    /// .singular(SingularTreatment::dls(2, 0.01, 0.2));
    /// assert_eq!(config.tasks.len(), 3);
    /// ```
    pub fn pseudo_inverse(tasks: Vec<TaskConfig>) -> Self {
        Self::priority(InverseKind::Pseudo, tasks)
    }

    /// [`priority`](Self::priority) with the dynamically consistent inverse `#` (Eq. 52).
    pub fn dynamically_consistent(tasks: Vec<TaskConfig>) -> Self {
        Self::priority(InverseKind::DynamicallyConsistent, tasks)
    }

    /// The torque-level hierarchy of Eq. (47).
    pub fn torque_level(tasks: Vec<TaskConfig>) -> Self {
        Self {
            controller: ControllerKind::TorqueLevel,
            ..Self::pseudo_inverse(tasks)
        }
    }

    /// The singular treatment (Eq. 30–31) of an acceleration-level controller (no effect on
    /// the torque level).
    pub fn singular(mut self, treatment: SingularTreatment) -> Self {
        if let ControllerKind::Priority { singular, .. } = &mut self.controller {
            *singular = treatment;
        }
        self
    }

    /// Singular values at or below `tol` count as zero.
    pub fn rank_tolerance(mut self, tol: f64) -> Self {
        self.rank_tolerance = tol;
        self
    }

    /// Eq. (18) (`true`: `τ` adds `τ_msr`) or Eq. (35) (`false`).
    pub fn compensate_tau_msr(mut self, on: bool) -> Self {
        self.compensate_tau_msr = on;
        self
    }

    /// Whether `τ` adds the compensation of the joints' URDF damping and friction (default
    /// true; see [`ControllerConfig::compensate_joint_losses`]).
    pub fn compensate_joint_losses(mut self, on: bool) -> Self {
        self.compensate_joint_losses = on;
        self
    }

    /// Implicit null-space damping at control period `dt`.
    pub fn implicit_damping(mut self, dt: f64) -> Self {
        self.implicit_damping_dt = Some(dt);
        self
    }
}

impl SingularTreatment {
    /// Eq. (30) without its last term: DLS with `λ` of Eq. (31) for `task` (0-based).
    pub fn dls(task: usize, epsilon: f64, lambda_max: f64) -> Self {
        SingularTreatment::Dls {
            task,
            epsilon,
            lambda_max,
        }
    }

    /// Eq. (30) in full with damping `B` and gain `k` (`K = 0`: damping only).
    pub fn damped(task: usize, epsilon: f64, lambda_max: f64, b: impl Into<Gain>, k: f64) -> Self {
        SingularTreatment::Damped {
            task,
            epsilon,
            lambda_max,
            b: b.into(),
            k,
            stiffness: Gain::Scalar(0.0),
            q_ds: None,
        }
    }
}
