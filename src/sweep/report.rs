//! The printed table of a sweep: one line per run, sorted by a figure (`--sort`), failed
//! runs last; the varied values, the main figures and each run's error or failed
//! expectations.

use super::figure::{figure_names, is_figure_name};
use super::table::{SummaryTable, ERROR, EXPECT, RUN};
use super::SweepError;

/// Figures shown besides the sort figure, when the table has them.
const SHOWN: [&str; 6] = [
    "tool_err_max",
    "task1_err_max",
    "task2_err_max",
    "task3_err_max",
    "contact_peak",
    "wall_time",
];

/// The row order of `t` sorted by figure `sort` (ascending; rows without a value, NaN or
/// an error last, then by run), or in run order.
pub fn sorted_rows(t: &SummaryTable, sort: Option<&str>) -> Result<Vec<usize>, SweepError> {
    let mut order: Vec<usize> = (0..t.rows.len()).collect();
    let run = |i: usize| t.rows[i][0].parse::<usize>().unwrap_or(usize::MAX);
    let Some(name) = sort else {
        order.sort_by_key(|&i| run(i));
        return Ok(order);
    };
    let err = t.column(ERROR);
    let failed = |i: usize| err.is_some_and(|e| !t.rows[i][e].is_empty());
    let Some(col) = t.column(name) else {
        if (0..t.rows.len()).all(failed) {
            // No run finished: nothing to sort by (the figure was checked before the runs).
            order.sort_by_key(|&i| run(i));
            return Ok(order);
        }
        return Err(SweepError::Figure {
            flag: "--sort".into(),
            name: name.to_string(),
            message: format!("no such figure in the table (figures: {})", figure_names()),
        });
    };
    let key = |i: usize| {
        let v = t.rows[i][col].parse::<f64>().ok().filter(|v| !v.is_nan());
        match (failed(i), v) {
            (false, Some(v)) => (0, v),
            _ => (1, 0.0),
        }
    };
    order.sort_by(|&a, &b| {
        let (ka, kb) = (key(a), key(b));
        ka.0.cmp(&kb.0)
            .then(ka.1.total_cmp(&kb.1))
            .then(run(a).cmp(&run(b)))
    });
    Ok(order)
}

/// The table as text: run, varied values, the sort figure and the `SHOWN` figures, then the status.
pub fn print_table(t: &SummaryTable, sort: Option<&str>) -> Result<String, SweepError> {
    let order = sorted_rows(t, sort)?;
    let keys = t
        .header
        .iter()
        .filter(|h| !is_figure_name(h) && ![RUN, ERROR, EXPECT].contains(&h.as_str()));
    let mut cols: Vec<&str> = vec![RUN];
    cols.extend(keys.map(String::as_str));
    for f in sort.into_iter().chain(SHOWN) {
        if !cols.contains(&f) && t.column(f).is_some() {
            cols.push(f);
        }
    }
    let idx: Vec<usize> = cols.iter().filter_map(|c| t.column(c)).collect();
    let mut lines: Vec<Vec<String>> = vec![cols.iter().map(|c| c.to_string()).collect()];
    lines[0].push("status".into());
    for &r in &order {
        let row = &t.rows[r];
        let mut cells: Vec<String> = idx
            .iter()
            .enumerate()
            .map(|(k, &i)| {
                if k == 0 {
                    row[i].clone()
                } else {
                    number(&row[i])
                }
            })
            .collect();
        cells.push(status(t, row));
        lines.push(cells);
    }
    Ok(layout(&lines))
}

/// `ok`, the error, or the failed expectations of a row.
fn status(t: &SummaryTable, row: &[String]) -> String {
    let cell = |name: &str| t.column(name).map(|i| row[i].as_str()).unwrap_or("");
    match (cell(ERROR), cell(EXPECT)) {
        ("", "") => "ok".into(),
        ("", f) => format!("expectation failed: {f}"),
        (e, _) => format!("error: {e}"),
    }
}

/// A number in 4 significant digits (whole numbers as they are, exponent form outside
/// 0.01…10⁵); other text unchanged.
fn number(cell: &str) -> String {
    match cell.parse::<f64>() {
        Ok(v) if v.fract() == 0.0 && v.abs() < 1e6 => format!("{v}"),
        Ok(v) if (1e-2..1e5).contains(&v.abs()) => {
            let digits = 3 - v.abs().log10().floor() as i32;
            format!("{v:.*}", digits.max(0) as usize)
        }
        Ok(v) if v.is_finite() => format!("{v:.3e}"),
        _ => cell.to_string(),
    }
}

/// Left-aligned columns two spaces apart.
fn layout(lines: &[Vec<String>]) -> String {
    let n = lines.iter().map(Vec::len).max().unwrap_or(0);
    let width = |c: usize| {
        lines
            .iter()
            .filter_map(|l| l.get(c))
            .map(|s| s.chars().count())
            .max()
            .unwrap_or(0)
    };
    let widths: Vec<usize> = (0..n).map(width).collect();
    let mut out = String::new();
    for l in lines {
        let cells: Vec<String> = l
            .iter()
            .zip(&widths)
            .map(|(s, &w)| format!("{s}{}", " ".repeat(w - s.chars().count())))
            .collect();
        out.push_str(cells.join("  ").trim_end());
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sort_puts_failed_runs_last() {
        let t = SummaryTable {
            header: ["run", "k", "tool_err_max", "error", "expect_failed"]
                .map(String::from)
                .to_vec(),
            rows: vec![
                ["0", "1", "3e-4", "", ""].map(String::from).to_vec(),
                ["1", "2", "", "diverged", ""].map(String::from).to_vec(),
                ["2", "3", "1e-4", "", ""].map(String::from).to_vec(),
            ],
        };
        assert_eq!(sorted_rows(&t, Some("tool_err_max")).unwrap(), [2, 0, 1]);
        assert!(sorted_rows(&t, Some("tau_max")).is_err());
        let text = print_table(&t, Some("tool_err_max")).unwrap();
        assert!(text.lines().nth(1).unwrap().starts_with("2 "), "{text}");
        assert!(text.contains("error: diverged"));
    }

    #[test]
    fn numbers_show_four_significant_digits() {
        assert_eq!(number("31.99999999"), "32.00");
        assert_eq!(number("0.0512345"), "0.05123");
        assert_eq!(number("64.0"), "64");
        assert_eq!(number("0.00004487"), "4.487e-5");
        assert_eq!(number("[1,2]"), "[1,2]");
    }
}
