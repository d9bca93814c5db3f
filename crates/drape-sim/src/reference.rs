//! Plain reference steps: the loop every integrator follows — compute forces, integrate,
//! collide, apply constraints — written once per method over the generic model, with arrays
//! of vectors and one loop per stage: no struct-of-arrays, no grid passes, no scheduler, no
//! SIMD. This is the place to read what a step does; the fast paths in
//! [`crate::integrators`] are tested against these steps (`tests/reference.rs`): bit for bit
//! where they do the same arithmetic in the same order (a cloth given as a mesh), within a
//! derived tolerance where they sum the spring forces in another order (a grid's vectorised
//! passes).
//!
//! The implicit methods (backward Euler, BDF2) are not here: their step is a Newton solve
//! whose reference is its own convergence test (`tests/fidelity.rs` compares them with the
//! converged explicit solution instead).

use glam::Vec3;

use crate::contact;
use crate::control::Control;
use crate::forces::{self, ForceBuffers, ForceSet};
use crate::integrators::{constraint_delta, grab_delta, resting_speed};
use crate::model::Model;
use crate::state::State;

/// `substeps` substeps of forward (`symplectic = false`) or symplectic Euler over `dt`:
/// a = f(x, v) / m, then forward: x += h v, v += h a; symplectic: v += h a, x += h v; then
/// contacts. Fixed particles move with their velocity and are not accelerated.
pub fn explicit_step(model: &Model, state: &mut State, control: &Control, symplectic: bool, dt: f32, substeps: u32) {
    let h = dt / substeps.max(1) as f32;
    let State { positions: x, velocities: v, .. } = state;
    let mut springs = vec![Vec3::ZERO; model.springs.len()];
    let mut drag = vec![Vec3::ZERO; model.triangles.len()];
    for _ in 0..substeps.max(1) {
        // 1. Forces: each spring's on its first particle, each triangle's drag share.
        for (s, f) in springs.iter_mut().enumerate() {
            *f = forces::spring_force(model, s, |i| x[i], |i| v[i]);
        }
        let drag_on = forces::drag_on(model);
        if drag_on {
            for (t, f) in drag.iter_mut().enumerate() {
                *f = forces::drag_share(model, t, control.wind_velocity, |i| x[i], |i| v[i]);
            }
        }
        // 2. Integrate, gathering each particle's forces.
        for i in 0..model.particle_count() {
            let dv = if model.fixed[i] {
                Vec3::ZERO
            } else {
                let elements = forces::element_forces(
                    model,
                    i,
                    forces::gather_springs(model, &springs, i),
                    drag_on.then_some(&drag[..]),
                    control.grab.as_ref(),
                    x[i],
                    v[i],
                );
                (forces::body_force(&model.environment, model.mass[i], v[i]) + elements) * (model.inv_mass[i] * h)
            };
            if symplectic {
                v[i] += dv;
                x[i] += v[i] * h;
            } else {
                (x[i], v[i]) = (x[i] + v[i] * h, v[i] + dv);
            }
        }
        // 3. Collide.
        contact::resolve(&model.environment, &model.fixed, x, v, resting_speed(model, h));
    }
}

/// `substeps` XPBD substeps over `dt` with `iterations` Gauss–Seidel sweeps each (Macklin et
/// al. 2016, 2019), without tethers: predict x* = x + h v + h² a_ext; project every spring
/// (in the model's order, which is colour by colour) and the grab, `iterations` times; then
/// v += (x − x*) / h and contacts.
pub fn xpbd_step(model: &Model, state: &mut State, control: &Control, dt: f32, substeps: u32, iterations: u32) {
    let h = dt / substeps.max(1) as f32;
    let n = model.particle_count();
    let (mut previous, mut predicted) = (vec![Vec3::ZERO; n], vec![Vec3::ZERO; n]);
    let mut lambda = vec![0.0f32; model.springs.len()];
    let mut buffers = ForceBuffers::default();
    let env = &model.environment;
    for _ in 0..substeps.max(1) {
        // 1. Forces from outside the cloth (springs and grab are constraints here).
        let drag_on = forces::drag_on(model);
        if drag_on {
            forces::accumulate(model, &state.positions, &state.velocities, control, ForceSet::EXTERNAL, &mut buffers);
        }
        // 2. Integrate: the inertial prediction.
        let State { positions: x, velocities: v, .. } = &mut *state;
        for i in 0..n {
            if !model.fixed[i] {
                let dv = if drag_on { buffers.total[i] * (model.inv_mass[i] * h) } else { (env.gravity - env.air.damping * v[i]) * h };
                v[i] += dv;
            }
            (previous[i], x[i]) = (x[i], x[i] + v[i] * h);
            predicted[i] = x[i];
        }
        // 3. Constraints.
        let mut grab_lambda = Vec3::ZERO;
        for iteration in 0..iterations.max(1) {
            for (s, spring) in model.springs.iter().enumerate() {
                let (a, b) = (spring.a as usize, spring.b as usize);
                let (wa, wb) = (model.inv_mass[a], model.inv_mass[b]);
                let m = model.materials.get(spring.kind);
                let d = x[b] - x[a];
                let motion = (x[b] - previous[b]) - (x[a] - previous[a]);
                let start = if iteration == 0 { 0.0 } else { lambda[s] };
                let (k, c) = (m.stiffness * h * h, m.damping * h);
                let (delta, scale) = constraint_delta(d.to_array(), motion.to_array(), spring.rest, k, c, wa + wb, start);
                lambda[s] = start + delta;
                (x[a], x[b]) = (x[a] - d * scale * wa, x[b] + d * scale * wb);
            }
            if let Some(grab) = control.grab.filter(|g| model.inv_mass.get(g.particle as usize).is_some_and(|&w| w > 0.0)) {
                let i = grab.particle as usize;
                let w = model.inv_mass[i];
                let delta = grab_delta(&grab, x[i], previous[i], grab_lambda, w, h);
                grab_lambda += delta;
                x[i] += delta * w;
            }
        }
        // 4. Velocities from the constraints' corrections; collide.
        for i in 0..n {
            if !model.fixed[i] {
                v[i] += (x[i] - predicted[i]) / h;
            }
        }
        contact::resolve(env, &model.fixed, x, v, resting_speed(model, h));
    }
}
