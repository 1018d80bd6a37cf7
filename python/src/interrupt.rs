//! Long work without the GIL that Ctrl-C stops cleanly: the work runs on its own thread
//! (it never takes the GIL); this thread waits with the GIL released and, between waits,
//! lets Python check for signals. On Ctrl-C the work is told to stop (`stop`), finishes what
//! it was doing (the record is written), and the `KeyboardInterrupt` is raised after.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Condvar, Mutex};
use std::time::Duration;

use pyo3::prelude::*;

/// How often Python checks for Ctrl-C while the work runs.
const POLL: Duration = Duration::from_millis(50);

/// `work(stop)` on another thread with the GIL released; the result, and the
/// `KeyboardInterrupt` (or other signal handler's error) if one came.
pub(crate) fn interruptible<T: Send>(
    py: Python<'_>,
    work: impl FnOnce(&AtomicBool) -> T + Send,
) -> (T, Option<PyErr>) {
    let stop = AtomicBool::new(false);
    let done = (Mutex::new(false), Condvar::new());
    let mut signal = None;
    let result = std::thread::scope(|s| {
        let (stop, done) = (&stop, &done);
        let handle = s.spawn(move || {
            // Marks the work done even when it panics (the join below re-raises it).
            struct Done<'a>(&'a (Mutex<bool>, Condvar));
            impl Drop for Done<'_> {
                fn drop(&mut self) {
                    if let Ok(mut d) = self.0 .0.lock() {
                        *d = true;
                    }
                    self.0 .1.notify_all();
                }
            }
            let _done = Done(done);
            work(stop)
        });
        loop {
            let done = py.detach(|| {
                let Ok(guard) = done.0.lock() else {
                    return true;
                };
                match done.1.wait_timeout_while(guard, POLL, |d| !*d) {
                    Ok((d, _)) => *d,
                    Err(_) => true,
                }
            });
            if done {
                break;
            }
            if signal.is_none() {
                if let Err(e) = py.check_signals() {
                    stop.store(true, Ordering::SeqCst);
                    signal = Some(e);
                }
            }
        }
        handle.join()
    });
    match result {
        Ok(out) => (out, signal),
        Err(panic) => std::panic::resume_unwind(panic),
    }
}
