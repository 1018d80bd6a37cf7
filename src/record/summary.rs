//! The summary of a run: the metrics users compare between scenes, as a table.

use super::{LimitFigures, StepRecord, Trace};

/// The name of the link–link entry of [`Summary::avoidance`] (a self-collision avoidance
/// task's pairs, after the obstacles).
pub const SELF_PAIRS: &str = "link–link";

/// The summary accumulated online, one step at a time, in constant memory: the run loop feeds
/// it every step instead of keeping the trace. Gives exactly the numbers of [`Summary::of`]
/// on the whole trace (the same operations in the same order).
#[derive(Clone, Debug)]
pub struct SummaryBuilder {
    /// One row of scratch in the trace's layout.
    row: Trace,
    acc: Accumulator,
}

/// Column indices of the trace layout and the running values.
#[derive(Clone, Debug)]
struct Accumulator {
    dt: f64,
    err: Vec<usize>,
    tau: Vec<usize>,
    ext: Vec<usize>,
    msr: Vec<usize>,
    contact: Option<(usize, usize)>,
    ee: Option<(usize, usize)>,
    rows: usize,
    s: Summary,
}

impl SummaryBuilder {
    /// An empty summary of a run of `joints` joints and `tasks` tasks with control period
    /// `dt` (s).
    pub fn new(joints: usize, tasks: usize, dt: f64) -> Self {
        let row = Trace::new(joints, tasks, 1);
        let col = |s: &str| row.column_index(s);
        let idx = |g: &str| {
            (1..=joints)
                .filter_map(|i| col(&format!("{g}{i}")))
                .collect::<Vec<_>>()
        };
        let acc = Accumulator {
            dt,
            err: (1..=tasks)
                .filter_map(|k| col(&format!("task{k}_err")))
                .collect(),
            tau: idx("tau"),
            ext: idx("tau_ext"),
            msr: idx("tau_msr"),
            contact: col("contact_fx").zip(col("contact_active")),
            ee: col("ee_x").zip(col("ee_xd")),
            rows: 0,
            s: Summary {
                task_err_max: vec![0.0; tasks],
                task_err_rms: vec![0.0; tasks],
                ..Default::default()
            },
        };
        Self { row, acc }
    }

    /// Adds one step. No allocation.
    pub fn push(&mut self, s: &StepRecord<'_>) {
        self.row.clear();
        self.row.push(s);
        self.acc.push_row(self.row.row(0));
    }

    /// Adds one row in the layout of `Trace::new(joints, tasks, _)`.
    pub fn push_row(&mut self, r: &[f64]) {
        self.acc.push_row(r);
    }

    /// Steps added so far.
    pub fn len(&self) -> usize {
        self.acc.rows
    }

    /// Whether no step was added.
    pub fn is_empty(&self) -> bool {
        self.acc.rows == 0
    }

    /// The summary.
    pub fn finish(self, name: &str, saturated_steps: usize, wall_time: f64) -> Summary {
        let mut s = self.acc.s;
        s.name = name.to_string();
        s.saturated_steps = saturated_steps;
        s.wall_time = wall_time;
        if self.acc.rows > 0 {
            for v in &mut s.task_err_rms {
                *v = (*v / self.acc.rows as f64).sqrt();
            }
        }
        s
    }
}

impl Accumulator {
    fn push_row(&mut self, r: &[f64]) {
        let s = &mut self.s;
        s.sim_time = r[0];
        for (k, &c) in self.err.iter().enumerate() {
            s.task_err_max[k] = s.task_err_max[k].max(r[c]);
            s.task_err_rms[k] += r[c] * r[c];
        }
        for (j, &c) in self.tau.iter().enumerate() {
            s.tau_max = s.tau_max.max(r[c].abs());
            s.tau_ext_peak = s.tau_ext_peak.max(r[self.ext[j]].abs());
            s.tau_msr_err_peak = s
                .tau_msr_err_peak
                .max((r[self.ext[j]] - r[self.msr[j]]).abs());
        }
        if let Some((fx, a)) = self.contact {
            let f = (r[fx].powi(2) + r[fx + 1].powi(2) + r[fx + 2].powi(2)).sqrt();
            s.contact_peak = s.contact_peak.max(f);
            if r[a] > 0.5 {
                s.contact_time += self.dt;
            }
        }
        if let Some((a, b)) = self.ee {
            let e = ((r[a] - r[b]).powi(2)
                + (r[a + 1] - r[b + 1]).powi(2)
                + (r[a + 2] - r[b + 2]).powi(2))
            .sqrt();
            s.ee_err_max = s.ee_err_max.max(e);
        }
        self.rows += 1;
    }
}

