//! Python values to TOML values and back, for scene keys.

use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};

/// A TOML value from a Python bool, int, float, str, sequence (list, tuple, NumPy array) or
/// dict; NumPy scalars count as the number they hold.
pub fn to_toml(key: &str, value: &Bound<'_, PyAny>) -> PyResult<toml::Value> {
    if value.is_instance_of::<PyBool>() || is_numpy_bool(value) {
        return Ok(toml::Value::Boolean(value.is_truthy()?));
    }
    if value.is_instance_of::<PyInt>() {
        return Ok(toml::Value::Integer(value.extract()?));
    }
    if value.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(value.extract()?));
    }
    if value.is_instance_of::<PyString>() {
        return Ok(toml::Value::String(value.extract()?));
    }
    if let Ok(dict) = value.cast::<PyDict>() {
        let mut table = toml::Table::new();
        for (k, v) in dict.iter() {
            let name: String = k.extract().map_err(|_| PyTypeError::new_err(format!("`{key}`: table keys must be strings")))?;
            let inner = to_toml(&format!("{key}.{name}"), &v)?;
            table.insert(name, inner);
        }
        return Ok(toml::Value::Table(table));
    }
    // NumPy arrays and scalars: their Python equivalents.
    if value.hasattr("tolist")? && !value.is_instance_of::<PyList>() {
        let plain = value.call_method0("tolist")?;
        if !plain.is(value) {
            return to_toml(key, &plain);
        }
    }
    if value.is_instance_of::<PyList>() || value.is_instance_of::<PyTuple>() {
        let items: Vec<Bound<'_, PyAny>> = value.try_iter()?.collect::<PyResult<_>>()?;
        return items.iter().map(|item| to_toml(key, item)).collect::<PyResult<Vec<_>>>().map(toml::Value::Array);
    }
    Err(PyTypeError::new_err(format!(
        "`{key}`: cannot be set to a {} (expected a bool, number, string, list or dict)",
        value.get_type().name()?
    )))
}

fn is_numpy_bool(value: &Bound<'_, PyAny>) -> bool {
    value.get_type().name().is_ok_and(|n| n == "bool" || n == "bool_")
}

/// A Python value for a TOML value (tables become dicts, arrays lists).
pub fn to_python<'py>(py: Python<'py>, value: &toml::Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match value {
        toml::Value::String(s) => s.into_pyobject(py)?.into_any(),
        toml::Value::Integer(i) => i.into_pyobject(py)?.into_any(),
        toml::Value::Float(f) => f.into_pyobject(py)?.into_any(),
        toml::Value::Boolean(b) => PyBool::new(py, *b).to_owned().into_any(),
        toml::Value::Datetime(d) => d.to_string().into_pyobject(py)?.into_any(),
        toml::Value::Array(items) => {
            let list = PyList::empty(py);
            for item in items {
                list.append(to_python(py, item)?)?;
            }
            list.into_any()
        }
        toml::Value::Table(table) => {
            let dict = PyDict::new(py);
            for (k, v) in table {
                dict.set_item(k, to_python(py, v)?)?;
            }
            dict.into_any()
        }
    })
}
