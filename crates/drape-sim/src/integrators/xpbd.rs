//! Small-step extended position-based dynamics (XPBD).
//!
//! Chosen as Drape's fast method because it (1) stays stable at any stiffness and step
//! (constraint projection cannot overshoot), (2) takes the brief's own parameters — spring
//! stiffness ks as compliance α = 1/ks and damping kd as the XPBD constraint damping — so
//! switching integrators does not change the material, (3) with many substeps of one sweep
//! each it converges to the true stiffness with very little artificial damping (Macklin et
//! al. 2019, "Small steps in physics simulation"), unlike backward Euler, and (4) it
//! parallelises without atomics by graph colouring, with no factorisation to redo when
//! stiffness, pins or the time step change (projective dynamics would need one).

use std::ops::Range;
use std::sync::Mutex;

use glam::Vec3;

use super::xpbd_grid::{GridSweep, SharedGrid, SweepInputs};
use super::xpbd_particles::{Acceleration, Finish, Particles, SharedParticles};
use super::{IntegrationParameters, Integrator, IntegratorKind, StepStats};
use crate::colouring::Colouring;
use crate::contact_planes::ContactPlanes;
use crate::control::{Control, Grab};
use crate::environment::Air;
use crate::forces::grid_drag::{FORCE, GridDrag};
use crate::forces::{self, ForceBuffers, ForceSet};
use crate::model::{Layout, Model};
use crate::parallel;
use crate::self_collision::HeldContacts;
use crate::soa::SharedSoa;
use crate::spring::SpringKind;
use crate::state::State;
use crate::tethers::Tethers;

/// XPBD with `substeps` substeps per step and `iterations` coloured Gauss-Seidel sweeps per
/// substep (Macklin, Müller & Chentanez 2016, "XPBD: position-based simulation of compliant
/// constrained dynamics", eq. 18 and 26 with damping γ = α β / h, α = 1/ks, β = kd; the
/// stiffness term with its own denominator, [`constraint_delta`]).
#[derive(Debug, Default)]
pub struct Xpbd {
    buffers: ForceBuffers,
    /// The particles as struct-of-arrays during a step.
    particles: Particles,
    /// The phases of the step being taken ([`parallel::phases_local`]).
    phases: Vec<Phase>,
    /// What each part of each phase touches (phase × parts + part).
    footprints: Vec<Range<usize>>,
    /// The part of its own pass that each part of a grid sweep pass waits for (pass × parts
    /// + part; see [`GridSweep::pass_after`]).
    chains: Vec<Option<usize>>,
    lambda: Vec<f32>,
    /// Scratch for [`forces::drag_rate`].
    drag_damping: Vec<f32>,
    /// The springs as this step's constraints, in the model's (colour-sorted) order.
    constraints: Vec<Constraint>,
    /// The vectorised sweep, when the model is a regular grid (see [`GridSweep`]).
    grid: Option<GridSweep>,
    /// The grid's drag computed inside the substeps' phases, with the grid sweep.
    grid_drag: Option<GridDrag<FORCE>>,
    /// The layout `grid` was detected for ([`Model::layout`]).
    layout: Option<Layout>,
    /// Never take the grid path (for comparing the two sweeps).
    generic_only: bool,
    /// Rest length of the shortest structural spring.
    shortest_spring: f32,
    /// The last step's self-contacts, projected after every substep's sweeps.
    held: HeldContacts,
    /// What each particle may meet of the colliders during the step.
    planes: ContactPlanes,
}

/// Largest motion of a particle per substep, as a fraction of the shortest spring: measured
/// on the benchmark cloth, 0.4 keeps the whip of its free corner under 9 % stretch at every
/// N up to 256 (0.3: 7 %, for a fifth more substeps), where 0.5 lets it reach 33 % at 256.
pub const CFL: f32 = 0.4;

impl Integrator for Xpbd {
    fn kind(&self) -> IntegratorKind {
        IntegratorKind::Xpbd
    }

