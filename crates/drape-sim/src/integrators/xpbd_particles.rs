//! XPBD's particles during a step, as struct-of-arrays, and the per-particle passes of a
//! substep.
//!
//! A step copies positions and velocities in once and out once; in between, every substep is
//! one prediction pass, the constraint sweeps, and one pass that ends the substep (tethers,
//! velocity update, contacts) fused with the next substep's prediction. Every pass is a loop
//! over runs of [`RUN`] particles: straight loops over contiguous `f32` slices that the
//! compiler vectorises, runs in parallel for large cloths (each run is its own particles'
//! alone, so results do not depend on the thread count).

use glam::Vec3;
use rayon::prelude::*;

use crate::contact;
use crate::model::Model;
use crate::parallel;
use crate::soa::{SharedSoa, Soa, select};
use crate::state::State;
use crate::tethers::Tethers;

/// Particles per run of a pass.
const RUN: usize = 1024;

/// Positions, velocities, the substep's start and predicted positions, and inverse masses.
#[derive(Debug, Default)]
pub(super) struct Particles {
    /// Positions, projected by the sweeps.
    pub x: Soa,
    /// Velocities.
    pub v: Soa,
    /// Positions at the start of the substep.
    pub previous: Soa,
    /// Positions predicted from the velocities, before the constraints.
    pub predicted: Soa,
    /// Inverse masses (zero for fixed particles).
    pub inv_mass: Vec<f32>,
    /// The tethers' anchors, where they are while a pass runs.
    anchors: Vec<Vec3>,
}

/// What accelerates free particles in a prediction.
#[derive(Clone, Copy)]
pub(super) enum Acceleration<'a> {
    /// Gravity g and viscous air damping: a = g − damping v.
    Gravity { g: Vec3, damping: f32 },
    /// Total external forces, a = f / m.
    Forces(&'a [Vec3]),
}

/// What ends a substep.
#[derive(Clone, Copy)]
pub(super) struct Finish<'a> {
    /// Project these tethers first.
    pub tethers: Option<&'a Tethers>,
    /// Substep length, s.
    pub h: f32,
    /// Start the next substep with this acceleration in the same pass.
    pub next: Option<Acceleration<'a>>,
}

impl Particles {
    /// Copies the state in.
    pub(super) fn load(&mut self, model: &Model, state: &State) {
        self.x.load(&state.positions);
        self.v.load(&state.velocities);
        let n = model.particle_count();
        self.previous.zero(n);
        self.predicted.zero(n);
        self.inv_mass.clear();
        self.inv_mass.extend_from_slice(&model.inv_mass);
    }

    /// Copies positions and velocities out.
    pub(super) fn store(&self, state: &mut State) {
        self.x.store(&mut state.positions);
        self.v.store(&mut state.velocities);
    }

    /// Starts a substep: v += h a (free particles); x_prev = x; x += h v; x_pred = x.
    pub(super) fn predict(&mut self, model: &Model, acceleration: Acceleration, h: f32) {
        self.passes(model, |mut run| run.predict(&model.fixed, acceleration, h));
    }

    /// Projects the tethers once (between sweeps, when a substep has several).
    pub(super) fn project_tethers(&mut self, model: &Model, tethers: &Tethers) {
        tethers.anchor_positions(&self.x, &mut self.anchors);
        let anchors = std::mem::take(&mut self.anchors);
        self.passes(model, |run| tethers.project_run(run.x, run.start, &anchors));
        self.anchors = anchors;
    }

    /// Ends a substep ([`Finish`]): tethers; v += (x − x_pred) / h (the velocity (x − x_prev)
    /// / h without the f32 rounding of x_prev + h v at large coordinates, which would quantise
    /// v to ulp(x) / h every substep); contacts; then, optionally, the next prediction.
    pub(super) fn finish(&mut self, model: &Model, finish: Finish) {
        if let Some(tethers) = finish.tethers {
            tethers.anchor_positions(&self.x, &mut self.anchors);
        }
        let anchors = std::mem::take(&mut self.anchors);
        let resting_speed = super::resting_speed(model, finish.h);
        self.passes(model, |mut run| {
            if let Some(tethers) = finish.tethers {
                let [xs, ys, zs] = &mut run.x;
                tethers.project_run([xs, ys, zs], run.start, &anchors);
            }
            run.update_velocity(&model.fixed, finish.h);
            run.collide(model, resting_speed);
            if let Some(acceleration) = finish.next {
                run.predict(&model.fixed, acceleration, finish.h);
            }
        });
        self.anchors = anchors;
    }