/// Metrics of one run, computed from its [`Trace`] (or step by step, [`SummaryBuilder`]) and
/// the run loop's counters.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Summary {
    /// Scene name.
    pub name: String,
    /// Simulated time (s).
    pub sim_time: f64,
    /// Per task: maximum and RMS of the error norm over the run.
    pub task_err_max: Vec<f64>,
    /// RMS of the error norm per task.
    pub task_err_rms: Vec<f64>,
    /// Each task's name in the scene file (empty for an unnamed task; may be shorter than
    /// the task list): what the summary labels the task by.
    pub task_names: Vec<String>,
    /// Largest |τ_i| applied (N·m).
    pub tau_max: f64,
    /// Control steps on which at least one torque was clamped to its limit.
    pub saturated_steps: usize,
    /// Time with an active contact (s).
    pub contact_time: f64,
    /// Largest total contact force norm (N).
    pub contact_peak: f64,
    /// Largest |τ_ext,i| (N·m).
    pub tau_ext_peak: f64,
    /// Largest |τ_ext,i − τ_msr,i| (N·m).
    pub tau_msr_err_peak: f64,
    /// Largest tool position error ‖x_d − x‖ (m).
    pub ee_err_max: f64,
    /// Wall-clock time of the run (s).
    pub wall_time: f64,
    /// Safety figures per obstacle (empty unless a scene obstacle has soft contact or a
    /// limit).
    pub safety: Vec<super::ObstacleSafety>,
    /// The joints with URDF `<dynamics>` acting in the engine, e.g.
    /// `"1–7: damping 0.003"`; `None` (no summary line) when no joint has any.
    pub joint_dynamics: Option<String>,
    /// Per obstacle of an avoidance task (empty without one): the closest approach and the
    /// time spent closer than the safety distance.
    pub avoidance: Vec<ObstacleClearance>,
    /// Time with some link closer than the safety distance to some obstacle of
    /// [`Summary::avoidance`] (s; 0 without one).
    pub clearance_time: f64,
    /// The time two of the robot's links touched in the engine (s); `None` (no summary line)
    /// unless the engine collides the robot with itself (`[engine] self_collision`).
    pub self_contact_time: Option<f64>,
    /// The limit figures, when the scene bounds the controller or a hard stop was hit.
    pub limits: Option<LimitFigures>,
    /// Speed and separation monitoring's figures, with `[speed_separation]`.
    pub speed_separation: Option<SeparationFigures>,
}

/// What speed and separation monitoring did over a run (`[speed_separation]`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SeparationFigures {
    /// Time with the references stopped, scale `ṡ = 0` (s).
    pub time_stopped: f64,
    /// Number of stops.
    pub stops: usize,
    /// Smallest margin `separation − S_p` over the steps where the references moved
    /// (`ṡ > 0`), m; +∞ when they never moved.
    pub min_margin_moving: f64,
    /// Smallest separation of the run (m).
    pub min_separation: f64,
}

impl SeparationFigures {
    /// The summary rows: `ssm time stopped`, `ssm stops`, `ssm smallest margin (moving)`,
    /// `ssm smallest separation`.
    pub fn rows(&self) -> Vec<(String, String)> {
        vec![
            (
                "ssm time stopped".into(),
                format!("{:.3} s", self.time_stopped),
            ),
            ("ssm stops".into(), format!("{}", self.stops)),
            (
                "ssm smallest margin separation − S_p (moving)".into(),
                format!("{:+.4} m", self.min_margin_moving),
            ),
            (
                "ssm smallest separation".into(),
                format!("{:.4} m", self.min_separation),
            ),
        ]
    }
}

/// How close the robot came to one obstacle of an avoidance task over a run.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ObstacleClearance {
    /// Obstacle name.
    pub obstacle: String,
    /// Smallest signed distance between any of the task's links and the obstacle (m).
    pub min_distance: f64,
    /// Time with some link closer than the safety distance (s).
    pub time_below_safety: f64,
    /// The task's safety distance (m).
    pub safety: f64,
}

