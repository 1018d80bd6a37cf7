//! `Controller`: our prioritized controller, configured in the scene file's vocabulary,
//! stepped from Python.

use std::sync::Arc;

use nalgebra::{DVector, UnitQuaternion, Vector3, Vector6};
use nullspace::control::{Controller as Inner, Gain, Reference};
use nullspace::model::RobotModel as Model;
use numpy::PyArray1;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};

use crate::arrays::{read_into, read_mat3, read_vec, vec_out};
use crate::config::to_toml;
use crate::errors;
use crate::model::RobotModel;

/// The name configuration errors give the configuration: ``config: tasks[0].kp: …``.
const CONFIG: &str = "config";

/// Our prioritized controller on a model, configured as a scene's ``[controller]`` and
/// ``[[tasks]]`` (optionally ``[engine]`` for ``dt``, ``substeps``): a dict or a TOML string.
///
/// Tasks count from 0 here (the scene file keeps the paper's 1-based numbers for joints).
///
/// >>> c = nullspace.Controller(model, {
/// ...     "controller": {"kind": "priority", "inverse": "pseudo"},
/// ...     "tasks": [{"kind": "position", "frame": "tool", "kp": 100.0, "kd": 20.0},
/// ...               {"kind": "configuration", "kp": 10.0, "kd": 5.0}]})
/// >>> c.set_reference(0, position=[0.0, -0.39, 0.61])
/// >>> tau = c.step(q, qd)
#[pyclass(module = "nullspace", name = "Controller")]
pub struct Controller {
    inner: Inner,
    model: Arc<Model>,
    labels: Vec<String>,
    q: DVector<f64>,
    qd: DVector<f64>,
    tau_msr: DVector<f64>,
}

/// A vector of `n` values, or zeros when `None`.
fn fixed<const N: usize>(obj: Option<&Bound<'_, PyAny>>, what: &str) -> PyResult<[f64; N]> {
    let mut out = [0.0; N];
    if let Some(o) = obj {
        read_into(o, &mut out, what)?;
    }
    Ok(out)
}

#[pymethods]
impl Controller {
    /// Builds the controller of ``config`` (a dict, or TOML text, with ``controller``,
    /// ``tasks`` and optionally ``engine``) on ``model``. Raises ``SceneError`` naming the
    /// field, as ``scene run`` names it in a scene file.
    #[new]
    fn new(model: PyRef<'_, RobotModel>, config: &Bound<'_, PyAny>) -> PyResult<Self> {
        let value = match config.cast::<PyString>() {
            Ok(text) => {
                nullspace::scene::parse_toml(&text.to_cow()?, CONFIG).map_err(errors::scene)?
            }
            Err(_) => match config.cast::<PyDict>() {
                Ok(_) => to_toml(config, CONFIG)?,
                Err(_) => {
                    return Err(PyValueError::new_err(
                        "config: expected a dict or a TOML string",
                    ))
                }
            },
        };
        let m = model.model.clone();
        let (inner, config) =
            nullspace::scene::controller_from_toml(&m, value, CONFIG).map_err(errors::scene)?;
        let labels = config
            .tasks
            .iter()
            .enumerate()
            .map(|(k, t)| match t.name.as_str() {
                "" => format!("task {}", k + 1),
                name => name.to_string(),
            })
            .collect();
        let n = m.nv();
        Ok(Self {
            inner,
            model: m,
            labels,
            q: DVector::zeros(n),
            qd: DVector::zeros(n),
            tau_msr: DVector::zeros(n),
        })
    }

    /// Number of joints.
    #[getter]
    fn nv(&self) -> usize {
        self.model.nv()
    }

    /// Number of tasks.
    #[getter]
    fn task_count(&self) -> usize {
        self.inner.task_count()
    }

    /// Each task's name (``task k``, 1-based, for an unnamed one), in priority order.
    #[getter]
    fn task_names(&self) -> Vec<String> {
        self.labels.clone()
    }

