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

/// `(column index, entity path)` of every series of a trace with this layout.
pub(super) fn layout(trace: &Trace, prefix: &str) -> Vec<(usize, String)> {
    trace
        .columns()
        .iter()
        .enumerate()
        .filter_map(|(c, name)| series_path(name).map(|p| (c, entity(prefix, &p))))
        .collect()
}

/// Names each series after its CSV column (static).
pub(super) fn log_styles(
    stream: &RecordingStream,
    series: &[(usize, String)],
    trace: &Trace,
) -> Result<(), RecordError> {
    for (c, p) in series {
        stream.log_static(
            p.as_str(),
            &::rerun::SeriesLines::new().with_names([trace.columns()[*c].as_str()]),
        )?;
    }
    Ok(())
}

/// Sends every row of `trace` (one `send_columns` per series).
pub(super) fn send(
    stream: &RecordingStream,
    trace: &Trace,
    series: &[(usize, String)],
) -> Result<(), RecordError> {
    if trace.is_empty() {
        return Ok(());
    }
    let n = trace.len();
    let w = trace.width();
    let t: Vec<f64> = (0..n).map(|i| trace.row(i)[0]).collect();
    let mut values = Vec::with_capacity(n);
    for (c, p) in series {
        if *c >= w {
            continue;
        }
        values.clear();
        values.extend((0..n).map(|i| trace.row(i)[*c]));
        let time = TimeColumn::new_duration_secs(TIMELINE, t.iter().copied());
        stream.send_columns(
            p.as_str(),
            [time],
            ::rerun::Scalars::new(values.iter().copied()).columns_of_unit_batches()?,
        )?;
    }
    Ok(())
}