    fn step(&mut self, model: &Model, state: &mut State, control: &Control, params: &IntegrationParameters, dt: f32) -> StepStats {
        self.refresh(model);
        // Drag is applied explicitly: a light cloth in a strong wind takes the substeps that
        // keep each one from reversing the flow through it (h ≤ 1 / drag rate).
        let drag_rate = forces::drag_rate(model, &state.positions, &state.velocities, control.wind_velocity, &mut self.drag_damping);
        let drag_substeps = (dt * drag_rate).ceil().min(u32::MAX as f32) as u32;
        let fastest = fastest_speed(model, state);
        let substeps = params.substeps.max(1).max(self.speed_substeps(fastest, dt)).max(drag_substeps).min(params.max_substeps.max(1));
        let iterations = params.iterations.max(1);
        let h = dt / substeps as f32;
        self.prepare(model, h);
        let env = &model.environment;
        // Held outside `self` while the plan refers to them.
        let mut planes = std::mem::take(&mut self.planes);
        let colliders = !env.colliders.is_empty();
        if colliders {
            // How far a particle may move in the step: twice the fastest one's speed over it,
            // plus gravity's fall, and at least the thickness.
            let reach = (2.0 * fastest * dt + env.gravity.length() * dt * dt).max(env.collision.thickness);
            planes.refresh(env, &model.fixed, &state.positions, reach);
        }
        let planes_ref = colliders.then_some(&planes);
        let drag = forces::drag_on(model);
        let fused_drag = (drag && self.grid_drag.is_some()).then_some((control.wind_velocity, env.air));
        let plan = Plan {
            iterations,
            tethers: params.tethers.then(|| model.tethers()),
            grab: control.grab,
            h,
            drag: fused_drag,
            planes: planes_ref,
        };
        self.particles.load(model, state);
        if drag && fused_drag.is_none() {
            // The external forces depend on the positions and velocities: the state is written
            // out and the forces computed from it before every substep.
            for _ in 0..substeps {
                self.particles.store(state);
                forces::accumulate(model, &state.positions, &state.velocities, control, ForceSet::EXTERNAL, &mut self.buffers);
                let forces = std::mem::take(&mut self.buffers.total);
                self.run(model, &plan, 1, Acceleration::Forces(&forces));
                self.buffers.total = forces;
            }
        } else {
            // Without drag, or with the grid's drag computed in the phases before each prediction.
            self.run(model, &plan, substeps, Acceleration::Gravity { g: env.gravity, damping: env.air.damping });
        }
        self.particles.store(state);
        self.planes = planes;
        StepStats { substeps, iterations: substeps * iterations, ..StepStats::default() }
    }

    fn held_contacts(&mut self) -> Option<&mut HeldContacts> {
        Some(&mut self.held)
    }
}

/// What every substep of a step does.
struct Plan<'a> {
    iterations: u32,
    tethers: Option<&'a Tethers>,
    grab: Option<Grab>,
    /// Substep length, s.
    h: f32,
    /// The wind and the air, when the grid's drag is computed before each prediction
    /// ([`Phase::Drag`]).
    drag: Option<(Vec3, Air)>,
    /// How the particles meet the colliders, when there are any.
    planes: Option<&'a ContactPlanes>,
}

/// One phase of a step ([`parallel::phases_chained`]); parts of a phase touch disjoint particles.
#[derive(Clone, Copy, Debug)]
enum Phase {
    /// The drag on the grid's quads at the positions and velocities a substep starts from.
    Drag,
    /// Start a substep (the first of a run of substeps, and every one after a `Drag`; the
    /// others start in `Finish`), recording its tethers' anchors in `anchor_buffer`.
    Predict { anchor_buffer: usize },
    /// One pass of a sweep; `first`: the substep's first sweep (multipliers start at zero);
    /// `last`: its last one (multipliers not needed afterwards).
    Sweep { pass: usize, first: bool, last: bool },
    /// The grab after a sweep, on one particle (part 0).
    Grab { first: bool },
    /// Tethers between sweeps, with anchor buffer `anchor_buffer`.
    Tethers { anchor_buffer: usize },
    /// The held self-contacts after a substep's last sweep, on part 0.
    Contacts,
    /// End a substep (its tethers with anchor buffer `anchor_buffer`); `next`: and start the next one
    /// in the same pass.
    Finish { next: bool, anchor_buffer: usize },
}

