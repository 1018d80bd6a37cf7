//! CSV export of a [`Trace`]: a header with the column names, one row per control step.

use std::io::Write;

use super::Trace;

/// Writes `trace` as CSV. Numbers are written with Rust's shortest round-trip formatting, so
/// the same run gives byte-identical files.
pub fn write_csv(trace: &Trace, out: &mut impl Write) -> std::io::Result<()> {
    writeln!(out, "{}", trace.columns().join(","))?;
    let mut line = String::with_capacity(trace.width() * 12);
    for i in 0..trace.len() {
        line.clear();
        for (k, x) in trace.row(i).iter().enumerate() {
            if k > 0 {
                line.push(',');
            }
            use std::fmt::Write as _;
            let _ = write!(line, "{x}");
        }
        line.push('\n');
        out.write_all(line.as_bytes())?;
    }
    Ok(())
}
