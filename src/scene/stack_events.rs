//! `[[events]]`: the scene's timeline of stack changes (issue 31, `control/stack.rs` for the
//! method). Tasks are named, levels count from 1 (the highest), times are seconds:
//!
//! ```toml
//! [[events]]
//! t = 4.0
//! action = "insert"   # insert | remove | swap | move | set
//! task = "elbow"
//! level = 2
//! duration = 0.5      # 0 = at once
//! ```
//!
//! Checked at load: the action's fields, the task names, the time inside the run, the level,
//! one change of a task at a time and one change of the order at a time (the controller's
//! rule), and every change against the controller itself (each applied at once, in time
//! order, to a controller built for the check: an insert of an active task, a remove of an
//! inactive one, a level below the null-space impedance are refused there).

use super::event_section::{Action, EventSection};
use super::file::SceneError;
use super::schema::SceneFile;
use crate::control::{Controller, ControllerConfig, Gain};

/// A change of the stack, resolved: tasks and levels from 0.
#[derive(Clone, Debug, PartialEq)]
pub enum StackChange {
    /// [`Controller::insert`].
    Insert {
        /// The task.
        task: usize,
        /// Its level.
        level: usize,
    },
    /// [`Controller::remove`].
    Remove {
        /// The task.
        task: usize,
    },
    /// [`Controller::swap`].
    Swap {
        /// One task.
        a: usize,
        /// The other.
        b: usize,
    },
    /// [`Controller::move_to`].
    Move {
        /// The task.
        task: usize,
        /// Its new level.
        level: usize,
    },
    /// [`Controller::set_gains`].
    Set {
        /// The task.
        task: usize,
        /// `K_P`.
        kp: Gain,
        /// `K_D`.
        kd: Gain,
    },
}

/// One event of the timeline, resolved and checked.
#[derive(Clone, Debug, PartialEq)]
pub struct StackEvent {
    /// Its index in `[[events]]` (for messages).
    pub index: usize,
    /// When it starts (s).
    pub t: f64,
    /// Its duration (s).
    pub duration: f64,
    /// What it does.
    pub change: StackChange,
}

impl StackEvent {
    /// Applies the change to `c`, over `duration` (or at once).
    pub fn apply(
        &self,
        c: &mut Controller,
        duration: f64,
    ) -> Result<(), crate::control::ControlError> {
        match &self.change {
            StackChange::Insert { task, level } => c.insert(*task, *level, duration),
            StackChange::Remove { task } => c.remove(*task, duration),
            StackChange::Swap { a, b } => c.swap(*a, *b, duration),
            StackChange::Move { task, level } => c.move_to(*task, *level, duration),
            StackChange::Set { task, kp, kd } => c.set_gains(*task, kp, kd, duration),
        }
    }

    /// The tasks it changes.
    pub fn tasks(&self) -> [Option<usize>; 2] {
        match &self.change {
            StackChange::Swap { a, b } => [Some(*a), Some(*b)],
            StackChange::Insert { task, .. }
            | StackChange::Remove { task }
            | StackChange::Move { task, .. }
            | StackChange::Set { task, .. } => [Some(*task), None],
        }
    }

    /// Whether it changes the order (every action but `set`).
    pub fn reorders(&self) -> bool {
        !matches!(self.change, StackChange::Set { .. })
    }

    /// When its transition ends (s).
    pub fn end(&self) -> f64 {
        self.t + self.duration
    }
}

/// The events of `scene`, resolved against its task names and checked (module doc), in
/// time order; `controller` is the scene's controller as configured, `duration` the run's.
pub fn stack_events(
    scene: &SceneFile,
    controller: &ControllerConfig,
    check: &mut Controller,
    file: &str,
) -> Result<Vec<StackEvent>, SceneError> {
    let names: Vec<&str> = scene.tasks.iter().map(|t| t.name.as_str()).collect();
    let mut events = Vec::with_capacity(scene.events.len());
    for (index, e) in scene.events.iter().enumerate() {
        events.push(resolve(index, e, &names, controller, scene.duration, file)?);
    }
    events.sort_by(|a, b| a.t.total_cmp(&b.t).then(a.index.cmp(&b.index)));
    check_overlaps(&events, file)?;
    for e in &events {
        let fail = |message: String| event_error(file, e.index, e.t, "", message);
        precheck(e, check, &names).map_err(fail)?;
        e.apply(check, 0.0).map_err(|err| fail(err.to_string()))?;
    }
    Ok(events)
}

/// What the scene can say in its own terms (task names, levels from 1) before the
/// controller checks the change: the task's state and the level's range at that time.
fn precheck(e: &StackEvent, c: &Controller, names: &[&str]) -> Result<(), String> {
    let name = |k: usize| format!("{:?}", names[k]);
    let levels = c.order().len();
    let range = |level: usize, top: usize| match level < top {
        true => Ok(()),
        false => Err(format!(
            "level {} is out of range: the stack then has levels 1 to {top}",
            level + 1
        )),
    };
    let active = |k: usize| c.level(k).is_some();
    match e.change {
        StackChange::Insert { task, .. } if active(task) => {
            Err(format!("{} is already active", name(task)))
        }
        StackChange::Insert { level, .. } => range(level, levels + 1),
        StackChange::Move { task, .. } | StackChange::Remove { task } if !active(task) => {
            Err(format!("{} is not active", name(task)))
        }
        StackChange::Move { level, .. } => range(level, levels),
        StackChange::Swap { a, b } => match [a, b].into_iter().find(|&k| !active(k)) {
            Some(k) => Err(format!("{} is not active", name(k))),
            None => Ok(()),
        },
        _ => Ok(()),
    }
}

