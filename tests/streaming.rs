//! Streaming a run (no trace kept) gives what the whole trace gives: the same CSV bytes, the
//! same summary, the same recording read back; and the streaming writers allocate nothing
//! per step.

mod common;

use std::sync::atomic::AtomicBool;

use common::alloc::allocations;
use nalgebra::{DVector, Vector3};
use nullspace::record::rerun::CHUNK_ROWS;
use nullspace::record::{
    write_csv, CsvWriter, Event, RecordTarget, Recorder, RunRecorder, RunSpec, SeriesLayout,
    Snapshot, StepRecord, Summary, SummaryBuilder, TaskStatus, Trace,
};
use nullspace::scene::{recorded_obstacles, run_spec, run_with, RunOptions, RunSink, Scene};

/// Feeds a streaming recorder and a trace-mode recorder, a CSV writer and a summary.
struct Both {
    streamed: Option<RunRecorder>,
    whole: Option<RunRecorder>,
    csv: CsvWriter<Vec<u8>>,
    summary: SummaryBuilder,
}

impl RunSink for Both {
    fn snapshot(&mut self, snapshot: &Snapshot, trace: &Trace) {
        for r in [&mut self.streamed, &mut self.whole].into_iter().flatten() {
            r.snapshot(snapshot, trace).expect("snapshot");
        }
    }
    fn event(&mut self, event: &Event) {
        for r in [&mut self.streamed, &mut self.whole].into_iter().flatten() {
            r.event(event).expect("event");
        }
    }
    fn step(&mut self, s: &StepRecord<'_>) {
        if let Some(r) = self.streamed.as_mut() {
            r.step(s).expect("step");
        }
        self.csv.push(s).expect("csv");
        self.summary.push(s);
    }
}

/// The summary without its wall time and the parts a trace does not hold (the task names,
/// the limit figures, which a run adds from the scene and its engine).
fn without_wall_time(s: &Summary) -> Summary {
    Summary {
        wall_time: 0.0,
        task_names: Vec::new(),
        limits: None,
        ..s.clone()
    }
}

/// 9 s of the long-run scene: the tool's line out and the start of the first press (8.08 s),
/// so events and contacts are in it, sent in chunks of 2048 steps (and a rest).
#[test]
fn streaming_gives_the_csv_summary_and_recording_of_the_whole_trace() {
    let scene = Scene::load(&common::repo("scenes/long_contacts.toml"), &[]).unwrap();
    let duration = 9.0;
    let steps = (duration / scene.file.engine.dt).round() as usize;
    let (n, l) = (scene.model.nv(), scene.controller.tasks.len());
    let obstacles = recorded_obstacles(&scene);
    let dir = common::scratch("streaming");
    let open = |name: &str| {
        let file = dir.join(name);
        let _ = std::fs::remove_file(&file);
        (
            Recorder::new(RecordTarget::File(file.clone()), "nullspace_test").unwrap(),
            file,
        )
    };
    let ((rec_a, file_a), (rec_b, file_b)) = (open("streamed.rrd"), open("whole.rrd"));
    let spec = run_spec(&scene, "", &obstacles, duration);
    let mut sink = Both {
        streamed: Some(
            rec_a
                .run(&spec)
                .unwrap()
                .streaming(steps)
                .with_chunk_rows(2048),
        ),
        whole: Some(rec_b.run(&spec).unwrap().with_chunk_rows(2048)),
        csv: CsvWriter::new(Vec::new(), n, l).unwrap(),
        summary: SummaryBuilder::new(n, l, scene.file.engine.dt),
    };
    let out = run_with(
        &scene,
        Some(duration),
        &mut sink,
        &AtomicBool::new(false),
        RunOptions { keep_trace: true },
    )
    .unwrap();
    assert!(out.stopped.is_none());
    assert_eq!(out.trace.len(), steps);
    assert!(
        out.trace.events.iter().any(|e| e.text.contains("contact")),
        "a contact starts within the run: {:?}",
        out.trace.events
    );
    // The streamed recording is finished with an empty trace, as `scene run` without --plot.
    let empty = Trace::new(n, l, 0);
    sink.streamed.take().unwrap().finish(&empty).unwrap();
    sink.whole.take().unwrap().finish(&out.trace).unwrap();
    rec_a.flush().unwrap();
    rec_b.flush().unwrap();
    drop((rec_a, rec_b));

    // CSV: byte for byte.
    let mut whole = Vec::new();
    write_csv(&out.trace, &mut whole).unwrap();
    let streamed = sink.csv.finish().unwrap();
    assert!(
        streamed == whole,
        "the streamed CSV differs from the trace's"
    );

    // Summary: the run's online summary, the sink's and the trace's are the same numbers.
    let of_trace = Summary::of(
        &scene.name,
        &out.trace,
        scene.file.engine.dt,
        out.summary.saturated_steps,
        0.0,
    );
    let of_sink = sink
        .summary
        .finish(&scene.name, out.summary.saturated_steps, 0.0);
    assert_eq!(without_wall_time(&out.summary), of_trace);
    assert_eq!(of_sink, of_trace);
    assert!(of_trace.contact_time > 0.5 && of_trace.task_err_max[0] > 0.0);

    // Recording: the same entities, components and time ranges; the same rows but for the
    // ends of the sends (each send ends with every entity's latest row, and the two send at
    // different steps: the streamed one when 2048 steps are pending, the other at the next
    // snapshot after that).
    let (a, b) = (common::read_rrd(&file_a), common::read_rrd(&file_b));
    let (mut ea, mut eb) = (a["entities"].clone(), b["entities"].clone());
    let sends = (steps / 2048 + 1) as u64;
    for (path, x) in ea.as_object_mut().expect("entities") {
        let y = eb[path.as_str()].as_object_mut().expect("in both");
        let (ra, rb) = (
            x["rows"].as_u64().unwrap_or(0),
            y["rows"].as_u64().unwrap_or(0),
        );
        assert!(ra.abs_diff(rb) <= 2 * sends, "{path}: {ra} and {rb} rows");
        x["rows"] = 0.into();
        y["rows"] = 0.into();
    }
    assert_eq!(ea, eb);
    let task_rows = a["entities"]["/plots/task_err"]["rows"]
        .as_u64()
        .unwrap_or(0);
    assert!((1..=steps as u64).contains(&task_rows), "{task_rows} rows");
    assert!(a["entities"]["/world/tool_path/actual"]["static_rows"].as_u64() > Some(0));

    // Without a trace the run reports the same summary.
    let mut quiet = nullspace::scene::NoSink;
    let lean = run_with(
        &scene,
        Some(duration),
        &mut quiet,
        &AtomicBool::new(false),
        RunOptions { keep_trace: false },
    )
    .unwrap();
    assert!(lean.trace.is_empty() && lean.trace.events.is_empty());
    assert_eq!(without_wall_time(&lean.summary), of_trace);
}