    /// Sets the reference of task ``k`` (0 = highest priority) for the next steps.
    ///
    /// - position task: ``position`` (3, m), optional ``velocity``, ``acceleration`` (3);
    /// - orientation task: ``orientation`` (3 × 3 rotation matrix), optional angular
    ///   ``velocity``, ``acceleration`` (3);
    /// - pose task: both, ``velocity``/``acceleration`` 6 (linear then angular);
    /// - joints, configuration, null-space impedance: ``joints`` (one per task row),
    ///   optional ``velocity``, ``acceleration``;
    /// - null-space velocity: ``xi`` (nv), optional ``xi_dot``.
    ///
    /// Raises ``ControlError`` when the reference does not fit the task's kind.
    #[pyo3(signature = (k, *, position=None, orientation=None, joints=None, velocity=None, acceleration=None, xi=None, xi_dot=None))]
    #[allow(clippy::too_many_arguments)]
    fn set_reference(
        &mut self,
        k: usize,
        position: Option<&Bound<'_, PyAny>>,
        orientation: Option<&Bound<'_, PyAny>>,
        joints: Option<&Bound<'_, PyAny>>,
        velocity: Option<&Bound<'_, PyAny>>,
        acceleration: Option<&Bound<'_, PyAny>>,
        xi: Option<&Bound<'_, PyAny>>,
        xi_dot: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<()> {
        let quat = |o: &Bound<'_, PyAny>| -> PyResult<UnitQuaternion<f64>> {
            let r = nalgebra::Rotation3::from_matrix(&read_mat3(o, "orientation")?);
            Ok(UnitQuaternion::from_rotation_matrix(&r))
        };
        let (vel, acc) = (velocity, acceleration);
        let result = match (position, orientation, joints, xi) {
            (Some(p), None, None, None) => {
                let p = Vector3::from(fixed::<3>(Some(p), "position")?);
                let v = Vector3::from(fixed::<3>(vel, "velocity")?);
                let a = Vector3::from(fixed::<3>(acc, "acceleration")?);
                self.inner.set_reference(k, Reference::Position { p, v, a })
            }
            (None, Some(o), None, None) => {
                let q = quat(o)?;
                let w = Vector3::from(fixed::<3>(vel, "velocity")?);
                let dw = Vector3::from(fixed::<3>(acc, "acceleration")?);
                self.inner
                    .set_reference(k, Reference::Orientation { q, w, dw })
            }
            (Some(p), Some(o), None, None) => {
                let p = Vector3::from(fixed::<3>(Some(p), "position")?);
                let q = quat(o)?;
                let v = Vector6::from(fixed::<6>(vel, "velocity")?);
                let a = Vector6::from(fixed::<6>(acc, "acceleration")?);
                self.inner.set_reference(k, Reference::Pose { p, q, v, a })
            }
            (None, None, Some(j), None) => {
                let q = read_vec(j, "joints")?;
                let v = vel.map(|v| read_vec(v, "velocity")).transpose()?;
                let a = acc.map(|a| read_vec(a, "acceleration")).transpose()?;
                let reference = Reference::Joints {
                    q: &q,
                    v: v.as_deref(),
                    a: a.as_deref(),
                };
                self.inner.set_reference(k, reference)
            }
            (None, None, None, Some(x)) => {
                let xi = read_vec(x, "xi")?;
                let xi_dot = xi_dot.map(|v| read_vec(v, "xi_dot")).transpose()?;
                let reference = Reference::NullSpaceVelocity {
                    xi: &xi,
                    xi_dot: xi_dot.as_deref(),
                };
                self.inner.set_reference(k, reference)
            }
            _ => {
                return Err(PyValueError::new_err(
                    "set_reference: give position and/or orientation, or joints, or xi",
                ))
            }
        };
        result.map_err(errors::control)
    }

