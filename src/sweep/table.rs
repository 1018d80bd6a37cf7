//! `summary.csv`: one row per run of a sweep (its number, the varied values, every figure
//! of its summary, its error and failed expectations), written, read back and merged
//! (`scene sweep-merge`), and printed as a table sorted by a figure.

use std::path::Path;

use super::figure::{figures, WALL_TIME_FIGURES};
use super::SweepError;
use crate::record::Summary;

/// Name of the run-number column.
pub const RUN: &str = "run";
/// Name of the column with a run's error (empty when it finished).
pub const ERROR: &str = "error";
/// Name of the column with a run's failed expectations (`; `-separated).
pub const EXPECT: &str = "expect_failed";

/// What a sweep knows of one run.
#[derive(Clone, Debug)]
pub struct Row {
    /// Run number in the plan.
    pub run: usize,
    /// The varied values (TOML text), one per axis.
    pub values: Vec<String>,
    /// The summary, if the run started (also when it stopped early).
    pub summary: Option<Summary>,
    /// Why the run failed to start or finish.
    pub error: Option<String>,
    /// Its failed expectations.
    pub failed: Vec<String>,
    /// Its warning events ([`JobOutcome::warnings`](super::JobOutcome::warnings)).
    pub warnings: Vec<String>,
}

/// A table of text cells with named columns: what `summary.csv` holds.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct SummaryTable {
    /// Column names.
    pub header: Vec<String>,
    /// Rows, each as long as the header.
    pub rows: Vec<Vec<String>>,
}

impl SummaryTable {
    /// The table of `rows` of a sweep over `keys`, in run order. Numbers are written in
    /// Rust's shortest round-trip form, so they read back exactly.
    pub fn of(keys: &[String], rows: &[Row]) -> Self {
        let mut header = vec![RUN.to_string()];
        header.extend(keys.iter().cloned());
        let mut t = Self {
            header,
            rows: Vec::new(),
        };
        let mut sorted: Vec<&Row> = rows.iter().collect();
        sorted.sort_by_key(|r| r.run);
        for r in sorted {
            let mut cells = vec![(RUN.to_string(), r.run.to_string())];
            cells.extend(keys.iter().cloned().zip(r.values.iter().cloned()));
            if let Some(s) = &r.summary {
                cells.extend(figures(s).into_iter().map(|(n, v)| (n, format!("{v:?}"))));
            }
            cells.push((ERROR.into(), r.error.clone().unwrap_or_default()));
            cells.push((EXPECT.into(), r.failed.join("; ")));
            t.push(cells);
        }
        t.move_to_end(&[ERROR, EXPECT]);
        t
    }

    /// Adds a row given as (column, cell); new columns are added at the end (earlier rows
    /// get empty cells).
    pub fn push(&mut self, cells: Vec<(String, String)>) {
        for (c, _) in &cells {
            if !self.header.contains(c) {
                self.header.push(c.clone());
                self.rows.iter_mut().for_each(|r| r.push(String::new()));
            }
        }
        let mut row = vec![String::new(); self.header.len()];
        for (c, v) in cells {
            if let Some(i) = self.header.iter().position(|h| *h == c) {
                row[i] = v;
            }
        }
        self.rows.push(row);
    }

    /// Moves columns `names` (those present) to the end, in that order.
    fn move_to_end(&mut self, names: &[&str]) {
        for name in names {
            if let Some(i) = self.header.iter().position(|h| h == name) {
                let h = self.header.remove(i);
                self.header.push(h);
                for r in &mut self.rows {
                    let c = r.remove(i);
                    r.push(c);
                }
            }
        }
    }

    /// Column index of `name`.
    pub fn column(&self, name: &str) -> Option<usize> {
        self.header.iter().position(|h| h == name)
    }

    /// The table without the wall-time columns (for comparing runs of the same sweep).
    pub fn without_wall_time(&self) -> Self {
        let keep: Vec<usize> = (0..self.header.len())
            .filter(|&i| !WALL_TIME_FIGURES.contains(&self.header[i].as_str()))
            .collect();
        Self {
            header: keep.iter().map(|&i| self.header[i].clone()).collect(),
            rows: self
                .rows
                .iter()
                .map(|r| keep.iter().map(|&i| r[i].clone()).collect())
                .collect(),
        }
    }

