//! The trace of a run: one row per control step with the columns of the CSV interface.

use nalgebra::{DVector, Isometry3, Vector3};

/// Status of one task at one step, as the controller reports it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TaskStatus {
    /// Norm of the task error `‖x_d − x‖` (m, rad, or mixed for a pose).
    pub err: f64,
    /// Smallest singular value of the projected Jacobian `J̄_k`.
    pub sigma: f64,
    /// Damping `λ` used for its inverse (0 away from singularities), Eq. (31).
    pub lambda: f64,
}

/// Everything one control step contributes to the trace (borrowed from the run loop).
#[derive(Clone, Copy, Debug)]
pub struct StepRecord<'a> {
    /// Simulated time (s).
    pub t: f64,
    /// Joint positions (n, rad).
    pub q: &'a DVector<f64>,
    /// Joint velocities (n, rad/s).
    pub qd: &'a DVector<f64>,
    /// Applied joint torques after clamping (n, N·m).
    pub tau: &'a DVector<f64>,
    /// True interaction torque (n, N·m), sign of Eq. (11).
    pub tau_ext: &'a DVector<f64>,
    /// What the controller used as `τ_msr` (n, N·m).
    pub tau_msr: &'a DVector<f64>,
    /// Actual tool position (m, base frame).
    pub ee: Vector3<f64>,
    /// Desired tool position (m).
    pub ee_d: Vector3<f64>,
    /// Unit-quaternion orientation error `(η, ε)` of the tool against its desired orientation.
    pub ori_eta: f64,
    /// Vector part `ε` of the orientation error.
    pub ori_eps: Vector3<f64>,
    /// One entry per task, in priority order.
    pub tasks: &'a [TaskStatus],
    /// Total contact force on the robot (N, base frame).
    pub contact_force: Vector3<f64>,
    /// Whether any contact is active.
    pub contact_active: bool,
    /// What the controller measured of `q`, `q̇` and the torque it commanded (a run with
    /// `[sensing]` or an observer); `None` otherwise.
    pub measured: Option<Measured<'a>>,
    /// Values of the trace's extra columns ([`Trace::with_extra`]; empty for none): the
    /// avoidance task's distances and activations when a scene has one.
    pub extra: &'a [f64],
    /// The controller's bounds, with `[controller.limits]` (else `None`).
    pub limits: Option<LimitStatus<'a>>,
}

/// The controller's bounds at one step: the `limits_active`, `limits_infeasible` and
/// `task{k}_scale` columns.
#[derive(Clone, Copy, Debug)]
pub struct LimitStatus<'a> {
    /// Joints held at a bound.
    pub active: usize,
    /// Whether the bounds could not all be met (the box rows were relaxed).
    pub infeasible: bool,
    /// Scale of each task's contribution (L; 1 = unscaled).
    pub scales: &'a [f64],
}

/// The joint state as the controller measured it (the sensors of `[sensing]`) and the torque
/// it commanded.
#[derive(Clone, Copy, Debug)]
pub struct Measured<'a> {
    /// Measured joint positions (n, rad).
    pub q: &'a DVector<f64>,
    /// Measured joint velocities (n, rad/s).
    pub qd: &'a DVector<f64>,
    /// The controller's torque `τ_k` (n, N·m), before the torque delay and the actuator's
    /// clamp (the `tau` columns are the applied torque): what the observer is given.
    pub tau_cmd: &'a DVector<f64>,
}

/// What happened, as a text log entry.
#[derive(Clone, Debug, PartialEq)]
pub enum EventKind {
    /// A contact began.
    ContactStart,
    /// The last contact ended.
    ContactEnd,
    /// Two of the robot's links began to touch in the engine (`[engine] self_collision`).
    SelfContactStart,
    /// The last link–link contact ended.
    SelfContactEnd,
    /// Task `k` (1-based) entered its singular region (`σ < ε`).
    SingularEnter(usize),
    /// Task `k` left its singular region.
    SingularLeave(usize),
    /// Joint torques were clamped to the effort limits on this step (joint numbers 1-based).
    Saturation(Vec<usize>),
    /// Joint `i` (1-based) arrived at a hard stop of the engine.
    StopHit(usize),
    /// Joint `i` (1-based) entered the controller's saturation (one of its bounds active).
    LimitEnter(usize),
    /// Joint `i` (1-based) left the controller's saturation.
    LimitLeave(usize),
    /// The controller's bounds could not all be met from this step on (the box rows were
    /// relaxed, by the widening in rad/s²).
    BoundsInfeasible,
    /// The run stopped early (divergence, interruption).
    Stopped,
    /// An obstacle's contact force or pressure rose above its limit (obstacle index).
    LimitExceeded(usize),
    /// What the model or the engine could not represent (at the start of the run).
    Warning,
    /// A change of the task stack started (`[[events]]`).
    TransitionStart,
    /// A change of the task stack ended.
    TransitionEnd,
    /// The task stack's order now (`stack: 1 tool, 2 elbow (0.40), …`): the recording shows
    /// it as its `stack` document.
    Stack,
    /// Speed and separation monitoring stopped the references, or resumed them
    /// (`[speed_separation]`).
    SpeedSeparation,
}