    /// One control step at ``q``, ``qd`` (nv) with the measured interaction torque
    /// ``tau_msr`` (nv; zeros when omitted): returns ``τ`` (nv), Eq. (18) or (35). The
    /// reports of the step: ``task_errors``, ``sigmas``, ``lambdas``, ``qdd``,
    /// ``limit_report``. Raises ``ControlError``.
    #[pyo3(signature = (q, qd, tau_msr=None))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        tau_msr: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        read_into(q, self.q.as_mut_slice(), "q")?;
        read_into(qd, self.qd.as_mut_slice(), "qd")?;
        match tau_msr {
            Some(t) => read_into(t, self.tau_msr.as_mut_slice(), "tau_msr")?,
            None => self.tau_msr.fill(0.0),
        }
        let out = self
            .inner
            .step(&self.model, &self.q, &self.qd, &self.tau_msr)
            .map_err(errors::control)?;
        Ok(vec_out(py, out.tau.as_slice()))
    }

    /// The last step's ``τ`` (nv).
    #[getter]
    fn tau<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, self.inner.output().tau.as_slice())
    }

    /// The last step's command acceleration ``q̈_c`` (nv).
    #[getter]
    fn qdd<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, self.inner.output().qdd.as_slice())
    }

    /// Each task's error norm ``‖e_k‖`` at the last step, in priority order.
    #[getter]
    fn task_errors<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let v: Vec<f64> = self
            .inner
            .output()
            .reports
            .iter()
            .map(|r| r.error_norm)
            .collect();
        vec_out(py, &v)
    }

    /// Each task's smallest singular value ``σ`` of its projected Jacobian (NaN for
    /// null-space impedance tasks).
    #[getter]
    fn sigmas<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let v: Vec<f64> = self
            .inner
            .output()
            .reports
            .iter()
            .map(|r| r.sigma)
            .collect();
        vec_out(py, &v)
    }

    /// Each task's damping ``λ`` of Eq. (31) (0 when undamped).
    #[getter]
    fn lambdas<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let v: Vec<f64> = self
            .inner
            .output()
            .reports
            .iter()
            .map(|r| r.lambda)
            .collect();
        vec_out(py, &v)
    }

    /// The reports of the last step, one dict per task: ``name``, ``error``, ``sigma``,
    /// ``lambda``.
    fn reports<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        let reports = &self.inner.output().reports;
        reports
            .iter()
            .zip(&self.labels)
            .map(|(r, name)| {
                let d = PyDict::new(py);
                d.set_item("name", name)?;
                d.set_item("error", r.error_norm)?;
                d.set_item("sigma", r.sigma)?;
                d.set_item("lambda", r.lambda)?;
                Ok(d)
            })
            .collect()
    }

    /// What ``[controller.limits]`` did at the last step (``None`` without limits): a dict
    /// with ``active`` (joints at a bound), ``joints`` (bool per joint), ``scales`` (per
    /// task), ``feasible``, ``relaxation``.
    #[getter]
    fn limit_report<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let Some(r) = self.inner.limit_report() else {
            return Ok(None);
        };
        let d = PyDict::new(py);
        d.set_item("active", r.active)?;
        d.set_item("joints", r.joints.clone())?;
        d.set_item("scales", vec_out(py, &r.scales))?;
        d.set_item("feasible", r.feasible)?;
        d.set_item("relaxation", r.relaxation)?;
        Ok(Some(d))
    }

    /// Inserts inactive task ``task`` at ``level`` of the active order (0 = highest),
    /// fading in over ``duration`` s (a task is configured inactive with
    /// ``"active": false``).
    #[pyo3(signature = (task, level, duration=0.0))]
    fn insert(&mut self, task: usize, level: usize, duration: f64) -> PyResult<()> {
        self.inner
            .insert(task, level, duration)
            .map_err(errors::control)
    }

    /// Removes active task ``task``, fading out over ``duration`` s.
    #[pyo3(signature = (task, duration=0.0))]
    fn remove(&mut self, task: usize, duration: f64) -> PyResult<()> {
        self.inner.remove(task, duration).map_err(errors::control)
    }

    /// Exchanges the levels of active tasks ``a`` and ``b`` over ``duration`` s.
    #[pyo3(signature = (a, b, duration=0.0))]
    fn swap(&mut self, a: usize, b: usize, duration: f64) -> PyResult<()> {
        self.inner.swap(a, b, duration).map_err(errors::control)
    }

    /// Moves active task ``task`` to ``level`` over ``duration`` s.
    #[pyo3(signature = (task, level, duration=0.0))]
    fn move_to(&mut self, task: usize, level: usize, duration: f64) -> PyResult<()> {
        self.inner
            .move_to(task, level, duration)
            .map_err(errors::control)
    }

    /// Changes the gains ``kp``, ``kd`` (a number or one per row) of PD task ``task`` over
    /// ``duration`` s.
    #[pyo3(signature = (task, kp, kd, duration=0.0))]
    fn set_gains(
        &mut self,
        task: usize,
        kp: &Bound<'_, PyAny>,
        kd: &Bound<'_, PyAny>,
        duration: f64,
    ) -> PyResult<()> {
        let gain = |g: &Bound<'_, PyAny>, what: &str| -> PyResult<Gain> {
            match g.extract::<f64>() {
                Ok(x) => Ok(Gain::Scalar(x)),
                Err(_) => Ok(Gain::Diagonal(read_vec(g, what)?)),
            }
        };
        let (kp, kd) = (gain(kp, "kp")?, gain(kd, "kd")?);
        self.inner
            .set_gains(task, &kp, &kd, duration)
            .map_err(errors::control)
    }

    /// The active tasks by level (0 = highest).
    #[getter]
    fn order(&self) -> Vec<usize> {
        self.inner.order().to_vec()
    }

    /// The level of ``task`` (0 = highest), ``None`` when inactive.
    fn level(&self, task: usize) -> Option<usize> {
        self.inner.level(task)
    }

    /// The activation of ``task``: 1 active, 0 inactive, between during a transition.
    fn activation(&self, task: usize) -> f64 {
        self.inner.activation(task)
    }

    /// Whether a transition of the order is under way.
    #[getter]
    fn in_transition(&self) -> bool {
        self.inner.in_transition()
    }

    /// Benchmark helper (not API): ``n`` steps at ``q``, ``qd`` in a Rust loop, without
    /// the GIL; the wall time per step (s): the Rust step, what ``step`` adds to is the
    /// call and the numpy conversions (scripts/bench_python.py).
    fn _step_loop(
        &mut self,
        py: Python<'_>,
        q: &Bound<'_, PyAny>,
        qd: &Bound<'_, PyAny>,
        n: usize,
    ) -> PyResult<f64> {
        read_into(q, self.q.as_mut_slice(), "q")?;
        read_into(qd, self.qd.as_mut_slice(), "qd")?;
        self.tau_msr.fill(0.0);
        let (inner, model) = (&mut self.inner, &self.model);
        let (q, qd, tau_msr) = (&self.q, &self.qd, &self.tau_msr);
        py.detach(|| {
            let start = std::time::Instant::now();
            for _ in 0..n {
                inner.step(model, q, qd, tau_msr)?;
            }
            Ok(start.elapsed().as_secs_f64() / n.max(1) as f64)
        })
        .map_err(errors::control)
    }

    fn __repr__(&self) -> String {
        format!("Controller(tasks={:?})", self.labels)
    }
}
