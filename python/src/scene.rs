//! `Scene`: a scene file loaded and checked, run as `scene run` runs it; `sweep` and
//! `compare`.

use std::path::PathBuf;
use std::sync::Arc;

use nullspace::record::rerun::{clearance_markdown, CompareView, COMPARISON};
use nullspace::record::{safety_markdown, summary_table, Recorder, Summary};
use nullspace::scene::{recorded_obstacles, run_spec, RunError as LibRunError, Scene as Inner};
use nullspace::sweep::{
    parallel, run_all, run_recorded, start_recording, Axis, Combine, Job, JobOutcome, Plan,
    Progress, SweepRun,
};
use pyo3::exceptions::{PyUserWarning, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::config::{overrides, set_text};
use crate::errors::{self, RunError};
use crate::interrupt::interruptible;
use crate::model::RobotModel;
use crate::run::{recorder_for, Recording, Run};
use crate::simulation::Simulation;

/// A scene file, loaded and checked as ``scene run`` checks it.
///
/// >>> scene = nullspace.Scene.load("scenes/case2_engine_msr.toml", set={"tasks.0.kp": 50})
/// >>> run = scene.run(duration=2.0)
/// >>> run.summary["tool_err_max"]
#[pyclass(module = "nullspace", name = "Scene", frozen)]
pub struct Scene {
    pub(crate) inner: Arc<Inner>,
    /// The `key=value` overrides it was loaded with.
    sets: Vec<String>,
}

/// Raises each warning of a run as a Python `UserWarning` (`warning: URDF: text`, as
/// `scene` prints it).
pub(crate) fn warn_all(py: Python<'_>, scene: &Inner, warnings: &[String]) -> PyResult<()> {
    let category = py.get_type::<PyUserWarning>();
    for w in warnings {
        let text = format!("{}: {w}", scene.urdf.display());
        let text = std::ffi::CString::new(text).unwrap_or_default();
        PyErr::warn(py, &category, &text, 1)?;
    }
    Ok(())
}

/// The `Run` of a finished job; raises `RunError` (with the run as its `run` attribute)
/// when it stopped early, `KeyboardInterrupt` when interrupted (the record written first).
fn finish(
    py: Python<'_>,
    scene: &Inner,
    prefix: &str,
    out: JobOutcome,
    signal: Option<PyErr>,
) -> PyResult<Run> {
    warn_all(py, scene, &out.warnings)?;
    if let Some(e) = &out.recording_warning {
        let text = format!(
            "{}: recording incomplete: {}",
            scene.path.display(),
            errors::line(e)
        );
        let text = std::ffi::CString::new(text).unwrap_or_default();
        PyErr::warn(py, &py.get_type::<PyUserWarning>(), &text, 1)?;
    }
    let stopped = out.stopped.as_ref().map(|e| errors::line(e));
    let run = Run::new(
        scene.name.clone(),
        prefix,
        out.trace,
        out.summary,
        stopped,
        out.warnings,
    );
    if let Some(signal) = signal {
        return Err(signal);
    }
    match out.stopped {
        None | Some(LibRunError::Interrupted { .. }) => Ok(run),
        Some(e) => {
            let err = errors::run(&e);
            err.value(py).setattr("run", Py::new(py, run)?)?;
            Err(err)
        }
    }
}

/// Logs a run's safety and clearance figures as documents (under `prefix/` when given),
/// as `scene run` does.
fn log_documents(recorder: &Recorder, prefix: &str, s: &Summary) -> PyResult<()> {
    let path = |doc: &str| match prefix.is_empty() {
        true => doc.to_string(),
        false => format!("{prefix}/{doc}"),
    };
    let io = |e: nullspace::record::RecordError| RunError::new_err(errors::line(&e));
    if !s.safety.is_empty() {
        recorder
            .document(&path("safety"), &safety_markdown(&s.safety))
            .map_err(io)?;
    }
    if !s.avoidance.is_empty() {
        let md = clearance_markdown(&s.avoidance);
        recorder.document(&path("clearance"), &md).map_err(io)?;
    }
    Ok(())
}

#[pymethods]
impl Scene {
    /// Loads the scene file ``path`` with the overrides ``set`` (``{"tasks.0.kp": 50}``, as
    /// ``--set tasks.0.kp=50``). Raises ``SceneError`` with ``scene run``'s message.
    #[staticmethod]
    #[pyo3(signature = (path, set=None))]
    fn load(path: PathBuf, set: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let sets = overrides(set)?;
        let inner = Inner::load(&path, &sets).map_err(errors::scene)?;
        Ok(Self {
            inner: Arc::new(inner),
            sets,
        })
    }

    /// The scene's name (its file stem).
    #[getter]
    fn name(&self) -> String {
        self.inner.name.clone()
    }

    /// The scene file.
    #[getter]
    fn path(&self) -> PathBuf {
        self.inner.path.clone()
    }

    /// The overrides it was loaded with, as ``key=value``.
    #[getter]
    fn overrides(&self) -> Vec<String> {
        self.sets.clone()
    }

    /// Simulated time of a run (s).
    #[getter]
    fn duration(&self) -> f64 {
        self.inner.file.duration
    }

    /// The control period (s).
    #[getter]
    fn dt(&self) -> f64 {
        self.inner.file.engine.dt
    }

    /// The start configuration ``q0`` (nv).
    #[getter]
    fn q0<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        crate::arrays::vec_out(py, self.inner.q0.as_slice())
    }

    /// Each task's label, in priority order.
    #[getter]
    fn task_names(&self) -> Vec<String> {
        self.inner.task_labels()
    }

    /// The robot the engine simulates, as a ``RobotModel``.
    #[getter]
    fn model(&self) -> RobotModel {
        RobotModel::of(self.inner.model.clone(), self.inner.urdf.clone())
    }

    /// The columns of the scene's trace and CSV.
    #[getter]
    fn columns(&self) -> Vec<String> {
        self.inner.trace_layout(0).columns().to_vec()
    }

    /// Runs the scene as ``scene run`` does, with the GIL released; ``csv``: write the CSV
    /// there (the CLI's, byte for byte); ``save``: the ``.rrd`` recording (none: record
    /// nothing), or ``recording`` shared with other runs under ``prefix``; ``duration``:
    /// simulated seconds instead of the scene's.
    ///
    /// Ctrl-C stops the run at the next step: the CSV and the recording keep what was run,
    /// then ``KeyboardInterrupt`` is raised. A run that stops early raises ``RunError``
    /// (the partial ``Run`` is its ``run`` attribute).
    #[pyo3(signature = (csv=None, save=None, duration=None, recording=None, prefix=""))]
    fn run(
        &self,
        py: Python<'_>,
        csv: Option<PathBuf>,
        save: Option<PathBuf>,
        duration: Option<f64>,
        recording: Option<PyRef<'_, Recording>>,
        prefix: &str,
    ) -> PyResult<Run> {
        let scene = &*self.inner;
        let app = format!("nullspace/{}", scene.name);
        let recorder = recorder_for(recording.as_deref(), save, &app)?;
        let job = Job {
            scene,
            duration,
            prefix: prefix.to_string(),
            csv,
            keep_trace: true,
        };
        let rec = start_recording(&job, &recorder).map_err(errors::sweep)?;
        let (out, signal) = interruptible(py, |stop| {
            run_recorded(&job, rec, &Progress::default(), stop)
        });
        let out = out.map_err(errors::sweep)?;
        log_documents(&recorder, prefix, &out.summary)?;
        if recording.is_none() {
            recorder
                .flush()
                .map_err(|e| RunError::new_err(errors::line(&e)))?;
        }
        finish(py, scene, prefix, out, signal)
    }

    /// The scene's engine, obstacles and recorder, stepped by you: ``sim.state()``,
    /// ``sim.step(tau)`` with your torque (or ``sim.step()`` with ours), then
    /// ``sim.finish()`` for the ``Run``. ``save``/``recording``/``prefix`` as for ``run``.
    #[pyo3(signature = (save=None, duration=None, recording=None, prefix=""))]
    fn simulation(
        &self,
        save: Option<PathBuf>,
        duration: Option<f64>,
        recording: Option<PyRef<'_, Recording>>,
        prefix: &str,
    ) -> PyResult<Simulation> {
        let app = format!("nullspace/{}", self.inner.name);
        let owns = recording.is_none();
        let recorder = recorder_for(recording.as_deref(), save, &app)?;
        Simulation::new(self.inner.clone(), recorder, owns, duration, prefix)
    }

    fn __repr__(&self) -> String {
        format!("Scene('{}')", self.inner.path.display())
    }
}

