//! Force computation: each element's force into a buffer, then a per-particle gather.
//!
//! The first stage of every integrator's loop (compute forces, integrate, collide, apply
//! constraints): gravity, viscous air damping, spring-dampers, aerodynamic drag and the grab
//! spring.

pub mod drag;
pub mod grid;
pub(crate) mod grid_drag;
pub mod spring;

use glam::Vec3;

use crate::control::{Control, Grab};
use crate::environment::Environment;
use crate::model::Model;
use crate::parallel;
use spring::spring_force_scale;

/// Which force families to include.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ForceSet {
    /// Spring-dampers.
    pub springs: bool,
    /// The grab spring.
    pub grab: bool,
}

impl ForceSet {
    /// Everything.
    pub const ALL: ForceSet = ForceSet { springs: true, grab: true };
    /// Only forces from outside the cloth (gravity, air, drag) — for constraint-based solvers.
    pub const EXTERNAL: ForceSet = ForceSet { springs: false, grab: false };
}

/// Reusable per-element buffers; sized on first use, never reallocated afterwards.
#[derive(Clone, Debug, Default)]
pub struct ForceBuffers {
    /// Force on the first particle of each spring.
    pub spring: Vec<Vec3>,
    /// A third of each triangle's drag.
    pub triangle: Vec<Vec3>,
    /// Total force on each particle (zero for fixed particles).
    pub total: Vec<Vec3>,
    /// The vectorised spring pass, when the model is a regular grid.
    grid: Option<grid::GridForces>,
    /// The layout `grid` was detected for ([`Model::layout`]).
    layout: Option<crate::model::Layout>,
}

impl ForceBuffers {
    fn fit(&mut self, model: &Model, springs: bool) {
        let layout = model.layout();
        // Only passes that compute spring forces need the grid layout.
        if springs && self.layout != Some(layout) {
            self.grid = grid::GridForces::detect(model);
            self.layout = Some(layout);
        }
        self.spring.resize(model.springs.len(), Vec3::ZERO);
        self.triangle.resize(model.triangles.len(), Vec3::ZERO);
        self.total.resize(model.particle_count(), Vec3::ZERO);
    }
}

/// Computes the total force on every free particle into `buffers.total`.
pub fn accumulate(model: &Model, x: &[Vec3], v: &[Vec3], control: &Control, set: ForceSet, buffers: &mut ForceBuffers) {
    buffers.fit(model, set.springs);
    let grid = match (&mut buffers.grid, set.springs) {
        (Some(grid), true) => {
            grid.compute(model, x, v);
            Some(&*grid)
        }
        (None, true) => {
            spring_forces(model, x, v, &mut buffers.spring);
            None
        }
        (_, false) => None,
    };
    let drag_on = drag_on(model);
    if drag_on {
        drag_forces(model, x, v, control.wind_velocity, &mut buffers.triangle);
    }
    let grab = if set.grab { control.grab } else { None };
    let env = &model.environment;
    let (springs, triangles) = (&buffers.spring, &buffers.triangle);
    parallel::for_each_mut(&mut buffers.total, |i, f| {
        if model.fixed[i] {
            *f = Vec3::ZERO;
            return;
        }
        let springs = match (set.springs, grid) {
            (false, _) => Vec3::ZERO,
            (true, Some(grid)) => grid.on(i),
            (true, None) => gather_springs(model, springs, i),
        };
        let elements = element_forces(model, i, springs, drag_on.then_some(&triangles[..]), grab.as_ref(), x[i], v[i]);
        *f = body_force(env, model.mass[i], v[i]) + elements;
    });
}

/// Gravity and the air's damping on a particle of mass `m` moving at `v`: m g − c m v.
#[inline(always)]
pub fn body_force(env: &Environment, m: f32, v: Vec3) -> Vec3 {
    Vec3::from_array(std::array::from_fn(|axis| body_force_along(env.gravity[axis], env.air.damping, m, v[axis])))
}

/// One component of [`body_force`] (for loops over one axis at a time): m g − c m v.
#[inline(always)]
pub fn body_force_along(g: f32, damping: f32, m: f32, v: f32) -> f32 {
    g * m - damping * m * v
}

/// The forces the cloth's elements put on particle `i` at `x`, moving at `v`: `springs` (the
/// spring forces' sum, however computed), its share of each of its triangles' drag (`drag`,
/// per triangle, when the air drags) and the grab's spring. Every integrator sums them in
/// this order, so the fast paths and the reference steps ([`crate::reference`]) agree.
#[inline(always)]
pub fn element_forces(model: &Model, i: usize, springs: Vec3, drag: Option<&[Vec3]>, grab: Option<&Grab>, x: Vec3, v: Vec3) -> Vec3 {
    let mut sum = springs;
    if let Some(drag) = drag {
        sum += gather_triangles(model, drag, i);
    }
    if let Some(g) = grab.filter(|g| g.particle as usize == i) {
        sum += grab_force(g, x, v);
    }
    sum
}