/// A timed event with its message.
#[derive(Clone, Debug, PartialEq)]
pub struct Event {
    /// Simulated time (s).
    pub t: f64,
    /// Kind.
    pub kind: EventKind,
    /// One line for the user.
    pub text: String,
}

/// A 3-D snapshot at the recording rate: body placements, obstacles, contacts.
#[derive(Clone, Debug, Default)]
pub struct Snapshot {
    /// Simulated time (s).
    pub t: f64,
    /// Placement of every body of the model (n + 1, index as in `RobotModel::bodies`).
    pub bodies: Vec<Isometry3<f64>>,
    /// Placement of every obstacle body, in the order of the scene's obstacles.
    pub obstacles: Vec<Isometry3<f64>>,
    /// Contact points on the robot and the force the robot receives there (N).
    pub contacts: Vec<(Vector3<f64>, Vector3<f64>)>,
    /// The link–obstacle pairs of an avoidance task (or `[recording] clearance`); empty
    /// for none.
    pub clearance: Vec<ClearanceSegment>,
}

/// One link–obstacle pair in a snapshot: its closest points, distance and activation.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ClearanceSegment {
    /// The link's closest point (world, m).
    pub link: Vector3<f64>,
    /// The obstacle's closest point (world, m).
    pub obstacle: Vector3<f64>,
    /// Signed distance (m).
    pub distance: f64,
    /// The avoidance task's activation of the pair (0 without a task).
    pub activation: f64,
}

/// The columnar trace of a run: `width()` values per step, names from [`Trace::columns`].
#[derive(Clone, Debug)]
pub struct Trace {
    n: usize,
    tasks: usize,
    /// Whether the rows hold `limits_active`, `task{k}_scale` after the standard columns.
    limits: bool,
    /// Whether the rows hold the measured `q_meas1..n, qd_meas1..n` and the commanded
    /// `tau_cmd1..n` (before the extra columns).
    measured: bool,
    /// Number of extra columns at the end of each row.
    extra: usize,
    columns: Vec<String>,
    values: Vec<f64>,
    /// Events in time order.
    pub events: Vec<Event>,
}

impl Trace {
    /// An empty trace for `n` joints and `tasks` tasks, room for `steps` rows.
    pub fn new(n: usize, tasks: usize, steps: usize) -> Self {
        Self::with_limits(n, tasks, steps, false)
    }

    /// [`Trace::new`], with (`limits`) the columns of the controller's bounds after the
    /// others: `limits_active`, `limits_infeasible` (0/1), `task1_scale..taskL_scale`.
    pub fn with_limits(n: usize, tasks: usize, steps: usize, limits: bool) -> Self {
        let mut columns = vec!["t".to_string()];
        for group in ["q", "qd", "tau", "tau_ext", "tau_msr"] {
            columns.extend((1..=n).map(|i| format!("{group}{i}")));
        }
        for c in ["ee_x", "ee_y", "ee_z", "ee_xd", "ee_yd", "ee_zd"] {
            columns.push(c.into());
        }
        columns.push("ori_eta".into());
        columns.extend((1..=3).map(|i| format!("ori_eps{i}")));
        for what in ["err", "sigma", "lambda"] {
            columns.extend((1..=tasks).map(|k| format!("task{k}_{what}")));
        }
        for c in ["contact_fx", "contact_fy", "contact_fz", "contact_active"] {
            columns.push(c.into());
        }
        if limits {
            columns.push("limits_active".into());
            columns.push("limits_infeasible".into());
            columns.extend((1..=tasks).map(|k| format!("task{k}_scale")));
        }
        let width = columns.len();
        Self {
            n,
            tasks,
            limits,
            measured: false,
            extra: 0,
            columns,
            values: Vec::with_capacity(width * steps),
            events: Vec::new(),
        }
    }

