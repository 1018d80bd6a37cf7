//! Changing the stack while the robot moves (`stack.rs` has the method): insert, remove,
//! swap, move a task and change its gains, each over a duration `T` (0 = at once). Tasks
//! and levels count from 0 (level 0 = the highest priority); a task must be configured when
//! the controller is built (inactive with [`TaskConfig::inactive`](super::TaskConfig::inactive)),
//! so no change allocates.

use super::controller::Controller;
use super::stack::{Change, Transition};
use super::task::{Placement, Shape};
use super::{ControlError, Gain};
use crate::gain::GainSign;

impl Controller {
    /// Inserts inactive task `task` at `level` of the active order (0 = highest; the tasks
    /// from `level` down move one level lower), fading in over `duration` seconds.
    ///
    /// ```
    /// use nalgebra::{DVector, Vector3};
    /// use nullspace::control::*;
    /// use nullspace::model::RobotModel;
    ///
    /// let urdf = concat!(env!("CARGO_MANIFEST_DIR"), "/robots/lwr4.urdf");
    /// let model = RobotModel::from_urdf_file(urdf, "tool")?;
    /// let config = ControllerConfig::pseudo_inverse(vec![
    ///     TaskConfig::position("tool").kp(100.0).kd(20.0),
    ///     TaskConfig::joints(&[2]).kp(81.0).kd(18.0).inactive(),
    ///     TaskConfig::configuration().kp(10.0).kd(5.0),
    /// ]);
    /// let period = ControlPeriod { dt: 1e-3, substeps: 1 };
    /// let mut c = Controller::with_period(&model, config, period)?;
    /// assert_eq!(c.order(), &[0, 2]);
    /// c.insert(1, 1, 0.5)?; // the joint task between the tool and the posture, over 0.5 s
    /// assert_eq!(c.order(), &[0, 1, 2]);
    /// assert_eq!(c.activation(1), 0.0);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn insert(&mut self, task: usize, level: usize, duration: f64) -> Result<(), ControlError> {
        self.can_change(task, duration)?;
        if self.stack.level(task).is_some() {
            return Err(change_error(task, "is already active"));
        }
        if level > self.stack.order.len() {
            return Err(level_error(level, self.stack.order.len() + 1));
        }
        self.stack.before.clone_from(&self.stack.order);
        self.stack.order.insert(level, task);
        self.check_order()?;
        if duration == 0.0 {
            self.stack.activation[task] = 1.0;
            return Ok(());
        }
        self.stack.rising[task] = true;
        self.start(Change::Insert(task), duration);
        Ok(())
    }

    /// Removes active task `task`, fading out over `duration` seconds; it stays configured
    /// (inactive) and can be inserted again.
    pub fn remove(&mut self, task: usize, duration: f64) -> Result<(), ControlError> {
        self.can_change(task, duration)?;
        let Some(level) = self.stack.level(task) else {
            return Err(change_error(task, "is not active"));
        };
        self.stack.before.clone_from(&self.stack.order);
        self.stack.before.remove(level);
        std::mem::swap(&mut self.stack.order, &mut self.stack.before);
        let checked = self.check_order();
        std::mem::swap(&mut self.stack.order, &mut self.stack.before);
        checked?;
        if duration == 0.0 {
            self.stack.order.clone_from(&self.stack.before);
            self.stack.activation[task] = 0.0;
            return Ok(());
        }
        self.stack.rising[task] = true;
        self.start(Change::Remove(task), duration);
        Ok(())
    }

    /// Exchanges the levels of active tasks `a` and `b` over `duration` seconds.
    pub fn swap(&mut self, a: usize, b: usize, duration: f64) -> Result<(), ControlError> {
        self.can_change(a, duration)?;
        self.can_change(b, duration)?;
        let (Some(la), Some(lb)) = (self.stack.level(a), self.stack.level(b)) else {
            return Err(change_error(a, "and the other task must both be active"));
        };
        if la == lb {
            return Err(change_error(a, "cannot be swapped with itself"));
        }
        let (high, low) = (la.min(lb), la.max(lb));
        self.stack.before.clone_from(&self.stack.order);
        self.stack.order.swap(high, low);
        // The lower task now leads, and the tasks between rise above the higher one.
        self.reorder(high..low, duration)
    }

    /// Moves active task `task` to `level` of the active order over `duration` seconds (the
    /// tasks between shift by one level).
    pub fn move_to(
        &mut self,
        task: usize,
        level: usize,
        duration: f64,
    ) -> Result<(), ControlError> {
        self.can_change(task, duration)?;
        let Some(from) = self.stack.level(task) else {
            return Err(change_error(task, "is not active"));
        };
        if level >= self.stack.order.len() {
            return Err(level_error(level, self.stack.order.len()));
        }
        self.stack.before.clone_from(&self.stack.order);
        self.stack.order.remove(from);
        self.stack.order.insert(level, task);
        // Moved up: the task rises; moved down: the tasks it passes rise above it.
        let rising = if level < from {
            level..level + 1
        } else {
            from..level
        };
        self.reorder(rising, duration)
    }

    /// Changes the gains `K_P`, `K_D` of PD task `task` (Eq. 21; a number or one per row)
    /// over `duration` seconds, `K(t) = (1 − S) K_0 + S K_1` with the quintic smoothstep `S`.
    pub fn set_gains(
        &mut self,
        task: usize,
        kp: &Gain,
        kd: &Gain,
        duration: f64,
    ) -> Result<(), ControlError> {
        check_duration(duration, self.model.period.is_some())?;
        let td = self
            .data
            .tasks
            .get_mut(task)
            .ok_or(ControlError::NoSuchTask(task))?;
        if self.model.tasks[task].spec.gains().is_none() {
            return Err(change_error(task, "has no gains K_P, K_D (not a PD task)"));
        }
        let change = &mut self.stack.gains[task];
        fill_gain(kp, &mut change.to_kp, task, "kp")?;
        fill_gain(kd, &mut change.to_kd, task, "kd")?;
        if duration == 0.0 {
            td.gains.kp.copy_from(&change.to_kp);
            td.gains.kd.copy_from(&change.to_kd);
            change.timing = None;
        } else {
            change.from_kp.copy_from(&td.gains.kp);
            change.from_kd.copy_from(&td.gains.kd);
            change.timing = Some((0.0, duration));
        }
        Ok(())
    }

    /// The active tasks by level (0 = highest); during a transition, the order it goes to
    /// (a task being removed is still listed until it has faded out).
    pub fn order(&self) -> &[usize] {
        &self.stack.order
    }

    /// The level of task `task` (0 = highest), or `None` if it is inactive.
    pub fn level(&self, task: usize) -> Option<usize> {
        self.stack.level(task)
    }

    /// The activation of task `task`: 1 active, 0 inactive, between while it is inserted
    /// or removed (0 for a task that does not exist).
    pub fn activation(&self, task: usize) -> f64 {
        self.stack.activation.get(task).copied().unwrap_or(0.0)
    }

    /// How the next transitions blend the two orders (default: intermediate desired values;
    /// [`TransitionMethod::Blend`] for comparison).
    pub fn set_transition_method(&mut self, method: super::TransitionMethod) {
        self.stack.method = method;
    }

    /// Whether a transition of the order is under way.
    pub fn in_transition(&self) -> bool {
        self.stack.transition.is_some()
    }

    /// Starts a reorder with `rising` the levels of `B` whose tasks rise.
    fn reorder(
        &mut self,
        rising: std::ops::Range<usize>,
        duration: f64,
    ) -> Result<(), ControlError> {
        if let Err(e) = self.check_order() {
            self.stack.order.clone_from(&self.stack.before);
            return Err(e);
        }
        if duration == 0.0 {
            return Ok(());
        }
        for l in rising {
            let k = self.stack.order[l];
            self.stack.rising[k] = true;
        }
        self.start(Change::Reorder, duration);
        Ok(())
    }

    fn start(&mut self, change: Change, duration: f64) {
        self.stack.transition = Some(Transition {
            change,
            elapsed: 0.0,
            duration,
        });
        if let Change::Insert(k) | Change::Remove(k) = change {
            self.stack.activation[k] = self.stack.transition.map_or(0.0, |t| t.weight());
        }
    }

    /// A change of `task` may start: it exists, the stack takes transitions, none is under
    /// way, the duration is valid.
    fn can_change(&mut self, task: usize, duration: f64) -> Result<(), ControlError> {
        // A transition that has run its duration ends before the next one starts.
        super::transition_step::update_order(&mut self.stack);
        if task >= self.model.tasks.len() {
            return Err(ControlError::NoSuchTask(task));
        }
        check_duration(duration, self.model.period.is_some())?;
        if let Some(k) = self
            .model
            .tasks
            .iter()
            .position(|t| !takes_transitions(t.shape()))
        {
            return Err(ControlError::Unsupported(format!(
                "{}: a stack with Eq. (23) or (41) cannot change while it runs",
                super::error::task_label(k)
            )));
        }
        match self.stack.transition {
            Some(t) => Err(ControlError::Unsupported(format!(
                "a transition of the stack is under way ({:.3} s of {:.3} s)",
                t.elapsed, t.duration
            ))),
            None => Ok(()),
        }
    }

    /// Every active task accepts its place in the new order; else the order is restored.
    fn check_order(&mut self) -> Result<(), ControlError> {
        let stack = &mut self.stack;
        stack.shapes.clear();
        stack
            .shapes
            .extend(stack.order.iter().map(|&k| self.model.tasks[k].shape()));
        let inverse = self.model.kind;
        let result = stack.order.iter().enumerate().try_for_each(|(index, &k)| {
            let at = Placement {
                index,
                shapes: &stack.shapes,
                inverse,
            };
            self.model.tasks[k].spec.check(&at)
        });
        if result.is_err() {
            stack.order.clone_from(&stack.before);
        }
        result
    }
}

