//! # drape-py: the native module of the `drape` Python package
//!
//! PyO3 bindings over the same crates as the command line: scenes ([`scene`]), running
//! simulations with their state as NumPy arrays ([`simulation`]), whole runs with exports
//! ([`run`]) and the package's exceptions ([`errors`]). The pure-Python half (datasets, the
//! public names) is `python/drape`.

mod arrays;
mod convert;
mod errors;
mod recording;
mod run;
mod scene;
mod simulation;

use pyo3::prelude::*;

/// Sets how many threads simulations step on (default: one per core, or the
/// ``RAYON_NUM_THREADS`` environment variable). It must come before the process's first step;
/// afterwards the thread pool is running and this raises ``RuntimeError``.
#[pyfunction]
fn set_threads(threads: usize) -> PyResult<()> {
    if !(1..=1024).contains(&threads) {
        return Err(errors::bad_argument("threads", format!("must be between 1 and 1024, got {threads}")));
    }
    rayon::ThreadPoolBuilder::new().num_threads(threads).build_global().map_err(|e| {
        pyo3::exceptions::PyRuntimeError::new_err(format!(
            "the thread pool is already running ({e}): call drape.set_threads before the first step"
        ))
    })
}

/// The extension module `drape._drape`; `drape/__init__.py` re-exports it.
#[pymodule]
fn _drape(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add_class::<scene::PyScene>()?;
    m.add_class::<simulation::PySimulation>()?;
    m.add_function(wrap_pyfunction!(run::run, m)?)?;
    m.add_function(wrap_pyfunction!(set_threads, m)?)?;
    m.add("SceneError", py.get_type::<errors::SceneError>())?;
    m.add("UnstableError", py.get_type::<errors::UnstableError>())?;
    m.add("INTEGRATORS", drape_sim::IntegratorKind::ALL.map(|k| k.name()).to_vec())?;
    m.add("FORMATS", drape_run::Format::ALL.map(|f| f.name()).to_vec())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
