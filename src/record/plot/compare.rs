//! Figures overlaying several runs.

use std::path::{Path, PathBuf};

use super::figure::{color, Entry, Figure, Line, Panel};
use super::run::sub;
use super::{column, contact_force_norm, create_dir, time_range, union_range, PlotError};
use crate::record::Trace;

/// One run's time column and a reader of its other columns.
struct Run<'a> {
    label: &'a str,
    trace: &'a Trace,
    t: Vec<f64>,
}

impl Run<'_> {
    fn col(&self, name: &str) -> Result<Vec<f64>, PlotError> {
        column(self.trace, self.label, name)
    }
}

/// Writes figures overlaying the labelled runs into `dir` (created if needed), one colour
/// per run, and returns their paths:
///
/// - `compare_position_error.png`: `‖x_d − x‖` (mm);
/// - `compare_orientation_error.png`: `η`, `ε_1`, `ε_2`, `ε_3` (small multiples);
/// - `compare_external_torques.png`: `τ_ext` per joint (N·m, small multiples);
/// - `compare_contact_force.png`: norm of the contact force (N);
/// - `compare_joint_positions.png`: `q` per joint (rad, small multiples);
/// - `compare_task_errors.png`: `‖e_k‖` per task, log scale (Case I: the third-task error
///   of DLS against the proposed method, Figs. 1–2).
///
/// - `compare_clearance.png`, when a run records link–obstacle distances (an avoidance task
///   or `[recording] clearance`): the distance to each obstacle (mm) and the largest pair
///   activation of each run with an avoidance task.
///
/// - `compare_limits.png`, when a run has `[controller.limits]`: the number of joints held at
///   a bound (`limits_active`) and each task's scale (`task{k}_scale`, 1 = unscaled).
///
/// Runs may differ in their number of tasks; a task a run does not have is left out of it.
pub fn plot_compare(traces: &[(&str, &Trace)], dir: &Path) -> Result<Vec<PathBuf>, PlotError> {
    let runs = Runs::new(traces)?;
    let mut figures = vec![
        runs.position_error()?,
        runs.orientation_error()?,
        runs.external_torques()?,
        runs.contact_force()?,
        runs.joint_positions()?,
        runs.task_errors()?,
    ];
    figures.extend(runs.clearance()?);
    figures.extend(runs.limits()?);
    create_dir(dir)?;
    figures.iter().map(|f| f.write(dir)).collect()
}

/// The runs of a comparison and the time range covering them all.
struct Runs<'a> {
    runs: Vec<Run<'a>>,
    range: (f64, f64),
}

impl<'a> Runs<'a> {
    fn new(traces: &[(&'a str, &'a Trace)]) -> Result<Self, PlotError> {
        if traces.is_empty() {
            return Err(PlotError::NoRuns);
        }
        let mut runs = Vec::with_capacity(traces.len());
        for &(label, trace) in traces {
            if trace.is_empty() {
                return Err(PlotError::EmptyTrace(label.to_string()));
            }
            let t = column(trace, label, "t")?;
            runs.push(Run { label, trace, t });
        }
        let range = union_range(runs.iter().map(|r| time_range(&r.t)));
        Ok(Self { runs, range })
    }

    /// An empty figure `file` headed `what`, with one legend entry (colour) per run.
    fn figure(&self, file: &str, what: &str) -> Figure {
        let mut f = Figure::new(file, what.to_string(), self.range);
        f.legend = self
            .runs
            .iter()
            .enumerate()
            .map(|(j, r)| Entry::line(r.label, color(j)))
            .collect();
        f
    }

    /// Panel `p` with one line per run for which `has` holds: its column `name`.
    fn overlay(
        &self,
        mut p: Panel,
        name: &str,
        has: impl Fn(&Run) -> bool,
    ) -> Result<Panel, PlotError> {
        for (j, r) in self.runs.iter().enumerate().filter(|(_, r)| has(r)) {
            p.lines
                .push(Line::new(&r.t, &r.col(name)?, color(j), false));
        }
        Ok(p)
    }

    /// `‖x_d − x‖` (mm).
    fn position_error(&self) -> Result<Figure, PlotError> {
        let mut f = self.figure("compare_position_error.png", "position error ‖x_d − x‖");
        let mut p = Panel::new("‖x_d − x‖ (mm)");
        for (j, r) in self.runs.iter().enumerate() {
            let mut e = vec![0.0; r.t.len()];
            for axis in ["x", "y", "z"] {
                let x = r.col(&format!("ee_{axis}"))?;
                let xd = r.col(&format!("ee_{axis}d"))?;
                for (ei, (d, a)) in e.iter_mut().zip(xd.iter().zip(&x)) {
                    *ei += (d - a) * (d - a);
                }
            }
            e.iter_mut().for_each(|v| *v = 1e3 * v.sqrt());
            p.lines.push(Line::new(&r.t, &e, color(j), false));
        }
        f.panels.push(p);
        Ok(f)
    }

    /// `η`, `ε_1`, `ε_2`, `ε_3` (small multiples).
    fn orientation_error(&self) -> Result<Figure, PlotError> {
        let mut f = self.figure("compare_orientation_error.png", "orientation error (η, ε)");
        for (name, what) in [
            ("ori_eta", "η".to_string()),
            ("ori_eps1", format!("ε{}", sub(1))),
            ("ori_eps2", format!("ε{}", sub(2))),
            ("ori_eps3", format!("ε{}", sub(3))),
        ] {
            let p = Panel::new(format!("{what} (–)"));
            f.panels.push(self.overlay(p, name, |_| true)?);
        }
        f.cols = 2;
        Ok(f)
    }

