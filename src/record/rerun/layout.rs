//! The viewer layout (Rerun blueprint): the 3-D scene with the event log and scene text
//! beside it, and one time-series view per group of series, each overlaying every run.

use ::rerun::blueprint::components::PanelState;
use ::rerun::blueprint::{
    Blueprint, BlueprintActivation, BlueprintPanel, ContainerLike, Grid, Horizontal,
    SelectionPanel, Spatial3DView, Tabs, TextDocumentView, TextLogView, TimePanel, TimeSeriesView,
    Vertical,
};
use ::rerun::RecordingStream;

use super::{entity, RecordError};

/// `(title, group under plots/)` of the time-series views on the first tab.
const MAIN: [(&str, &str); 6] = [
    ("q (rad)", "q"),
    ("τ (N·m)", "tau"),
    ("τ_ext (N·m)", "tau_ext"),
    ("task error", "task_err"),
    ("σ of J̄_k", "sigma"),
    ("contact force (N)", "contact_force"),
];

/// `(title, group)` of the other time-series views, one tab each.
const MORE: [(&str, &str); 7] = [
    ("q̇ (rad/s)", "qd"),
    ("τ_msr (N·m)", "tau_msr"),
    ("λ", "lambda"),
    ("tool (m)", "ee"),
    ("desired tool (m)", "ee_d"),
    ("orientation error", "ori_err"),
    ("contact active", "contact_active"),
];

/// One query per run: `+ /P/<rel>/**`.
fn contents(prefixes: &[String], rel: &str) -> Vec<String> {
    prefixes
        .iter()
        .map(|p| format!("+ /{}/**", entity(p, rel)))
        .collect()
}

fn series_view(prefixes: &[String], title: &str, group: &str) -> ContainerLike {
    TimeSeriesView::new(title)
        .with_contents(contents(prefixes, &format!("plots/{group}")))
        .into()
}

/// The layout for runs under `prefixes` (`""` for a single run without prefix).
pub(super) fn blueprint(prefixes: &[String]) -> Blueprint {
    let world = Spatial3DView::new("3-D").with_origin("/").with_contents(
        prefixes
            .iter()
            .map(|p| format!("+ /{}/**", entity(p, "world")))
            .collect::<Vec<_>>(),
    );
    let side = Tabs::new([
        TextLogView::new("events")
            .with_contents(contents(prefixes, "events"))
            .into(),
        TextDocumentView::new("scene")
            .with_contents(contents(prefixes, "scene"))
            .into(),
    ]);
    let left = Vertical::new([world.into(), side.into()]).with_row_shares([3.0, 1.0]);
    let main = Grid::new(MAIN.map(|(t, g)| series_view(prefixes, t, g)))
        .with_name("plots")
        .with_grid_columns(2);
    let mut tabs: Vec<ContainerLike> = vec![main.into()];
    tabs.extend(MORE.map(|(t, g)| series_view(prefixes, t, g)));
    let right = Tabs::new(tabs);
    Blueprint::new(Horizontal::new([left.into(), right.into()]).with_column_shares([1.0, 1.0]))
        .with_auto_views(false)
        // Room for the views; both side panels open with one click.
        .with_blueprint_panel(BlueprintPanel::from_state(PanelState::Collapsed))
        .with_selection_panel(SelectionPanel::from_state(PanelState::Collapsed))
        .with_time_panel(TimePanel::new().with_timeline(super::TIMELINE))
}

/// Sends the layout for `prefixes`, making it the active and default one.
pub(super) fn send(stream: &RecordingStream, prefixes: &[String]) -> Result<(), RecordError> {
    blueprint(prefixes).send(stream, BlueprintActivation::default())?;
    Ok(())
}
