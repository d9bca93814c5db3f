//! `drape.run`: what `drape run` does, from Python.

use std::path::PathBuf;
use std::sync::Mutex;
use std::time::Instant;

use drape_run::{Format, RunOptions, Verbosity};
use pyo3::prelude::*;

use crate::errors::{bad_argument, positive, scene_error, sim_error};
use crate::recording::Recording;
use crate::scene::scene_argument;
use crate::simulation::python_signal;

/// Runs ``scene`` (a :class:`Scene` or a scene file's path) for ``duration`` simulated seconds
/// at ``fps``, exactly as ``drape run`` does.
///
/// With ``out``: writes the frames into that folder in ``formats`` (``"obj"``, ``"ply"``,
/// ``"gltf"``; default ``["obj"]``) and the JSON summary to ``summary`` if given, and returns
/// the summary as a dict. Without ``out``: returns the frames, a (frames + 1, n, 3) float32
/// array whose frame 0 is the initial state. Raises :class:`drape.UnstableError` if the run
/// went unstable (after writing what it reached, as ``drape run`` does; the error carries
/// ``frames`` or ``summary``), :class:`drape.SceneError` for a bad scene.
#[pyfunction]
#[pyo3(signature = (scene, duration = 2.0, fps = 60.0, out = None, formats = None, summary = None, verbose = false))]
#[allow(clippy::too_many_arguments)]
pub fn run<'py>(
    py: Python<'py>,
    scene: &Bound<'py, PyAny>,
    duration: f64,
    fps: f64,
    out: Option<PathBuf>,
    formats: Option<Vec<String>>,
    summary: Option<PathBuf>,
    verbose: bool,
) -> PyResult<Bound<'py, PyAny>> {
    let started = Instant::now();
    let file = scene_argument(py, scene)?;
    positive("duration", duration, 1e6)?;
    positive("fps", fps, 1e4)?;
    let formats = match formats {
        None => vec![Format::Obj],
        Some(names) => names.iter().map(|n| n.parse::<Format>().map_err(|e| bad_argument("formats", e))).collect::<PyResult<_>>()?,
    };
    if out.is_none() && formats != [Format::Obj] {
        return Err(bad_argument("formats", "needs `out`, the folder to write them into"));
    }
    let collect = out.is_none();
    let options =
        RunOptions { duration, fps, out, formats, summary, verbosity: if verbose { Verbosity::Verbose } else { Verbosity::Quiet } };
    let mut sim = py.detach(|| file.simulation()).map_err(|e| scene_error(py, &e))?;
    let mut recording = Recording::new(sim.model.particle_count(), false);
    let signal = Mutex::new(None);
    let result = py.detach(|| {
        drape_run::run(&file.scene, &mut sim, &options, started, &|| python_signal(&signal), |sim, _| {
            if collect {
                recording.frame(sim);
            }
        })
    });
    let summary = result.map_err(|e| pyo3::exceptions::PyOSError::new_err(format!("{e:#}")))?;
    if let Some(err) = signal.into_inner().unwrap_or_else(|p| p.into_inner()) {
        return Err(err);
    }
    let summary_dict =
        json_to_python(py, &serde_json::to_string(&summary).map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?)?;
    if let Some(failure) = sim.failure() {
        let err = sim_error(py, failure);
        let value = err.value(py);
        value.setattr("summary", &summary_dict)?;
        if collect {
            value.setattr("frames", recording.positions(py)?)?;
        }
        return Err(err);
    }
    if collect { recording.positions(py) } else { Ok(summary_dict) }
}

/// Parses JSON with Python's own `json`, so numbers and nulls come out as Python users expect.
fn json_to_python<'py>(py: Python<'py>, text: &str) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?.call_method1("loads", (text,))
}