impl Summary {
    /// Computes the metrics of `trace`; `dt` is the control period. The same numbers as a
    /// [`SummaryBuilder`] fed the run step by step.
    pub fn of(name: &str, trace: &Trace, dt: f64, saturated_steps: usize, wall_time: f64) -> Self {
        let mut b = SummaryBuilder::new(trace.joints(), trace.task_count(), dt);
        for i in 0..trace.len() {
            b.push_row(trace.row(i));
        }
        b.finish(name, saturated_steps, wall_time)
    }

    /// Simulated seconds per wall-clock second.
    pub fn real_time_factor(&self) -> f64 {
        if self.wall_time > 0.0 {
            self.sim_time / self.wall_time
        } else {
            f64::INFINITY
        }
    }

    /// Task `k`'s label in the summary (0-based `k`): `task "name"` by its name, so that a
    /// comparison puts the same task of two scenes on one line whatever its position;
    /// `task k` (1-based) when it has no name, `task "name" (k)` when two tasks share it.
    pub fn task_label(&self, k: usize) -> String {
        let name = self.task_names.get(k).map_or("", String::as_str);
        let shared = self
            .task_names
            .iter()
            .filter(|n| n.as_str() == name)
            .count()
            > 1;
        match (name, shared) {
            ("", _) => format!("task {}", k + 1),
            (n, false) => format!("task \"{n}\""),
            (n, true) => format!("task \"{n}\" ({})", k + 1),
        }
    }

    /// The summary lines: (label, value).
    pub fn rows(&self) -> Vec<(String, String)> {
        let mut rows = vec![(
            "simulated time".to_string(),
            format!("{:.3} s", self.sim_time),
        )];
        for k in 0..self.task_err_max.len() {
            rows.push((
                format!("{} error max / RMS", self.task_label(k)),
                format!(
                    "{:.3e} / {:.3e}",
                    self.task_err_max[k], self.task_err_rms[k]
                ),
            ));
        }
        rows.extend([
            (
                "tool position error max".into(),
                format!("{:.3e} m", self.ee_err_max),
            ),
            ("max |τ|".into(), format!("{:.2} N·m", self.tau_max)),
            (
                "saturated steps".into(),
                format!("{}", self.saturated_steps),
            ),
            (
                "contact duration".into(),
                format!("{:.3} s", self.contact_time),
            ),
            (
                "peak contact force".into(),
                format!("{:.2} N", self.contact_peak),
            ),
            (
                "peak |τ_ext|".into(),
                format!("{:.2} N·m", self.tau_ext_peak),
            ),
            (
                "peak |τ_ext − τ_msr|".into(),
                format!("{:.2} N·m", self.tau_msr_err_peak),
            ),
        ]);
        self.figure_rows(&mut rows);
        rows.extend([
            ("wall time".into(), format!("{:.2} s", self.wall_time)),
            (
                "real-time factor".into(),
                format!("{:.1}×", self.real_time_factor()),
            ),
        ]);
        rows
    }

    /// The rows of the figures a run has or not: safety, joint dynamics, clearance, limits.
    fn figure_rows(&self, rows: &mut Vec<(String, String)>) {
        rows.extend(self.safety.iter().flat_map(|s| s.rows()));
        if let Some(d) = &self.joint_dynamics {
            rows.push(("joint damping / friction".into(), d.clone()));
        }
        for c in &self.avoidance {
            rows.push((
                format!("{} min distance", c.obstacle),
                format!("{:.4} m", c.min_distance),
            ));
            rows.push((
                format!("{} time < {:.3} m", c.obstacle, c.safety),
                format!("{:.3} s", c.time_below_safety),
            ));
        }
        if let Some(t) = self.self_contact_time {
            rows.push(("self-contact duration".into(), format!("{t:.3} s")));
        }
        if let Some(l) = self.limits.as_ref().filter(|l| l.shown) {
            rows.extend(l.rows());
        }
        if let Some(f) = &self.speed_separation {
            rows.extend(f.rows());
        }
    }
}

