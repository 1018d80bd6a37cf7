//! `Run`: what a run gives back (its trace as numpy columns, its summary's figures, its
//! events), and `Recording`: one Rerun recording shared by several runs.

use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use nullspace::record::{summary_table, RecordTarget, Recorder, Summary, Trace};
use nullspace::sweep::figures;
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{IntoPyDict, PyDict, PyList};

use crate::errors::RunError;

/// The result of a run: ``trace`` (the CSV's columns), ``summary`` (the named figures of
/// docs/sweeps.md), ``events``, ``warnings``, ``stopped`` (why it ended early, or
/// ``None``), and ``label``, its column's title in ``summary_table_of``.
#[pyclass(module = "nullspace", name = "Run", frozen)]
pub struct Run {
    name: String,
    /// The column title of the run in a summary table (settable from Python).
    label: Mutex<String>,
    pub(crate) trace: Trace,
    /// The trace's columns as read-only numpy arrays, made on the first access of `trace`.
    columns: PyOnceLock<Vec<Py<PyArray1<f64>>>>,
    pub(crate) summary: Summary,
    stopped: Option<String>,
    warnings: Vec<String>,
}

impl Run {
    /// The run of the scene `name` recorded under `prefix`: labelled by its prefix, or by the
    /// scene's name at the root (as `scene compare` titles its columns: by the run's prefix,
    /// which is the scene's name there).
    pub(crate) fn new(
        name: String,
        prefix: &str,
        trace: Trace,
        summary: Summary,
        stopped: Option<String>,
        warnings: Vec<String>,
    ) -> Self {
        let label = match prefix.is_empty() {
            true => name.clone(),
            false => prefix.to_string(),
        };
        Self {
            name,
            label: Mutex::new(label),
            trace,
            columns: PyOnceLock::new(),
            summary,
            stopped,
            warnings,
        }
    }
}

impl Run {
    /// The label's text.
    fn label_text(&self) -> String {
        self.label
            .lock()
            .map_or_else(|_| self.name.clone(), |l| l.clone())
    }

    /// The summary, named by the run's label (the title of its column in a table).
    pub(crate) fn labelled_summary(&self) -> Summary {
        let mut s = self.summary.clone();
        s.name = self.label_text();
        s
    }
}

/// `trace`'s columns as read-only numpy arrays, in the CSV's order (the rows read once).
fn trace_columns(py: Python<'_>, trace: &Trace) -> PyResult<Vec<Py<PyArray1<f64>>>> {
    let rows = trace.len();
    let mut columns: Vec<Vec<f64>> = (0..trace.width())
        .map(|_| Vec::with_capacity(rows))
        .collect();
    for i in 0..rows {
        for (column, x) in columns.iter_mut().zip(trace.row(i)) {
            column.push(*x);
        }
    }
    let read_only = [("write", false)].into_py_dict(py)?;
    columns
        .into_iter()
        .map(|c| {
            let a = PyArray1::from_vec(py, c);
            a.call_method("setflags", (), Some(&read_only))?;
            Ok(a.unbind())
        })
        .collect()
}

/// `summary`'s figures as a dict (name → value), in the order of `summary.csv`.
pub(crate) fn summary_dict<'py>(py: Python<'py>, s: &Summary) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (name, value) in figures(s) {
        d.set_item(name, value)?;
    }
    Ok(d)
}

/// The event kind's name: `ContactStart`, `Saturation`, …
fn kind_name(kind: &nullspace::record::EventKind) -> String {
    let text = format!("{kind:?}");
    text.split('(').next().unwrap_or_default().to_string()
}

#[pymethods]
impl Run {
    /// The scene's name.
    #[getter]
    fn name(&self) -> String {
        self.name.clone()
    }

    /// The run's title in a summary table (``summary_table``, ``summary_table_of``): the
    /// ``prefix`` it was recorded under, or the scene's name (as ``scene compare`` titles
    /// its columns). Settable: ``run.label = "kp 50"``.
    #[getter]
    fn label(&self) -> String {
        self.label_text()
    }