    /// This layout with the measured state and the commanded torque in each row: `q_meas1..n`,
    /// `qd_meas1..n`, `tau_cmd1..n` after the standard columns, before the extra ones (the
    /// columns of a run with `[sensing]` or an observer; room kept for as many rows).
    pub fn with_measured(mut self) -> Self {
        if self.measured {
            return self;
        }
        let rows = self.capacity();
        self.measured = true;
        let at = self.columns.len() - self.extra;
        let names: Vec<String> = ["q_meas", "qd_meas", "tau_cmd"]
            .iter()
            .flat_map(|group| (1..=self.n).map(move |i| format!("{group}{i}")))
            .collect();
        self.columns.splice(at..at, names);
        self.values.reserve_exact(rows * self.width());
        self
    }

    /// Whether the rows hold the measured state ([`Trace::with_measured`]).
    pub fn has_measured(&self) -> bool {
        self.measured
    }

    /// An empty trace of the same layout, with room for `steps` rows.
    pub fn empty_like(&self, steps: usize) -> Self {
        let t = Self::with_limits(self.n, self.tasks, steps, self.limits)
            .with_extra(self.extra_columns());
        match self.measured {
            true => t.with_measured(),
            false => t,
        }
    }

    /// This layout with the extra columns `extra` at the end of each row (room kept for as
    /// many rows; each step's [`StepRecord::extra`] fills them, NaN where it has fewer
    /// values).
    pub fn with_extra(mut self, extra: &[String]) -> Self {
        let rows = self.capacity();
        self.columns.extend(extra.iter().cloned());
        self.extra += extra.len();
        self.values.reserve_exact(rows * self.width());
        self
    }

    /// Names of the extra columns.
    pub fn extra_columns(&self) -> &[String] {
        &self.columns[self.columns.len() - self.extra..]
    }

    /// Column names, in CSV order.
    pub fn columns(&self) -> &[String] {
        &self.columns
    }

    /// Values per row.
    pub fn width(&self) -> usize {
        self.columns.len()
    }

    /// Number of joints.
    pub fn joints(&self) -> usize {
        self.n
    }

    /// Number of tasks.
    pub fn task_count(&self) -> usize {
        self.tasks
    }

    /// Number of rows (control steps) recorded.
    pub fn len(&self) -> usize {
        self.values.len() / self.width()
    }

    /// Whether no step was recorded.
    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    /// Row `i`.
    pub fn row(&self, i: usize) -> &[f64] {
        let w = self.width();
        &self.values[i * w..(i + 1) * w]
    }

    /// Index of a column by name.
    pub fn column_index(&self, name: &str) -> Option<usize> {
        self.columns.iter().position(|c| c == name)
    }

    /// Every value of one column, copied out.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let c = self.column_index(name)?;
        Some((0..self.len()).map(|i| self.row(i)[c]).collect())
    }

    /// Removes every row and event, keeping the capacity (a chunk reused while streaming).
    pub fn clear(&mut self) {
        self.values.clear();
        self.events.clear();
    }

    /// Room for this many rows in all (allocated once; `push` within it does not allocate).
    pub fn capacity(&self) -> usize {
        self.values.capacity() / self.width()
    }

    /// Appends one step.
    pub fn push(&mut self, s: &StepRecord<'_>) {
        let v = &mut self.values;
        v.push(s.t);
        for x in [s.q, s.qd, s.tau, s.tau_ext, s.tau_msr] {
            v.extend(x.iter().take(self.n));
        }
        v.extend(s.ee.iter());
        v.extend(s.ee_d.iter());
        v.push(s.ori_eta);
        v.extend(s.ori_eps.iter());
        for k in 0..self.tasks {
            v.push(s.tasks.get(k).map_or(f64::NAN, |t| t.err));
        }
        for k in 0..self.tasks {
            v.push(s.tasks.get(k).map_or(f64::NAN, |t| t.sigma));
        }
        for k in 0..self.tasks {
            v.push(s.tasks.get(k).map_or(f64::NAN, |t| t.lambda));
        }
        v.extend(s.contact_force.iter());
        v.push(if s.contact_active { 1.0 } else { 0.0 });
        if self.limits {
            let l = s.limits;
            v.push(l.map_or(f64::NAN, |l| l.active as f64));
            v.push(l.map_or(f64::NAN, |l| f64::from(u8::from(l.infeasible))));
            for k in 0..self.tasks {
                v.push(l.and_then(|l| l.scales.get(k).copied()).unwrap_or(f64::NAN));
            }
        }
        if self.measured {
            match s.measured {
                Some(m) => {
                    v.extend(m.q.iter().take(self.n));
                    v.extend(m.qd.iter().take(self.n));
                    v.extend(m.tau_cmd.iter().take(self.n));
                }
                None => v.extend(std::iter::repeat_n(f64::NAN, 3 * self.n)),
            }
        }
        v.extend((0..self.extra).map(|i| s.extra.get(i).copied().unwrap_or(f64::NAN)));
    }
}
