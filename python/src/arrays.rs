//! numpy in and out: length-checked copies into preallocated `DVector`s, matrices out in
//! numpy's row-major layout.

use nalgebra::DMatrix;
use numpy::ndarray::{Array2, ShapeBuilder};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

/// Copies the 1-D array (or sequence of numbers) `obj` into `out`, which must have its
/// length; `what` names the argument in the error.
pub(crate) fn read_into(obj: &Bound<'_, PyAny>, out: &mut [f64], what: &str) -> PyResult<()> {
    if let Ok(a) = obj.extract::<PyReadonlyArray1<'_, f64>>() {
        let view = a.as_array();
        check_len(view.len(), out.len(), what)?;
        for (o, x) in out.iter_mut().zip(view.iter()) {
            *o = *x;
        }
        return Ok(());
    }
    let v: Vec<f64> = obj.extract().map_err(|_| {
        PyValueError::new_err(format!(
            "{what}: expected a 1-D array or sequence of numbers"
        ))
    })?;
    check_len(v.len(), out.len(), what)?;
    out.copy_from_slice(&v);
    Ok(())
}

/// `obj` as a vector of its own length.
pub(crate) fn read_vec(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<f64>> {
    if let Ok(a) = obj.extract::<PyReadonlyArray1<'_, f64>>() {
        return Ok(a.as_array().iter().copied().collect());
    }
    obj.extract().map_err(|_| {
        PyValueError::new_err(format!(
            "{what}: expected a 1-D array or sequence of numbers"
        ))
    })
}

/// `obj` as a 3×3 matrix (nested sequences or a 2-D array).
pub(crate) fn read_mat3(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<nalgebra::Matrix3<f64>> {
    let rows: Vec<Vec<f64>> = obj
        .extract()
        .map_err(|_| PyValueError::new_err(format!("{what}: expected a 3×3 matrix")))?;
    if rows.len() != 3 || rows.iter().any(|r| r.len() != 3) {
        return Err(PyValueError::new_err(format!(
            "{what}: expected a 3×3 matrix"
        )));
    }
    Ok(nalgebra::Matrix3::from_fn(|i, j| rows[i][j]))
}

fn check_len(got: usize, n: usize, what: &str) -> PyResult<()> {
    if got != n {
        return Err(PyValueError::new_err(format!(
            "{what}: expected {n} values (one per joint), got {got}"
        )));
    }
    Ok(())
}

/// A new 1-D array with the values of `v`.
pub(crate) fn vec_out<'py>(py: Python<'py>, v: &[f64]) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, v)
}

/// A new 2-D array of `m`, rows and columns as in `m`.
pub(crate) fn mat_out<'py>(py: Python<'py>, m: &DMatrix<f64>) -> Bound<'py, PyArray2<f64>> {
    let shape = (m.nrows(), m.ncols()).f();
    let a = Array2::from_shape_vec(shape, m.as_slice().to_vec()).expect("column-major shape");
    a.into_pyarray(py)
}
