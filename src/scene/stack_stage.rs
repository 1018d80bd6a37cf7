//! The run's stage of `[[events]]` (`stack_events.rs`): starts each change of the stack at
//! its time, logs its start and end (and the order, for the recording's `stack` document),
//! and gives the trace each task's level and activation.

use super::run_record::Log;
use super::sink::RunSink;
use super::stack_events::{StackChange, StackEvent};
use crate::control::Controller;
use crate::record::EventKind;

/// The trace columns of a run with events: `task{k}_level` (1 = highest, 0 = inactive) and
/// `task{k}_activation` for every task `k` (1-based).
pub fn stack_columns(tasks: usize) -> Vec<String> {
    let mut out: Vec<String> = (1..=tasks).map(|k| format!("task{k}_level")).collect();
    out.extend((1..=tasks).map(|k| format!("task{k}_activation")));
    out
}

/// The stage: the timeline and the row values it adds.
pub(crate) struct StackStage {
    /// The events in time order.
    events: Vec<StackEvent>,
    /// The next event to start.
    next: usize,
    /// Events started whose end is not logged yet.
    open: Vec<usize>,
    /// Task labels (name, or `task k`).
    names: Vec<String>,
    /// The extra values of the row: the proximity stage's, then levels and activations.
    row: Vec<f64>,
    /// How many of `row` are the proximity stage's.
    proximity: usize,
}

impl StackStage {
    /// The stage of a run with `events` (`None` without), for `names` (one per task) and
    /// `proximity` extra values before its own.
    pub fn new(events: &[StackEvent], names: Vec<String>, proximity: usize) -> Option<Self> {
        if events.is_empty() {
            return None;
        }
        let l = names.len();
        Some(Self {
            events: events.to_vec(),
            next: 0,
            open: Vec::with_capacity(events.len()),
            names,
            row: vec![0.0; proximity + 2 * l],
            proximity,
        })
    }

    /// Starts the events due at `t` (the first step at or after their time, to half a step).
    pub fn start(
        &mut self,
        (t, dt): (f64, f64),
        c: &mut Controller,
        log: &mut Log,
        sink: &mut dyn RunSink,
    ) -> Result<(), String> {
        if t == 0.0 {
            log.event(t, EventKind::Stack, self.order(c), sink);
        }
        let started = self.next;
        while let Some(e) = self.events.get(self.next) {
            if e.t > t + 0.5 * dt {
                break;
            }
            e.apply(c, e.duration)
                .map_err(|err| format!("events[{}] (t = {} s): {err}", e.index, e.t))?;
            let text = format!("{} {}", self.describe(e), over(e.duration));
            log.event(t, EventKind::TransitionStart, text, sink);
            self.open.push(self.next);
            self.next += 1;
        }
        if self.next > started {
            log.event(t, EventKind::Stack, self.order(c), sink);
        }
        Ok(())
    }

    /// After the controller's step at `t`: logs the ends due, with the order, and fills the
    /// row (after the proximity stage's `values`).
    pub fn after(
        &mut self,
        (t, dt): (f64, f64),
        c: &Controller,
        values: &[f64],
        log: &mut Log,
        sink: &mut dyn RunSink,
    ) {
        let mut ended = false;
        while let Some(pos) = self
            .open
            .iter()
            .position(|&i| self.events[i].end() <= t + 0.5 * dt)
        {
            let e = &self.events[self.open.swap_remove(pos)];
            let text = format!("{} done", self.describe(e));
            log.event(t, EventKind::TransitionEnd, text, sink);
            ended = true;
        }
        if ended {
            log.event(t, EventKind::Stack, self.order(c), sink);
        }
        let (l, p) = (self.names.len(), self.proximity);
        self.row[..p].copy_from_slice(&values[..p.min(values.len())]);
        for k in 0..l {
            self.row[p + k] = c.level(k).map_or(0.0, |v| (v + 1) as f64);
            self.row[p + l + k] = c.activation(k);
        }
    }

    /// The proximity stage's `values` into the row again (after the engine's step, which
    /// sets its `self_contact`).
    pub fn copy_proximity(&mut self, values: &[f64]) {
        let p = self.proximity.min(values.len());
        self.row[..p].copy_from_slice(&values[..p]);
    }

    /// The extra values of the last row.
    pub fn row(&self) -> &[f64] {
        &self.row
    }

    /// `insert elbow at level 2`, `swap tool and elbow`, ….
    fn describe(&self, e: &StackEvent) -> String {
        let name = |k: &usize| self.names[*k].as_str();
        match &e.change {
            StackChange::Insert { task, level } => {
                format!("insert {} at level {}", name(task), level + 1)
            }
            StackChange::Remove { task } => format!("remove {}", name(task)),
            StackChange::Swap { a, b } => format!("swap {} and {}", name(a), name(b)),
            StackChange::Move { task, level } => {
                format!("move {} to level {}", name(task), level + 1)
            }
            StackChange::Set { task, .. } => format!("set the gains of {}", name(task)),
        }
    }

    /// The order as one line: `1 tool, 2 elbow (0.40), 3 impedance`.
    fn order(&self, c: &Controller) -> String {
        let parts: Vec<String> = c
            .order()
            .iter()
            .enumerate()
            .map(|(l, &k)| match c.activation(k) {
                a if a < 1.0 => format!("{} {} ({a:.2})", l + 1, self.names[k]),
                _ => format!("{} {}", l + 1, self.names[k]),
            })
            .collect();
        format!("stack: {}", parts.join(", "))
    }
}

fn over(duration: f64) -> String {
    match duration {
        0.0 => "at once".into(),
        d => format!("over {d} s"),
    }
}
