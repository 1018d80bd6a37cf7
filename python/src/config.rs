//! Python values → TOML: a controller configuration given as a dict, and `--set` values.

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use toml::Value;

/// `obj` (dict, list, tuple, str, bool, int, float, or a numpy array or scalar) as a TOML
/// value; `at` names the place in errors.
pub(crate) fn to_toml(obj: &Bound<'_, PyAny>, at: &str) -> PyResult<Value> {
    if obj.is_instance_of::<PyBool>() {
        return Ok(Value::Boolean(obj.extract()?));
    }
    if obj.is_instance_of::<PyInt>() {
        return Ok(Value::Integer(obj.extract()?));
    }
    if obj.is_instance_of::<PyFloat>() {
        return Ok(Value::Float(obj.extract()?));
    }
    if obj.is_instance_of::<PyString>() {
        return Ok(Value::String(obj.extract()?));
    }
    if let Ok(d) = obj.cast::<PyDict>() {
        let mut table = toml::map::Map::new();
        for (k, v) in d.iter() {
            let key: String = k
                .extract()
                .map_err(|_| PyValueError::new_err(format!("{at}: keys must be strings")))?;
            let value = to_toml(&v, &format!("{at}.{key}"))?;
            table.insert(key, value);
        }
        return Ok(Value::Table(table));
    }
    if obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>() {
        let items = obj
            .try_iter()?
            .enumerate()
            .map(|(i, x)| to_toml(&x?, &format!("{at}[{i}]")))
            .collect::<PyResult<Vec<_>>>()?;
        return Ok(Value::Array(items));
    }
    // numpy arrays and scalars: their Python values.
    if obj.hasattr("tolist")? {
        return to_toml(&obj.call_method0("tolist")?, at);
    }
    Err(PyValueError::new_err(format!(
        "{at}: expected a dict, list, str, bool or number, got {}",
        obj.get_type().name()?
    )))
}

/// A `--set` value's text: TOML for numbers, booleans, lists and tables; a string as is
/// (as the command line takes `--set controller.kind=torque_level`).
pub(crate) fn set_text(obj: &Bound<'_, PyAny>, key: &str) -> PyResult<String> {
    if obj.is_instance_of::<PyString>() {
        return obj.extract();
    }
    let value = to_toml(obj, key)?;
    Ok(inline(&value))
}

/// `v` as inline TOML.
fn inline(v: &Value) -> String {
    match v {
        Value::Float(x) if x.fract() == 0.0 && x.is_finite() => format!("{x:.1}"),
        Value::Table(t) => {
            let items: Vec<String> = t
                .iter()
                .map(|(k, x)| format!("{} = {}", toml_key(k), inline(x)))
                .collect();
            format!("{{ {} }}", items.join(", "))
        }
        Value::Array(a) => {
            let items: Vec<String> = a.iter().map(inline).collect();
            format!("[{}]", items.join(", "))
        }
        other => other.to_string(),
    }
}

/// A key, quoted when it is not bare.
fn toml_key(k: &str) -> String {
    let bare = !k.is_empty()
        && k.chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
    match bare {
        true => k.to_string(),
        false => Value::String(k.to_string()).to_string(),
    }
}

/// The `key=value` overrides of a `set` dict, in its order.
pub(crate) fn overrides(set: Option<&Bound<'_, PyDict>>) -> PyResult<Vec<String>> {
    let Some(set) = set else {
        return Ok(Vec::new());
    };
    set.iter()
        .map(|(k, v)| {
            let key: String = k.extract()?;
            Ok(format!("{key}={}", set_text(&v, &key)?))
        })
        .collect()
}
