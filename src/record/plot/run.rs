//! The figures of one run.

use std::path::{Path, PathBuf};

use plotters::style::BLACK;

use super::figure::{color, Entry, Figure, Line, Panel};
use super::{column, create_dir, heading, time_range, PlotError};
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
///   scale) and the damping `λ_k` used, Eq. (31).
///
/// Intervals with an active contact are shaded in every figure. `title` (e.g. the scene
/// name) heads each figure.
pub fn plot_run(trace: &Trace, title: &str, dir: &Path) -> Result<Vec<PathBuf>, PlotError> {
    if trace.is_empty() {
        return Err(PlotError::EmptyTrace(title.to_string()));
    }
    let col = |name: &str| column(trace, title, name);
    let n = trace.joints();
    let t = col("t")?;
    let range = time_range(&t);
    let shade = contact_intervals(&t, &col("contact_active")?, range);
    let figure = |file: &str, what: &str| {
        let mut f = Figure::new(file, heading(title, what), range);
        f.shade = shade.clone();
        f.shade_label = "contact".into();
        f
    };
    let mut figures = Vec::new();

    // Joint positions (Figs. 1–4, top left).
    let mut f = figure("joint_positions.png", "joint positions");
    let mut p = Panel::new("q (rad)");
    for i in 1..=n {
        p.lines
            .push(Line::new(&t, &col(&format!("q{i}"))?, color(i - 1), false));
        f.legend
            .push(Entry::line(format!("q{}", sub(i)), color(i - 1)));
    }
    f.panels.push(p);
    figures.push(f);

    // Task errors (Figs. 1–2 show task 3's).
    let mut f = figure("task_errors.png", "task errors (log scale)");
    let mut p = Panel::new("‖e_k‖ (m or rad)").log();
    for k in 1..=trace.task_count() {
        p.lines.push(Line::new(
            &t,
            &col(&format!("task{k}_err"))?,
            color(k - 1),
            false,
        ));
        f.legend
            .push(Entry::line(format!("task {k}"), color(k - 1)));
    }
    f.panels.push(p);
    figures.push(f);

    // Joint torques (Figs. 3–4).
    let mut f = figure("joint_torques.png", "joint torques");
    let mut p = Panel::new("τ (N·m)");
    for i in 1..=n {
        p.lines.push(Line::new(
            &t,
            &col(&format!("tau{i}"))?,
            color(i - 1),
            false,
        ));
        f.legend
            .push(Entry::line(format!("τ{}", sub(i)), color(i - 1)));
    }
    f.panels.push(p);
    figures.push(f);

    // External torques: true solid, what the controller used dashed (Figs. 3–4).
    let mut f = figure("external_torques.png", "external torques");
    let mut p = Panel::new("τ_ext, τ_msr (N·m)");
    for i in 1..=n {
        let c = color(i - 1);
        p.lines
            .push(Line::new(&t, &col(&format!("tau_ext{i}"))?, c, false));
        p.lines
            .push(Line::new(&t, &col(&format!("tau_msr{i}"))?, c, true));
        f.legend.push(Entry::line(format!("joint {i}"), c));
    }
    f.legend.push(Entry::line("τ_ext", BLACK));
    f.legend.push(Entry::dashed("τ_msr", BLACK));
    f.panels.push(p);
    figures.push(f);

    // Position error x_d − x in mm (Figs. 3–4 in m).
    let mut f = figure("position_error.png", "position error x_d − x");
    let mut p = Panel::new("error (mm)");
    for (k, axis) in ["x", "y", "z"].iter().enumerate() {
        let x = col(&format!("ee_{axis}"))?;
        let xd = col(&format!("ee_{axis}d"))?;
        let e: Vec<f64> = xd.iter().zip(&x).map(|(d, a)| 1e3 * (d - a)).collect();
        p.lines.push(Line::new(&t, &e, color(k), false));
        f.legend.push(Entry::line(format!("e_{axis}"), color(k)));
    }
    f.panels.push(p);
    figures.push(f);

    // Orientation error as a unit quaternion (η, ε) (Figs. 3–4).
    let mut f = figure("orientation_error.png", "orientation error (η, ε)");
    let mut top = Panel::new("η (–)");
    top.lines
        .push(Line::new(&t, &col("ori_eta")?, color(0), false));
    f.legend.push(Entry::line("η", color(0)));
    let mut bottom = Panel::new("ε (–)");
    for i in 1..=3 {
        bottom.lines.push(Line::new(
            &t,
            &col(&format!("ori_eps{i}"))?,
            color(i),
            false,
        ));
        f.legend.push(Entry::line(format!("ε{}", sub(i)), color(i)));
    }
    f.panels.extend([top, bottom]);
    f.heights = vec![1, 2];
    figures.push(f);

    // Contact force norm.
    let mut f = figure("contact_force.png", "contact force");
    let mut p = Panel::new("‖f‖ (N)");
    let (fx, fy, fz) = (col("contact_fx")?, col("contact_fy")?, col("contact_fz")?);
    let norm: Vec<f64> = (0..t.len())
        .map(|i| (fx[i] * fx[i] + fy[i] * fy[i] + fz[i] * fz[i]).sqrt())
        .collect();
    p.lines.push(Line::new(&t, &norm, color(0), false));
    f.legend.push(Entry::line("‖f‖", color(0)));
    f.panels.push(p);
    figures.push(f);

    // Singular values and damping of the projected Jacobians, Eq. (31).
    let mut f = figure(
        "singular_values.png",
        "smallest singular values and damping",
    );
    let mut sigma = Panel::new("σ_k (log)").log();
    let mut lambda = Panel::new("λ_k");
    for k in 1..=trace.task_count() {
        let c = color(k - 1);
        sigma
            .lines
            .push(Line::new(&t, &col(&format!("task{k}_sigma"))?, c, false));
        lambda
            .lines
            .push(Line::new(&t, &col(&format!("task{k}_lambda"))?, c, false));
        f.legend.push(Entry::line(format!("task {k}"), c));
    }
    f.panels.extend([sigma, lambda]);
    figures.push(f);

    create_dir(dir)?;
    figures.iter().map(|f| f.write(dir)).collect()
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