impl Xpbd {
    /// XPBD that always runs the generic coloured sweep, even on a grid (the default picks
    /// the vectorised grid sweep when it applies; both solve the same constraints).
    pub fn generic() -> Self {
        Xpbd { generic_only: true, ..Xpbd::default() }
    }

    /// True when the last step used the vectorised grid sweep.
    pub fn uses_grid_sweep(&self) -> bool {
        self.grid.is_some()
    }

    /// Substeps that keep every free particle moving less than [`CFL`] of the shortest
    /// spring's rest length per substep: Gauss-Seidel sweeps repair a stretch only as fast
    /// as one spring per sweep, so a fast particle — the tip of a swinging cloth cracks like
    /// a whip — must not outrun its springs within one substep (a CFL condition). `fastest` is
    /// the fastest free particle's speed ([`fastest_speed`]).
    fn speed_substeps(&self, fastest: f32, dt: f32) -> u32 {
        let needed = fastest * dt / (CFL * self.shortest_spring);
        if needed.is_finite() { needed.ceil().min(u32::MAX as f32) as u32 } else { 1 }
    }

    /// What depends only on the model's layout: the grid sweep and the shortest spring,
    /// found again when the model is not the one they were found for.
    fn refresh(&mut self, model: &Model) {
        let layout = model.layout();
        if self.layout != Some(layout) {
            self.grid = if self.generic_only { None } else { GridSweep::detect(model) };
            self.grid_drag = self.grid.as_ref().and_then(|_| GridDrag::detect(model));
            let structural = model.springs.iter().filter(|s| s.kind == SpringKind::Structural);
            self.shortest_spring = structural.map(|s| s.rest).fold(f32::INFINITY, f32::min);
            self.layout = Some(layout);
        }
    }

    /// Builds this step's constraint records (materials may change between steps).
    fn prepare(&mut self, model: &Model, h: f32) {
        if self.grid.is_some() {
            return;
        }
        self.constraints.resize(model.springs.len(), Constraint::default());
        parallel::for_each_mut(&mut self.constraints, |s, out| *out = Constraint::new(model, s, h));
    }

    /// The phases of `substeps` substeps (the first starts with `Predict`, later ones inside
    /// the previous `Finish`, or, with the grid's drag, each with `Drag` and `Predict`): per
    /// substep `iterations` sweeps, each followed by the grab, tethers between sweeps, then the
    /// end of the substep.
    fn plan(&mut self, model: &Model, plan: &Plan, substeps: u32) {
        let passes = match &self.grid {
            Some(grid) => grid.pass_count(),
            None => model.colouring().colour_count(),
        };
        let phases = &mut self.phases;
        phases.clear();
        let drag = plan.drag.is_some();
        for substep in 0..substeps {
            let anchor_buffer = substep as usize % 2; // substeps alternate between the two anchor buffers
            if drag {
                phases.push(Phase::Drag);
            }
            if drag || substep == 0 {
                phases.push(Phase::Predict { anchor_buffer });
            }
            for iteration in 0..plan.iterations {
                let first = iteration == 0;
                if plan.tethers.is_some() && !first {
                    phases.push(Phase::Tethers { anchor_buffer }); // after the previous sweep and grab
                }
                let last = iteration + 1 == plan.iterations;
                phases.extend((0..passes).map(|pass| Phase::Sweep { pass, first, last }));
                if plan.grab.is_some() {
                    phases.push(Phase::Grab { first });
                }
            }
            if !self.held.is_empty() {
                phases.push(Phase::Contacts);
            }
            // The tethers after the last sweep are projected in `Finish`.
            phases.push(Phase::Finish { next: !drag && substep + 1 < substeps, anchor_buffer });
        }
    }

