//! The viewer layouts (Rerun blueprints).
//!
//! - One run ([`blueprint`] with one [`RunView`]): the 3-D scene with the event log and scene
//!   text beside it, and one time-series view per group of series.
//! - Several runs (a comparison): the 3-D scene with every run (offset side by side or
//!   overlaid, [`CompareView`]), one events log for all runs, the comparison table and each
//!   run's scene text; plot tabs in which every plot overlays one quantity from all runs — tool
//!   position and orientation error, each task's error, τ and τ_ext per joint, contact
//!   force — each run in its own colour ([`run_color`]) in every view.
//!
//! The layout is sent before the runs' data (see `Recorder::announce`): a viewer that loads a
//! file and meets its data before any blueprint builds an automatic layout of its own, and a
//! large comparison file is still loading when that happens.

use ::rerun::blueprint::components::{PanelState, PlayState};
use ::rerun::blueprint::{
    Blueprint, BlueprintActivation, BlueprintPanel, ContainerLike, Grid, Horizontal,
    SelectionPanel, Spatial3DView, Tabs, TextDocumentView, TextLogView, TimePanel, TimeSeriesView,
    Vertical, VisualizableArchetype as _, Visualizer, VisualizerComponentMapping,
};
use ::rerun::RecordingStream;

use super::series::TOOL;
use super::{entity, RecordError, SeriesLayout};

/// Entity (root level) of the comparison table of a multi-run recording.
pub const COMPARISON: &str = "comparison";

/// `(title, group under plots/)` of the time-series views on the first tab of one run.
const MAIN: [(&str, &str); 6] = [
    ("q (rad)", "q"),
    ("τ (N·m)", "tau"),
    ("τ_ext (N·m)", "tau_ext"),
    ("task error", "task_err"),
    ("σ of J̄_k", "sigma"),
    ("contact force (N)", "contact_force"),
];

/// `(title, group)` of the other time-series views of one run, one tab each.
const MORE: [(&str, &str); 6] = [
    ("q̇ (rad/s)", "qd"),
    ("τ_msr (N·m)", "tau_msr"),
    ("λ", "lambda"),
    ("tool (m)", "ee"),
    ("orientation error", "ori_err"),
    ("contact active", "contact_active"),
];

/// Colours of the runs of a comparison, in run order (then repeating): Tableau 10.
const RUN_COLORS: [[u8; 4]; 10] = [
    [31, 119, 180, 255],
    [255, 127, 14, 255],
    [44, 160, 44, 255],
    [214, 39, 40, 255],
    [148, 103, 189, 255],
    [140, 86, 75, 255],
    [227, 119, 194, 255],
    [127, 127, 127, 255],
    [188, 189, 34, 255],
    [23, 190, 207, 255],
];

/// The colour of the `i`-th run of a comparison (0-based), the same in every view.
pub fn run_color(i: usize) -> [u8; 4] {
    RUN_COLORS[i % RUN_COLORS.len()]
}

/// How a comparison shows its runs in the 3-D view.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CompareView {
    /// Each run's world offset by `i × spacing` along `axis` (unit vector), labelled with its
    /// name.
    SideBySide {
        /// Direction of the offset (base frame).
        axis: [f64; 3],
        /// Distance between two runs (m).
        spacing: f64,
    },
    /// Every run in the same place; robot and tool path in the run's colour.
    Overlay,
}

impl Default for CompareView {
    /// Side by side along y, 1.5 m apart (the LWR reaches about 1.1 m).
    fn default() -> Self {
        Self::SideBySide {
            axis: [0.0, 1.0, 0.0],
            spacing: 1.5,
        }
    }
}

impl CompareView {
    /// Where the world of the `i`-th run is placed.
    pub fn offset(&self, i: usize) -> [f64; 3] {
        match *self {
            Self::SideBySide { axis, spacing } => axis.map(|a| a * spacing * i as f64),
            Self::Overlay => [0.0; 3],
        }
    }
}

/// What the layout needs of one run.
#[derive(Clone, Debug, PartialEq)]
pub struct RunView {
    /// Entity prefix (`""` for a single run).
    pub prefix: String,
    /// Joints.
    pub joints: usize,
    /// Tasks.
    pub tasks: usize,
    /// How its series are laid out.
    pub series: SeriesLayout,
    /// Whether it logs collision hulls (a robot with collision meshes), which the 3-D view
    /// leaves out.
    pub hulls: bool,
}

