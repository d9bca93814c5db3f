//! The state: what a step changes (struct of arrays).

use glam::Vec3;

/// Positions, velocities and smooth normals of every particle.
#[derive(Clone, Debug, PartialEq)]
pub struct State {
    /// Positions, m.
    pub positions: Vec<Vec3>,
    /// Velocities, m/s.
    pub velocities: Vec<Vec3>,
    /// Smooth vertex normals (area-weighted mean of adjacent triangle normals), for rendering
    /// and picking; updated after every step.
    pub normals: Vec<Vec3>,
}

impl State {
    /// A state at `positions`, every particle moving with `velocity`.
    pub fn new(positions: Vec<Vec3>, velocity: Vec3) -> Self {
        let n = positions.len();
        State { positions, velocities: vec![velocity; n], normals: vec![Vec3::Y; n] }
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// True when there are no particles.
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// Copies `other` into `self` without reallocating when sizes match.
    pub fn copy_from(&mut self, other: &State) {
        self.positions.clone_from(&other.positions);
        self.velocities.clone_from(&other.velocities);
        self.normals.clone_from(&other.normals);
    }
}
