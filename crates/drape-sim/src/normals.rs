//! Smooth vertex normals: zero them, add each triangle's normal to its three particles,
//! normalise (the brief's dynamic smooth shading).
//!
//! The triangle normal added is the unnormalised cross product, so larger triangles weigh
//! more (area weighting). Each triangle's cross product is computed once into a buffer, then
//! every particle gathers those of its triangles over the triangle incidence: the same sum
//! without scattered writes, and a third of the cross products of a gather that recomputes
//! each triangle for each of its corners.

use glam::Vec3;

use crate::model::Model;
use crate::parallel;

/// Recomputes `normals` from `positions`; `faces` is scratch space for the triangles' cross
/// products (sized here, reused without allocating). Particles without triangles (ropes)
/// keep +y.
pub fn update(model: &Model, positions: &[Vec3], normals: &mut [Vec3], faces: &mut Vec<Vec3>) {
    let triangles = &model.triangles;
    faces.resize(triangles.len(), Vec3::ZERO);
    parallel::for_each_mut(faces, |t, face| {
        let [a, b, c] = triangles[t].map(|k| positions[k as usize]);
        *face = (b - a).cross(c - a);
    });
    let incidence = model.triangle_incidence();
    let faces = &faces[..];
    parallel::for_each_mut(normals, |i, normal| {
        let sum: Vec3 = incidence.of(i).iter().map(|e| faces[e.element as usize]).sum();
        *normal = sum.try_normalize().unwrap_or(Vec3::Y);
    });
}

/// Unit normal of a triangle (zero if degenerate).
pub fn triangle_normal(a: Vec3, b: Vec3, c: Vec3) -> Vec3 {
    (b - a).cross(c - a).normalize_or_zero()
}
