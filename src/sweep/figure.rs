//! The named figures of a run's [`Summary`]: the columns of `summary.csv`, the names
//! `--expect`, `--sort` and `--plot-y` take. One registry, [`FIGURES`], documents them all
//! and reads each from the summary.
//!
//! A name is a template with at most one placeholder: `task<k>_err_max` (one per task, `k`
//! from 1 as in the scene file), `<name>.contact_peak` (one per obstacle, by its name).
//! Every summary line shows figures of the registry: each entry names the line it is shown
//! in ([`FigureDoc::line`]), and a test keeps every line of the summary covered.
//!
//! To add a figure: a field in [`Summary`] (and its line in `Summary::rows`), then an entry
//! here (name, meaning, unit, the line's label pattern, a function that pushes its values),
//! then its row in the figure tables of docs/sweeps.md and docs/command.md (tests keep the
//! three in step).

use super::SweepError;
use crate::record::Summary;

/// The values of one figure of a summary, pushed as `(name, value)` (none when the run does
/// not have it, several for a per-task or per-obstacle figure).
pub type Values = fn(&Summary, &mut Vec<(String, f64)>);

/// One named figure: its name, what it measures, its unit, its summary line, its values.
#[derive(Clone, Copy, Debug)]
pub struct FigureDoc {
    /// Name, a template: `task<k>_…` one per task (`k` from 1), `<name>.…` one per obstacle.
    pub name: &'static str,
    /// What it measures.
    pub meaning: &'static str,
    /// Unit.
    pub unit: &'static str,
    /// The label of the summary line it is shown in, `*` for any text (`* min distance`).
    pub line: &'static str,
    /// Its values in a summary.
    pub values: Values,
}