    /// Calls `f` on every run of particles, in parallel for large cloths.
    fn passes(&mut self, model: &Model, f: impl Fn(Run) + Sync + Send) {
        let n = model.particle_count();
        let shared = [&mut self.x, &mut self.v, &mut self.previous, &mut self.predicted].map(SharedSoa::new);
        let inv_mass = &self.inv_mass[..];
        let run = |k: usize| {
            let (start, len) = (k * RUN, RUN.min(n - k * RUN));
            // SAFETY: runs are disjoint ranges of particles in bounds, each used by one task.
            let [x, v, previous, predicted] = shared.map(|s| unsafe { s.range(start, len) });
            f(Run { start, x, v, previous, predicted, inv_mass: &inv_mass[start..start + len] });
        };
        let runs = n.div_ceil(RUN);
        if n < parallel::PARALLEL_MIN_ITEMS {
            (0..runs).for_each(run);
        } else {
            (0..runs).into_par_iter().for_each(run);
        }
    }
}

/// Particles `start..start + len` of every array.
struct Run<'a> {
    start: usize,
    x: [&'a mut [f32]; 3],
    v: [&'a mut [f32]; 3],
    previous: [&'a mut [f32]; 3],
    predicted: [&'a mut [f32]; 3],
    inv_mass: &'a [f32],
}

impl Run<'_> {
    /// See [`Particles::predict`]; fixed particles drift with their velocity (the one that
    /// brings them to their targets) and are not accelerated.
    fn predict(&mut self, fixed: &[bool], acceleration: Acceleration, h: f32) {
        let (start, inv_mass) = (self.start, self.inv_mass);
        let fixed = &fixed[start..start + inv_mass.len()];
        for axis in 0..3 {
            let (x, v, previous, predicted) = self.axis(axis);
            match acceleration {
                Acceleration::Gravity { g, damping } => {
                    let g = g[axis];
                    advance([x, v, previous, predicted], fixed, h, |_, v| (g - damping * v) * h);
                }
                Acceleration::Forces(force) => {
                    let force = &force[start..start + fixed.len()];
                    advance([x, v, previous, predicted], fixed, h, |i, _| force[i][axis] * (inv_mass[i] * h));
                }
            }
        }
    }

    /// v += (x − x_pred) / h for free particles.
    fn update_velocity(&mut self, fixed: &[bool], h: f32) {
        let fixed = &fixed[self.start..self.start + self.inv_mass.len()];
        for axis in 0..3 {
            let (x, v, _, pred) = self.axis(axis);
            for i in 0..x.len() {
                v[i] = select(fixed[i], v[i], v[i] + (x[i] - pred[i]) / h);
            }
        }
    }

    /// Contacts of the free particles with the ground and the sphere ([`contact`]).
    fn collide(&mut self, model: &Model, resting_speed: f32) {
        let env = &model.environment;
        let (ground, sphere) = (env.ground.enabled, env.sphere.enabled);
        if !ground && !sphere {
            return;
        }
        let fixed = &model.fixed[self.start..self.start + self.inv_mass.len()];
        let [xs, ys, zs] = &mut self.x;
        let [vx, vy, vz] = &mut self.v;
        for i in 0..fixed.len() {
            if fixed[i] || !(sphere || ys[i] < env.ground.height) {
                continue;
            }
            let (mut x, mut v) = (Vec3::new(xs[i], ys[i], zs[i]), Vec3::new(vx[i], vy[i], vz[i]));
            contact::resolve_particle(env, &mut x, &mut v, resting_speed);
            (xs[i], ys[i], zs[i], vx[i], vy[i], vz[i]) = (x.x, x.y, x.z, v.x, v.y, v.z);
        }
    }

    /// One component of x, v, x_prev and x_pred.
    fn axis(&mut self, axis: usize) -> (&mut [f32], &mut [f32], &mut [f32], &mut [f32]) {
        let len = self.inv_mass.len();
        let x = &mut self.x[axis][..len];
        let v = &mut self.v[axis][..len];
        let prev = &mut self.previous[axis][..len];
        let pred = &mut self.predicted[axis][..len];
        (x, v, prev, pred)
    }
}

/// One component of a prediction: v += Δv(i, v) for free particles; x_prev = x; x += h v;
/// x_pred = x. Inlined into each caller, so that each is a straight loop.
#[inline(always)]
fn advance([x, v, previous, predicted]: [&mut [f32]; 4], fixed: &[bool], h: f32, dv: impl Fn(usize, f32) -> f32) {
    let m = fixed.len();
    let (x, v, previous, predicted) = (&mut x[..m], &mut v[..m], &mut previous[..m], &mut predicted[..m]);
    for i in 0..m {
        v[i] = select(fixed[i], v[i], v[i] + dv(i, v[i]));
        (previous[i], x[i]) = (x[i], x[i] + v[i] * h);
        predicted[i] = x[i];
    }
}
