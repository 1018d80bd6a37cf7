//! The named figures of a run's [`Summary`]: the columns of `summary.csv`, the names
//! `--expect` and `--sort` take. One table, [`FIGURES`], documents them all.

use crate::record::Summary;

/// One named figure: its name, what it measures, its unit.
#[derive(Clone, Copy, Debug)]
pub struct FigureDoc {
    /// Name (`task<k>_…`: one per task, `k` from 1 as in the scene file).
    pub name: &'static str,
    /// What it measures (the summary table's label).
    pub meaning: &'static str,
    /// Unit.
    pub unit: &'static str,
}

/// Every figure of a summary, in the order of `summary.csv`.
#[rustfmt::skip]
pub const FIGURES: [FigureDoc; 12] = [
    doc("sim_time", "simulated time", "s"),
    doc("task<k>_err_max", "task k error max (norm of e_k)", "task's unit"),
    doc("task<k>_err_rms", "task k error RMS", "task's unit"),
    doc("tool_err_max", "tool position error max ‖x_d − x‖", "m"),
    doc("tau_max", "max |τ_i| applied", "N·m"),
    doc("saturated_steps", "steps with a torque clamped at its limit", "steps"),
    doc("contact_time", "contact duration", "s"),
    doc("contact_peak", "peak contact force norm", "N"),
    doc("tau_ext_peak", "peak |τ_ext,i|", "N·m"),
    doc("tau_msr_err_peak", "peak |τ_ext,i − τ_msr,i|", "N·m"),
    doc("wall_time", "wall-clock time of the run", "s"),
    doc("real_time_factor", "simulated seconds per wall-clock second", "×"),
];

const fn doc(name: &'static str, meaning: &'static str, unit: &'static str) -> FigureDoc {
    FigureDoc {
        name,
        meaning,
        unit,
    }
}

/// The figures that measure the machine, not the run (left out when tables are compared).
pub const WALL_TIME_FIGURES: [&str; 2] = ["wall_time", "real_time_factor"];

/// Every figure of `s` by name, in [`FIGURES`] order (the task figures once per task).
pub fn figures(s: &Summary) -> Vec<(String, f64)> {
    let mut out = vec![("sim_time".to_string(), s.sim_time)];
    for (k, v) in s.task_err_max.iter().enumerate() {
        out.push((format!("task{}_err_max", k + 1), *v));
    }
    for (k, v) in s.task_err_rms.iter().enumerate() {
        out.push((format!("task{}_err_rms", k + 1), *v));
    }
    out.extend([
        ("tool_err_max".to_string(), s.ee_err_max),
        ("tau_max".to_string(), s.tau_max),
        ("saturated_steps".to_string(), s.saturated_steps as f64),
        ("contact_time".to_string(), s.contact_time),
        ("contact_peak".to_string(), s.contact_peak),
        ("tau_ext_peak".to_string(), s.tau_ext_peak),
        ("tau_msr_err_peak".to_string(), s.tau_msr_err_peak),
        ("wall_time".to_string(), s.wall_time),
        ("real_time_factor".to_string(), s.real_time_factor()),
    ]);
    out
}

/// Figure `name` of `s`, if the run has it.
pub fn figure(s: &Summary, name: &str) -> Option<f64> {
    figures(s)
        .into_iter()
        .find(|(n, _)| n == name)
        .map(|(_, v)| v)
}

/// Whether `name` is a figure's name (for some number of tasks).
pub fn is_figure_name(name: &str) -> bool {
    if let Some(rest) = name.strip_prefix("task") {
        let k = rest
            .strip_suffix("_err_max")
            .or_else(|| rest.strip_suffix("_err_rms"));
        return k.is_some_and(|k| k.parse::<usize>().is_ok_and(|k| k >= 1));
    }
    FIGURES.iter().any(|f| f.name == name)
}

/// The figure names as a comma-separated list, for error messages.
pub fn figure_names() -> String {
    FIGURES
        .iter()
        .map(|f| f.name)
        .collect::<Vec<_>>()
        .join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_figure_of_a_summary_is_named_in_the_table() {
        let s = Summary {
            task_err_max: vec![1.0, 2.0],
            task_err_rms: vec![0.5, 0.25],
            ee_err_max: 3e-5,
            wall_time: 2.0,
            sim_time: 4.0,
            ..Default::default()
        };
        for (name, _) in figures(&s) {
            assert!(is_figure_name(&name), "{name}");
        }
        assert_eq!(figure(&s, "tool_err_max"), Some(3e-5));
        assert_eq!(figure(&s, "task2_err_rms"), Some(0.25));
        assert_eq!(figure(&s, "real_time_factor"), Some(2.0));
        assert_eq!(figure(&s, "task3_err_max"), None);
        assert!(!is_figure_name("task0_err_max") && !is_figure_name("tool_err"));
    }
}
