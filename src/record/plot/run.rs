//! The figures of one run.

use std::path::{Path, PathBuf};

use plotters::style::BLACK;

use super::figure::{color, Entry, Figure, Line, Panel};
use super::{column, contact_force_norm, create_dir, heading, time_range, PlotError};
use crate::record::Trace;

/// Writes the figures of one run into `dir` (created if needed) and returns their paths:
///
/// - `joint_positions.png`: `q_1..q_n` (rad), as in Figs. 1–4;
/// - `task_errors.png`: `‖e_k‖` of every task on a log scale (task 3 in Case I is the paper's
///   "third-task error", Figs. 1–2);
/// - `joint_torques.png`: applied `τ_1..τ_n` (N·m), Figs. 3–4;
/// - `external_torques.png`: `τ_ext` solid and `τ_msr` dashed per joint (N·m), Figs. 3–4;
/// - `position_error.png`: components of `x_d − x` (mm), Figs. 3–4;
/// - `orientation_error.png`: quaternion error `η` and `ε_1..3`, Figs. 3–4;
/// - `contact_force.png`: norm of the total contact force (N);
/// - `singular_values.png`: smallest singular value `σ_k` of each projected Jacobian (log
///   scale) and the damping `λ_k` used, Eq. (31);
/// - `measurement_errors.png` (a run with `[sensing]` or an observer; zero without
///   `[sensing]`): `q_meas − q` (mrad) and
///   `q̇_meas − q̇` (rad/s) per joint;
/// - `limits.png` (a run with `[controller.limits]`): the joints held at a bound
///   (`limits_active`) and the steps whose bounds were infeasible (`limits_infeasible`, 0/1)
///   above, each task's scale (`task{k}_scale`, 1 = unscaled) below.
///
/// Intervals with an active contact are shaded in every figure. `title` (e.g. the scene
/// name) heads each figure.
pub fn plot_run(trace: &Trace, title: &str, dir: &Path) -> Result<Vec<PathBuf>, PlotError> {
    if trace.is_empty() {
        return Err(PlotError::EmptyTrace(title.to_string()));
    }
    let run = RunFigures::new(trace, title)?;
    let figures = [
        run.joint_positions()?,
        run.task_errors()?,
        run.joint_torques()?,
        run.external_torques()?,
        run.position_error()?,
        run.orientation_error()?,
        run.contact_force()?,
        run.singular_values()?,
    ];
    let measured = match trace.has_measured() {
        true => Some(run.measurement_errors()?),
        false => None,
    };
    let limits = match trace.column_index("limits_active") {
        Some(_) => Some(run.limits()?),
        None => None,
    };
    create_dir(dir)?;
    figures
        .iter()
        .chain(measured.as_ref())
        .chain(limits.as_ref())
        .map(|f| f.write(dir))
        .collect()
}

/// What every figure of one run shares: its trace, title, time column and range, and the
/// shaded contact intervals.
struct RunFigures<'a> {
    trace: &'a Trace,
    title: &'a str,
    t: Vec<f64>,
    range: (f64, f64),
    shade: Vec<(f64, f64)>,
}

impl<'a> RunFigures<'a> {
    fn new(trace: &'a Trace, title: &'a str) -> Result<Self, PlotError> {
        let t = column(trace, title, "t")?;
        let range = time_range(&t);
        let shade = contact_intervals(&t, &column(trace, title, "contact_active")?, range);
        Ok(Self {
            trace,
            title,
            t,
            range,
            shade,
        })
    }

    /// The trace's column `name`.
    fn col(&self, name: &str) -> Result<Vec<f64>, PlotError> {
        column(self.trace, self.title, name)
    }

    /// An empty figure `file` headed `what`, with the contact intervals shaded.
    fn figure(&self, file: &str, what: &str) -> Figure {
        let mut f = Figure::new(file, heading(self.title, what), self.range);
        f.shade = self.shade.clone();
        f.shade_label = "contact".into();
        f
    }

    /// Figure `file` of one panel `p` with a solid line per column `column(i)`,
    /// `i = 1..=count`, in the legend as `legend(i)`.
    fn indexed(
        &self,
        (file, what): (&str, &str),
        mut p: Panel,
        count: usize,
        column: impl Fn(usize) -> String,
        legend: impl Fn(usize) -> String,
    ) -> Result<Figure, PlotError> {
        let mut f = self.figure(file, what);
        for i in 1..=count {
            let y = self.col(&column(i))?;
            p.lines.push(Line::new(&self.t, &y, color(i - 1), false));
            f.legend.push(Entry::line(legend(i), color(i - 1)));
        }
        f.panels.push(p);
        Ok(f)
    }