/// Every figure of a summary, in the order of `summary.csv`.
#[rustfmt::skip]
pub const FIGURES: [FigureDoc; 34] = [
    doc("sim_time", "simulated time", "s", "simulated time", |s, o| one(o, "sim_time", s.sim_time)),
    doc("task<k>_err_max", "task k error max (norm of e_k; the avoidance task's e_k: below)", "task's unit", "* error max / RMS", |s, o| per_task(o, "_err_max", &s.task_err_max)),
    doc("task<k>_err_rms", "task k error RMS", "task's unit", "* error max / RMS", |s, o| per_task(o, "_err_rms", &s.task_err_rms)),
    doc("tool_err_max", "tool position error max ‖x_d − x‖", "m", "tool position error max", |s, o| one(o, "tool_err_max", s.ee_err_max)),
    doc("tau_max", "max |τ_i| applied", "N·m", "max |τ|", |s, o| one(o, "tau_max", s.tau_max)),
    doc("saturated_steps", "steps with a torque clamped at its limit", "steps", "saturated steps", |s, o| one(o, "saturated_steps", s.saturated_steps as f64)),
    doc("contact_time", "contact duration", "s", "contact duration", |s, o| one(o, "contact_time", s.contact_time)),
    doc("contact_peak", "peak contact force norm", "N", "peak contact force", |s, o| one(o, "contact_peak", s.contact_peak)),
    doc("tau_ext_peak", "peak |τ_ext,i|", "N·m", "peak |τ_ext|", |s, o| one(o, "tau_ext_peak", s.tau_ext_peak)),
    doc("tau_msr_err_peak", "peak |τ_ext,i − τ_msr,i|", "N·m", "peak |τ_ext − τ_msr|", |s, o| one(o, "tau_msr_err_peak", s.tau_msr_err_peak)),
    doc("<name>.contact_peak", "obstacle's peak contact force ‖Σ F‖ (obstacles with soft contact or limits)", "N", "*: peak force", |s, o| per_safety(s, o, "contact_peak", |x| Some(x.peak_force))),
    doc("<name>.contact_peak_time", "when the obstacle's peak force occurred", "s", "*: peak force", |s, o| per_safety(s, o, "contact_peak_time", |x| Some(x.peak_force_t))),
    doc("<name>.force_ratio", "obstacle's peak force over its max_force (with max_force)", "×", "*: peak force", |s, o| per_safety(s, o, "force_ratio", |x| x.force_ratio())),
    doc("<name>.pressure_peak", "obstacle's peak pressure (soft patches with a contact area)", "N/cm²", "*: peak pressure", |s, o| per_safety(s, o, "pressure_peak", |x| x.peak_pressure)),
    doc("<name>.pressure_ratio", "obstacle's peak pressure over its max_pressure", "×", "*: peak pressure", |s, o| per_safety(s, o, "pressure_ratio", |x| x.pressure_ratio())),
    doc("<name>.impulse", "impulse transferred ∫ ‖Σ F‖ dt", "N·s", "*: impulse", |s, o| per_safety(s, o, "impulse", |x| Some(x.impulse))),
    doc("<name>.force_exceeded", "times the force rose above max_force", "times", "*: limits exceeded", |s, o| per_safety(s, o, "force_exceeded", |x| Some(x.force_exceeded as f64))),
    doc("<name>.pressure_exceeded", "times the pressure rose above max_pressure", "times", "*: limits exceeded", |s, o| per_safety(s, o, "pressure_exceeded", |x| Some(x.pressure_exceeded as f64))),
    doc("clearance_min", "smallest link–obstacle distance of the run, over the measured obstacles (avoidance task or [recording] clearance)", "m", "* min distance", clearance_min),
    doc("clearance_time", "time with some link closer than the safety distance to some obstacle", "s", "* time < * m", clearance_time),
    doc("<name>.clearance_min", "smallest distance between any measured link and the obstacle", "m", "* min distance", |s, o| per_clearance(s, o, "clearance_min", |c| c.min_distance)),
    doc("self_clearance_min", "smallest distance between two links of a self-collision avoidance task's pairs", "m", "link–link min distance", |s, o| self_clearance(s, o, "self_clearance_min", |c| c.min_distance)),
    doc("self_contact_time", "time two of the robot's links touched in the engine (with [engine] self_collision)", "s", "self-contact duration", |s, o| if let Some(t) = s.self_contact_time { one(o, "self_contact_time", t) }),
    doc("self_clearance_time", "time with two such links closer than the safety distance", "s", "link–link time < * m", |s, o| self_clearance(s, o, "self_clearance_time", |c| c.time_below_safety)),
    doc("<name>.clearance_time", "time with some link closer than the safety distance to the obstacle", "s", "* time < * m", |s, o| per_clearance(s, o, "clearance_time", |c| c.time_below_safety)),
    doc("limit_distance_min", "smallest distance of a joint to its position limit (negative beyond it)", "m or rad", "min distance to a position limit", |s, o| limit(s, o, "limit_distance_min", |l| l.position_margin_min)),
    doc("velocity_ratio_max", "largest |q̇_i| / v_max,i", "×", "max |q̇|/limit", |s, o| limit(s, o, "velocity_ratio_max", |l| l.velocity_ratio_max)),
    doc("torque_ratio_max", "largest |τ_i| / effort_i commanded (before the clamp)", "×", "max |τ|/effort (commanded)", |s, o| limit(s, o, "torque_ratio_max", |l| l.torque_ratio_max)),
    doc("stops_hit", "times a joint arrived at a hard stop of the engine", "times", "hard stops hit", |s, o| limit(s, o, "stops_hit", |l| l.stops_hit as f64)),
    doc("clamped_steps", "steps on which the actuator clamped a torque", "steps", "steps clamped", |s, o| limit(s, o, "clamped_steps", |l| l.steps_clamped as f64)),
    doc("bound_steps", "steps with a bound of [controller.limits] active", "steps", "steps with a bound active", |s, o| limit(s, o, "bound_steps", |l| l.steps_limited as f64)),
    doc("infeasible_steps", "steps on which the bounds could not all be met", "steps", "steps with infeasible bounds", |s, o| limit(s, o, "infeasible_steps", |l| l.steps_infeasible as f64)),
    doc("wall_time", "wall-clock time of the run", "s", "wall time", |s, o| one(o, "wall_time", s.wall_time)),
    doc("real_time_factor", "simulated seconds per wall-clock second", "×", "real-time factor", |s, o| one(o, "real_time_factor", s.real_time_factor())),
];