/// A step record of the LWR layout (7 joints, 3 tasks) with values that change with `k`.
fn with_step<R>(k: usize, f: impl FnOnce(&StepRecord<'_>) -> R) -> R {
    let x = k as f64 * 1e-3;
    let v = DVector::from_fn(7, |i, _| (x + i as f64).sin());
    let tasks = [TaskStatus {
        err: x,
        sigma: 0.1,
        lambda: 0.0,
    }; 3];
    let r = StepRecord {
        t: x,
        q: &v,
        qd: &v,
        tau: &v,
        tau_ext: &v,
        tau_msr: &v,
        ee: Vector3::new(x, 0.1, 0.2),
        ee_d: Vector3::new(x, 0.1, 0.21),
        ori_eta: 1.0,
        ori_eps: Vector3::zeros(),
        tasks: &tasks,
        contact_force: Vector3::new(0.0, x, 0.0),
        contact_active: k.is_multiple_of(2),
        measured: None,
        extra: &[],
        limits: None,
    };
    f(&r)
}

#[test]
fn the_streaming_writers_allocate_nothing_per_step() {
    let model = common::lwr();
    // CSV and summary: nothing per step.
    let mut csv = CsvWriter::new(std::io::sink(), 7, 3).unwrap();
    let mut summary = SummaryBuilder::new(7, 3, 1e-3);
    with_step(0, |s| csv.push(s)).unwrap();
    let (mut records, mut allocs) = (0, 0);
    for k in 1..5000 {
        with_step(k, |s| {
            allocs += allocations(|| {
                csv.push(s).unwrap();
                summary.push(s);
            });
        });
        records += 1;
    }
    assert_eq!(allocs, 0, "{allocs} allocations in {records} steps");
    // The streaming recorder: nothing per step between two sends of CHUNK_ROWS steps.
    let file = common::scratch("streaming").join("alloc.rrd");
    let rec = Recorder::new(RecordTarget::File(file), "nullspace_test").unwrap();
    let mut run = rec
        .run(&RunSpec {
            prefix: "",
            model: &model,
            urdf: &common::repo("robots/lwr4.urdf"),
            scene_text: "",
            obstacles: &[],
            tasks: 3,
            measured: false,
            extra_columns: &[],
            limits: false,
            snapshots: 1,
            series: SeriesLayout::PerColumn,
            mesh_collision: Default::default(),
        })
        .unwrap()
        .streaming(3 * CHUNK_ROWS);
    let mut allocs = 0;
    for k in 0..CHUNK_ROWS - 1 {
        with_step(k, |s| allocs += allocations(|| run.step(s).unwrap()));
    }
    assert_eq!(
        allocs,
        0,
        "{allocs} allocations in {} steps",
        CHUNK_ROWS - 1
    );
    // The send itself allocates (Arrow columns), once per chunk.
    for k in CHUNK_ROWS - 1..3 * CHUNK_ROWS {
        with_step(k, |s| run.step(s).unwrap());
    }
    run.finish(&Trace::new(7, 3, 0)).unwrap();
    // A step of another layout is an error, not a panic.
    let mut other = rec
        .run(&RunSpec {
            prefix: "b",
            model: &model,
            urdf: &common::repo("robots/lwr4.urdf"),
            scene_text: "",
            obstacles: &[],
            tasks: 2,
            measured: false,
            extra_columns: &[],
            limits: false,
            snapshots: 1,
            series: SeriesLayout::PerColumn,
            mesh_collision: Default::default(),
        })
        .unwrap();
    assert!(with_step(0, |s| other.step(s)).is_err());
}
