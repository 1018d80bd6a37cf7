//! Time series under `plots/`: one `Scalars` entity per group of trace columns (or per
//! column), and the derived tool position and orientation errors. The tool's entity
//! `plots/ee` holds both derived errors, its position, the desired position and the
//! orientation error (`tool_err`, `ori_angle`, `ee_x..z`, `ee_xd..zd`, `ori_eta`,
//! `ori_eps1..3`); in [`SeriesLayout::PerColumn`] each is its own entity (`plots/ee/x`,
//! `plots/ori_err/eta`, `plots/tool_err`, `plots/ori_angle`, …).

use std::sync::Arc;

use ::rerun::components::AggregationPolicy;
use ::rerun::external::arrow::array::{ArrayRef, Float32Array};
use ::rerun::log::TimeColumn;
use ::rerun::{ComponentDescriptor, RecordingStream, SerializedComponentBatch};

use super::constant_runs::ConstantRuns;
use super::{entity, RecordError, TIMELINE};
use crate::record::Trace;

/// Entity path (without the run prefix) of a trace column, `None` for `t`.
///
/// `q3 → plots/q/3`, `qd3 → plots/qd/3`, `tau3 → plots/tau/3`, `tau_ext3 → plots/tau_ext/3`,
/// `tau_msr3 → plots/tau_msr/3`, `tau_cmd3 → plots/tau_cmd/3`, `q_meas3 → plots/q_meas/3`, `qd_meas3 → plots/qd_meas/3`, `ee_x → plots/ee/x`, `ee_xd → plots/ee/xd`,
/// `ori_eta → plots/ori_err/eta`, `ori_eps1 → plots/ori_err/eps1`, `task2_err →
/// plots/task_err/2` (also `sigma`, `lambda`), `contact_fx → plots/contact_force/x`,
/// `contact_active → plots/contact_active`, `dist_forearm → plots/distance/forearm`,
/// `act_link_4_forearm → plots/activation/link_4_forearm`.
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
    if let Some(p) = [
        "tau_ext", "tau_msr", "tau_cmd", "tau", "qd_meas", "q_meas", "qd", "q",
    ]
    .iter()
    .find_map(|g| indexed(g))
    {
        return Some(p);
    }
    if let Some(rest) = column.strip_prefix("task") {
        if let Some((k, what)) = rest.split_once('_') {
            let what = match what {
                "err" => "task_err",
                "level" => "task_level",
                "activation" => "task_activation",
                w => w,
            };
            return Some(format!("plots/{what}/{k}"));
        }
    }
    if let Some(axis) = column.strip_prefix("ee_") {
        return Some(format!("plots/ee/{axis}"));
    }
    if let Some(part) = column.strip_prefix("ori_") {
        return Some(format!("plots/ori_err/{part}"));
    }
    if let Some(obstacle) = column.strip_prefix("dist_") {
        return Some(format!("plots/distance/{obstacle}"));
    }
    if let Some(pair) = column.strip_prefix("act_") {
        return Some(format!("plots/activation/{pair}"));
    }
    if let Some(axis) = column.strip_prefix("contact_f") {
        return Some(format!("plots/contact_force/{axis}"));
    }
    Some(format!("plots/{column}"))
}

/// How trace columns map onto `Scalars` entities.
///
/// Either way every value is written as an `f32` (see [`scalars_descriptor`]), one row per
/// control step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum SeriesLayout {
    /// One wide entity per group, one named series per column: `plots/q` holding `q1..qn`,
    /// `plots/task_err` holding `task1_err..taskL_err`, `plots/contact_force` holding
    /// `contact_fx..fz`, `plots/ee` holding the tool's position and orientation error, …
    /// (the entity of a column is [`group_of`] its [`series_path`]).
    /// The default, and the paths of the recording interface: one row id, time and list
    /// offset per group and step instead of per column (docs/recording.md, "Why one entity
    /// per quantity"; `case2_engine_msr` records 10.0 MB instead of 28.8 MB).
    #[default]
    PerGroup,
    /// One entity per column: `plots/q/1`, …, `plots/q/n` (the layout before issue 37, then
    /// in `f64`): every value carries its own row id, time and list offset.
    PerColumn,
}

/// One `Scalars` entity and the trace columns it shows.
#[derive(Clone, Debug)]
pub(super) struct Series {
    /// Entity path (with the run prefix).
    pub path: String,
    /// Trace column indices, one series each, after the derived series.
    pub columns: Vec<usize>,
    /// Series computed from trace columns, first (a view that shows one of them finds it
    /// at the top of its legend, which lists every series of the entity): each with the
    /// trace column indices of its inputs ([`Derived::spec`]).
    pub derived: Vec<(Derived, Vec<usize>)>,
    /// Rows left out of runs of equal rows, between sends ([`ConstantRuns`]).
    pub runs: ConstantRuns,
}