/// One query per run: `+ /P/<rel>/**`.
fn contents(runs: &[RunView], rel: &str) -> Vec<String> {
    runs.iter()
        .map(|r| format!("+ /{}/**", entity(&r.prefix, rel)))
        .collect()
}

fn series_view(runs: &[RunView], title: &str, group: &str) -> ContainerLike {
    // The tool's two views each show part of `plots/ee` in the wide layout: the actual and
    // desired positions, and the orientation error with its angle (the tool position error
    // has a view of its own, [`tool_error`]).
    let tool_part = match group {
        "ee" => Some(&EE_POSITION[..]),
        "ori_err" => Some(&EE_ORIENTATION[..]),
        _ => None,
    };
    match (runs.first(), tool_part) {
        (Some(run), Some(part)) if run.series == SeriesLayout::PerGroup => {
            let view = TimeSeriesView::new(title).with_contents(contents(runs, TOOL));
            let path = format!("/{}", entity(&run.prefix, TOOL));
            let mask: Vec<bool> = (0..EE_SERIES).map(|i| part.contains(&i)).collect();
            view.with_override(path.as_str(), visible_series(&mask))
                .into()
        }
        _ => TimeSeriesView::new(title)
            .with_contents(contents(runs, &format!("plots/{group}")))
            .into(),
    }
}

/// The 3-D view of every run's world, without the engine's collision hulls (hidden by
/// default: add `world/robot/collision_hulls` back in the viewer to see what collides).
fn world_view(runs: &[RunView]) -> ContainerLike {
    let hidden = runs
        .iter()
        .filter(|r| r.hulls)
        .map(|r| format!("- /{}/**", entity(&r.prefix, super::hulls::COLLISION_HULLS)));
    Spatial3DView::new("3-D")
        .with_origin("/")
        .with_contents(contents(runs, "world").into_iter().chain(hidden))
        .into()
}

/// The layout for `runs` (one run: the single-run layout; more: the comparison layout).
pub fn blueprint(runs: &[RunView]) -> Blueprint {
    let root = if runs.len() > 1 {
        compare_root(runs)
    } else {
        single_root(runs)
    };
    let time = TimePanel::new().with_timeline(super::TIMELINE);
    // A comparison opens at the end of its runs, so every 3-D trace is drawn; play replays it.
    let time = if runs.len() > 1 {
        time.with_play_state(PlayState::Following)
    } else {
        time
    };
    Blueprint::new(root)
        .with_auto_views(false)
        // Room for the views; both side panels open with one click.
        .with_blueprint_panel(BlueprintPanel::from_state(PanelState::Collapsed))
        .with_selection_panel(SelectionPanel::from_state(PanelState::Collapsed))
        .with_time_panel(time)
}

/// One run: 3-D with events and scene text; a grid of the main plots and a tab per group.
fn single_root(runs: &[RunView]) -> ContainerLike {
    let side = Tabs::new([
        TextLogView::new("events")
            .with_contents(contents(runs, "events"))
            .into(),
        TextDocumentView::new("scene")
            .with_contents(contents(runs, "scene"))
            .into(),
    ]);
    let left = Vertical::new([world_view(runs), side.into()]).with_row_shares([3.0, 1.0]);
    let main = Grid::new(MAIN.map(|(t, g)| series_view(runs, t, g)))
        .with_name("plots")
        .with_grid_columns(2);
    let mut tabs: Vec<ContainerLike> = vec![main.into()];
    tabs.extend(MORE.map(|(t, g)| series_view(runs, t, g)));
    if let Some(run) = runs.first() {
        tabs.push(overlay(runs, "tool position error (m)", &tool_error(run)));
    }
    Horizontal::new([left.into(), Tabs::new(tabs).into()])
        .with_column_shares([1.0, 1.0])
        .into()
}

