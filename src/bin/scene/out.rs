//! Standard output that a closed pipe does not break: `scene list | head` ends quietly.
//!
//! `print!` panics when stdout is a pipe its reader has closed (Rust ignores `SIGPIPE`, so
//! the write fails with `BrokenPipe`). Every line of `scene` goes through [`write_out`] instead:
//! once stdout is closed, what follows is dropped and the command goes on to its end (its
//! files written, its exit code that of the work, not of the pipe).

use std::io::Write;
use std::sync::atomic::{AtomicBool, Ordering};

/// Whether stdout was found closed.
static CLOSED: AtomicBool = AtomicBool::new(false);

/// Writes `args` to stdout; nothing once stdout is closed (any other write error is
/// reported once on stderr, then stdout is treated as closed).
pub(crate) fn write_out(args: std::fmt::Arguments<'_>) {
    if CLOSED.load(Ordering::Relaxed) {
        return;
    }
    let mut stdout = std::io::stdout().lock();
    if let Err(e) = stdout.write_fmt(args).and_then(|()| stdout.flush()) {
        CLOSED.store(true, Ordering::Relaxed);
        if e.kind() != std::io::ErrorKind::BrokenPipe {
            eprintln!("warning: stdout: {e}");
        }
    }
}

/// `print!` through [`write_out`].
macro_rules! out {
    ($($t:tt)*) => { $crate::out::write_out(format_args!($($t)*)) };
}

/// `println!` through [`write_out`].
macro_rules! outln {
    () => { $crate::out::write_out(format_args!("\n")) };
    ($($t:tt)*) => { $crate::out::write_out(format_args!("{}\n", format_args!($($t)*))) };
}

pub(crate) use {out, outln};
