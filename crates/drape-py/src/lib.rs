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

/// The extension module `drape._drape`; `drape/__init__.py` re-exports it.
#[pymodule]
fn _drape(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add_class::<scene::PyScene>()?;
    m.add_class::<simulation::PySimulation>()?;
    m.add_function(wrap_pyfunction!(run::run, m)?)?;
    m.add("SceneError", py.get_type::<errors::SceneError>())?;
    m.add("UnstableError", py.get_type::<errors::UnstableError>())?;
    m.add("INTEGRATORS", drape_sim::IntegratorKind::ALL.map(|k| k.name()).to_vec())?;
    m.add("FORMATS", drape_run::Format::ALL.map(|f| f.name()).to_vec())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
