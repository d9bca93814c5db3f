//! What a run keeps of each frame, for Python: positions, and optionally the diagnostics.

use drape_sim::Simulation;
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays;

/// Frames as they come, flattened.
#[derive(Default)]
pub struct Recording {
    particles: usize,
    with_diagnostics: bool,
    positions: Vec<f32>,
    time: Vec<f64>,
    kinetic_energy: Vec<f64>,
    gravitational_energy: Vec<f64>,
    elastic_energy: Vec<f64>,
    total_energy: Vec<f64>,
    max_stretch: Vec<f32>,
    min_height: Vec<f32>,
    center_of_mass: Vec<[f32; 3]>,
}

impl Recording {
    /// An empty recording of a cloth of `particles` particles.
    pub fn new(particles: usize, with_diagnostics: bool) -> Self {
        Recording { particles, with_diagnostics, ..Recording::default() }
    }

    /// Keeps the current frame of `sim`.
    pub fn frame(&mut self, sim: &Simulation) {
        self.positions.extend_from_slice(bytemuck::cast_slice(&sim.state.positions));
        self.time.push(sim.time());
        if self.with_diagnostics {
            let d = sim.diagnostics();
            self.kinetic_energy.push(d.kinetic_energy);
            self.gravitational_energy.push(d.gravitational_energy);
            self.elastic_energy.push(d.elastic_energy);
            self.total_energy.push(d.total_energy());
            self.max_stretch.push(d.max_stretch);
            self.min_height.push(d.min_height);
            self.center_of_mass.push(d.center_of_mass.to_array());
        }
    }

    /// The positions as a (frames, n, 3) float32 array.
    pub fn positions<'py>(self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        Ok(arrays::frames(py, self.positions, self.particles)?.into_any())
    }

    /// Everything as a dict of arrays: `world_pos` (frames, n, 3), `time` (frames,), and per
    /// frame `kinetic_energy`, `gravitational_energy`, `elastic_energy`, `total_energy`,
    /// `max_stretch`, `min_height` (frames,) and `center_of_mass` (frames, 3).
    pub fn into_dict<'py>(self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("time", PyArray1::from_slice(py, &self.time))?;
        d.set_item("kinetic_energy", PyArray1::from_slice(py, &self.kinetic_energy))?;
        d.set_item("gravitational_energy", PyArray1::from_slice(py, &self.gravitational_energy))?;
        d.set_item("elastic_energy", PyArray1::from_slice(py, &self.elastic_energy))?;
        d.set_item("total_energy", PyArray1::from_slice(py, &self.total_energy))?;
        d.set_item("max_stretch", PyArray1::from_slice(py, &self.max_stretch))?;
        d.set_item("min_height", PyArray1::from_slice(py, &self.min_height))?;
        d.set_item("center_of_mass", arrays::rows(py, &self.center_of_mass)?)?;
        d.set_item("world_pos", arrays::frames(py, self.positions, self.particles)?)?;
        Ok(d)
    }
}
