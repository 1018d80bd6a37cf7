//! Time series under `plots/`: one `Scalars` entity per trace column.

use ::rerun::log::TimeColumn;
use ::rerun::RecordingStream;

use super::{entity, RecordError, TIMELINE};
use crate::record::Trace;

/// Entity path (without the run prefix) of a trace column, `None` for `t`.
///
/// `q3 → plots/q/3`, `qd3 → plots/qd/3`, `tau3 → plots/tau/3`, `tau_ext3 → plots/tau_ext/3`,
/// `tau_msr3 → plots/tau_msr/3`, `ee_x → plots/ee/x`, `ee_xd → plots/ee_d/x`,
/// `ori_eta → plots/ori_err/eta`, `ori_eps1 → plots/ori_err/eps1`, `task2_err →
/// plots/task_err/2` (also `sigma`, `lambda`), `contact_fx → plots/contact_force/x`,
/// `contact_active → plots/contact_active`.
pub fn series_path(column: &str) -> Option<String> {
    if column == "t" {
        return None;
    }
    let indexed = |group: &str| {
        column
            .strip_prefix(group)
            .filter(|i| !i.is_empty() && i.bytes().all(|b| b.is_ascii_digit()))
            .map(|i| format!("plots/{group}/{i}"))
    };
    if let Some(p) = ["tau_ext", "tau_msr", "tau", "qd", "q"]
        .iter()
        .find_map(|g| indexed(g))
    {
        return Some(p);
    }
    if let Some(rest) = column.strip_prefix("task") {
        if let Some((k, what)) = rest.split_once('_') {
            let what = if what == "err" { "task_err" } else { what };
            return Some(format!("plots/{what}/{k}"));
        }
    }
    if let Some(axis) = column.strip_prefix("ee_") {
        return Some(match axis.strip_suffix('d') {
            Some(a) => format!("plots/ee_d/{a}"),
            None => format!("plots/ee/{axis}"),
        });
    }
    if let Some(part) = column.strip_prefix("ori_") {
        return Some(format!("plots/ori_err/{part}"));
    }
    if let Some(axis) = column.strip_prefix("contact_f") {
        return Some(format!("plots/contact_force/{axis}"));
    }
    Some(format!("plots/{column}"))
}

/// How trace columns map onto `Scalars` entities.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum SeriesLayout {
    /// One entity per column: `plots/q/1`, …, `plots/q/n`. About 8× slower to write than
    /// [`SeriesLayout::PerGroup`] and 2.5× the file size (a time and a row-id column per
    /// entity): 0.45 s for a 25-s run at 1 kHz. The default: these are the paths of the
    /// recording interface (`docs`, design).
    #[default]
    PerColumn,
    /// One wide entity per group, one named series per column: `plots/q` holding `q1..qn`,
    /// `plots/task_err` holding `task1_err..taskL_err`, … (0.05 s for a 25-s run at 1 kHz).
    PerGroup,
}

/// One `Scalars` entity and the trace columns it shows.
#[derive(Clone, Debug)]
pub(super) struct Series {
    /// Entity path (with the run prefix).
    pub path: String,
    /// Trace column indices, one series each.
    pub columns: Vec<usize>,
}

/// The group of a series path: `plots/q/3 → plots/q`; `plots/contact_active` is its own.
fn group_of(path: &str) -> &str {
    match path.rsplit_once('/') {
        Some((group, _)) if group.contains('/') => group,
        _ => path,
    }
}

/// The `Scalars` entities of a trace with this layout of columns.
pub(super) fn layout(trace: &Trace, prefix: &str, kind: SeriesLayout) -> Vec<Series> {
    let mut out: Vec<Series> = Vec::new();
    for (c, name) in trace.columns().iter().enumerate() {
        let Some(p) = series_path(name) else {
            continue;
        };
        let path = match kind {
            SeriesLayout::PerColumn => entity(prefix, &p),
            SeriesLayout::PerGroup => entity(prefix, group_of(&p)),
        };
        match out.iter_mut().find(|s| s.path == path) {
            Some(s) => s.columns.push(c),
            None => out.push(Series {
                path,
                columns: vec![c],
            }),
        }
    }
    out
}

/// Names each series after its CSV column, after `prefix: ` too in a comparison (static).
pub(super) fn log_styles(
    stream: &RecordingStream,
    series: &[Series],
    trace: &Trace,
    prefix: &str,
) -> Result<(), RecordError> {
    for s in series {
        let names = s.columns.iter().map(|c| {
            let col = &trace.columns()[*c];
            if prefix.is_empty() {
                col.clone()
            } else {
                format!("{prefix}: {col}")
            }
        });
        stream.log_static(
            s.path.as_str(),
            &::rerun::SeriesLines::new().with_names(names),
        )?;
    }
    Ok(())
}

/// Sends the rows `from..` of `trace` (one `send_columns` per entity).
pub(super) fn send(
    stream: &RecordingStream,
    trace: &Trace,
    from: usize,
    series: &[Series],
) -> Result<(), RecordError> {
    if from >= trace.len() {
        return Ok(());
    }
    let rows = from..trace.len();
    let n = rows.len();
    let w = trace.width();
    let t: Vec<f64> = rows.clone().map(|i| trace.row(i)[0]).collect();
    let mut values = Vec::new();
    for s in series {
        if s.columns.iter().any(|c| *c >= w) {
            continue;
        }
        let k = s.columns.len();
        values.clear();
        values.reserve(n * k);
        for i in rows.clone() {
            let r = trace.row(i);
            values.extend(s.columns.iter().map(|c| r[*c]));
        }
        let time = TimeColumn::new_duration_secs(TIMELINE, t.iter().copied());
        let cols =
            ::rerun::Scalars::new(values.iter().copied()).columns(std::iter::repeat_n(k, n))?;
        stream.send_columns(s.path.as_str(), [time], cols)?;
    }
    Ok(())
}
