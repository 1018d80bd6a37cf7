//! The package's exceptions, each carrying the one line the command line prints after
//! `error: ` ([`nullspace::error_chain`]).

use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::PyErr;

pyo3::create_exception!(
    nullspace,
    SceneError,
    PyValueError,
    "A scene file (or a controller configuration in its vocabulary) cannot be used: the \
     message names the file and the field, as `scene run` prints it."
);
pyo3::create_exception!(
    nullspace,
    ModelError,
    PyValueError,
    "A robot description cannot be used (URDF file, link, joint, frame)."
);
pyo3::create_exception!(
    nullspace,
    ControlError,
    PyRuntimeError,
    "The controller refused a configuration, a reference, a stack change or a step."
);
pyo3::create_exception!(
    nullspace,
    RunError,
    PyRuntimeError,
    "A run could not start, or stopped before its end (diverged, a stage failed)."
);

/// The one line of `e` and its causes.
pub(crate) fn line(e: &(dyn std::error::Error + 'static)) -> String {
    nullspace::error_chain(e)
}

/// `SceneError` of a library scene error.
pub(crate) fn scene(e: nullspace::scene::SceneError) -> PyErr {
    SceneError::new_err(line(&e))
}

/// `ModelError` of a library model error.
pub(crate) fn model(e: nullspace::model::ModelError) -> PyErr {
    ModelError::new_err(line(&e))
}

/// `ControlError` of a library control error.
pub(crate) fn control(e: nullspace::control::ControlError) -> PyErr {
    ControlError::new_err(line(&e))
}

/// `RunError` of a library run error.
pub(crate) fn run(e: &nullspace::scene::RunError) -> PyErr {
    RunError::new_err(line(e))
}

/// The Python exception of a sweep's error (a scene, a run, a recording, a file).
pub(crate) fn sweep(e: nullspace::sweep::SweepError) -> PyErr {
    use nullspace::sweep::SweepError as E;
    match e {
        E::Scene(s) => scene(s),
        E::Run(r) => run(&r),
        E::Vary { .. } | E::Plan(_) | E::Expect { .. } | E::Figure { .. } => {
            PyValueError::new_err(line(&e))
        }
        e => RunError::new_err(line(&e)),
    }
}