/// The summary lines that are text, not figures.
pub const TEXT_LINES: [&str; 1] = ["joint damping / friction"];

const fn doc(
    name: &'static str,
    meaning: &'static str,
    unit: &'static str,
    line: &'static str,
    values: Values,
) -> FigureDoc {
    FigureDoc {
        name,
        meaning,
        unit,
        line,
        values,
    }
}

fn one(out: &mut Vec<(String, f64)>, name: &str, v: f64) {
    out.push((name.to_string(), v));
}

fn per_task(out: &mut Vec<(String, f64)>, suffix: &str, v: &[f64]) {
    for (k, v) in v.iter().enumerate() {
        out.push((format!("task{}{suffix}", k + 1), *v));
    }
}

fn per_safety(
    s: &Summary,
    out: &mut Vec<(String, f64)>,
    what: &str,
    f: fn(&crate::record::ObstacleSafety) -> Option<f64>,
) {
    for x in &s.safety {
        if let Some(v) = f(x) {
            out.push((format!("{}.{what}", x.name), v));
        }
    }
}

fn per_clearance(
    s: &Summary,
    out: &mut Vec<(String, f64)>,
    what: &str,
    f: fn(&crate::record::ObstacleClearance) -> f64,
) {
    for c in obstacles(s) {
        out.push((format!("{}.{what}", c.obstacle), f(c)));
    }
}

/// The link–obstacle entries of [`Summary::avoidance`] (the link–link one left out).
fn obstacles(s: &Summary) -> impl Iterator<Item = &crate::record::ObstacleClearance> {
    s.avoidance
        .iter()
        .filter(|c| c.obstacle != crate::record::SELF_PAIRS)
}

fn self_clearance(
    s: &Summary,
    out: &mut Vec<(String, f64)>,
    name: &str,
    f: fn(&crate::record::ObstacleClearance) -> f64,
) {
    let pairs = s
        .avoidance
        .iter()
        .filter(|c| c.obstacle == crate::record::SELF_PAIRS);
    for c in pairs {
        one(out, name, f(c));
    }
}

fn clearance_min(s: &Summary, out: &mut Vec<(String, f64)>) {
    if obstacles(s).next().is_some() {
        let min = obstacles(s).map(|c| c.min_distance);
        one(out, "clearance_min", min.fold(f64::INFINITY, f64::min));
    }
}

fn clearance_time(s: &Summary, out: &mut Vec<(String, f64)>) {
    if obstacles(s).next().is_some() {
        one(out, "clearance_time", s.clearance_time);
    }
}

fn limit(
    s: &Summary,
    out: &mut Vec<(String, f64)>,
    name: &str,
    f: fn(&crate::record::LimitFigures) -> f64,
) {
    if let Some(l) = &s.limits {
        one(out, name, f(l));
    }
}

/// The figures that measure the machine, not the run (left out when tables are compared).
pub const WALL_TIME_FIGURES: [&str; 2] = ["wall_time", "real_time_factor"];

/// Every figure of `s` by name, in [`FIGURES`] order (a per-task or per-obstacle figure
/// once per task or obstacle).
pub fn figures(s: &Summary) -> Vec<(String, f64)> {
    let mut out = Vec::new();
    for f in &FIGURES {
        (f.values)(s, &mut out);
    }
    out
}