    /// The particles that a part of a phase touches ([`parallel::phases_local`]): its runs of
    /// particles, its rows of a grid pass, the grabbed particle, or, for a generic sweep's
    /// colour, anything. Tethers read every anchor, so a phase with tethers right after the
    /// phase that recorded them (no sweep in between) waits for all of it.
    fn footprint(&self, model: &Model, plan: &Plan, phase: usize, part: usize, parts: usize) -> Range<usize> {
        let n = model.particle_count();
        let everything = 0..usize::MAX;
        match self.phases[phase] {
            Phase::Predict { .. } => parallel::runs_span(n, part, parts),
            // The rows of particles its quads' corners lie in; the predictions after it read
            // the quads around their particles, whose parts' rows meet theirs.
            Phase::Drag => self.grid_drag.as_ref().map_or(everything.clone(), |drag| drag.footprint(part, parts)),
            Phase::Tethers { .. } | Phase::Finish { .. } => {
                let after_anchors = phase > 0 && matches!(self.phases[phase - 1], Phase::Predict { .. } | Phase::Finish { .. });
                if after_anchors && plan.tethers.is_some() { everything } else { parallel::runs_span(n, part, parts) }
            }
            Phase::Sweep { pass, .. } => match &self.grid {
                Some(grid) => grid.pass_footprint(pass, part, parts),
                None => everything,
            },
            Phase::Grab { .. } => match plan.grab {
                Some(grab) if part == 0 => grab.particle as usize..grab.particle as usize + 1,
                _ => 0..0,
            },
            Phase::Contacts if part == 0 => everything,
            Phase::Contacts => 0..0,
        }
    }

    /// Runs `substeps` substeps as one parallel region of phases.
    fn run(&mut self, model: &Model, plan: &Plan, substeps: u32, acceleration: Acceleration) {
        self.plan(model, plan, substeps);
        let parts = parallel::parts_for(model.springs.len());
        let mut footprints = std::mem::take(&mut self.footprints);
        footprints.clear();
        footprints.extend((0..self.phases.len() * parts).map(|t| self.footprint(model, plan, t / parts, t % parts, parts)));
        let gravity = Acceleration::Gravity { g: model.environment.gravity, damping: model.environment.air.damping };
        let mut chains = std::mem::take(&mut self.chains);
        chains.clear();
        if let Some(grid) = &self.grid {
            chains.extend((0..grid.pass_count() * parts).map(|t| grid.pass_after(t / parts, t % parts, parts)));
        }
        let Xpbd { particles, phases, lambda, constraints, grid, grid_drag, footprints: kept, chains: kept_chains, held, .. } = self;
        let held = Mutex::new(held);
        lambda.resize(model.springs.len(), 0.0);
        let p = particles.shared(model);
        // With the grid's drag, every prediction adds the drag its `Drag` phase computed.
        let drag = plan.drag.zip(grid_drag.as_mut().map(GridDrag::shared));
        let acceleration = match (drag, acceleration) {
            (Some((_, drag)), Acceleration::Gravity { g, damping }) => Acceleration::Drag { g, damping, drag },
            _ => acceleration,
        };
        let sweep = match grid {
            Some(grid) => Sweep::Grid(grid.shared()),
            None => Sweep::Generic { constraints, lambda: SharedLambda(lambda.as_mut_ptr()) },
        };
        let inputs = SweepInputs {
            x: p.x,
            previous: p.previous,
            inv_mass: p.inv_mass,
            materials: &model.materials,
            h: plan.h,
            first: true,
            last: true,
        };
        let grab_lambda = Mutex::new(Vec3::ZERO);
        let h = plan.h;
        let phases = &phases[..];
        let footprint = |phase: usize, part: usize| footprints[phase * parts + part].clone();
        let after = |phase: usize, part: usize| match phases[phase] {
            Phase::Sweep { pass, .. } => chains.get(pass * parts + part).copied().flatten(),
            _ => None,
        };
        parallel::phases_chained(phases.len(), parts, footprint, after, |phase, part| {
            // SAFETY: a part runs after the earlier parts that touch its particles (its
            // footprint), and parts of one phase touch disjoint particles or, in a grid
            // sweep's pass along columns, run after the part they share particles with (their
            // chain): a sweep pass's springs are independent, the grab and the held contacts
            // are part 0's (the contacts' footprint is every particle), and
            // particle passes split the particles into pieces. Anchor buffers are written two
            // phases or more before they are read, or the reader waits for the whole phase
            // that wrote them.
            unsafe {
                match phases[phase] {
                    Phase::Predict { anchor_buffer } => p.predict(model, plan.tethers, acceleration, h, anchor_buffer, part, parts),
                    Phase::Drag => {
                        let ((wind, air), drag) = drag.expect("a drag phase has the grid's drag");
                        drag.quads(p.x, p.v, wind, air, part, parts);
                    }
                    Phase::Sweep { pass, first, last } => sweep.project(model, pass, part, parts, SweepInputs { first, last, ..inputs }),
                    Phase::Grab { first } if part == 0 => {
                        let mut lambda = grab_lambda.lock().unwrap_or_else(|e| e.into_inner());
                        if first {
                            *lambda = Vec3::ZERO;
                        }
                        project_grab(&plan.grab.expect("a grab phase has a grab"), p, &mut lambda, h);
                    }
                    Phase::Tethers { anchor_buffer } => {
                        p.project_tethers(plan.tethers.expect("tethers are on"), anchor_buffer, part, parts)
                    }
                    Phase::Finish { next, anchor_buffer } => {
                        let finish = Finish { tethers: plan.tethers, h, next: next.then_some(gravity), anchor_buffer, planes: plan.planes };
                        p.finish(model, finish, part, parts);
                    }
                    Phase::Contacts if part == 0 => {
                        let mut held = held.lock().unwrap_or_else(|e| e.into_inner());
                        // Part 0 of this phase touches every particle alone (its footprint).
                        held.project_with_friction(|i| p.x.get(i), |i| p.previous.get(i), h, |i, x| p.x.set(i, x));
                    }
                    Phase::Grab { .. } | Phase::Contacts => {}
                }
            }
        });
        *kept = footprints;
        *kept_chains = chains;
    }
}

