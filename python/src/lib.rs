//! `nullspace._native`: the compiled part of the Python package `nullspace` (PyO3). The
//! package (`python/nullspace/__init__.py`) re-exports every name; the stubs are
//! `python/nullspace/_native.pyi`.

mod arrays;
mod config;
mod controller;
mod errors;
mod interrupt;
mod model;
mod run;
mod scene;
mod simulation;

use pyo3::prelude::*;

/// The compiled module.
#[pymodule]
#[pyo3(name = "_native")]
fn native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add_class::<model::RobotModel>()?;
    m.add_class::<controller::Controller>()?;
    m.add_class::<scene::Scene>()?;
    m.add_class::<run::Run>()?;
    m.add_class::<run::Recording>()?;
    m.add_class::<simulation::Simulation>()?;
    m.add_function(wrap_pyfunction!(scene::sweep, m)?)?;
    m.add_function(wrap_pyfunction!(scene::compare, m)?)?;
    m.add_function(wrap_pyfunction!(scene::summary_table_of, m)?)?;
    m.add("SceneError", py.get_type::<errors::SceneError>())?;
    m.add("ModelError", py.get_type::<errors::ModelError>())?;
    m.add("ControlError", py.get_type::<errors::ControlError>())?;
    m.add("RunError", py.get_type::<errors::RunError>())?;
    Ok(())
}
