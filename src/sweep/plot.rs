//! `scene sweep --plot FILE.png`: the sweep's figures (`--plot-y`, one panel each) against
//! its first varied value, one line per combination of the other varied values.

use std::path::Path;

use super::figure::doc_of;
use super::table::{SummaryTable, ERROR};
use super::SweepError;
use crate::record::{plot_sweep, SweepPanel, SweepSeries};

/// The y-axis description of figure `name`: with its unit from
/// [`FIGURES`](super::FIGURES) (the task figures have the task's unit: the name alone).
fn y_desc(name: &str) -> String {
    match doc_of(name).filter(|f| !f.name.starts_with("task<")) {
        Some(f) => format!("{name} ({})", f.unit),
        None => name.to_string(),
    }
}

/// The panels of figures `ys` against column `x_key` of `t`; the other `keys` label the
/// lines. Runs with an error are left out. `x_key` must hold numbers.
pub fn sweep_panels(
    t: &SummaryTable,
    keys: &[String],
    x_key: &str,
    ys: &[String],
) -> Result<Vec<SweepPanel>, SweepError> {
    let col = |name: &str| {
        t.column(name).ok_or_else(|| {
            SweepError::Plan(format!("--plot-y {name}: no such figure in the table"))
        })
    };
    let xc = col(x_key)?;
    let others: Vec<usize> = keys
        .iter()
        .filter(|k| *k != x_key)
        .filter_map(|k| t.column(k))
        .collect();
    let err = t.column(ERROR);
    let ok: Vec<&Vec<String>> = t
        .rows
        .iter()
        .filter(|r| err.is_none_or(|e| r[e].is_empty()))
        .collect();
    let label = |r: &[String]| {
        others
            .iter()
            .map(|&i| format!("{} = {}", t.header[i], r[i]))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let mut labels: Vec<String> = Vec::new();
    for r in &ok {
        let l = label(r);
        if !labels.contains(&l) {
            labels.push(l);
        }
    }
    let mut panels = Vec::new();
    for y in ys {
        let yc = col(y)?;
        let mut series = Vec::new();
        for l in &labels {
            let rows = ok.iter().filter(|r| label(r) == *l);
            series.push(SweepSeries {
                label: l.clone(),
                points: points(rows, (x_key, xc), yc)?,
            });
        }
        panels.push(SweepPanel {
            y_desc: y_desc(y),
            log_y: false,
            series,
        });
    }
    Ok(panels)
}

/// The points `(x, y)` of `rows`, `x` from column `xc` (named `x_key`, which must hold
/// numbers) and `y` from column `yc` (NaN where it does not parse), sorted by `x`.
fn points<'a>(
    rows: impl Iterator<Item = &'a &'a Vec<String>>,
    (x_key, xc): (&str, usize),
    yc: usize,
) -> Result<Vec<(f64, f64)>, SweepError> {
    let mut points = Vec::new();
    for r in rows {
        let x = r[xc].parse::<f64>().map_err(|_| {
            SweepError::Plan(format!("--plot: {x_key} = {} is not a number", r[xc]))
        })?;
        points.push((x, r[yc].parse::<f64>().unwrap_or(f64::NAN)));
    }
    points.sort_by(|a, b| a.0.total_cmp(&b.0));
    Ok(points)
}

/// Whether `values` are all positive and the largest is more than `ratio` times the
/// smallest (then a log axis reads better).
pub fn spans(values: impl Iterator<Item = f64>, ratio: f64) -> bool {
    let (lo, hi) = values.fold((f64::INFINITY, 0.0f64), |(a, b), v| (a.min(v), b.max(v)));
    lo > 0.0 && hi.is_finite() && hi > ratio * lo
}

/// Draws the sweep figure of `t` to `path`: `ys` against `keys[0]`; the x-axis logarithmic
/// and each y-axis when its values span more than a factor 20.
pub fn write_plot(
    path: &Path,
    title: &str,
    t: &SummaryTable,
    keys: &[String],
    ys: &[String],
) -> Result<(), SweepError> {
    let x_key = keys
        .first()
        .ok_or_else(|| SweepError::Plan("--plot: nothing varied".into()))?;
    let mut panels = sweep_panels(t, keys, x_key, ys)?;
    let pts = |p: &SweepPanel| -> Vec<(f64, f64)> {
        p.series.iter().flat_map(|s| s.points.clone()).collect()
    };
    let log_x = panels
        .first()
        .is_some_and(|p| spans(pts(p).into_iter().map(|q| q.0), 20.0));
    for p in &mut panels {
        p.log_y = spans(pts(p).into_iter().map(|q| q.1), 20.0);
    }
    Ok(plot_sweep(path, title, x_key, log_x, &panels)?)
}