/// Several runs: 3-D of all runs with one events log, the comparison table and the scene
/// texts; tabs of plots overlaying one quantity from every run each.
fn compare_root(runs: &[RunView]) -> ContainerLike {
    let mut side: Vec<ContainerLike> = vec![
        TextLogView::new("events")
            .with_contents(contents(runs, "events"))
            .into(),
        TextDocumentView::new("comparison")
            .with_contents([format!("+ /{COMPARISON}")])
            .into(),
    ];
    side.extend(runs.iter().map(|r| {
        TextDocumentView::new(format!("scene: {}", r.prefix))
            .with_contents([format!("+ /{}", entity(&r.prefix, "scene"))])
            .into()
    }));
    let left =
        Vertical::new([world_view(runs), Tabs::new(side).into()]).with_row_shares([3.0, 1.0]);
    let tabs = vec![
        errors_tab(runs),
        per_joint_tab(runs, "τ (N·m)", "tau"),
        per_joint_tab(runs, "τ_ext (N·m)", "tau_ext"),
        contact_tab(runs),
        per_joint_tab(runs, "q (rad)", "q"),
        per_task_tab(runs, "σ of J̄_k", "sigma"),
        per_task_tab(runs, "λ", "lambda"),
    ];
    Horizontal::new([left.into(), Tabs::new(tabs).into()])
        .with_column_shares([1.0, 1.0])
        .into()
}

/// What an overlay shows of each run: the entity `rel`, or one series of it.
#[derive(Clone, Debug)]
struct Pick {
    /// Entity path under the run's prefix.
    rel: String,
    /// `(i, count)`: only series `i` (0-based) of the entity's `count` (one group of
    /// [`SeriesLayout::PerGroup`]); `None`: the whole entity.
    series: Option<(usize, usize)>,
}

impl Pick {
    /// The whole entity `rel`.
    fn entity(rel: &str) -> Self {
        Self {
            rel: rel.to_string(),
            series: None,
        }
    }
}

/// A time-series view of what `pick` selects of every run (one series per run).
fn overlay(runs: &[RunView], title: &str, pick: &Pick) -> ContainerLike {
    let paths: Vec<String> = runs
        .iter()
        .map(|r| format!("/{}", entity(&r.prefix, &pick.rel)))
        .collect();
    let mut view = TimeSeriesView::new(title)
        .with_contents(paths.iter().map(|p| format!("+ {p}")).collect::<Vec<_>>());
    if let Some((i, count)) = pick.series {
        for p in &paths {
            view = view.with_override(p.as_str(), only_series(i, count));
        }
    }
    view.into()
}

/// The line visualizer of a wide entity showing its series `i` of `count` only (the others
/// stay in the legend, greyed out).
///
/// The scalars are mapped explicitly onto the visualizer's input: Rerun 0.36's viewer casts
/// the `f32` series ([`super::scalars_descriptor`]) for the visualizers it picks itself,
/// but reads an overriding visualizer's input as `f64` unless it is mapped (headless
/// screenshots with 0.36.3: an empty plot without the mapping, the series with it).
fn only_series(i: usize, count: usize) -> Visualizer {
    let mask: Vec<bool> = (0..count).map(|j| j == i).collect();
    visible_series(&mask)
}

/// The line visualizer of a wide entity showing the series where `mask` is true (see
/// [`only_series`]).
fn visible_series(mask: &[bool]) -> Visualizer {
    let scalars = ::rerun::Scalars::descriptor_scalars().component;
    ::rerun::SeriesLines::new()
        .with_visible_series(mask.iter().copied())
        .visualizer()
        .with_mappings([VisualizerComponentMapping::new_source_component(
            scalars.as_str(),
            scalars.as_str(),
        )
        .into()])
}

/// Series `i` (1-based as the CSV, `name` its suffix) of `count` in `group`: its own entity
/// ([`SeriesLayout::PerColumn`]) or one series of the group's entity.
fn indexed(run: &RunView, group: &str, i: usize, name: &str, count: usize) -> Pick {
    match run.series {
        SeriesLayout::PerColumn => Pick::entity(&format!("plots/{group}/{name}")),
        SeriesLayout::PerGroup => Pick {
            rel: format!("plots/{group}"),
            series: Some((i - 1, count)),
        },
    }
}

/// A grid of overlays, one per `(title, pick)` of `views`, each showing that entity (or
/// series) of every run.
fn overlay_grid(
    runs: &[RunView],
    name: &str,
    views: impl IntoIterator<Item = (String, Pick)>,
) -> ContainerLike {
    let views: Vec<ContainerLike> = views
        .into_iter()
        .map(|(title, pick)| overlay(runs, &title, &pick))
        .collect();
    let columns = if views.len() > 4 { 3 } else { 2 };
    Grid::new(views)
        .with_name(name)
        .with_grid_columns(columns)
        .into()
}