impl Series {
    /// Values per row: one per column and one per derived series.
    fn width(&self) -> usize {
        self.columns.len() + self.derived.len()
    }

    /// The series' names: the derived series' names, then the columns' names.
    fn names<'t>(&'t self, trace: &'t Trace) -> impl Iterator<Item = &'t str> + 't {
        let columns = self.columns.iter().map(|c| trace.columns()[*c].as_str());
        let derived = self.derived.iter().map(|(d, _)| d.spec().name);
        derived.chain(columns)
    }

    /// Appends the `f32` values of trace row `r` to `out`, in the order of [`Series::names`].
    fn push_row(&self, r: &[f64], out: &mut Vec<f32>) {
        out.extend(self.derived.iter().map(|(d, c)| d.value(r, c) as f32));
        out.extend(self.columns.iter().map(|c| r[*c] as f32));
    }
}

/// Where a [`Derived`] series is recorded and what it reads.
pub(super) struct DerivedSpec {
    /// Its own entity (without the run prefix) in [`SeriesLayout::PerColumn`].
    pub own: &'static str,
    /// The group entity it joins in [`SeriesLayout::PerGroup`], as its last series.
    pub group: &'static str,
    /// Series name.
    pub name: &'static str,
    /// Input trace columns.
    pub inputs: &'static [&'static str],
}

/// A series computed from trace columns, recorded beside them (not a CSV column).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Derived {
    /// `plots/tool_err` (a series of `plots/ee` in [`SeriesLayout::PerGroup`]): tool
    /// position error `‖x − x_d‖` (m) from `ee_x..z`, `ee_xd..zd`.
    ToolError,
    /// `plots/ori_angle` (a series of `plots/ee` in [`SeriesLayout::PerGroup`]): rotation
    /// angle of the orientation error `2·atan2(‖ε‖, |η|)` (rad) from `ori_eta, ori_eps1..3`.
    OrientationAngle,
}

impl Derived {
    /// Where it is recorded, its name and its inputs.
    pub(super) fn spec(self) -> DerivedSpec {
        match self {
            Self::ToolError => DerivedSpec {
                own: "plots/tool_err",
                group: "plots/ee",
                name: "tool_err",
                inputs: &["ee_x", "ee_y", "ee_z", "ee_xd", "ee_yd", "ee_zd"],
            },
            Self::OrientationAngle => DerivedSpec {
                own: "plots/ori_angle",
                group: TOOL,
                name: "ori_angle",
                inputs: &["ori_eta", "ori_eps1", "ori_eps2", "ori_eps3"],
            },
        }
    }

    /// The value of a trace row `r`, with `c` the input columns of [`Derived::spec`].
    fn value(self, r: &[f64], c: &[usize]) -> f64 {
        match self {
            Self::ToolError => (0..3)
                .map(|i| (r[c[i]] - r[c[i + 3]]).powi(2))
                .sum::<f64>()
                .sqrt(),
            Self::OrientationAngle => {
                let eps = (1..4).map(|i| r[c[i]].powi(2)).sum::<f64>().sqrt();
                2.0 * eps.atan2(r[c[0]].abs())
            }
        }
    }
}

/// The group of a series path, the entity of [`SeriesLayout::PerGroup`]:
/// `plots/q/3 → plots/q`, `plots/contact_force/x → plots/contact_force`;
/// `plots/contact_active` is its own; the tool's orientation error joins the tool's
/// position, `plots/ori_err/eta → plots/ee`.
///
/// ```
/// use nullspace::record::rerun::{group_of, series_path};
///
/// let p = series_path("tau_ext4").unwrap();
/// assert_eq!(group_of(&p), "plots/tau_ext");
/// assert_eq!(group_of("plots/contact_active"), "plots/contact_active");
/// assert_eq!(group_of(&series_path("ori_eps2").unwrap()), "plots/ee");
/// ```
pub fn group_of(path: &str) -> &str {
    match path.rsplit_once('/') {
        Some((ORI_ERR, _)) => TOOL,
        Some((group, _)) if group.contains('/') => group,
        _ => path,
    }
}

