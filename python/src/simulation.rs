//! `Simulation`: a scene's engine, obstacles and record stepped from Python, with your
//! controller's torque (`sim.step(tau)`) or ours (`sim.step()`).

use std::sync::Arc;

use nalgebra::DVector;
use nullspace::record::{Event, EventKind, Recorder, Snapshot, StepRecord, Trace};
use nullspace::scene::{RecordSink, RunError as LibRunError, RunOptions, RunSink, Runner, Scene};
use nullspace::sweep::{start_recording, Job, JobOutcome};
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::arrays::{read_into, vec_out};
use crate::errors::{self, RunError};
use crate::run::Run;

/// The record of a simulation: the recorder's sink, and the warning events.
struct Sink {
    rec: RecordSink,
    warnings: Vec<String>,
}

impl RunSink for Sink {
    fn snapshot(&mut self, snapshot: &Snapshot, trace: &Trace) {
        self.rec.snapshot(snapshot, trace);
    }
    fn event(&mut self, event: &Event) {
        if event.kind == EventKind::Warning {
            self.warnings.push(event.text.clone());
        }
        self.rec.event(event);
    }
    fn step(&mut self, step: &StepRecord<'_>) {
        self.rec.step(step);
    }
}

/// A run of a scene that you step: ``state()`` → ``t``, ``q``, ``qd``, ``tau_ext``,
/// ``tau_msr``, ``contacts``; ``step(tau)`` applies your joint torque (clamped to the
/// robot's limits, as ours is) for one control period ``dt`` while the obstacles move on
/// the scene's paths and the engine resolves the contacts; ``finish()`` ends the run and
/// returns its ``Run`` (trace, summary: the task errors are those of the scene's tasks, so
/// a run of yours compares with ours).
///
/// >>> sim = scene.simulation(save="mine.rrd")
/// >>> while not sim.done:
/// ...     s = sim.state()
/// ...     qdd = kp * (q_d - s["q"]) - kd * s["qd"]
/// ...     sim.step(model.crba(s["q"]) @ qdd + model.nonlinear_effects(s["q"], s["qd"]))
/// >>> run = sim.finish()
#[pyclass(module = "nullspace", name = "Simulation")]
pub struct Simulation {
    // Declared before `scene`: dropped first, as it borrows it.
    runner: Option<Runner<'static>>,
    sink: Option<Sink>,
    stopped: Option<LibRunError>,
    recorder: Arc<Recorder>,
    owns_recorder: bool,
    /// The prefix of the run in the recording (its `Run`'s label when not empty).
    prefix: String,
    q: DVector<f64>,
    qd: DVector<f64>,
    tau: DVector<f64>,
    scene: Arc<Scene>,
}

impl Simulation {
    pub(crate) fn new(
        scene: Arc<Scene>,
        recorder: Arc<Recorder>,
        owns_recorder: bool,
        duration: Option<f64>,
        prefix: &str,
    ) -> PyResult<Self> {
        // SAFETY: the scene lives in an `Arc` this struct owns and never replaces; the
        // runner that borrows it is dropped before it (field order, and `finish` takes the
        // runner out first), so the borrow never outlives the scene.
        let borrowed: &'static Scene = unsafe { &*Arc::as_ptr(&scene) };
        let job = Job {
            scene: borrowed,
            duration,
            prefix: prefix.to_string(),
            csv: None,
            keep_trace: true,
        };
        let rec = start_recording(&job, &recorder).map_err(errors::sweep)?;
        let options = RunOptions { keep_trace: true };
        let runner =
            Runner::with_options(borrowed, duration, options).map_err(|e| errors::run(&e))?;
        let n = scene.model.nv();
        Ok(Self {
            runner: Some(runner),
            sink: Some(Sink {
                rec: RecordSink::new(rec),
                warnings: Vec::new(),
            }),
            stopped: None,
            recorder,
            owns_recorder,
            prefix: prefix.to_string(),
            q: DVector::zeros(n),
            qd: DVector::zeros(n),
            tau: DVector::zeros(n),
            scene,
        })
    }

    fn runner(&self) -> PyResult<&Runner<'static>> {
        self.runner.as_ref().ok_or_else(|| {
            RunError::new_err(format!("{}: the simulation is finished", self.scene.name))
        })
    }

    /// `q`, `q̇` read from the engine now.
    fn read_state(&mut self) -> PyResult<()> {
        let runner = self.runner.as_ref().ok_or_else(|| {
            RunError::new_err(format!("{}: the simulation is finished", self.scene.name))
        })?;
        runner
            .sim()
            .read_state(&mut self.q, &mut self.qd)
            .map_err(|e| RunError::new_err(errors::line(&e)))
    }
}

#[pymethods]
impl Simulation {
    /// Simulated time of the next step (s).
    #[getter]
    fn t(&self) -> PyResult<f64> {
        Ok(self.runner()?.time())
    }

    /// The control period (s).
    #[getter]
    fn dt(&self) -> f64 {
        self.scene.file.engine.dt
    }

    /// Number of joints.
    #[getter]
    fn nv(&self) -> usize {
        self.scene.model.nv()
    }

    /// Steps taken.
    #[getter]
    fn steps(&self) -> PyResult<usize> {
        Ok(self.runner()?.steps_taken())
    }

    /// Whether the scene's duration (or the one given) is reached.
    #[getter]
    fn done(&self) -> PyResult<bool> {
        Ok(self.runner()?.is_done() || self.stopped.is_some())
    }

