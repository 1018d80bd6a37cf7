//! A long run with repeated contacts (`scenes/long_contacts.toml`, shortened to three of its
//! 30-s cycles): the task errors of the last cycle are no larger than a small factor of the
//! first's, and the heap does not grow from cycle to cycle while the run streams its steps
//! to a CSV writer, a Rerun recording and the online summary (no trace kept).
//!
//! Memory is measured by this binary's global allocator (live heap bytes, every thread),
//! never by wall time. This file does not use `tests/common` (which brings its own
//! allocator).

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicIsize, Ordering};

use nullspace::record::{
    CsvWriter, Event, RecordTarget, Recorder, RunRecorder, Snapshot, StepRecord, Trace,
};
use nullspace::scene::{run_with, RunOptions, RunSink, Scene};

/// Live heap bytes (allocated − freed), and the largest value seen since the last reset.
static LIVE: AtomicIsize = AtomicIsize::new(0);
static PEAK: AtomicIsize = AtomicIsize::new(0);

struct Tracking;

unsafe impl GlobalAlloc for Tracking {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            let now =
                LIVE.fetch_add(layout.size() as isize, Ordering::Relaxed) + layout.size() as isize;
            PEAK.fetch_max(now, Ordering::Relaxed);
        }
        p
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) };
        LIVE.fetch_sub(layout.size() as isize, Ordering::Relaxed);
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let p = unsafe { System.realloc(ptr, layout, new_size) };
        if !p.is_null() {
            let d = new_size as isize - layout.size() as isize;
            let now = LIVE.fetch_add(d, Ordering::Relaxed) + d;
            PEAK.fetch_max(now, Ordering::Relaxed);
        }
        p
    }
}

#[global_allocator]
static GLOBAL: Tracking = Tracking;

fn repo(path: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(path)
}

/// Period of the scene's cycle (s).
const PERIOD: f64 = 30.0;
/// Cycles simulated.
const CYCLES: usize = 3;

/// What one cycle shows.
#[derive(Clone, Copy, Debug, Default)]
struct Cycle {
    contact_steps: usize,
    /// Largest main-task error during the contact (m).
    during: f64,
    /// Largest main-task error after the contact, to the end of the cycle (m).
    after: f64,
    /// Largest tool orientation error 2·asin‖ε‖ (rad).
    orientation: f64,
    /// Live heap bytes at the end of the cycle, and the largest during it.
    live_end: isize,
    peak: isize,
}

/// Streams every step as `scene run --csv --save` does, and measures each cycle.
struct Sink<'a> {
    recorder: &'a Recorder,
    rec: Option<RunRecorder>,
    csv: CsvWriter<std::io::Sink>,
    cycles: Vec<Cycle>,
    contact_ended: bool,
    error: Option<String>,
}

impl RunSink for Sink<'_> {
    fn snapshot(&mut self, snapshot: &Snapshot, trace: &Trace) {
        if let Some(rec) = self.rec.as_mut() {
            if let Err(e) = rec.snapshot(snapshot, trace) {
                self.error.get_or_insert(e.to_string());
            }
        }
    }
    fn event(&mut self, event: &Event) {
        if let Some(rec) = self.rec.as_mut() {
            if let Err(e) = rec.event(event) {
                self.error.get_or_insert(e.to_string());
            }
        }
    }
    fn step(&mut self, s: &StepRecord<'_>) {
        if let Some(rec) = self.rec.as_mut() {
            if let Err(e) = rec.step(s) {
                self.error.get_or_insert(e.to_string());
            }
        }
        if let Err(e) = self.csv.push(s) {
            self.error.get_or_insert(e.to_string());
        }
        let k = (s.t / PERIOD) as usize;
        if k >= self.cycles.len() {
            // A new cycle: close the last one's memory figures, once the recording's writer
            // thread has written everything sent so far (its queue is empty).
            if let Some(c) = self.cycles.last_mut() {
                c.peak = PEAK.load(Ordering::Relaxed);
                if let Err(e) = self.recorder.flush() {
                    self.error.get_or_insert(e.to_string());
                }
                c.live_end = LIVE.load(Ordering::Relaxed);
                PEAK.store(c.live_end, Ordering::Relaxed);
            }
            self.cycles.push(Cycle::default());
            self.contact_ended = false;
        }
        let c = self.cycles.last_mut().expect("a cycle");
        let e = s.tasks[0].err;
        if s.contact_active {
            c.contact_steps += 1;
            c.during = c.during.max(e);
        } else if c.contact_steps > 0 {
            self.contact_ended = true;
        }
        if self.contact_ended {
            c.after = c.after.max(e);
        }
        c.orientation = c.orientation.max(2.0 * s.ori_eps.norm().min(1.0).asin());
    }
}

