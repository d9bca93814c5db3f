//! `drape.Scene`: a validated scene, loaded from a file or TOML text, edited key by key.

use std::path::PathBuf;

use drape_scene::{Scene, SceneFile};
use pyo3::prelude::*;
use pyo3::types::PyTuple;

use crate::convert;
use crate::errors::scene_error;
use crate::simulation::PySimulation;

/// A cloth scene: the same TOML contract as `drape run` (see the README's scene reference).
///
/// Keys are dotted paths (``"cloth.resolution"``, ``"springs.bending.stiffness"``,
/// ``"collider[0].radius"``). Every change is validated as a scene file would be and fails
/// with :class:`drape.SceneError` naming the key and the allowed range.
#[pyclass(name = "Scene", module = "drape", from_py_object)]
#[derive(Clone)]
pub struct PyScene {
    pub file: SceneFile,
}

#[pymethods]
impl PyScene {
    /// Reads and validates the scene file at ``path``; mesh paths in it resolve against its folder.
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        let file = py.detach(|| SceneFile::load(&path)).map_err(|e| scene_error(py, &e))?;
        Ok(PyScene { file })
    }

    /// Parses and validates TOML ``text``; ``origin`` names it in messages and ``base_dir`` is
    /// where relative mesh paths start.
    #[staticmethod]
    #[pyo3(signature = (text, origin = "<string>".to_string(), base_dir = PathBuf::from(".")))]
    fn from_toml(py: Python<'_>, text: &str, origin: String, base_dir: PathBuf) -> PyResult<Self> {
        let scene = Scene::parse(text, &origin).map_err(|e| scene_error(py, &e))?;
        Ok(PyScene { file: SceneFile { scene, origin, base_dir } })
    }

    /// The built-in default scene (what ``cargo run --release`` opens).
    #[staticmethod]
    fn default() -> Self {
        PyScene { file: SceneFile::built_in() }
    }

    /// The standard benchmark scene (``scenes/bench-hang.toml``).
    #[staticmethod]
    fn bench() -> Self {
        PyScene { file: SceneFile::bench() }
    }

    /// Sets the dotted ``key`` to ``value`` (bool, number, string, list, dict or NumPy value).
    /// Raises :class:`drape.SceneError` when the scene would be invalid; the scene is then unchanged.
    fn set(&mut self, py: Python<'_>, key: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
        let value = convert::to_toml(key, value)?;
        self.file.scene = self.file.scene.with_key(key, value, &self.file.origin).map_err(|e| scene_error(py, &e))?;
        Ok(())
    }

    /// The value at dotted ``key``; ``None`` for an optional key left unset (or one that does
    /// not apply to this cloth's shape).
    fn get<'py>(&self, py: Python<'py>, key: &str) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.file.scene.get(key).map(|v| convert::to_python(py, &v)).transpose()
    }

    fn __getitem__<'py>(&self, py: Python<'py>, key: &str) -> PyResult<Bound<'py, PyAny>> {
        self.get(py, key)?.ok_or_else(|| pyo3::exceptions::PyKeyError::new_err(key.to_string()))
    }

    fn __setitem__(&mut self, py: Python<'_>, key: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
        self.set(py, key, value)
    }

    /// The scene as TOML (every key that applies to the cloth's shape).
    fn to_toml(&self) -> String {
        self.file.scene.to_toml()
    }

    /// Writes the scene as TOML to ``path`` (whole or not at all).
    fn save(&self, path: PathBuf) -> PyResult<()> {
        let text = self.file.scene.to_toml();
        drape_run::export::atomic::write(&path, |w| w.write_all(text.as_bytes()))
            .map_err(|e| pyo3::exceptions::PyOSError::new_err(format!("{e:#}")))
    }

    /// The scene's name.
    #[getter]
    fn name(&self) -> String {
        self.file.scene.name.clone()
    }

    /// Where the scene came from: its path, or ``<built-in>``, ``<string>``.
    #[getter]
    fn origin(&self) -> String {
        self.file.origin.clone()
    }

    /// The scene's time step ``solver.dt``, s.
    #[getter]
    fn dt(&self) -> f32 {
        self.file.scene.solver.dt
    }

    /// A new simulation of this scene (the mesh file is loaded now for mesh cloths).
    fn simulation(&self, py: Python<'_>) -> PyResult<PySimulation> {
        PySimulation::build(py, &self.file)
    }

    /// An independent copy.
    fn copy(&self) -> Self {
        self.clone()
    }

    fn __copy__(&self) -> Self {
        self.clone()
    }

    fn __deepcopy__(&self, _memo: &Bound<'_, PyAny>) -> Self {
        self.clone()
    }

    fn __eq__(&self, other: &Self) -> bool {
        self.file.scene == other.file.scene
    }

    /// Pickling (Ray ships scenes to its workers this way): rebuilt from its TOML.
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyTuple>> {
        let py = slf.py();
        let this = slf.borrow();
        let from_toml = slf.get_type().getattr("from_toml")?;
        let args = (this.file.scene.to_toml(), this.file.origin.clone(), this.file.base_dir.clone());
        PyTuple::new(py, [from_toml, args.into_pyobject(py)?.into_any()])
    }

    fn __repr__(&self) -> String {
        let c = &self.file.scene.cloth;
        format!(
            "Scene(name={:?}, origin={:?}, shape={:?}, resolution={:?}, integrator={:?})",
            self.file.scene.name,
            self.file.origin,
            c.shape.name(),
            c.resolution,
            self.file.scene.solver.integrator.name()
        )
    }
}

/// A scene from a :class:`Scene` or a path to a scene file.
pub fn scene_argument(py: Python<'_>, scene: &Bound<'_, PyAny>) -> PyResult<SceneFile> {
    if let Ok(s) = scene.cast::<PyScene>() {
        return Ok(s.borrow().file.clone());
    }
    let path: PathBuf = scene
        .extract()
        .map_err(|_| pyo3::exceptions::PyTypeError::new_err("`scene`: expected a drape.Scene or the path of a scene file"))?;
    PyScene::load(py, path).map(|s| s.file)
}