    /// The engine's joint positions now (nv).
    #[getter]
    fn q<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        self.read_state()?;
        Ok(vec_out(py, self.q.as_slice()))
    }

    /// The engine's joint velocities now (nv).
    #[getter]
    fn qd<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        self.read_state()?;
        Ok(vec_out(py, self.qd.as_slice()))
    }

    /// The state now: ``t``, ``q``, ``qd`` (the engine's), ``tau_ext`` (the true
    /// interaction torque of the last step), ``tau_msr`` (what the scene's ``[tau_msr]``
    /// source measured for the last step: the ideal sensor's is the ``tau_ext`` of the step
    /// before), ``contacts`` (the last step's: ``link``, ``point``, ``force``, ``normal``,
    /// world frame).
    fn state<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        self.read_state()?;
        let runner = self.runner()?;
        let d = PyDict::new(py);
        d.set_item("t", runner.time())?;
        d.set_item("q", vec_out(py, self.q.as_slice()))?;
        d.set_item("qd", vec_out(py, self.qd.as_slice()))?;
        d.set_item("tau_ext", vec_out(py, runner.tau_ext().as_slice()))?;
        d.set_item("tau_msr", vec_out(py, runner.tau_msr().as_slice()))?;
        let contacts = PyList::empty(py);
        for c in runner.sim().contacts() {
            let item = PyDict::new(py);
            item.set_item("link", &self.scene.model.bodies[c.body].name)?;
            item.set_item("point", vec_out(py, c.point.as_slice()))?;
            item.set_item("force", vec_out(py, c.force.as_slice()))?;
            item.set_item("normal", vec_out(py, c.normal.as_slice()))?;
            contacts.append(item)?;
        }
        d.set_item("contacts", contacts)?;
        Ok(d)
    }

    /// One control period: applies ``tau`` (nv, N·m; clamped to the effort limits) — or,
    /// without it, the scene's own controller's torque — and steps the engine, with the GIL
    /// released. Raises ``RunError`` when the run stops (diverged, a stage failed); the
    /// ``Run`` of ``finish()`` then holds the steps up to it.
    #[pyo3(signature = (tau=None))]
    fn step(&mut self, py: Python<'_>, tau: Option<&Bound<'_, PyAny>>) -> PyResult<()> {
        if let Some(e) = &self.stopped {
            return Err(errors::run(e));
        }
        if let Some(t) = tau {
            read_into(t, self.tau.as_mut_slice(), "tau")?;
        }
        let name = &self.scene.name;
        let finished = || RunError::new_err(format!("{name}: the simulation is finished"));
        let runner = self.runner.as_mut().ok_or_else(finished)?;
        let sink = self.sink.as_mut().ok_or_else(finished)?;
        let torque = &self.tau;
        let own = tau.is_none();
        let result = py.detach(|| match own {
            true => runner.step(sink),
            false => runner.step_with_torque(torque.as_slice(), sink),
        });
        if let Err(e) = result {
            let err = errors::run(&e);
            self.stopped = Some(e);
            return Err(err);
        }
        Ok(())
    }

    /// Ends the run: the summary, the recording written (when this simulation has its own);
    /// returns the ``Run``.
    fn finish(&mut self, py: Python<'_>) -> PyResult<Run> {
        let name = &self.scene.name;
        let finished = || RunError::new_err(format!("{name}: the simulation is finished"));
        let runner = self.runner.take().ok_or_else(finished)?;
        let mut sink = self.sink.take().ok_or_else(finished)?;
        let stopped = self.stopped.take();
        let outcome = runner.finish(stopped, &mut sink);
        let recording_warning = sink.rec.finish(&outcome.trace);
        if self.owns_recorder {
            self.recorder
                .flush()
                .map_err(|e| RunError::new_err(errors::line(&e)))?;
        }
        let out = JobOutcome {
            trace: outcome.trace,
            summary: outcome.summary,
            stopped: outcome.stopped,
            recording_warning,
            warnings: sink.warnings,
        };
        let stopped = out.stopped.as_ref().map(|e| errors::line(e));
        crate::scene::warn_all(py, &self.scene, &out.warnings)?;
        Ok(Run::new(
            self.scene.name.clone(),
            &self.prefix,
            out.trace,
            out.summary,
            stopped,
            out.warnings,
        ))
    }

    /// Benchmark helper (not API): ``n`` steps with the torque ``tau`` in a Rust loop,
    /// without the GIL; the wall time per step (s) (scripts/bench_python.py).
    fn _step_loop(&mut self, py: Python<'_>, tau: &Bound<'_, PyAny>, n: usize) -> PyResult<f64> {
        read_into(tau, self.tau.as_mut_slice(), "tau")?;
        let name = &self.scene.name;
        let finished = || RunError::new_err(format!("{name}: the simulation is finished"));
        let runner = self.runner.as_mut().ok_or_else(finished)?;
        let sink = self.sink.as_mut().ok_or_else(finished)?;
        let torque = &self.tau;
        py.detach(|| {
            let start = std::time::Instant::now();
            for _ in 0..n {
                runner.step_with_torque(torque.as_slice(), sink)?;
            }
            Ok(start.elapsed().as_secs_f64() / n.max(1) as f64)
        })
        .map_err(|e: LibRunError| errors::run(&e))
    }

    fn __repr__(&self) -> String {
        let t = self.runner.as_ref().map_or(f64::NAN, |r| r.time());
        format!("Simulation('{}', t={t})", self.scene.name)
    }
}
