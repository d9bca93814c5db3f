//! Energies, stretch and other read-outs of a state.

use glam::Vec3;
use serde::Serialize;

use crate::forces::spring::SpringFrame;
use crate::model::Model;
use crate::spring::SpringKind;

/// A summary of one state.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Diagnostics {
    /// ½ Σ m v², J.
    pub kinetic_energy: f64,
    /// −Σ m g·x (zero at the origin), J.
    pub gravitational_energy: f64,
    /// ½ Σ ks (l − L0)² over every spring, J.
    pub elastic_energy: f64,
    /// Largest l / L0 − 1 over structural springs.
    pub max_stretch: f32,
    /// Mass-weighted mean position, m.
    pub center_of_mass: Vec3,
    /// Lowest particle height, m.
    pub min_height: f32,
    /// Σ m v, kg m/s.
    pub momentum: Vec3,
}

impl Diagnostics {
    /// Kinetic + gravitational + elastic energy, J.
    pub fn total_energy(&self) -> f64 {
        self.kinetic_energy + self.gravitational_energy + self.elastic_energy
    }
}

/// Computes the diagnostics of a state (one pass over particles, one over springs).
pub fn diagnose(model: &Model, x: &[Vec3], v: &[Vec3]) -> Diagnostics {
    let g = model.environment.gravity;
    let mut d = Diagnostics { min_height: f32::INFINITY, ..Diagnostics::default() };
    let mut momentum = glam::DVec3::ZERO;
    for i in 0..x.len() {
        let m = model.mass[i] as f64;
        d.kinetic_energy += 0.5 * m * v[i].length_squared() as f64;
        d.gravitational_energy -= m * g.dot(x[i]) as f64;
        momentum += v[i].as_dvec3() * m;
        d.min_height = d.min_height.min(x[i].y);
    }
    d.center_of_mass = center_of_mass(model, x);
    d.momentum = momentum.as_vec3();
    let mut max_stretch = f32::NEG_INFINITY;
    for s in &model.springs {
        let frame = SpringFrame::new(x[s.a as usize], x[s.b as usize]);
        let extension = frame.length - s.rest;
        d.elastic_energy += 0.5 * model.materials.get(s.kind).stiffness as f64 * (extension as f64).powi(2);
        if s.kind == SpringKind::Structural && s.rest > 0.0 {
            max_stretch = max_stretch.max(frame.length / s.rest - 1.0);
        }
    }
    d.max_stretch = if max_stretch.is_finite() { max_stretch } else { 0.0 };
    d
}

/// Mass-weighted mean of `x`.
pub fn center_of_mass(model: &Model, x: &[Vec3]) -> Vec3 {
    let mut weighted = glam::DVec3::ZERO;
    let mut total = 0.0f64;
    for (p, &m) in x.iter().zip(&model.mass) {
        weighted += p.as_dvec3() * m as f64;
        total += m as f64;
    }
    (weighted / total.max(f64::MIN_POSITIVE)).as_vec3()
}
