//! XPBD's particles during a step, as struct-of-arrays, and the per-particle passes of a
//! substep.
//!
//! A step copies positions and velocities in once and out once; in between, every substep is
//! the constraint sweeps and one pass that ends the substep (tethers, velocity update,
//! contacts) fused with the next substep's prediction. Every pass is a loop over runs of
//! [`parallel::RUN`] particles: straight loops over contiguous `f32` slices that the compiler
//! vectorises. Passes run as parts of [`crate::parallel::phases`]: a part is a piece of the
//! runs, its particles' alone, so results do not depend on the thread count.

use glam::Vec3;

use crate::contact;
use crate::contact_planes::ContactPlanes;
use crate::forces::grid_drag::{FORCE, SharedGridDrag};
use crate::model::Model;
use crate::parallel;
use crate::soa::{SharedSoa, Soa, select};
use crate::state::State;
use crate::tethers::Tethers;

/// Positions, velocities, and the substep's start and predicted positions.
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
    /// The tethers' anchors where a substep's prediction put them, two buffers: substep s's
    /// tethers read buffer s mod 2 while the parts that end it write buffer (s + 1) mod 2
    /// with the next prediction.
    anchors: Vec<Vec3>,
}

/// What accelerates free particles in a prediction.
#[derive(Clone, Copy)]
pub(super) enum Acceleration<'a> {
    /// Gravity g and viscous air damping: a = g − damping v.
    Gravity { g: Vec3, damping: f32 },
    /// Total external forces, a = f / m.
    Forces(&'a [Vec3]),
    /// Gravity, viscous air damping and the grid's drag f_d computed by the phase before:
    /// a = g − damping v + f_d / m.
    Drag { g: Vec3, damping: f32, drag: SharedGridDrag<FORCE> },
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
    /// Which anchor buffer this substep's tethers read (the next prediction writes the other).
    pub anchor_buffer: usize,
    /// How the particles meet the colliders this step, when there are any.
    pub planes: Option<&'a ContactPlanes>,
}

impl Particles {
    /// Copies the state in.
    pub(super) fn load(&mut self, model: &Model, state: &State) {
        self.x.load(&state.positions);
        self.v.load(&state.velocities);
        // Written by every substep's prediction before anything reads them.
        let n = model.particle_count();
        self.previous.resize(n);
        self.predicted.resize(n);
        self.anchors.resize(2 * model.tethers().anchors.len(), Vec3::ZERO);
    }

    /// Copies positions and velocities out.
    pub(super) fn store(&self, state: &mut State) {
        self.x.store(&mut state.positions);
        self.v.store(&mut state.velocities);
    }

    /// The arrays as raw views, for the parts of [`parallel::phases`], with `model`'s
    /// inverse masses.
    pub(super) fn shared<'a>(&mut self, model: &'a Model) -> SharedParticles<'a> {
        SharedParticles {
            x: SharedSoa::new(&mut self.x),
            v: SharedSoa::new(&mut self.v),
            previous: SharedSoa::new(&mut self.previous),
            predicted: SharedSoa::new(&mut self.predicted),
            inv_mass: &model.inv_mass,
            anchors: self.anchors.as_mut_ptr(),
            anchor_count: self.anchors.len() / 2,
        }
    }
}

/// Raw views of [`Particles`] shared by the parts of a step's phases.
#[derive(Clone, Copy)]
pub(super) struct SharedParticles<'a> {
    pub x: SharedSoa,
    pub v: SharedSoa,
    pub previous: SharedSoa,
    predicted: SharedSoa,
    /// Inverse masses (zero for fixed particles), one per particle.
    pub inv_mass: &'a [f32],
    anchors: *mut Vec3,
    anchor_count: usize,
}

// SAFETY: the parts of one phase touch disjoint particles (each method's contract).
unsafe impl Send for SharedParticles<'_> {}
// SAFETY: as for `Send`.
unsafe impl Sync for SharedParticles<'_> {}