/// Figure `name` of `s`, if the run has it.
pub fn figure(s: &Summary, name: &str) -> Option<f64> {
    figures(s)
        .into_iter()
        .find(|(n, _)| n == name)
        .map(|(_, v)| v)
}

/// Whether `name` is an instance of template `template` (`task<k>_err_max`: `k` ≥ 1;
/// `<name>.impulse`: any non-empty name).
fn matches(template: &str, name: &str) -> bool {
    let Some((head, rest)) = template.split_once('<') else {
        return template == name;
    };
    let Some((hole, tail)) = rest.split_once('>') else {
        return false;
    };
    let Some(mid) = name.strip_prefix(head).and_then(|n| n.strip_suffix(tail)) else {
        return false;
    };
    match hole {
        "k" => mid.parse::<usize>().is_ok_and(|k| k >= 1),
        _ => !mid.is_empty(),
    }
}

/// Whether `name` is a figure's name (for some scene).
pub fn is_figure_name(name: &str) -> bool {
    FIGURES.iter().any(|f| matches(f.name, name))
}

/// The registry entry of figure `name`.
pub fn doc_of(name: &str) -> Option<&'static FigureDoc> {
    FIGURES.iter().find(|f| matches(f.name, name))
}

/// The figure names as a comma-separated list, for error messages.
pub fn figure_names() -> String {
    FIGURES
        .iter()
        .map(|f| f.name)
        .collect::<Vec<_>>()
        .join(", ")
}

/// The names of the figures of `shape` (a run's summary, or
/// [`summary_shape`](crate::scene::summary_shape) of a scene) as a comma-separated list.
pub fn figure_names_of(shape: &Summary) -> String {
    let names: Vec<String> = figures(shape).into_iter().map(|(n, _)| n).collect();
    names.join(", ")
}

/// Checks that figure `name`, given to `flag` on the command line, is one the runs of a
/// scene will have (`shape`: [`summary_shape`](crate::scene::summary_shape) of the scene).
///
/// ```
/// use nullspace::record::Summary;
/// use nullspace::sweep::figure::check_figure;
/// let shape = Summary { task_err_max: vec![0.0], task_err_rms: vec![0.0], ..Default::default() };
/// assert!(check_figure("--sort", "tool_err_max", &shape).is_ok());
/// let e = check_figure("--sort", "task2_err_max", &shape).unwrap_err().to_string();
/// assert!(e.starts_with("--sort task2_err_max (from the command line): the scene has no"), "{e}");
/// ```
pub fn check_figure(flag: &str, name: &str, shape: &Summary) -> Result<(), SweepError> {
    let message = if !is_figure_name(name) {
        format!("unknown figure (figures: {})", figure_names())
    } else if figure(shape, name).is_none() {
        format!(
            "the scene has no such figure (its figures: {})",
            figure_names_of(shape)
        )
    } else {
        return Ok(());
    };
    Err(SweepError::Figure {
        flag: flag.to_string(),
        name: name.to_string(),
        message,
    })
}

/// Whether the summary line `label` shows figures of the registry (or is a text line).
pub fn line_has_figure(label: &str) -> bool {
    TEXT_LINES.contains(&label) || FIGURES.iter().any(|f| glob(f.line, label))
}

