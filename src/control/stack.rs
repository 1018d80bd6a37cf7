//! The stack at run time: which tasks are active, in which order, and the transition under
//! way (issue 31). Tasks are inserted, removed, swapped, moved and re-tuned while the robot
//! runs; each change takes a duration `T` (0 = at once).
//!
//! **Method: intermediate desired values** (Lee, Mansard, Park, IEEE T-RO 28(1), 2012), on
//! the acceleration level. During a transition two orders are at hand: `A` (the order before
//! an insertion, swap or move; the order after a removal) and `B` (the other one). The
//! hierarchy runs on `A` once, giving `q̈_A`, then on `B` with the desired acceleration of
//! every *rising* task (one that in `B` is above a task it was below in `A`: the inserted or
//! removed task, the one moved up or the ones a task moved down passes, a swap's lower task
//! and those between) replaced by
//!
//! `ẍ_k^int = w ẍ_kc + (1 − w) (J_k q̈_A + J̇_k q̇)`, `w = S(t/T)` (quintic smoothstep;
//! `1 − S` for a removal).
//!
//! At `w = 0` every rising task asks for exactly what it gets in `A`, which `A`'s solution
//! achieves together with the tasks above; so (for exact levels) `B` returns `q̈_A` itself,
//! and at `w = 1` the strict hierarchy of `B`. In between the output is continuous in `w`
//! and every level of `B` is still strict: the tasks above the first changed level keep
//! their accelerations throughout, and no task is ever blended with the one it trades
//! places with. An avoidance task inserted or removed fades its rows' activations by `w`
//! instead (its level is a weighted least squares, which the argument does not cover).
//! Gains change by `K(t) = (1 − S) K_0 + S K_1`, the strict hierarchy throughout.
//! Outside transitions the resolution is the strict hierarchy of the current order.

use nalgebra::DVector;

/// How a transition blends the two orders.
///
/// ```
/// use nullspace::control::TransitionMethod;
/// assert_eq!(TransitionMethod::default(), TransitionMethod::IntermediateValues);
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum TransitionMethod {
    /// The strict hierarchy of the new order with the rising tasks' intermediate desired
    /// accelerations (Lee, Mansard, Park 2012; the module doc): every level stays strict.
    #[default]
    IntermediateValues,
    /// The two orders' outputs blended, `q̈ = (1 − w) q̈_A + w q̈_B` (equivalently their
    /// torques, `τ = M q̈ + h`): no level of either order is strict while it lasts. For
    /// comparison.
    Blend,
}

/// What a transition does.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Change {
    /// Task inserted: `A` = the order without it, `B` = with it (it fades in).
    Insert(usize),
    /// Task removed: `A` = the order without it, `B` = with it (it fades out).
    Remove(usize),
    /// Tasks reordered (swap, move): `A` = the old order, `B` = the new one.
    Reorder,
}

/// A transition under way.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Transition {
    /// What it does.
    pub change: Change,
    /// Time since it started (s).
    pub elapsed: f64,
    /// Its duration `T` (s, > 0).
    pub duration: f64,
}

/// A transition is over when its clock is within this share of its duration of the end (the
/// clock adds the period each step, which does not sum to the duration exactly).
pub(crate) const END_TOLERANCE: f64 = 1e-9;

impl Transition {
    /// Whether it has run its duration.
    pub fn is_over(&self) -> bool {
        self.elapsed + END_TOLERANCE * self.duration >= self.duration
    }

    /// `S(t/T)`, the quintic smoothstep `x³(10 − 15x + 6x²)` (C², flat at both ends).
    pub fn progress(&self) -> f64 {
        smoothstep(self.elapsed / self.duration)
    }

    /// The weight `w` of a rising task's own command: `S` (1 − `S` for a removal).
    pub fn weight(&self) -> f64 {
        match self.change {
            Change::Remove(_) => 1.0 - self.progress(),
            _ => self.progress(),
        }
    }
}

/// `x³(10 − 15x + 6x²)` on `[0, 1]`, clamped outside.
pub(crate) fn smoothstep(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    x * x * x * (10.0 + x * (-15.0 + 6.0 * x))
}

/// A gain change under way on one task: from `from` to the task's target over `duration`.
#[derive(Clone, Debug)]
pub(crate) struct GainChange {
    /// `K_P`, `K_D` at the start (m each).
    pub from_kp: DVector<f64>,
    /// `K_D` at the start (m).
    pub from_kd: DVector<f64>,
    /// `K_P` at the end (m).
    pub to_kp: DVector<f64>,
    /// `K_D` at the end (m).
    pub to_kd: DVector<f64>,
    /// Time since it started and its duration (s); `None`: no change under way.
    pub timing: Option<(f64, f64)>,
}

impl GainChange {
    /// Buffers for `m` rows, no change under way.
    pub fn new(m: usize) -> Self {
        Self {
            from_kp: DVector::zeros(m),
            from_kd: DVector::zeros(m),
            to_kp: DVector::zeros(m),
            to_kd: DVector::zeros(m),
            timing: None,
        }
    }
}

/// The run-time state of the stack (L tasks, n joints), allocated once with room for every
/// task: each change rearranges these buffers and allocates nothing.
#[derive(Clone, Debug)]
pub(crate) struct Stack {
    /// The active tasks by level (0 = highest); during a transition, the order `B`.
    pub order: Vec<usize>,
    /// The order `A` during a transition (capacity L).
    pub before: Vec<usize>,
    /// Per task (L): its activation, 1 active, 0 inactive, `S` or `1 − S` while it is
    /// inserted or removed.
    pub activation: Vec<f64>,
    /// Per task (L): whether it rises in the transition under way (see the module doc).
    pub rising: Vec<bool>,
    /// The transition of the order under way, if any.
    pub transition: Option<Transition>,
    /// Per task (L): its gain change.
    pub gains: Vec<GainChange>,
    /// `q̈_A` (n), the hierarchy's output on the order `A`.
    pub qdd_a: DVector<f64>,
    /// Scratch for placement checks (L).
    pub shapes: Vec<super::task::Shape>,
    /// How transitions blend the two orders.
    pub method: TransitionMethod,
}

impl Stack {
    /// Every task with `rows[k]` rows, active as `active[k]` says, in the configured order.
    pub fn new(active: &[bool], rows: &[usize], n: usize) -> Self {
        let l = active.len();
        let mut order = Vec::with_capacity(l);
        order.extend((0..l).filter(|&k| active[k]));
        Self {
            order,
            before: Vec::with_capacity(l),
            activation: active.iter().map(|&a| f64::from(u8::from(a))).collect(),
            rising: vec![false; l],
            transition: None,
            gains: rows.iter().map(|&m| GainChange::new(m)).collect(),
            qdd_a: DVector::zeros(n),
            shapes: Vec::with_capacity(l),
            method: TransitionMethod::default(),
        }
    }

    /// The level of `task` in the current order, if active.
    pub fn level(&self, task: usize) -> Option<usize> {
        self.order.iter().position(|&k| k == task)
    }
}

/// A task's place in the order a resolution runs: which task, whether it is first (nothing
/// above: `N_0 = I`) or last (nothing reads its projector), and whether the posture term of
/// Eq. (30) acts above it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Level {
    /// The task (its index in the configuration).
    pub task: usize,
    /// The highest level.
    pub first: bool,
    /// The lowest level.
    pub last: bool,
    /// The posture term of Eq. (30) acts on a task above (its acceleration is not in the
    /// range of the higher `J̄ᵀ`, so `N_{k−1}` does not remove it: Eq. 14 needed).
    pub posture_above: bool,
}