/// The speed of the fastest free particle, m/s.
fn fastest_speed(model: &Model, state: &State) -> f32 {
    let free = state.velocities.iter().zip(&model.fixed).filter(|(_, fixed)| !**fixed);
    free.map(|(v, _)| v.length_squared()).fold(0.0f32, f32::max).sqrt()
}

/// The sweep of a step: the grid's vectorised passes or the generic coloured one.
enum Sweep<'a> {
    Grid(SharedGrid<'a>),
    Generic { constraints: &'a [Constraint], lambda: SharedLambda },
}

impl Sweep<'_> {
    /// This part's piece of one pass of a sweep (a grid pass, or one colour).
    ///
    /// # Safety
    /// As [`SharedGrid::project`].
    unsafe fn project(&self, model: &Model, pass: usize, part: usize, parts: usize, inputs: SweepInputs) {
        match self {
            // SAFETY: the caller's contract.
            Sweep::Grid(grid) => unsafe { grid.project(pass, part, parts, inputs) },
            Sweep::Generic { constraints, lambda } => {
                let colouring: &Colouring = model.colouring();
                // Model::new stores springs sorted by colour: this colour is a contiguous run,
                // whose springs touch pairwise disjoint particles (except the overflow colour,
                // which part 0 projects alone).
                let (start, end) = (colouring.ranges[pass] as usize, colouring.ranges[pass + 1] as usize);
                let piece = if Colouring::is_overflow(pass) {
                    if part == 0 { 0..end - start } else { 0..0 }
                } else {
                    parallel::piece(end - start, part, parts)
                };
                // SAFETY: springs of one colour touch disjoint particles and have distinct indices.
                let previous = unsafe { inputs.previous.read(0, inputs.inv_mass.len()) };
                for s in piece.start + start..piece.end + start {
                    // SAFETY: as above; spring s is this part's alone.
                    unsafe { constraints[s].project(inputs.x, previous, *lambda, s, inputs.first) }
                }
            }
        }
    }
}