/// Whether `text` matches `pattern`, `*` standing for any text.
fn glob(pattern: &str, text: &str) -> bool {
    match pattern.split_once('*') {
        None => pattern == text,
        Some((head, rest)) => {
            let Some(t) = text.strip_prefix(head) else {
                return false;
            };
            (0..=t.len())
                .filter(|&i| t.is_char_boundary(i))
                .any(|i| glob(rest, &t[i..]))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::record::{LimitFigures, ObstacleClearance, ObstacleSafety, SafetyLimits};

    /// A summary with every optional part: two tasks, an obstacle with safety and
    /// clearance figures, the limit figures, the joint dynamics line.
    fn full() -> Summary {
        Summary {
            task_err_max: vec![1.0, 2.0],
            task_err_rms: vec![0.5, 0.25],
            task_names: vec!["position".into(), String::new()],
            ee_err_max: 3e-5,
            wall_time: 2.0,
            sim_time: 4.0,
            safety: vec![ObstacleSafety {
                name: "torso".into(),
                limits: SafetyLimits {
                    max_force: Some(100.0),
                    max_pressure: Some(10.0),
                },
                peak_force: 50.0,
                peak_pressure: Some(2.0),
                ..Default::default()
            }],
            joint_dynamics: Some("1–7: damping 0.1".into()),
            avoidance: vec![
                ObstacleClearance {
                    obstacle: "torso".into(),
                    min_distance: 0.07,
                    time_below_safety: 0.5,
                    safety: 0.1,
                },
                ObstacleClearance {
                    obstacle: "forearm".into(),
                    min_distance: 0.03,
                    time_below_safety: 1.5,
                    safety: 0.1,
                },
                ObstacleClearance {
                    obstacle: crate::record::SELF_PAIRS.into(),
                    min_distance: 0.01,
                    time_below_safety: 0.25,
                    safety: 0.03,
                },
            ],
            clearance_time: 1.75,
            self_contact_time: Some(0.125),
            limits: Some(LimitFigures {
                stops_hit: 2,
                shown: true,
                ..Default::default()
            }),
            ..Default::default()
        }
    }

    #[test]
    fn every_figure_of_a_summary_is_named_in_the_table() {
        let s = full();
        for (name, _) in figures(&s) {
            assert!(is_figure_name(&name), "{name}");
        }
        assert_eq!(figure(&s, "tool_err_max"), Some(3e-5));
        assert_eq!(figure(&s, "task2_err_rms"), Some(0.25));
        assert_eq!(figure(&s, "real_time_factor"), Some(2.0));
        assert_eq!(figure(&s, "task3_err_max"), None);
        assert_eq!(figure(&s, "clearance_min"), Some(0.03));
        assert_eq!(figure(&s, "clearance_time"), Some(1.75));
        assert_eq!(figure(&s, "forearm.clearance_min"), Some(0.03));
        assert_eq!(figure(&s, "self_clearance_min"), Some(0.01));
        assert_eq!(figure(&s, "self_clearance_time"), Some(0.25));
        assert_eq!(figure(&s, "self_contact_time"), Some(0.125));
        assert_eq!(figure(&s, "torso.clearance_time"), Some(0.5));
        assert_eq!(figure(&s, "torso.contact_peak"), Some(50.0));
        assert_eq!(figure(&s, "torso.force_ratio"), Some(0.5));
        assert_eq!(figure(&s, "stops_hit"), Some(2.0));
        assert!(!is_figure_name("task0_err_max") && !is_figure_name("tool_err"));
        assert!(!is_figure_name(".contact_peak") && is_figure_name("a.b.impulse"));
    }

    /// Every line of the summary shows figures of the registry: a new summary line without
    /// its figure fails here.
    #[test]
    fn every_summary_line_is_a_figure() {
        let s = full();
        let rows = s.rows();
        assert!(rows.len() > 25, "{rows:?}");
        for (label, _) in rows {
            assert!(
                line_has_figure(&label),
                "summary line '{label}' has no figure"
            );
        }
        assert!(glob("* time < * m", "forearm time < 0.050 m"));
        assert!(!glob("* min distance", "min distance to a position limit"));
    }

    #[test]
    fn templates_match_their_instances() {
        assert!(matches("task<k>_err_max", "task12_err_max"));
        assert!(!matches("task<k>_err_max", "taskx_err_max"));
        assert!(matches("<name>.contact_peak", "forearm.contact_peak"));
        assert!(!matches("<name>.contact_peak", "contact_peak"));
        assert_eq!(doc_of("forearm.impulse").map(|d| d.unit), Some("N·s"));
    }
}
