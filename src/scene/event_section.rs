//! One `[[events]]` entry as a scene file writes it (the schema; `stack_events.rs` resolves
//! and checks the timeline).

use serde::Deserialize;

use crate::control::Gain;

/// What an event does.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Action {
    /// Insert the (inactive) `task` at `level`.
    Insert,
    /// Remove the (active) `task`.
    Remove,
    /// Exchange the levels of the two `tasks`.
    Swap,
    /// Move `task` to `level`.
    Move,
    /// Change `task`'s gains to `kp`, `kd`.
    Set,
}

/// One `[[events]]` entry as the file writes it.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EventSection {
    /// When it starts (s, within the run).
    pub t: f64,
    /// What it does.
    pub action: Action,
    /// The task, by name (every action but `swap`).
    #[serde(default)]
    pub task: Option<String>,
    /// The two tasks of a `swap`, by name.
    #[serde(default)]
    pub tasks: Option<Vec<String>>,
    /// The level of an `insert` or `move`, from 1 (the highest).
    #[serde(default)]
    pub level: Option<usize>,
    /// The transition's duration `T` (s, default 0: at once).
    #[serde(default)]
    pub duration: f64,
    /// `set`: the new `K_P` (a number or one per row; default: unchanged).
    #[serde(default)]
    pub kp: Option<Gain>,
    /// `set`: the new `K_D` (default: unchanged).
    #[serde(default)]
    pub kd: Option<Gain>,
}