    /// Figure `file` of one panel `label` with a line per joint `i`: the column
    /// `{column}{i}`, in the legend as `{symbol}ᵢ`.
    fn per_joint(
        &self,
        file: (&str, &str),
        label: &str,
        column: &str,
        symbol: &str,
    ) -> Result<Figure, PlotError> {
        let name = |i| format!("{column}{i}");
        let legend = |i| format!("{symbol}{}", sub(i));
        self.indexed(file, Panel::new(label), self.trace.joints(), name, legend)
    }

    /// `q_1..q_n` (rad), Figs. 1–4 top left.
    fn joint_positions(&self) -> Result<Figure, PlotError> {
        let file = ("joint_positions.png", "joint positions");
        self.per_joint(file, "q (rad)", "q", "q")
    }

    /// `‖e_k‖` of every task, log scale (Figs. 1–2 show task 3's).
    fn task_errors(&self) -> Result<Figure, PlotError> {
        let l = self.trace.task_count();
        let name = |k| format!("task{k}_err");
        let legend = |k| format!("task {k}");
        let file = ("task_errors.png", "task errors (log scale)");
        self.indexed(file, Panel::new("‖e_k‖ (m or rad)").log(), l, name, legend)
    }

    /// Applied `τ_1..τ_n` (N·m), Figs. 3–4.
    fn joint_torques(&self) -> Result<Figure, PlotError> {
        let file = ("joint_torques.png", "joint torques");
        self.per_joint(file, "τ (N·m)", "tau", "τ")
    }

    /// `τ_ext` solid and `τ_msr` (what the controller used) dashed per joint, Figs. 3–4.
    fn external_torques(&self) -> Result<Figure, PlotError> {
        let t = &self.t;
        let mut f = self.figure("external_torques.png", "external torques");
        let mut p = Panel::new("τ_ext, τ_msr (N·m)");
        for i in 1..=self.trace.joints() {
            let c = color(i - 1);
            p.lines
                .push(Line::new(t, &self.col(&format!("tau_ext{i}"))?, c, false));
            p.lines
                .push(Line::new(t, &self.col(&format!("tau_msr{i}"))?, c, true));
            f.legend.push(Entry::line(format!("joint {i}"), c));
        }
        f.legend.push(Entry::line("τ_ext", BLACK));
        f.legend.push(Entry::dashed("τ_msr", BLACK));
        f.panels.push(p);
        Ok(f)
    }

    /// Components of `x_d − x` in mm (Figs. 3–4 in m).
    fn position_error(&self) -> Result<Figure, PlotError> {
        let mut f = self.figure("position_error.png", "position error x_d − x");
        let mut p = Panel::new("error (mm)");
        for (k, axis) in ["x", "y", "z"].iter().enumerate() {
            let x = self.col(&format!("ee_{axis}"))?;
            let xd = self.col(&format!("ee_{axis}d"))?;
            let e: Vec<f64> = xd.iter().zip(&x).map(|(d, a)| 1e3 * (d - a)).collect();
            p.lines.push(Line::new(&self.t, &e, color(k), false));
            f.legend.push(Entry::line(format!("e_{axis}"), color(k)));
        }
        f.panels.push(p);
        Ok(f)
    }

    /// What the sensors got wrong: `q_meas − q` (mrad) above, `q̇_meas − q̇` (rad/s) below,
    /// per joint.
    fn measurement_errors(&self) -> Result<Figure, PlotError> {
        let mut f = self.figure("measurement_errors.png", "measurement errors");
        let groups = [
            ("q", "q_meas − q (mrad)", 1e3),
            ("qd", "q̇_meas − q̇ (rad/s)", 1.0),
        ];
        for (group, label, scale) in groups {
            let mut p = Panel::new(label);
            for i in 1..=self.trace.joints() {
                let m = self.col(&format!("{group}_meas{i}"))?;
                let x = self.col(&format!("{group}{i}"))?;
                let e: Vec<f64> = m.iter().zip(&x).map(|(m, x)| scale * (m - x)).collect();
                p.lines.push(Line::new(&self.t, &e, color(i - 1), false));
            }
            f.panels.push(p);
        }
        for i in 1..=self.trace.joints() {
            f.legend
                .push(Entry::line(format!("joint {i}"), color(i - 1)));
        }
        Ok(f)
    }