/// The summary line of the joints' URDF `<dynamics>` (1-based joint numbers, grouped by
/// equal values: `"1–7: damping 0.003"`, `"2: damping 0.1, friction 0.5; 4: ..."`);
/// `None` when no joint has any.
pub fn joint_dynamics_line(joints: &[crate::model::Joint]) -> Option<String> {
    let mut groups: Vec<(usize, usize, String)> = Vec::new();
    for (k, j) in joints.iter().enumerate() {
        if j.dynamics.is_none() {
            continue;
        }
        let d = &j.dynamics;
        let text = match (d.damping > 0.0, d.friction > 0.0) {
            (true, true) => format!("damping {}, friction {}", d.damping, d.friction),
            (true, false) => format!("damping {}", d.damping),
            _ => format!("friction {}", d.friction),
        };
        match groups.last_mut() {
            Some((_, last, t)) if *last == k && *t == text => *last = k + 1,
            _ => groups.push((k + 1, k + 1, text)),
        }
    }
    let parts: Vec<String> = groups
        .iter()
        .map(|(a, b, t)| match a == b {
            true => format!("{a}: {t}"),
            false => format!("{a}–{b}: {t}"),
        })
        .collect();
    (!parts.is_empty()).then(|| parts.join("; "))
}

/// The summaries side by side as a plain-text table, one column per run. The limit figures
/// are figures of every run: when one run shows them, every run that has them does (a `—`
/// reads as "no figure").
pub fn summary_table(runs: &[Summary]) -> String {
    let tables = table_rows(runs);
    let labels = row_labels(&tables);
    let cells: Vec<Vec<String>> = tables
        .iter()
        .map(|t| {
            labels
                .iter()
                .map(|l| {
                    t.iter()
                        .find(|(k, _)| k == l)
                        .map_or("—".into(), |(_, v)| v.clone())
                })
                .collect()
        })
        .collect();
    layout_table(runs, &labels, &cells)
}

/// Each run's `(label, value)` rows, the limit figures shown in every run when one shows them.
fn table_rows(runs: &[Summary]) -> Vec<Vec<(String, String)>> {
    let limits = runs
        .iter()
        .any(|r| r.limits.as_ref().is_some_and(|l| l.shown));
    runs.iter()
        .map(|r| match (limits, &r.limits) {
            (true, Some(l)) if !l.shown => {
                let mut r = r.clone();
                r.limits = Some(LimitFigures {
                    shown: true,
                    ..l.clone()
                });
                r.rows()
            }
            _ => r.rows(),
        })
        .collect()
}

/// Every label of the runs' rows, in the order they first appear.
fn row_labels(tables: &[Vec<(String, String)>]) -> Vec<String> {
    let mut labels: Vec<String> = Vec::new();
    for t in tables {
        for (l, _) in t {
            if !labels.contains(l) {
                labels.push(l.clone());
            }
        }
    }
    labels
}

/// The table's text: a header of run names, then one line per label, columns padded.
fn layout_table(runs: &[Summary], labels: &[String], cells: &[Vec<String>]) -> String {
    let lw = labels
        .iter()
        .map(|l| l.chars().count())
        .max()
        .unwrap_or(0)
        .max(6);
    let widths: Vec<usize> = runs
        .iter()
        .zip(cells)
        .map(|(r, c)| {
            c.iter()
                .map(|s| s.chars().count())
                .chain([r.name.chars().count()])
                .max()
                .unwrap_or(0)
        })
        .collect();
    let pad = |s: &str, w: usize| format!("{s}{}", " ".repeat(w.saturating_sub(s.chars().count())));
    let mut out = String::new();
    out.push_str(&pad("", lw));
    for (r, w) in runs.iter().zip(&widths) {
        out.push_str("  ");
        out.push_str(&pad(&r.name, *w));
    }
    out.push('\n');
    for (i, l) in labels.iter().enumerate() {
        out.push_str(&pad(l, lw));
        for (c, w) in cells.iter().zip(&widths) {
            out.push_str("  ");
            out.push_str(&pad(&c[i], *w));
        }
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_limit_figures_of_every_run_when_one_shows_them() {
        let run = |name: &str, stops_hit, shown| Summary {
            name: name.into(),
            limits: Some(LimitFigures {
                stops_hit,
                shown,
                ..LimitFigures::default()
            }),
            ..Summary::default()
        };
        let line = |table: &str| {
            let l = table.lines().find(|l| l.starts_with("hard stops hit"));
            l.map(|l| l.split_whitespace().skip(3).collect::<Vec<_>>().join(" "))
        };
        let both = summary_table(&[run("ours", 0, false), run("python", 1, true)]);
        assert_eq!(line(&both).as_deref(), Some("0 1"), "{both}");
        let alone = summary_table(&[run("ours", 0, false)]);
        assert_eq!(line(&alone), None, "{alone}");
        let neither = summary_table(&[run("a", 0, false), run("b", 0, false)]);
        assert_eq!(line(&neither), None, "{neither}");
    }
}
