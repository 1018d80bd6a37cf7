//! The clock the hand-written benches time a call with.

/// CPU time of this thread (ns): unlike the wall clock, it does not count the time the
/// thread waits for a core on a loaded machine (another process's cache pressure still does).
pub fn thread_ns() -> f64 {
    let mut t = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `t` is a valid timespec to write; the clock id is a constant.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut t) };
    t.tv_sec as f64 * 1e9 + t.tv_nsec as f64
}