/// Tool position error, orientation error and each task's error.
fn errors_tab(runs: &[RunView]) -> ContainerLike {
    let tasks = runs.iter().map(|r| r.tasks).max().unwrap_or(0);
    let Some(first) = runs.first() else {
        return overlay_grid(runs, "errors", Vec::new());
    };
    let mut views = vec![
        ("tool position error (m)".to_string(), tool_error(first)),
        (
            "orientation error (rad)".to_string(),
            derived(first, "plots/ori_angle", ORI_ANGLE),
        ),
    ];
    views.extend(picks(runs, "task_err", tasks, |k| {
        format!("task {k} error")
    }));
    overlay_grid(runs, "errors", views)
}

/// Series of the tool's entity `plots/ee` in the wide layout: the derived tool error
/// `tool_err` and rotation angle `ori_angle` first (`series::layout`: a view that shows one
/// of them finds it at the top of the legend, which lists every series of the entity), then
/// the actual and desired tool positions `ee_x..z`, `ee_xd..zd` and the orientation error
/// `ori_eta`, `ori_eps1..3` (the trace's column order).
const EE_SERIES: usize = 12;
/// `tool_err` in `plots/ee`.
const TOOL_ERR: usize = 0;
/// `ori_angle` in `plots/ee`.
const ORI_ANGLE: usize = 1;
/// The tool position view's series of `plots/ee`: `ee_x..z`, `ee_xd..zd`.
const EE_POSITION: [usize; 6] = [2, 3, 4, 5, 6, 7];
/// The orientation error view's series of `plots/ee`: `ori_angle`, `ori_eta`, `ori_eps1..3`.
const EE_ORIENTATION: [usize; 5] = [ORI_ANGLE, 8, 9, 10, 11];

/// The tool position error `‖x − x_d‖` of `run`.
fn tool_error(run: &RunView) -> Pick {
    derived(run, "plots/tool_err", TOOL_ERR)
}

/// A derived series of `run`: its own entity `own` ([`SeriesLayout::PerColumn`]) or series
/// `i` of the tool's entity.
fn derived(run: &RunView, own: &str, i: usize) -> Pick {
    match run.series {
        SeriesLayout::PerColumn => Pick::entity(own),
        SeriesLayout::PerGroup => Pick {
            rel: TOOL.to_string(),
            series: Some((i, EE_SERIES)),
        },
    }
}

/// `(title, pick)` of series `1..=count` of `group`, as the first run lays it out.
fn picks(
    runs: &[RunView],
    group: &str,
    count: usize,
    title: impl Fn(usize) -> String,
) -> Vec<(String, Pick)> {
    let Some(first) = runs.first() else {
        return Vec::new();
    };
    (1..=count)
        .map(|i| (title(i), indexed(first, group, i, &i.to_string(), count)))
        .collect()
}

/// One overlay per joint of `group` (`q`, `tau`, `tau_ext`).
fn per_joint_tab(runs: &[RunView], name: &str, group: &str) -> ContainerLike {
    let joints = runs.iter().map(|r| r.joints).max().unwrap_or(0);
    overlay_grid(
        runs,
        name,
        picks(runs, group, joints, |i| format!("{group} {i}")),
    )
}

/// One overlay per task of `group` (`sigma`, `lambda`).
fn per_task_tab(runs: &[RunView], name: &str, group: &str) -> ContainerLike {
    let tasks = runs.iter().map(|r| r.tasks).max().unwrap_or(0);
    overlay_grid(
        runs,
        name,
        picks(runs, group, tasks, |i| format!("{group} {i}")),
    )
}

/// The contact force along x, y and z, and whether a contact is active.
fn contact_tab(runs: &[RunView]) -> ContainerLike {
    let mut views: Vec<(String, Pick)> = match runs.first() {
        Some(first) => ["x", "y", "z"]
            .iter()
            .enumerate()
            .map(|(i, a)| {
                (
                    format!("contact force {a} (N)"),
                    indexed(first, "contact_force", i + 1, a, 3),
                )
            })
            .collect(),
        None => Vec::new(),
    };
    views.push((
        "contact active".into(),
        Pick::entity("plots/contact_active"),
    ));
    overlay_grid(runs, "contact force", views)
}

/// Sends the layout for `runs`, making it the active and default one.
pub(super) fn send(stream: &RecordingStream, runs: &[RunView]) -> Result<(), RecordError> {
    blueprint(runs).send(stream, BlueprintActivation::default())?;
    Ok(())
}
