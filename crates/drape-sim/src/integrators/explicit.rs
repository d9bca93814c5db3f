//! The loop the explicit integrators share: forces, integrate, collide.

use glam::Vec3;

use crate::contact;
use crate::control::Control;
use crate::forces::{self, ForceBuffers, ForceSet};
use crate::model::Model;
use crate::parallel;
use crate::state::State;

/// How velocities and positions are updated from accelerations.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Scheme {
    /// x ← x + h v, v ← v + h a (both from the start of the substep).
    Forward,
    /// v ← v + h a, x ← x + h v (the new velocity): symplectic.
    Symplectic,
}

/// One explicit substep of length `h`: the brief's loop in three lines.
pub(crate) fn substep(model: &Model, state: &mut State, control: &Control, buffers: &mut ForceBuffers, scheme: Scheme, h: f32) {
    forces::accumulate(model, &state.positions, &state.velocities, control, ForceSet::ALL, buffers);
    integrate(model, state, &buffers.total, scheme, h);
    contact::resolve(&model.environment, &model.fixed, &mut state.positions, &mut state.velocities, super::resting_speed(model, h));
}

/// Integrates motion; fixed particles keep their velocity and only drift with it.
fn integrate(model: &Model, state: &mut State, force: &[Vec3], scheme: Scheme, h: f32) {
    let inv_mass = &model.inv_mass;
    parallel::for_each_mut2(&mut state.positions, &mut state.velocities, |i, x, v| {
        let dv = force[i] * (inv_mass[i] * h);
        match scheme {
            Scheme::Forward => {
                *x += *v * h;
                *v += dv;
            }
            Scheme::Symplectic => {
                *v += dv;
                *x += *v * h;
            }
        }
    });
}

/// Runs `substeps` equal substeps of `dt / substeps`.
pub(crate) fn run(model: &Model, state: &mut State, control: &Control, buffers: &mut ForceBuffers, scheme: Scheme, dt: f32, substeps: u32) {
    let substeps = substeps.max(1);
    let h = dt / substeps as f32;
    for _ in 0..substeps {
        substep(model, state, control, buffers, scheme, h);
    }
}