#[derive(Clone, Copy)]
struct SharedLambda(*mut f32);
// SAFETY: each spring index is visited by exactly one part per sweep pass.
unsafe impl Send for SharedLambda {}
// SAFETY: as for `Send`.
unsafe impl Sync for SharedLambda {}

/// XPBD's update of one distance constraint C = l − L0 with compliance 1/ks and damping kd
/// (Macklin et al. 2016, eq. 18 and 26), multiplied through by ks h² so that ks = 0 is well
/// defined: for d = x_b − x_a, the motion m = (x_b − x_b,prev) − (x_a − x_a,prev) and
/// w = w_a + w_b,
/// Δλ = −(ks h² C + λ) / (ks h² w + 1) − kd h (d/l)·m / ((ks h² + kd h) w + 1),
/// Δx_a = −w_a (d/l) Δλ, Δx_b = +w_b (d/l) Δλ. Returns (Δλ, Δλ / l); `k` = ks h², `c` = kd h.
///
/// The paper divides both terms by ((ks h² + kd h) w + 1). With one sweep per substep (the
/// multipliers start at zero every substep) a spring's correction then answers its stretch
/// only by that fraction, and kd h w is not small at the substeps XPBD takes — 0.7 on the
/// `corners` preset's corner springs at 64 substeps of 1/240 s, 30 times its ks h² w — so the
/// damping cut the corrections that hold the cloth's weight, and its springs had to stretch
/// further to give them: that preset hung at twice its material's stretch (measured), and
/// more substeps closed the gap only slowly. Over its own denominator ks h² w + 1 the
/// stiffness term is the implicit Euler step of a lone spring, exact at rest; the damping
/// term keeps the whole denominator, so it removes a fraction
/// kd h w / ((ks h² + kd h) w + 1) < 1 of the relative motion along the spring and never
/// reverses it (stable at any h, as the paper's). With several sweeps per substep the
/// multipliers converge to ks C + λ/h² + kd (d/l)·m/h · (ks h² w + 1)/((ks h² + kd h) w + 1) = 0:
/// the damping weakened by that ratio where kd h w is large.
///
/// What the own denominator adds to the paper's update, (ks h² C + λ) kd h w / (s q) with
/// s = ks h² w + 1 and q = (ks h² + kd h) w + 1, is bounded so that the sum never carries the
/// spring past its rest length (Δλ ≥ −C / w for a stretched one, the full projection): the
/// paper's update alone never does, and the sum, left free, over-corrected springs that
/// stretch fast at long substeps by up to twice their stretch (the default scene at one
/// substep of 1/240 s reached 96 % stretch; bounded, 19 %). At rest the bound is far away.
///
/// Everything is computed with one division, of w s q l² (Δλ / l times it below) — the
/// division is what bounds the throughput of a vectorised sweep. Plain scalar code (no
/// branches) so that loops over it vectorise; a zero-length spring has no direction, and one
/// between two fixed particles no mass to move, and both are left as they are.
#[inline(always)]
pub(crate) fn constraint_delta(d: [f32; 3], motion: [f32; 3], rest: f32, k: f32, c: f32, w: f32, lambda: f32) -> (f32, f32) {
    let length_squared = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
    // The square root and the reciprocal depend only on l², so they run side by side.
    let length = length_squared.sqrt();
    let (stiff, damped) = (k * w + 1.0, (k + c) * w + 1.0);
    // Everything below is Δλ / l times −w s q l², so that one division serves all of it.
    let reciprocal = 1.0 / (w * stiff * damped * length_squared);
    let along_motion = d[0] * motion[0] + d[1] * motion[1] + d[2] * motion[2];
    let stretch = length - rest;
    let spring = (k * stretch + lambda) * length;
    // The paper's update, and what the stiffness term's own denominator adds to it.
    let paper = w * (spring + c * along_motion) * stiff;
    let extra = w * spring * (c * w);
    // The addition never carries the spring past its rest length (the full projection,
    // stretch / w along it): the paper's update alone never does, and the sum, left free,
    // over-corrected a fast-stretching spring by up to twice its stretch at long substeps.
    let room = stretch * length * stiff * damped - paper;
    let extra = extra.max(room.min(0.0)).min(room.max(0.0));
    let scale = -(paper + extra) * reciprocal;
    let scale = if length_squared > 0.0 && w > 0.0 { scale } else { 0.0 };
    (scale * length, scale)
}