    #[setter]
    fn set_label(&self, label: String) {
        if let Ok(mut l) = self.label.lock() {
            *l = label;
        }
    }

    /// Every column of the run's CSV as a numpy array (``t``, ``q1`` … , ``task1_err`` …).
    /// The arrays are made once, on the first access, and are read-only (copy one to change
    /// it); each access gives a new dict of them.
    #[getter]
    fn trace<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let columns = self
            .columns
            .get_or_try_init(py, || trace_columns(py, &self.trace))?;
        let d = PyDict::new(py);
        for (name, column) in self.trace.columns().iter().zip(columns) {
            d.set_item(name, column.bind(py))?;
        }
        Ok(d)
    }

    /// The summary's figures by name (``tool_err_max``, ``task1_err_max``, ``tau_max``,
    /// …: the names of ``summary.csv`` and ``--expect``, docs/sweeps.md).
    #[getter]
    fn summary<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        summary_dict(py, &self.summary)
    }

    /// The summary table ``scene run`` prints (titled by ``label``).
    #[getter]
    fn summary_table(&self) -> String {
        summary_table(std::slice::from_ref(&self.labelled_summary()))
    }

    /// The events in time order: ``(t, kind, text)``.
    #[getter]
    fn events<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let items: Vec<(f64, String, String)> = self
            .trace
            .events
            .iter()
            .map(|e| (e.t, kind_name(&e.kind), e.text.clone()))
            .collect();
        PyList::new(py, items)
    }

    /// The warnings of the run (the model's and the engine's), as ``scene`` prints them.
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.warnings.clone()
    }

    /// Why the run stopped before its end (the CLI's message), or ``None``.
    #[getter]
    fn stopped(&self) -> Option<String> {
        self.stopped.clone()
    }

    /// The trace as a ``pandas.DataFrame`` (pandas is an optional dependency).
    fn to_pandas<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let pandas = py.import("pandas")?;
        pandas.call_method1("DataFrame", (self.trace(py)?,))
    }

    fn __repr__(&self) -> String {
        format!(
            "Run('{}', label='{}', steps={}, stopped={:?})",
            self.name,
            self.label_text(),
            self.trace.len(),
            self.stopped
        )
    }
}

/// A Rerun recording (``.rrd`` file) that several runs write into, each under its own
/// prefix: ``scene.run(recording=rec, prefix="ours")`` and
/// ``scene.simulation(recording=rec, prefix="mine")``; ``close()`` writes it.
#[pyclass(module = "nullspace", name = "Recording", frozen)]
pub struct Recording {
    pub(crate) recorder: Arc<Recorder>,
    path: PathBuf,
}

#[pymethods]
impl Recording {
    /// A recording to the file ``path`` (its folder is created), titled ``app``.
    #[new]
    #[pyo3(signature = (path, app="nullspace/python"))]
    fn new(path: PathBuf, app: &str) -> PyResult<Self> {
        let recorder = Recorder::new(RecordTarget::File(path.clone()), app)
            .map_err(|e| RunError::new_err(crate::errors::line(&e)))?;
        Ok(Self {
            recorder: Arc::new(recorder),
            path,
        })
    }

    /// The file.
    #[getter]
    fn path(&self) -> PathBuf {
        self.path.clone()
    }

    /// Writes what was recorded (the layout, every run so far) to the file.
    fn close(&self) -> PyResult<()> {
        self.recorder
            .flush()
            .map_err(|e| RunError::new_err(crate::errors::line(&e)))
    }
}

/// The recorder of a run: `recording`'s, or a new one to `save` (none: nothing recorded).
pub(crate) fn recorder_for(
    recording: Option<&Recording>,
    save: Option<PathBuf>,
    app: &str,
) -> PyResult<Arc<Recorder>> {
    if let Some(r) = recording {
        return Ok(r.recorder.clone());
    }
    let target = save.map_or(RecordTarget::None, RecordTarget::File);
    let recorder =
        Recorder::new(target, app).map_err(|e| RunError::new_err(crate::errors::line(&e)))?;
    Ok(Arc::new(recorder))
}