    /// The table as CSV text (RFC 4180 quoting).
    pub fn to_csv(&self) -> String {
        let mut out = String::new();
        for r in std::iter::once(&self.header).chain(&self.rows) {
            let cells: Vec<String> = r.iter().map(|c| quote(c)).collect();
            out.push_str(&cells.join(","));
            out.push('\n');
        }
        out
    }

    /// Writes the table to `path` (creating its folder).
    pub fn write(&self, path: &Path) -> Result<(), SweepError> {
        let io = |source| SweepError::Io {
            path: path.to_path_buf(),
            source,
        };
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(io)?;
        }
        std::fs::write(path, self.to_csv()).map_err(io)
    }

    /// Reads a `summary.csv`.
    pub fn read(path: &Path) -> Result<Self, SweepError> {
        let text = std::fs::read_to_string(path).map_err(|source| SweepError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let bad = |message: String| SweepError::Table {
            path: path.to_path_buf(),
            message,
        };
        let mut lines = parse_csv(&text).map_err(bad)?.into_iter();
        let header = lines.next().ok_or_else(|| bad("empty file".into()))?;
        if header.first().map(String::as_str) != Some(RUN) {
            return Err(bad(format!("the first column must be '{RUN}'")));
        }
        let rows: Vec<Vec<String>> = lines.collect();
        if let Some((i, r)) = rows
            .iter()
            .enumerate()
            .find(|(_, r)| r.len() != header.len())
        {
            return Err(bad(format!(
                "row {} has {} cells, the header {}",
                i + 1,
                r.len(),
                header.len()
            )));
        }
        Ok(Self { header, rows })
    }
}

/// A CSV cell, quoted if it holds a comma, a quote or a line break.
fn quote(cell: &str) -> String {
    if cell.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", cell.replace('"', "\"\""))
    } else {
        cell.to_string()
    }
}

/// Parses CSV text with RFC 4180 quoting into rows of cells.
fn parse_csv(text: &str) -> Result<Vec<Vec<String>>, String> {
    let (mut rows, mut row, mut cell) = (Vec::new(), Vec::new(), String::new());
    let (mut quoted, mut chars) = (false, text.chars().peekable());
    while let Some(c) = chars.next() {
        match (quoted, c) {
            (true, '"') if chars.peek() == Some(&'"') => {
                chars.next();
                cell.push('"');
            }
            (true, '"') => quoted = false,
            (true, _) => cell.push(c),
            (false, '"') => quoted = true,
            (false, ',') => row.push(std::mem::take(&mut cell)),
            (false, '\r') => {}
            (false, '\n') => {
                row.push(std::mem::take(&mut cell));
                rows.push(std::mem::take(&mut row));
            }
            (false, _) => cell.push(c),
        }
    }
    if quoted {
        return Err("unterminated quote".into());
    }
    if !cell.is_empty() || !row.is_empty() {
        row.push(cell);
        rows.push(row);
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_round_trips_quoted_cells() {
        let t = SummaryTable {
            header: vec!["run".into(), "tasks.0.kp".into(), "error".into()],
            rows: vec![
                vec!["0".into(), "[1,2]".into(), String::new()],
                vec!["1".into(), "\"a\"".into(), "x, \"y\"".into()],
            ],
        };
        let path = std::env::temp_dir().join(format!("sweep_table_{}.csv", std::process::id()));
        t.write(&path).unwrap();
        assert_eq!(SummaryTable::read(&path).unwrap(), t);
        let _ = std::fs::remove_file(path);
    }

    #[test]
    fn a_failed_run_is_a_row_with_its_error() {
        let rows = vec![
            Row {
                run: 1,
                values: vec!["2".into()],
                summary: None,
                error: Some("bad".into()),
                failed: vec![],
                warnings: vec![],
            },
            Row {
                run: 0,
                values: vec!["1".into()],
                summary: Some(Summary {
                    task_err_max: vec![1.0],
                    task_err_rms: vec![1.0],
                    ..Default::default()
                }),
                error: None,
                failed: vec![],
                warnings: vec![],
            },
        ];
        let t = SummaryTable::of(&["k".into()], &rows);
        assert_eq!(t.header.last().map(String::as_str), Some(EXPECT));
        let e = t.column(ERROR).unwrap();
        assert_eq!(t.rows[0][0], "0");
        assert_eq!(t.rows[1][e], "bad");
        assert_eq!(t.rows[1][t.column("tool_err_max").unwrap()], "");
    }
}
