//! Smooth vertex normals: zero them, add each triangle's normal to its three particles,
//! normalise (the brief's dynamic smooth shading).
//!
//! The triangle normal added is the unnormalised cross product, so larger triangles weigh
//! more (area weighting). Implemented as a per-particle gather over the triangle incidence,
//! which is the same sum without scattered writes.

use glam::Vec3;

use crate::model::Model;
use crate::parallel;

/// Recomputes `normals` from `positions`. Particles without triangles (ropes) keep +y.
pub fn update(model: &Model, positions: &[Vec3], normals: &mut [Vec3]) {
    let incidence = model.triangle_incidence();
    let triangles = &model.triangles;
    parallel::for_each_mut(normals, |i, normal| {
        let sum: Vec3 = incidence
            .of(i)
            .iter()
            .map(|e| {
                let [a, b, c] = triangles[e.element as usize].map(|k| positions[k as usize]);
                (b - a).cross(c - a)
            })
            .sum();
        *normal = sum.try_normalize().unwrap_or(Vec3::Y);
    });
}

/// Unit normal of a triangle (zero if degenerate).
pub fn triangle_normal(a: Vec3, b: Vec3, c: Vec3) -> Vec3 {
    (b - a).cross(c - a).normalize_or_zero()
}
