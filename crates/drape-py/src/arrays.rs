//! Simulation data as NumPy arrays. Every array handed out is a fresh copy (a single memcpy
//! for positions): it stays valid and unchanged while the simulation steps on.

use drape_sim::glam::{Vec2, Vec3};
use numpy::{PyArray1, PyArray2, PyArray3, PyArrayMethods};
use pyo3::prelude::*;

/// An (n, 3) float32 array.
pub fn vec3s<'py>(py: Python<'py>, v: &[Vec3]) -> PyResult<Bound<'py, PyArray2<f32>>> {
    PyArray1::from_slice(py, bytemuck::cast_slice::<Vec3, f32>(v)).reshape([v.len(), 3])
}

/// An (n, 2) float32 array.
pub fn vec2s<'py>(py: Python<'py>, v: &[Vec2]) -> PyResult<Bound<'py, PyArray2<f32>>> {
    PyArray1::from_slice(py, bytemuck::cast_slice::<Vec2, f32>(v)).reshape([v.len(), 2])
}

/// An (n, k) array of rows.
pub fn rows<'py, T: numpy::Element + Copy, const K: usize>(py: Python<'py>, v: &[[T; K]]) -> PyResult<Bound<'py, PyArray2<T>>> {
    let flat: Vec<T> = v.iter().flatten().copied().collect();
    PyArray1::from_vec(py, flat).reshape([v.len(), K])
}

/// A (frames, n, 3) float32 array from frames recorded one after another.
pub fn frames<'py>(py: Python<'py>, flat: Vec<f32>, particles: usize) -> PyResult<Bound<'py, PyArray3<f32>>> {
    let count = flat.len() / (3 * particles.max(1));
    PyArray1::from_vec(py, flat).reshape([count, particles, 3])
}