    /// The controller's bounds: joints held at a bound and infeasible steps above, each
    /// task's scale below (`[controller.limits]`, docs/limits.md).
    fn limits(&self) -> Result<Figure, PlotError> {
        let t = &self.t;
        let mut f = self.figure("limits.png", "bounds held and task scales");
        let mut held = Panel::new("joints at a bound (–)");
        held.lines
            .push(Line::new(t, &self.col("limits_active")?, color(0), false));
        held.lines
            .push(Line::new(t, &self.col("limits_infeasible")?, BLACK, true));
        f.legend.push(Entry::line("joints held", color(0)));
        f.legend.push(Entry::dashed("infeasible", BLACK));
        let mut scales = Panel::new("task scale (–)");
        for k in 1..=self.trace.task_count() {
            let c = color(k);
            let s = self.col(&format!("task{k}_scale"))?;
            scales.lines.push(Line::new(t, &s, c, false));
            f.legend.push(Entry::line(format!("task {k} scale"), c));
        }
        f.panels.extend([held, scales]);
        Ok(f)
    }

    /// The orientation error as a unit quaternion: `η` above, `ε_1..3` below (Figs. 3–4).
    fn orientation_error(&self) -> Result<Figure, PlotError> {
        let t = &self.t;
        let mut f = self.figure("orientation_error.png", "orientation error (η, ε)");
        let mut top = Panel::new("η (–)");
        top.lines
            .push(Line::new(t, &self.col("ori_eta")?, color(0), false));
        f.legend.push(Entry::line("η", color(0)));
        let mut bottom = Panel::new("ε (–)");
        for i in 1..=3 {
            let y = self.col(&format!("ori_eps{i}"))?;
            bottom.lines.push(Line::new(t, &y, color(i), false));
            f.legend.push(Entry::line(format!("ε{}", sub(i)), color(i)));
        }
        f.panels.extend([top, bottom]);
        f.heights = vec![1, 2];
        Ok(f)
    }

    /// The norm of the total contact force (N).
    fn contact_force(&self) -> Result<Figure, PlotError> {
        let mut f = self.figure("contact_force.png", "contact force");
        let mut p = Panel::new("‖f‖ (N)");
        let norm = contact_force_norm(self.trace, self.title)?;
        p.lines.push(Line::new(&self.t, &norm, color(0), false));
        f.legend.push(Entry::line("‖f‖", color(0)));
        f.panels.push(p);
        Ok(f)
    }

    /// The smallest singular value `σ_k` of each projected Jacobian (log scale) and the
    /// damping `λ_k` used, Eq. (31).
    fn singular_values(&self) -> Result<Figure, PlotError> {
        let t = &self.t;
        let what = "smallest singular values and damping";
        let mut f = self.figure("singular_values.png", what);
        let mut sigma = Panel::new("σ_k (log)").log();
        let mut lambda = Panel::new("λ_k");
        for k in 1..=self.trace.task_count() {
            let c = color(k - 1);
            let s = self.col(&format!("task{k}_sigma"))?;
            sigma.lines.push(Line::new(t, &s, c, false));
            let l = self.col(&format!("task{k}_lambda"))?;
            lambda.lines.push(Line::new(t, &l, c, false));
            f.legend.push(Entry::line(format!("task {k}"), c));
        }
        f.panels.extend([sigma, lambda]);
        Ok(f)
    }
}

/// Time intervals where `active > 0.5`, each closed at the next sample (the contact holds
/// over the control step), merging gaps shorter than 1/500 of the run.
pub(super) fn contact_intervals(t: &[f64], active: &[f64], range: (f64, f64)) -> Vec<(f64, f64)> {
    let gap = (range.1 - range.0) / 500.0;
    let mut out: Vec<(f64, f64)> = Vec::new();
    let mut start: Option<f64> = None;
    let mut last = f64::NAN;
    for (&ti, &a) in t.iter().zip(active) {
        if !ti.is_finite() {
            continue;
        }
        if a > 0.5 {
            start.get_or_insert(ti);
            last = ti;
        } else if let Some(s) = start.take() {
            push_merged(&mut out, (s, ti), gap);
        }
    }
    if let Some(s) = start {
        push_merged(&mut out, (s, last.max(s)), gap);
    }
    out
}

fn push_merged(out: &mut Vec<(f64, f64)>, iv: (f64, f64), gap: f64) {
    match out.last_mut() {
        Some(prev) if iv.0 - prev.1 <= gap => prev.1 = prev.1.max(iv.1),
        _ => out.push(iv),
    }
}

/// `i` in subscript digits (q₁, τ₇).
pub(super) fn sub(i: usize) -> String {
    const SUB: [char; 10] = ['₀', '₁', '₂', '₃', '₄', '₅', '₆', '₇', '₈', '₉'];
    i.to_string()
        .chars()
        .map(|d| SUB[d.to_digit(10).unwrap_or(0) as usize])
        .collect()
}