    /// The most joints of any run.
    fn joints(&self) -> usize {
        self.runs
            .iter()
            .map(|r| r.trace.joints())
            .max()
            .unwrap_or(0)
    }

    /// Small multiples, one panel per joint `i` (labelled `label(i)`) overlaying the runs'
    /// column `{column}{i}`, in two columns.
    fn per_joint(
        &self,
        (file, what): (&str, &str),
        label: impl Fn(usize) -> String,
        column: &str,
    ) -> Result<Figure, PlotError> {
        let mut f = self.figure(file, what);
        for i in 1..=self.joints() {
            let p = Panel::new(label(i)).caption(format!("joint {i}"));
            let name = format!("{column}{i}");
            f.panels
                .push(self.overlay(p, &name, |r| i <= r.trace.joints())?);
        }
        f.cols = 2;
        Ok(f)
    }

    /// `τ_ext` per joint (N·m, small multiples).
    fn external_torques(&self) -> Result<Figure, PlotError> {
        let file = ("compare_external_torques.png", "external torques τ_ext");
        self.per_joint(file, |i| format!("τ_ext{} (N·m)", sub(i)), "tau_ext")
    }

    /// The norm of the contact force (N).
    fn contact_force(&self) -> Result<Figure, PlotError> {
        let mut f = self.figure("compare_contact_force.png", "contact force");
        let mut p = Panel::new("‖f‖ (N)");
        for (j, r) in self.runs.iter().enumerate() {
            let norm = contact_force_norm(r.trace, r.label)?;
            p.lines.push(Line::new(&r.t, &norm, color(j), false));
        }
        f.panels.push(p);
        Ok(f)
    }

    /// `q` per joint (rad, small multiples).
    fn joint_positions(&self) -> Result<Figure, PlotError> {
        let file = ("compare_joint_positions.png", "joint positions");
        self.per_joint(file, |i| format!("q{} (rad)", sub(i)), "q")
    }

    /// The distance to each obstacle (mm, columns `dist_<obstacle>`) and the largest pair
    /// activation (columns `act_*`) of each run that has them; `None` when no run does.
    fn clearance(&self) -> Result<Option<Figure>, PlotError> {
        let mut obstacles: Vec<&str> = Vec::new();
        for r in &self.runs {
            for c in r.trace.extra_columns() {
                if let Some(o) = c.strip_prefix("dist_") {
                    if !obstacles.contains(&o) {
                        obstacles.push(o);
                    }
                }
            }
        }
        if obstacles.is_empty() {
            return Ok(None);
        }
        let mut f = self.figure("compare_clearance.png", "link–obstacle clearance");
        for o in obstacles {
            let name = format!("dist_{o}");
            let mut p = Panel::new(format!("distance to {o} (mm)"));
            for (j, r) in self.runs.iter().enumerate() {
                if r.trace.column_index(&name).is_some() {
                    let mm: Vec<f64> = r.col(&name)?.iter().map(|d| 1e3 * d).collect();
                    p.lines.push(Line::new(&r.t, &mm, color(j), false));
                }
            }
            f.panels.push(p);
        }
        let mut p = Panel::new("largest activation h (–)");
        for (j, r) in self.runs.iter().enumerate() {
            let acts: Vec<&String> = r
                .trace
                .extra_columns()
                .iter()
                .filter(|c| c.starts_with("act_"))
                .collect();
            if acts.is_empty() {
                continue;
            }
            let mut h = vec![0.0f64; r.t.len()];
            for c in acts {
                for (hi, v) in h.iter_mut().zip(r.col(c)?) {
                    *hi = hi.max(v);
                }
            }
            p.lines.push(Line::new(&r.t, &h, color(j), false));
        }
        f.panels.push(p);
        Ok(Some(f))
    }

    /// `limits_active` and `task{k}_scale` of each run that has them (`[controller.limits]`);
    /// `None` when no run does.
    fn limits(&self) -> Result<Option<Figure>, PlotError> {
        let has = |r: &Run, name: &str| r.trace.column_index(name).is_some();
        if !self.runs.iter().any(|r| has(r, "limits_active")) {
            return Ok(None);
        }
        let mut f = self.figure("compare_limits.png", "bounds held and task scales");
        let p = Panel::new("joints held at a bound (–)");
        f.panels
            .push(self.overlay(p, "limits_active", |r| has(r, "limits_active"))?);
        let tasks = self.runs.iter().map(|r| r.trace.task_count()).max();
        for k in 1..=tasks.unwrap_or(0) {
            let name = format!("task{k}_scale");
            let p = Panel::new(format!("task {k} scale (–)"));
            f.panels.push(self.overlay(p, &name, |r| has(r, &name))?);
        }
        Ok(Some(f))
    }

    /// `‖e_k‖` per task, log scale; a task a run does not have is left out of it.
    fn task_errors(&self) -> Result<Figure, PlotError> {
        let tasks = self
            .runs
            .iter()
            .map(|r| r.trace.task_count())
            .max()
            .unwrap_or(0);
        let mut f = self.figure("compare_task_errors.png", "task errors (log scale)");
        for k in 1..=tasks {
            let p = Panel::new(format!("‖e_{k}‖"))
                .caption(format!("task {k}"))
                .log();
            let name = format!("task{k}_err");
            f.panels
                .push(self.overlay(p, &name, |r| k <= r.trace.task_count())?);
        }
        f.cols = if tasks > 3 { 2 } else { 1 };
        Ok(f)
    }
}