/// One event's fields, resolved.
fn resolve(
    index: usize,
    e: &EventSection,
    names: &[&str],
    controller: &ControllerConfig,
    duration: f64,
    file: &str,
) -> Result<StackEvent, SceneError> {
    let fail = |field: &str, message: String| event_error(file, index, e.t, field, message);
    check_times(e, duration, &fail)?;
    let task = |name: &Option<String>| -> Result<usize, SceneError> {
        let name = name
            .as_deref()
            .ok_or_else(|| fail("task", "missing".into()))?;
        task_index(names, name).ok_or_else(|| fail("task", unknown(name, names)))
    };
    let level = || -> Result<usize, SceneError> {
        match e.level {
            Some(l) if l >= 1 => Ok(l - 1),
            Some(_) => Err(fail("level", "levels count from 1 (the highest)".into())),
            None => Err(fail("level", "missing".into())),
        }
    };
    let change = match e.action {
        Action::Insert => StackChange::Insert {
            task: task(&e.task)?,
            level: level()?,
        },
        Action::Remove => StackChange::Remove {
            task: task(&e.task)?,
        },
        Action::Move => StackChange::Move {
            task: task(&e.task)?,
            level: level()?,
        },
        Action::Swap => swap(e, names, &fail)?,
        Action::Set => set_gains(e, task(&e.task)?, controller, &fail)?,
    };
    Ok(StackEvent {
        index,
        t: e.t,
        duration: e.duration,
        change,
    })
}

/// The event's time within the run, its duration finite and ≥ 0.
fn check_times(
    e: &EventSection,
    duration: f64,
    fail: &dyn Fn(&str, String) -> SceneError,
) -> Result<(), SceneError> {
    if !(e.t.is_finite() && e.t >= 0.0 && e.t < duration) {
        let message = format!("must be within the run, 0 ≤ t < {duration} s");
        return Err(fail("t", message));
    }
    if !(e.duration.is_finite() && e.duration >= 0.0) {
        return Err(fail("duration", "must be finite and ≥ 0".into()));
    }
    Ok(())
}

/// A `set`: the new gains, the one not given kept as configured.
fn set_gains(
    e: &EventSection,
    task: usize,
    controller: &ControllerConfig,
    fail: &dyn Fn(&str, String) -> SceneError,
) -> Result<StackChange, SceneError> {
    if e.kp.is_none() && e.kd.is_none() {
        return Err(fail("kp", "a set event needs kp, kd or both".into()));
    }
    let (kp, kd) = gains(&controller.tasks[task].kind);
    let kp = e.kp.clone().or(kp);
    let kd = e.kd.clone().or(kd);
    Ok(StackChange::Set {
        task,
        kp: kp.ok_or_else(|| fail("kp", "the task has no kp".into()))?,
        kd: kd.ok_or_else(|| fail("kd", "the task has no kd".into()))?,
    })
}

/// A swap's two tasks.
fn swap(
    e: &EventSection,
    names: &[&str],
    fail: &dyn Fn(&str, String) -> SceneError,
) -> Result<StackChange, SceneError> {
    let pair = match e.tasks.as_deref() {
        Some([a, b]) => [a, b],
        _ => {
            return Err(fail(
                "tasks",
                "a swap names two tasks: tasks = [\"a\", \"b\"]".into(),
            ))
        }
    };
    let [a, b] = pair.map(|n| task_index(names, n).ok_or_else(|| fail("tasks", unknown(n, names))));
    Ok(StackChange::Swap { a: a?, b: b? })
}

/// The configured gains of a PD task (for a `set` that changes only one of them).
fn gains(kind: &crate::control::TaskKind) -> (Option<Gain>, Option<Gain>) {
    use crate::control::TaskKind as K;
    match kind {
        K::Position { kp, kd, .. }
        | K::Orientation { kp, kd, .. }
        | K::Pose { kp, kd, .. }
        | K::Joints { kp, kd, .. }
        | K::Configuration { kp, kd } => (Some(kp.clone()), Some(kd.clone())),
        _ => (None, None),
    }
}

/// One change of a task at a time, and one change of the order at a time.
fn check_overlaps(events: &[StackEvent], file: &str) -> Result<(), SceneError> {
    for (i, e) in events.iter().enumerate() {
        for before in &events[..i] {
            if before.end() <= e.t {
                continue;
            }
            let shared = e
                .tasks()
                .iter()
                .flatten()
                .any(|k| before.tasks().contains(&Some(*k)));
            let what = match (shared, e.reorders() && before.reorders()) {
                (true, _) => "changes a task that is still changing",
                (false, true) => "changes the order while it is still changing",
                _ => continue,
            };
            let message = format!(
                "{what} (events[{}] runs from t = {} s to {} s)",
                before.index,
                before.t,
                before.end()
            );
            return Err(event_error(file, e.index, e.t, "t", message));
        }
    }
    Ok(())
}

fn task_index(names: &[&str], name: &str) -> Option<usize> {
    names.iter().position(|n| *n == name)
}

fn unknown(name: &str, names: &[&str]) -> String {
    let known: Vec<&str> = names.iter().copied().filter(|n| !n.is_empty()).collect();
    format!(
        "no task is named {name:?} (named tasks: {})",
        known.join(", ")
    )
}

/// `events[i] (t = … s).field: message`.
fn event_error(file: &str, index: usize, t: f64, field: &str, message: String) -> SceneError {
    let field = match field {
        "" => format!("events[{index}] (t = {t} s)"),
        f => format!("events[{index}].{f} (t = {t} s)"),
    };
    SceneError::field(file, field, message)
}