/// Eq. (23) and (41) stack the rows of every task above into fixed buffers.
fn takes_transitions(shape: Shape) -> bool {
    !shape.reads_jdot_above()
}

fn check_duration(duration: f64, has_period: bool) -> Result<(), ControlError> {
    if !(duration.is_finite() && duration >= 0.0) {
        return Err(ControlError::BadParameter(format!(
            "a transition's duration must be finite and ≥ 0, got {duration}"
        )));
    }
    if duration > 0.0 && !has_period {
        return Err(ControlError::Unsupported(
            "a transition over time needs the control period: build the controller with Controller::with_period or with_limits".into(),
        ));
    }
    Ok(())
}

fn change_error(task: usize, what: &str) -> ControlError {
    ControlError::BadParameter(format!("{} {what}", super::error::task_label(task)))
}

fn level_error(level: usize, levels: usize) -> ControlError {
    ControlError::BadParameter(format!(
        "level {level} is out of range: the stack has levels 0 to {}",
        levels.saturating_sub(1)
    ))
}

/// `g` as the m values of `out` (a number, or one per row), finite and ≥ 0; errors name
/// `tasks[task].name`, as the configuration's do.
fn fill_gain(
    g: &Gain,
    out: &mut nalgebra::DVector<f64>,
    task: usize,
    name: &str,
) -> Result<(), ControlError> {
    g.fill_diagonal(out, GainSign::NonNegative)
        .map_err(|source| ControlError::Gain {
            field: source.field(&format!("tasks[{task}].{name}")),
            source,
        })
}