#[test]
fn a_long_run_keeps_its_errors_bounded_and_its_memory_flat() {
    let scene = Scene::load(&repo("scenes/long_contacts.toml"), &[]).expect("scene loads");
    let duration = PERIOD * CYCLES as f64;
    let steps = (duration / scene.file.engine.dt).round() as usize;
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("long_run");
    std::fs::create_dir_all(&dir).unwrap();
    let obstacles = nullspace::scene::recorded_obstacles(&scene);
    let recorder = Recorder::new(
        RecordTarget::File(dir.join("long_contacts.rrd")),
        "nullspace_test",
    )
    .expect("recorder");
    let rec = recorder
        .run(&nullspace::scene::run_spec(
            &scene, "", &obstacles, duration,
        ))
        .expect("run recording")
        .streaming(steps);
    let csv = CsvWriter::new(
        std::io::sink(),
        scene.model.nv(),
        scene.controller.tasks.len(),
    )
    .unwrap();
    let mut sink = Sink {
        recorder: &recorder,
        rec: Some(rec),
        csv,
        cycles: Vec::new(),
        contact_ended: false,
        error: None,
    };
    let out = run_with(
        &scene,
        Some(duration),
        &mut sink,
        &AtomicBool::new(false),
        RunOptions { keep_trace: false },
    )
    .expect("run starts");
    assert!(out.stopped.is_none(), "{:?}", out.stopped);
    assert!(out.trace.is_empty() && out.trace.events.is_empty());
    assert_eq!(out.trace.capacity(), 0, "the run reserved no trace");
    if let Some(c) = sink.cycles.last_mut() {
        c.peak = PEAK.load(Ordering::Relaxed);
        recorder.flush().expect("flush");
        c.live_end = LIVE.load(Ordering::Relaxed);
    }
    sink.rec.take().unwrap().finish(&out.trace).expect("finish");
    assert!(sink.error.is_none(), "{:?}", sink.error);
    let cycles = sink.cycles;
    for (k, c) in cycles.iter().enumerate() {
        eprintln!(
            "cycle {}: contact {:.3} s, task 1 max during {:.3e} m, after {:.3e} m, orientation {:.3e} rad; heap {:.1} MB at the end, peak {:.1} MB",
            k + 1,
            c.contact_steps as f64 * scene.file.engine.dt,
            c.during,
            c.after,
            c.orientation,
            c.live_end as f64 / 1e6,
            c.peak as f64 / 1e6
        );
    }
    assert_eq!(cycles.len(), CYCLES);
    assert_eq!(out.summary.sim_time, duration - scene.file.engine.dt);
    let (first, last) = (cycles[0], cycles[CYCLES - 1]);
    for (k, c) in cycles.iter().enumerate() {
        // Every cycle has its press (about 4.9 s) and keeps the tool on its line.
        assert!(c.contact_steps > 4000, "cycle {}: {c:?}", k + 1);
        assert!(c.during < 1e-4 && c.after < 1e-4, "cycle {}: {c:?}", k + 1);
    }
    // Bounded: no growth from the first press to the last (measured: ratios 1.06, 0.96, 1.00).
    assert!(last.during <= 1.5 * first.during, "{first:?} → {last:?}");
    assert!(last.after <= 1.5 * first.after, "{first:?} → {last:?}");
    assert!(
        last.orientation <= 1.1 * first.orientation,
        "{first:?} → {last:?}"
    );
    // Flat: a kept trace would add 30 000 rows × 472 B = 14 MB per cycle; what remains is
    // the SDK's footer index of the chunks written (measured: 0.1 MB per cycle). The peaks
    // (one send in flight, about 30 MB) depend on the writer thread's timing: printed, not
    // asserted.
    assert!(
        first.live_end < 25_000_000,
        "{} B live after the first cycle (measured 9.9 MB; the trace of 90 s would be 42 MB)",
        first.live_end
    );
    let growth = last.live_end - first.live_end;
    assert!(
        growth < 1_000_000,
        "heap grew by {growth} B from the end of cycle 1 to the end of cycle {CYCLES}"
    );
}