/// Runs ``scene`` (a path or a ``Scene``, whose overrides apply first) once per combination
/// of ``vary`` (``{"tasks.0.kp": [50, 100], "tasks.0.kd": [10, 20]}``; ``combine="zip"``
/// pairs the i-th values instead) on ``jobs`` threads (default: every core), with the GIL
/// released. One dict per run, in run order: ``run``, the varied values, every summary
/// figure, ``error`` (``None`` when it finished), ``warnings``.
#[pyfunction]
#[pyo3(signature = (scene, vary, jobs=None, set=None, duration=None, combine="grid"))]
pub(crate) fn sweep<'py>(
    py: Python<'py>,
    scene: &Bound<'py, PyAny>,
    vary: &Bound<'py, PyDict>,
    jobs: Option<usize>,
    set: Option<&Bound<'py, PyDict>>,
    duration: Option<f64>,
    combine: &str,
) -> PyResult<Bound<'py, PyList>> {
    let (path, mut sets) = match scene.extract::<PyRef<'_, Scene>>() {
        Ok(s) => (s.inner.path.clone(), s.sets.clone()),
        Err(_) => (scene.extract::<PathBuf>()?, Vec::new()),
    };
    sets.extend(overrides(set)?);
    let combine = match combine {
        "grid" => Combine::Grid,
        "zip" => Combine::Zip,
        other => {
            return Err(PyValueError::new_err(format!(
                "combine: expected \"grid\" or \"zip\", got \"{other}\""
            )))
        }
    };
    let mut values: Vec<Vec<Bound<'py, PyAny>>> = Vec::new();
    let mut axes = Vec::new();
    for (k, v) in vary.iter() {
        let key: String = k.extract()?;
        let items: Vec<Bound<'py, PyAny>> = v.try_iter()?.collect::<PyResult<_>>()?;
        let texts = items
            .iter()
            .map(|x| set_text(x, &key))
            .collect::<PyResult<Vec<_>>>()?;
        axes.push(Axis::parse(&format!("{key}={}", texts.join(","))).map_err(errors::sweep)?);
        values.push(items);
    }
    let plan = Plan::new(axes, combine).map_err(errors::sweep)?;
    let base = Inner::load(&path, &sets).map_err(errors::scene)?;
    plan.check(&path, &sets).map_err(errors::sweep)?;
    let recorder = Recorder::new(nullspace::record::RecordTarget::None, "nullspace/sweep")
        .map_err(|e| RunError::new_err(errors::line(&e)))?;
    let run = SweepRun {
        scene: &path,
        sets: &sets,
        plan: &plan,
        duration,
        csv_dir: None,
        record: false,
        expectations: &[],
        run_ms: nullspace::sweep::job::run_ms(&base, duration),
    };
    let threads =
        jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let (rows, signal) = interruptible(py, |stop| {
        run_all(
            &run,
            &plan.points,
            threads,
            &recorder,
            &Progress::default(),
            stop,
        )
    });
    let rows = rows.map_err(errors::sweep)?;
    if let Some(signal) = signal {
        return Err(signal);
    }
    let keys: Vec<String> = plan.axes.iter().map(|a| a.key.clone()).collect();
    let out = PyList::empty(py);
    for row in &rows {
        let d = PyDict::new(py);
        d.set_item("run", row.run)?;
        let point = &plan.points[row.run];
        for (axis, (key, at)) in keys.iter().zip(&point.at).enumerate() {
            d.set_item(key, &values[axis][*at])?;
        }
        if let Some(s) = &row.summary {
            for (name, value) in nullspace::sweep::figures(s) {
                d.set_item(name, value)?;
            }
        }
        d.set_item("error", row.error.clone())?;
        d.set_item("warnings", row.warnings.clone())?;
        out.append(d)?;
    }
    Ok(out)
}

