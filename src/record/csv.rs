//! CSV export: a header with the column names, one row per control step — of a whole
//! [`Trace`] ([`write_csv`]) or streamed step by step while a run goes ([`CsvWriter`]), with
//! the same bytes.

use std::fmt::Write as _;
use std::io::Write;

use super::{StepRecord, Trace};

/// Writes `trace` as CSV. Numbers are written with Rust's shortest round-trip formatting, so
/// the same run gives byte-identical files.
pub fn write_csv(trace: &Trace, out: &mut impl Write) -> std::io::Result<()> {
    writeln!(out, "{}", trace.columns().join(","))?;
    let mut line = String::with_capacity(trace.width() * 12);
    for i in 0..trace.len() {
        format_row(trace.row(i), &mut line);
        out.write_all(line.as_bytes())?;
    }
    Ok(())
}

/// One CSV line (with its newline) of a trace row into `line`.
fn format_row(row: &[f64], line: &mut String) {
    line.clear();
    for (k, x) in row.iter().enumerate() {
        if k > 0 {
            line.push(',');
        }
        let _ = write!(line, "{x}");
    }
    line.push('\n');
}

/// Streams a run as CSV: the header when created, then one row per [`CsvWriter::push`], the
/// same bytes as [`write_csv`] of the whole trace, without keeping it. Holds one row; wrap a
/// file in a `BufWriter`. No allocation per row once the line buffer has grown to the
/// longest row.
pub struct CsvWriter<W: Write> {
    out: W,
    row: Trace,
    line: String,
}

impl<W: Write> CsvWriter<W> {
    /// Writes the header of a trace of `joints` joints and `tasks` tasks to `out`.
    pub fn new(out: W, joints: usize, tasks: usize) -> std::io::Result<Self> {
        Self::with_layout(out, &Trace::new(joints, tasks, 0))
    }

    /// Writes the header of traces of `layout`'s columns (e.g. with the measured state,
    /// [`Trace::with_measured`], or extra columns, [`Trace::with_extra`]) to `out`.
    pub fn with_layout(mut out: W, layout: &Trace) -> std::io::Result<Self> {
        let row = layout.empty_like(1);
        writeln!(out, "{}", row.columns().join(","))?;
        let line = String::with_capacity(row.width() * 24);
        Ok(Self { out, row, line })
    }

    /// Writes one step.
    pub fn push(&mut self, s: &StepRecord<'_>) -> std::io::Result<()> {
        self.row.clear();
        self.row.push(s);
        format_row(self.row.row(0), &mut self.line);
        self.out.write_all(self.line.as_bytes())
    }

    /// Flushes and returns the writer.
    pub fn finish(mut self) -> std::io::Result<W> {
        self.out.flush()?;
        Ok(self.out)
    }
}
