//! PNG figures of a run in the style of the paper's Figs. 1–4 (Section 7): joint positions,
//! task errors, joint and external torques, position and orientation error, contact force,
//! singular values; and figures overlaying several runs.
//!
//! Drawn with plotters' bitmap backend; the font (DejaVu Sans) is embedded in the binary, so
//! no system font is needed. Long series are decimated to [`MAX_POINTS`] points per line by
//! min/max per bucket ([`decimate`](fn@decimate)), so spikes survive. Time intervals with contact are
//! shaded.

mod canvas;
mod compare;
mod decimate;
mod figure;
mod run;
mod sweep;

use std::path::PathBuf;

pub use compare::plot_compare;
pub use decimate::decimate;
pub use figure::{FIGURE_SIZE, MAX_POINTS, SMALL_MULTIPLES_SIZE};
pub use run::plot_run;
pub use sweep::{plot_sweep, SweepPanel, SweepSeries};

use super::Trace;

/// Why figures could not be written.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// Creating the directory or writing a file failed.
    #[error("cannot write {path}: {source}")]
    Io {
        /// The directory or file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The trace has no rows.
    #[error("trace `{0}` is empty: nothing to plot")]
    EmptyTrace(String),
    /// `plot_compare` was given no traces.
    #[error("no runs to compare")]
    NoRuns,
    /// A column the figure needs is not in the trace.
    #[error("trace `{trace}` has no column `{column}`")]
    MissingColumn {
        /// Title or label of the trace.
        trace: String,
        /// Column name.
        column: String,
    },
    /// Plotters failed while drawing.
    #[error("drawing {figure} failed: {message}")]
    Draw {
        /// File name of the figure.
        figure: String,
        /// Plotters' message.
        message: String,
    },
    /// PNG encoding failed.
    #[error("PNG encoding of {path} failed: {message}")]
    Encode {
        /// The file.
        path: PathBuf,
        /// The encoder's message.
        message: String,
    },
}

/// Column `name` of `trace`, or [`PlotError::MissingColumn`].
fn column(trace: &Trace, label: &str, name: &str) -> Result<Vec<f64>, PlotError> {
    trace.column(name).ok_or_else(|| PlotError::MissingColumn {
        trace: label.to_string(),
        column: name.to_string(),
    })
}

/// First and last finite time of a trace, widened if they coincide.
fn time_range(t: &[f64]) -> (f64, f64) {
    let mut it = t.iter().copied().filter(|v| v.is_finite());
    let first = it.next().unwrap_or(0.0);
    let last = it.next_back().unwrap_or(first);
    let (a, b) = (first.min(last), first.max(last));
    if b - a > 1e-12 {
        (a, b)
    } else {
        (a - 0.5, b + 0.5)
    }
}

/// Common time range of several time columns.
fn union_range(ranges: impl Iterator<Item = (f64, f64)>) -> (f64, f64) {
    ranges.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), (c, d)| {
        (a.min(c), b.max(d))
    })
}

/// Creates `dir` (and its parents).
fn create_dir(dir: &std::path::Path) -> Result<(), PlotError> {
    std::fs::create_dir_all(dir).map_err(|source| PlotError::Io {
        path: dir.to_path_buf(),
        source,
    })
}

/// "title: what", or "what" for an empty title.
fn heading(title: &str, what: &str) -> String {
    if title.is_empty() {
        what.to_string()
    } else {
        format!("{title}: {what}")
    }
}

/// The norm of the total contact force at every row of `trace` (N).
pub(super) fn contact_force_norm(trace: &Trace, label: &str) -> Result<Vec<f64>, PlotError> {
    let (fx, fy, fz) = (
        column(trace, label, "contact_fx")?,
        column(trace, label, "contact_fy")?,
        column(trace, label, "contact_fz")?,
    );
    Ok(fx
        .iter()
        .zip(&fy)
        .zip(&fz)
        .map(|((x, y), z)| (x * x + y * y + z * z).sqrt())
        .collect())
}