/// Runs ``scenes`` (paths or ``Scene``s) in parallel into one recording (``save``), each
/// under its scene's name, as ``scene compare`` does; ``csv``: a folder, one
/// ``<scene>.csv`` per run. Returns the ``Run``s in order; ``summary_table(runs)`` prints
/// them side by side.
#[pyfunction]
#[pyo3(signature = (scenes, save=None, csv=None, duration=None, jobs=None, set=None))]
pub(crate) fn compare(
    py: Python<'_>,
    scenes: Vec<Bound<'_, PyAny>>,
    save: Option<PathBuf>,
    csv: Option<PathBuf>,
    duration: Option<f64>,
    jobs: Option<usize>,
    set: Option<&Bound<'_, PyDict>>,
) -> PyResult<Vec<Run>> {
    let extra = overrides(set)?;
    let mut loaded = Vec::new();
    for s in &scenes {
        let scene = match s.extract::<PyRef<'_, Scene>>() {
            Ok(s) if extra.is_empty() => (*s.inner).clone(),
            Ok(s) => {
                let sets: Vec<String> = s.sets.iter().chain(&extra).cloned().collect();
                Inner::load(&s.inner.path, &sets).map_err(errors::scene)?
            }
            Err(_) => Inner::load(&s.extract::<PathBuf>()?, &extra).map_err(errors::scene)?,
        };
        loaded.push(scene);
    }
    if loaded.len() < 2 {
        return Err(PyValueError::new_err(
            "compare: expected two or more scenes",
        ));
    }
    let name = loaded
        .iter()
        .map(|s| s.name.as_str())
        .collect::<Vec<_>>()
        .join("_vs_");
    let recorder = recorder_for(None, save, &format!("nullspace/{name}"))?;
    let recorder = Arc::try_unwrap(recorder)
        .unwrap_or_else(|_| unreachable!("a new recorder has one owner"))
        .with_compare_view(CompareView::SideBySide {
            axis: [0.0, 1.0, 0.0],
            spacing: 1.5,
        });
    let obstacles: Vec<_> = loaded.iter().map(recorded_obstacles).collect();
    let specs: Vec<_> = loaded
        .iter()
        .zip(&obstacles)
        .map(|(s, o)| run_spec(s, &s.name, o, duration.unwrap_or(s.file.duration)))
        .collect();
    let io = |e: nullspace::record::RecordError| RunError::new_err(errors::line(&e));
    recorder.announce(&specs).map_err(io)?;
    let job_list: Vec<Job<'_>> = loaded
        .iter()
        .map(|s| Job {
            scene: s,
            duration,
            prefix: s.name.clone(),
            csv: csv.as_ref().map(|d| d.join(format!("{}.csv", s.name))),
            keep_trace: true,
        })
        .collect();
    let recordings = job_list
        .iter()
        .map(|j| start_recording(j, &recorder))
        .collect::<Result<Vec<_>, _>>()
        .map_err(errors::sweep)?;
    let threads = jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .min(job_list.len());
    let items: Vec<_> = job_list.iter().zip(recordings).collect();
    let (outcomes, signal) = interruptible(py, |stop| {
        parallel(threads, items, |(j, rec)| {
            run_recorded(j, rec, &Progress::default(), stop)
        })
    });
    let outcomes = outcomes.map_err(errors::sweep)?;
    let mut runs = Vec::new();
    let mut failure = None;
    for (scene, outcome) in loaded.iter().zip(outcomes) {
        let out = outcome.map_err(errors::sweep)?;
        log_documents(&recorder, &scene.name, &out.summary)?;
        warn_all(py, scene, &out.warnings)?;
        if let Some(e) = &out.stopped {
            if failure.is_none() && !matches!(e, LibRunError::Interrupted { .. }) {
                failure = Some(errors::run(e));
            }
        }
        let stopped = out.stopped.as_ref().map(|e| errors::line(e));
        runs.push(Run::new(
            scene.name.clone(),
            &scene.name,
            out.trace,
            out.summary,
            stopped,
            out.warnings,
        ));
    }
    let summaries: Vec<Summary> = runs.iter().map(Run::labelled_summary).collect();
    let table = summary_table(&summaries);
    recorder
        .document(COMPARISON, &format!("```text\n{table}```\n"))
        .map_err(io)?;
    recorder.flush().map_err(io)?;
    if let Some(signal) = signal {
        return Err(signal);
    }
    if let Some(e) = failure {
        e.value(py).setattr("runs", runs.into_pyobject(py)?)?;
        return Err(e);
    }
    Ok(runs)
}

/// The summary table of ``runs`` side by side, as ``scene compare`` prints it, each column
/// titled by its run's ``label``.
#[pyfunction]
pub(crate) fn summary_table_of(runs: Vec<PyRef<'_, Run>>) -> String {
    let summaries: Vec<Summary> = runs.iter().map(|r| r.labelled_summary()).collect();
    summary_table(&summaries)
}