impl SharedParticles<'_> {
    /// Starts a substep for this part's particles: v += h a (free particles); x_prev = x;
    /// x += h v; x_pred = x; the anchors of `tethers` among them are recorded in anchor buffer
    /// `anchor_buffer`.
    ///
    /// # Safety
    /// Concurrent calls of any pass must be distinct parts of one phase; no one reads the
    /// anchor buffer meanwhile; with [`Acceleration::Drag`], no one writes the quads around
    /// this part's particles.
    #[allow(clippy::too_many_arguments)]
    pub(super) unsafe fn predict(
        &self,
        model: &Model,
        tethers: Option<&Tethers>,
        acceleration: Acceleration,
        h: f32,
        anchor_buffer: usize,
        part: usize,
        parts: usize,
    ) {
        // SAFETY: the caller's contract.
        unsafe {
            self.runs(
                part,
                parts,
                #[inline(always)]
                |mut run| self.start_substep(&mut run, &model.fixed, tethers, acceleration, h, anchor_buffer),
            )
        };
    }

    /// Projects the tethers of this part's particles once (between sweeps, when a substep has
    /// several), with the anchors of buffer `anchor_buffer`, which are read, never written.
    ///
    /// # Safety
    /// As [`SharedParticles::predict`], and the substep's prediction is complete.
    pub(super) unsafe fn project_tethers(&self, tethers: &Tethers, anchor_buffer: usize, part: usize, parts: usize) {
        // SAFETY: the caller's contract.
        let anchors = unsafe { self.anchors(anchor_buffer) };
        // SAFETY: the caller's contract.
        unsafe {
            self.runs(
                part,
                parts,
                #[inline(always)]
                |run| tethers.project_run(run.x, run.start, anchors),
            )
        };
    }

    /// Starts a substep for `run` ([`Run::predict`]) and records where its anchors of
    /// `tethers` now are in anchor buffer `anchor_buffer`.
    ///
    /// # Safety
    /// As [`SharedParticles::record_anchors`].
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    unsafe fn start_substep(
        &self,
        run: &mut Run,
        fixed: &[bool],
        tethers: Option<&Tethers>,
        acceleration: Acceleration,
        h: f32,
        anchor_buffer: usize,
    ) {
        run.predict(fixed, acceleration, h);
        // SAFETY: the caller's contract.
        unsafe { self.record_anchors(tethers, run, anchor_buffer) };
    }

    /// Records the positions of the anchors in `run` (fixed particles, which move only in
    /// predictions) in anchor buffer `anchor_buffer`.
    ///
    /// # Safety
    /// No one may read buffer `anchor_buffer` meanwhile; the run is this part's.
    #[inline(always)]
    unsafe fn record_anchors(&self, tethers: Option<&Tethers>, run: &Run, anchor_buffer: usize) {
        let Some(tethers) = tethers else { return };
        let end = run.start + run.inv_mass.len();
        let anchors = &tethers.anchors[..self.anchor_count.min(tethers.anchors.len())];
        let first = anchors.partition_point(|&a| (a as usize) < run.start);
        for (k, &a) in anchors.iter().enumerate().skip(first).take_while(|(_, a)| (**a as usize) < end) {
            let i = a as usize - run.start;
            // SAFETY: k < anchor_count, so the slot is in buffer `anchor_buffer`, which is ours now.
            unsafe { *self.anchors.add(anchor_buffer * self.anchor_count + k) = Vec3::new(run.x[0][i], run.x[1][i], run.x[2][i]) };
        }
    }

    /// Ends a substep for this part's particles ([`Finish`]): tethers; v += (x − x_pred) / h
    /// (the velocity (x − x_prev) / h without the f32 rounding of x_prev + h v at large
    /// coordinates, which would quantise v to ulp(x) / h every substep); contacts; then,
    /// optionally, the next prediction, which records its anchors in the other buffer.
    ///
    /// # Safety
    /// As [`SharedParticles::project_tethers`], and no one reads the other anchor buffer
    /// meanwhile.
    pub(super) unsafe fn finish(&self, model: &Model, finish: Finish, part: usize, parts: usize) {
        let impacts = super::impacts(model, finish.h, finish.h);
        // SAFETY: the caller's contract.
        let anchors = unsafe { self.anchors(finish.anchor_buffer) };
        // SAFETY: the caller's contract.
        unsafe {
            self.runs(
                part,
                parts,
                #[inline(always)]
                |mut run| {
                    if let Some(tethers) = finish.tethers {
                        let [xs, ys, zs] = &mut run.x;
                        tethers.project_run([xs, ys, zs], run.start, anchors);
                    }
                    run.update_velocity(&model.fixed, finish.h);
                    run.collide(model, impacts, finish.planes);
                    if let Some(acceleration) = finish.next {
                        self.start_substep(&mut run, &model.fixed, finish.tethers, acceleration, finish.h, 1 - finish.anchor_buffer);
                    }
                },
            )
        };
    }

    /// Anchor buffer `anchor_buffer`.
    ///
    /// # Safety
    /// No one may write the buffer while the slice lives.
    unsafe fn anchors<'a>(&self, anchor_buffer: usize) -> &'a [Vec3] {
        // SAFETY: the caller's contract; the array lives for the step and holds two buffers.
        unsafe { std::slice::from_raw_parts(self.anchors.add(anchor_buffer * self.anchor_count), self.anchor_count) }
    }

    /// Calls `f` on every run of this part's piece of the particles.
    ///
    /// # Safety
    /// Concurrent calls must be distinct parts of one phase.
    unsafe fn runs(&self, part: usize, parts: usize, f: impl Fn(Run)) {
        for run in parallel::runs(self.inv_mass.len(), part, parts) {
            let (start, len) = (run.start, run.len());
            // SAFETY: runs are disjoint ranges of particles in bounds, each in one part.
            let [x, v, previous, predicted] = [self.x, self.v, self.previous, self.predicted].map(|s| unsafe { s.range(start, len) });
            // Each run's passes compiled with the CPU's widest vectors ([`crate::simd`]).
            crate::simd::wide(
                #[inline(always)]
                || f(Run { start, x, v, previous, predicted, inv_mass: &self.inv_mass[run] }),
            );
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
    #[inline(always)]
    fn predict(&mut self, fixed: &[bool], acceleration: Acceleration, h: f32) {
        let (start, inv_mass) = (self.start, self.inv_mass);
        let fixed = &fixed[start..start + inv_mass.len()];
        // The run's drag, gathered once for the three axes (only with the grid's drag: the
        // other predictions, every substep of a cloth in still air, zero no buffer).
        let drag_force = match acceleration {
            Acceleration::Drag { drag, .. } => {
                let mut force = [[0.0f32; parallel::RUN]; 3];
                let [dx, dy, dz] = &mut force;
                let len = fixed.len();
                // SAFETY: [`SharedParticles::predict`]'s contract: the quads are written.
                unsafe { drag.gather(start, [&mut dx[..len], &mut dy[..len], &mut dz[..len]]) };
                Some(force)
            }
            _ => None,
        };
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
                Acceleration::Drag { g, damping, .. } => {
                    let drag = drag_force.as_ref().expect("gathered above");
                    let (g, drag) = (g[axis], &drag[axis][..fixed.len()]);
                    advance([x, v, previous, predicted], fixed, h, |i, v| (g - damping * v + drag[i] * inv_mass[i]) * h);
                }
            }
        }
    }

    /// v += (x − x_pred) / h for free particles.
    #[inline(always)]
    fn update_velocity(&mut self, fixed: &[bool], h: f32) {
        let fixed = &fixed[self.start..self.start + self.inv_mass.len()];
        for axis in 0..3 {
            let (x, v, _, pred) = self.axis(axis);
            for i in 0..x.len() {
                v[i] = select(fixed[i], v[i], v[i] + (x[i] - pred[i]) / h);
            }
        }
    }

    /// Contacts of the free particles with the ground, the sphere and the colliders
    /// ([`contact`]), these through this step's `planes` where given.
    #[inline(always)]
    fn collide(&mut self, model: &Model, impacts: contact::Impacts, planes: Option<&ContactPlanes>) {
        let fixed = &model.fixed[self.start..self.start + self.inv_mass.len()];
        let ([xs, ys, zs], [vx, vy, vz]) = (&mut self.x, &mut self.v);
        let planes = planes.map(|planes| (planes, self.start));
        contact::resolve_run_with(&model.environment, fixed, [xs, ys, zs], [vx, vy, vz], impacts, planes);
    }

    /// One component of x, v, x_prev and x_pred.
    #[inline(always)]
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
