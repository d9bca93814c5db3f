//! The package's exceptions: `drape.SceneError` for a scene that is wrong (the CLI's messages,
//! each naming file, line, key and allowed range) and `drape.UnstableError` for a simulation
//! that blew up (its state kept at the last good step).

use drape_scene::SceneErrors;
use drape_sim::{Fault, SimError};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

pyo3::create_exception!(
    drape,
    SceneError,
    PyValueError,
    "A scene file, TOML text or scene key that is wrong. `str(e)` is the command line's message \
     (one problem per line); `e.errors` lists them as dicts with file, line, column, key and message."
);

pyo3::create_exception!(
    drape,
    UnstableError,
    PyRuntimeError,
    "A step left the cloth unusable (non-finite, runaway, escaped or torn). The simulation keeps the \
     state before that step. Attributes: time (s), step, integrator, kind, particle and spring (None \
     where they do not apply), frames (what a run recorded before it failed, or None), summary \
     (drape.run with out=), message."
);

/// A `SceneError` carrying every problem.
pub fn scene_error(py: Python<'_>, errors: &SceneErrors) -> PyErr {
    let err = SceneError::new_err(errors.to_string());
    if let Err(e) = attach_errors(py, &err, errors) {
        return e;
    }
    err
}

fn attach_errors(py: Python<'_>, err: &PyErr, errors: &SceneErrors) -> PyResult<()> {
    let list = pyo3::types::PyList::empty(py);
    for e in &errors.0 {
        let d = PyDict::new(py);
        d.set_item("file", &e.file)?;
        d.set_item("line", e.line)?;
        d.set_item("column", e.column)?;
        d.set_item("key", &e.key)?;
        d.set_item("message", &e.message)?;
        list.append(d)?;
    }
    err.value(py).setattr("errors", list)
}

/// `UnstableError` (or `ValueError` for a bad time step) for a failed step.
pub fn sim_error(py: Python<'_>, error: &SimError) -> PyErr {
    match error {
        SimError::InvalidTimeStep(_) => PyValueError::new_err(error.to_string()),
        SimError::Unstable { time, step, integrator, fault } => {
            let err = UnstableError::new_err(error.to_string());
            let (kind, particle, spring) = match *fault {
                Fault::NonFinite { particle } => ("non-finite", Some(particle), None),
                Fault::Runaway { particle, .. } => ("runaway", Some(particle), None),
                Fault::Escaped { particle, .. } => ("escaped", Some(particle), None),
                Fault::Overstretched { spring, .. } => ("overstretched", None, Some(spring)),
            };
            let value = err.value(py);
            let set = || -> PyResult<()> {
                value.setattr("time", time)?;
                value.setattr("step", step)?;
                value.setattr("integrator", *integrator)?;
                value.setattr("kind", kind)?;
                value.setattr("particle", particle)?;
                value.setattr("spring", spring)?;
                value.setattr("frames", py.None())?;
                value.setattr("summary", py.None())?;
                value.setattr("message", error.to_string())
            };
            match set() {
                Ok(()) => err,
                Err(e) => e,
            }
        }
    }
}

/// A `ValueError` for an argument out of range or of the wrong kind, naming it.
pub fn bad_argument(name: &str, message: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(format!("`{name}`: {message}"))
}

/// Checks that `value` is finite, above 0 and at most `max`.
pub fn positive(name: &str, value: f64, max: f64) -> PyResult<()> {
    if value.is_finite() && value > 0.0 && value <= max {
        Ok(())
    } else {
        Err(bad_argument(name, format!("must be greater than 0 and at most {max}, got {value}")))
    }
}
