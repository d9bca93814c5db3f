//! Cloth set-up: grids, ropes and arbitrary triangle meshes, and the choice of fixed particles.

pub(crate) mod grid;
pub mod lumping;
mod mesh;
mod pin;
mod rope;

pub use grid::{GridSpec, Plane};
pub use mesh::MeshSpec;
pub use pin::PinSpec;
pub use rope::RopeSpec;

use glam::Vec3;

use crate::model::Model;

/// A freshly built cloth: its model and the initial particle positions.
#[derive(Clone, Debug)]
pub struct Blueprint {
    /// Masses, springs, triangles (every particle free).
    pub model: Model,
    /// Initial positions.
    pub positions: Vec<Vec3>,
}

/// Why a cloth could not be built.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum BuildError {
    /// A count is outside what the builder accepts.
    #[error("{what} must be between {min} and {max}, got {got}")]
    CountOutOfRange {
        /// Which count.
        what: &'static str,
        /// Smallest allowed.
        min: usize,
        /// Largest allowed.
        max: usize,
        /// What was given.
        got: usize,
    },
    /// A length, mass or size that must be positive and finite is not.
    #[error("{what} must be positive and finite, got {got}")]
    NotPositive {
        /// Which quantity.
        what: &'static str,
        /// What was given.
        got: f32,
    },
    /// A rope shorter than the distance between its ends.
    #[error("rope length {length} is shorter than the distance {span} between its ends")]
    RopeTooShort {
        /// Requested length.
        length: f32,
        /// Distance between start and end.
        span: f32,
    },
    /// A particle index past the end.
    #[error("{what} index {index} is out of range (the cloth has {count} particles)")]
    IndexOutOfRange {
        /// Where the index came from.
        what: &'static str,
        /// The index.
        index: usize,
        /// Number of particles.
        count: usize,
    },
    /// A triangle that uses one vertex twice or has zero area.
    #[error("triangle {0} is degenerate (repeated vertex or zero area)")]
    DegenerateTriangle(usize),
    /// A coordinate that is NaN or infinite.
    #[error("{0} contains a non-finite coordinate")]
    NonFinite(&'static str),
}

/// Largest particle count any builder accepts (a 2048 × 2048 grid).
pub const MAX_PARTICLES: usize = 2048 * 2048;

pub(crate) fn positive(what: &'static str, got: f32) -> Result<f32, BuildError> {
    if got > 0.0 && got.is_finite() { Ok(got) } else { Err(BuildError::NotPositive { what, got }) }
}

pub(crate) fn finite(what: &'static str, v: Vec3) -> Result<Vec3, BuildError> {
    if v.is_finite() { Ok(v) } else { Err(BuildError::NonFinite(what)) }
}

pub(crate) fn count(what: &'static str, got: usize, min: usize, max: usize) -> Result<usize, BuildError> {
    if (min..=max).contains(&got) { Ok(got) } else { Err(BuildError::CountOutOfRange { what, min, max, got }) }
}