/// Σ over the springs at particle `i` of their force on it, from per-spring forces on end `a`.
#[inline]
pub fn gather_springs(model: &Model, spring_force_on_a: &[Vec3], i: usize) -> Vec3 {
    model
        .spring_incidence()
        .of(i)
        .iter()
        .map(|e| {
            let f = spring_force_on_a[e.element as usize];
            if e.slot == 0 { f } else { -f }
        })
        .sum()
}

/// Σ over the triangles at particle `i` of their per-particle share of drag.
#[inline]
pub fn gather_triangles(model: &Model, share: &[Vec3], i: usize) -> Vec3 {
    model.triangle_incidence().of(i).iter().map(|e| share[e.element as usize]).sum()
}

/// Force of every spring on its first particle.
pub fn spring_forces(model: &Model, x: &[Vec3], v: &[Vec3], out: &mut [Vec3]) {
    parallel::for_each_mut(out, |s, f| *f = spring_force(model, s, |i| x[i], |i| v[i]));
}

/// Force of spring `s` on its first particle, with positions and velocities read through
/// `x` and `v` (arrays of vectors, or struct-of-arrays).
#[inline]
pub fn spring_force(model: &Model, s: usize, x: impl Fn(usize) -> Vec3, v: impl Fn(usize) -> Vec3) -> Vec3 {
    let sp = model.springs[s];
    let (a, b) = (sp.a as usize, sp.b as usize);
    let m = model.materials.get(sp.kind);
    let d = x(b) - x(a);
    d * spring_force_scale(d.to_array(), (v(b) - v(a)).to_array(), sp.rest, m.stiffness, m.damping)
}

/// A third of each triangle's aerodynamic drag.
fn drag_forces(model: &Model, x: &[Vec3], v: &[Vec3], wind: Vec3, out: &mut [Vec3]) {
    parallel::for_each_mut(out, |t, f| *f = drag_share(model, t, wind, |i| x[i], |i| v[i]));
}

/// A third of triangle `t`'s aerodynamic drag (each of its particles' share), with positions
/// and velocities read through `x` and `v`.
#[inline]
pub fn drag_share(model: &Model, t: usize, wind: Vec3, x: impl Fn(usize) -> Vec3, v: impl Fn(usize) -> Vec3) -> Vec3 {
    let [a, b, c] = model.triangles[t].map(|i| i as usize);
    drag::triangle_drag([x(a), x(b), x(c)], [v(a), v(b), v(c)], wind, model.environment.air) / 3.0
}

/// Triangle `t`'s drag terms ([`drag::triangle_drag_terms`]), with positions and velocities
/// read through `x` and `v`.
#[inline]
pub fn drag_terms(model: &Model, t: usize, wind: Vec3, x: impl Fn(usize) -> Vec3, v: impl Fn(usize) -> Vec3) -> Option<drag::TriangleDrag> {
    let [a, b, c] = model.triangles[t].map(|i| i as usize);
    drag::triangle_drag_terms([x(a), x(b), x(c)], [v(a), v(b), v(c)], wind, model.environment.air)
}

/// The fastest rate at which drag damps a free particle's velocity, 1/s: the largest
/// (Σ c_t / 3) / m over the particles, c_t each of its triangles' normal drag damping
/// ([`drag::triangle_drag_damping`]). A method that applies drag explicitly overshoots
/// (reverses the flow through the cloth) with a step above 1 / rate and diverges above 2 / rate.
/// `damping` is scratch space.
pub fn drag_rate(model: &Model, positions: &[Vec3], velocities: &[Vec3], wind: Vec3, damping: &mut Vec<f32>) -> f32 {
    if !drag_on(model) {
        return 0.0;
    }
    damping.clear();
    damping.resize(model.particle_count(), 0.0);
    for t in &model.triangles {
        let corners = t.map(|i| i as usize);
        let air = model.environment.air;
        if let Some((_, c)) = drag::triangle_drag_damping(corners.map(|i| positions[i]), corners.map(|i| velocities[i]), wind, air) {
            for i in corners {
                damping[i] += c / 3.0;
            }
        }
    }
    damping.iter().zip(&model.inv_mass).zip(&model.fixed).filter(|(_, fixed)| !**fixed).map(|((c, w), _)| c * w).fold(0.0, f32::max)
}

/// True when the air's aerodynamic drag is on.
pub fn drag_on(model: &Model) -> bool {
    model.environment.air.density > 0.0 && model.environment.air.drag > 0.0
}

/// Grab spring-damper: f = k (target - x) - c v.
#[inline]
pub fn grab_force(grab: &Grab, x: Vec3, v: Vec3) -> Vec3 {
    grab.stiffness * (grab.target - x) - grab.damping * v
}