/// A spring as this step's constraint, with what stays fixed during a step gathered in one
/// record (28 bytes, read in order).
#[derive(Clone, Copy, Debug, Default)]
struct Constraint {
    a: u32,
    b: u32,
    wa: f32,
    wb: f32,
    rest: f32,
    /// ks h².
    k: f32,
    /// kd h.
    c: f32,
}

impl Constraint {
    fn new(model: &Model, s: usize, h: f32) -> Self {
        let spring = model.springs[s];
        let (wa, wb) = (model.inv_mass[spring.a as usize], model.inv_mass[spring.b as usize]);
        let m = model.materials.get(spring.kind);
        Constraint { a: spring.a, b: spring.b, wa, wb, rest: spring.rest, k: m.stiffness * h * h, c: m.damping * h }
    }

    /// Projects the constraint once ([`constraint_delta`]).
    ///
    /// # Safety
    /// No other thread may touch this constraint's particles or its λ (index `s`) meanwhile.
    #[inline(always)]
    unsafe fn project(&self, x: SharedSoa, previous: [&[f32]; 3], lambda: SharedLambda, s: usize, first: bool) {
        let (a, b) = (self.a as usize, self.b as usize);
        // SAFETY: a and b are in range (model invariant) and exclusively ours (caller's contract).
        let (xa, xb, l) = unsafe { (x.get(a), x.get(b), &mut *lambda.0.add(s)) };
        let d = xb - xa;
        let [px, py, pz] = previous;
        let motion = (xb - Vec3::new(px[b], py[b], pz[b])) - (xa - Vec3::new(px[a], py[a], pz[a]));
        let start = if first { 0.0 } else { *l };
        let (delta, scale) = constraint_delta(d.to_array(), motion.to_array(), self.rest, self.k, self.c, self.wa + self.wb, start);
        *l = start + delta;
        let step = d * scale;
        // SAFETY: as above.
        unsafe {
            x.set(a, xa - step * self.wa);
            x.set(b, xb + step * self.wb);
        }
    }
}

/// The change of the grab's multiplier for one projection of the grabbed particle at `x`
/// (at `previous` when the substep began, inverse mass `w`, multiplier so far `lambda`): a
/// zero-length spring of stiffness k and damping c as the vector XPBD constraint
/// C = x − target, Δλ = −(k h² C + λ) / (k h² w + 1) − c h (x − x_prev) / ((k h² + c h) w + 1),
/// the damping term over its own denominator as a spring's ([`constraint_delta`]: the hand
/// holds the cloth at the grab's stiffness, not softened by its damping); the particle moves by
/// w Δλ.
#[inline]
pub(crate) fn grab_delta(grab: &Grab, x: Vec3, previous: Vec3, lambda: Vec3, w: f32, h: f32) -> Vec3 {
    let (k, c) = (grab.stiffness * h * h, grab.damping * h);
    -(k * (x - grab.target) + lambda) / (k * w + 1.0) - c * (x - previous) / ((k + c) * w + 1.0)
}

/// Pulls the grabbed particle towards its target ([`grab_delta`]).
///
/// # Safety
/// No one else may touch the grabbed particle meanwhile.
unsafe fn project_grab(grab: &Grab, p: SharedParticles, lambda: &mut Vec3, h: f32) {
    let i = grab.particle as usize;
    let Some(&w) = p.inv_mass.get(i) else { return };
    if w == 0.0 {
        return;
    }
    // SAFETY: i is in bounds (checked above) and ours (the caller's contract).
    let (x, previous) = unsafe { (p.x.get(i), p.previous.get(i)) };
    let delta = grab_delta(grab, x, previous, *lambda, w, h);
    *lambda += delta;
    // SAFETY: as above.
    unsafe { p.x.set(i, x + delta * w) };
}