/// The tool's entity in [`SeriesLayout::PerGroup`]: the two derived errors, its position, the
/// desired position and the orientation error (docs/recording.md, "Rows where nothing
/// changes": a quantity that changes every step pays 14 bytes a row for its row id, time
/// and list offset, so the tool's orientation error shares the tool position's rows).
pub(super) const TOOL: &str = "plots/ee";
/// The group of the orientation error's series paths (`plots/ori_err/eta`, …), its own
/// entity only in [`SeriesLayout::PerColumn`].
const ORI_ERR: &str = "plots/ori_err";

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
                derived: Vec::new(),
                runs: ConstantRuns::default(),
            }),
        }
    }
    for d in [Derived::ToolError, Derived::OrientationAngle] {
        let spec = d.spec();
        let inputs: Option<Vec<usize>> =
            spec.inputs.iter().map(|c| trace.column_index(c)).collect();
        let Some(inputs) = inputs else {
            continue;
        };
        let path = match kind {
            SeriesLayout::PerColumn => entity(prefix, spec.own),
            SeriesLayout::PerGroup => entity(prefix, spec.group),
        };
        match out.iter_mut().find(|s| s.path == path) {
            Some(s) => s.derived.push((d, inputs)),
            None => out.push(Series {
                path,
                columns: Vec::new(),
                derived: vec![(d, inputs)],
                runs: ConstantRuns::default(),
            }),
        }
    }
    out
}

/// The component every series is written to: `Scalars:scalars` of the `Scalars` archetype,
/// holding `f32` values, with no component type (Rerun's `rerun.components.Scalar` is an
/// `f64`; its viewer plots any numeric type there).
///
/// `f32` keeps 7 significant digits, beyond what a plot resolves; the CSV keeps every digit.
/// Rerun compresses each chunk with LZ4, which cannot shrink the noisy low bits of `f64`
/// measurements: at `f64` the values alone of a 25-s run at 1 kHz (58 columns) take 11.6 MB.
///
/// ```
/// let d = nullspace::record::rerun::scalars_descriptor();
/// assert_eq!(d.component.as_str(), "Scalars:scalars");
/// assert!(d.component_type.is_none());
/// ```
pub fn scalars_descriptor() -> ComponentDescriptor {
    ComponentDescriptor {
        component_type: None,
        ..::rerun::Scalars::descriptor_scalars()
    }
}

/// Names each series after its CSV column (or derived name), after `prefix: ` too in a
/// comparison (static); `color`: every series in the run's colour (a comparison).
pub(super) fn log_styles(
    stream: &RecordingStream,
    series: &[Series],
    trace: &Trace,
    prefix: &str,
    color: Option<[u8; 4]>,
) -> Result<(), RecordError> {
    for s in series {
        let columns: Vec<&str> = s.names(trace).collect();
        let names = columns.iter().map(|col| {
            if prefix.is_empty() {
                col.to_string()
            } else {
                format!("{prefix}: {col}")
            }
        });
        let mut style = ::rerun::SeriesLines::new()
            .with_names(names)
            .with_aggregation_policy(AggregationPolicy::Off);
        if let Some(c) = color {
            style = style.with_colors(std::iter::repeat_n(c, columns.len()));
        }
        stream.log_static(s.path.as_str(), &style)?;
    }
    Ok(())
}

/// Sends the rows `from..` of `trace` (one `send_columns` per entity, `f32` values), each
/// entity without the rows inside its runs of equal rows ([`ConstantRuns`]: every send ends
/// with the entity's latest row).
pub(super) fn send(
    stream: &RecordingStream,
    trace: &Trace,
    from: usize,
    series: &mut [Series],
) -> Result<(), RecordError> {
    if from >= trace.len() {
        return Ok(());
    }
    let rows: Vec<&[f64]> = (from..trace.len()).map(|i| trace.row(i)).collect();
    let w = trace.width();
    for s in series {
        let inputs = s.derived.iter().flat_map(|(_, c)| c);
        if s.columns.iter().chain(inputs).any(|c| *c >= w) {
            continue;
        }
        let k = s.width();
        // Every row's f32 values once; the runs pick the rows to send from them.
        let mut all: Vec<f32> = Vec::with_capacity(rows.len() * k);
        for r in &rows {
            s.push_row(r, &mut all);
        }
        let row_values: Vec<&[f32]> = all.chunks(k).collect();
        let keep = s.runs.kept(&row_values, |r, v| v.extend_from_slice(r));
        let values: Vec<f32> = keep.iter().flat_map(|i| row_values[*i]).copied().collect();
        let time = TimeColumn::new_duration_secs(TIMELINE, keep.iter().map(|i| rows[*i][0]));
        let array: ArrayRef = Arc::new(Float32Array::from(values));
        let column = SerializedComponentBatch::new(array, scalars_descriptor())
            .partitioned(std::iter::repeat_n(k, keep.len()))?;
        stream.send_columns(s.path.as_str(), [time], [column])?;
    }
    Ok(())
}
