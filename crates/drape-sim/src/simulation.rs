//! The simulation: a model, its state and controls, an integrator, and the safety net.

use glam::Vec3;

use crate::accuracy::AccuracyCheck;
use crate::build::{Blueprint, BuildError, PinSpec};
use crate::contact_step::{Check, MOST_HALVINGS, Stage};
use crate::control::{Control, Grab, Pin};
use crate::diagnostics::{self, Diagnostics};
use crate::error::SimError;
use crate::integrators::{IntegrationParameters, Integrator, IntegratorKind, StepStats};
use crate::model::Model;
use crate::normals;
use crate::parallel;
use crate::pick::{self, Pick, Ray};
use crate::safety::{self, SafetyLimits};
use crate::self_collision::SelfCollision;
use crate::sharp_contact::SharpContacts;
use crate::state::State;

/// Stiffness and damping of the mouse grab spring.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GrabSettings {
    /// N/m.
    pub stiffness: f32,
    /// N s/m.
    pub damping: f32,
}

impl Default for GrabSettings {
    fn default() -> Self {
        GrabSettings { stiffness: 20.0, damping: 0.02 }
    }
}

/// A running cloth simulation.
///
/// Each [`step`](Self::step): the pins turn at the control's turn rate and moved colliders
/// move; fixed particles get the velocity that brings them to their
/// targets by the end of the step; the wind velocity is resolved; the integrator runs
/// (forces → integrate → collide, per substep); XPBD's result is measured against the
/// material's equations every few steps ([`crate::accuracy`]); self-collision resolves the step's motion
/// ([`crate::self_collision`]) — a step it leaves tangled is taken again in halves
/// ([`crate::contact_step`]); fixed particles are placed exactly on their
/// targets; the state is checked (NaN/inf, runaway speed, escape) and, on failure, restored to
/// the state before the step and the failure reported — now and on every later step until
/// [`reset`](Self::reset); finally smooth normals are recomputed.
pub struct Simulation {
    /// Masses, springs, materials, environment.
    pub model: Model,
    /// Positions, velocities, normals.
    pub state: State,
    /// Wind, pin targets, grab.
    pub control: Control,
    /// Substeps, iterations, solver tolerances.
    pub params: IntegrationParameters,
    /// What counts as unstable.
    pub limits: SafetyLimits,
    /// The mouse grab spring.
    pub grab_settings: GrabSettings,
    integrator: Box<dyn Integrator>,
    initial_state: State,
    initial_pins: Vec<u32>,
    backup: State,
    time: f64,
    steps: u64,
    failure: Option<SimError>,
    last_stats: StepStats,
    /// Scratch space of the normals' update: each triangle's cross product.
    faces: Vec<Vec3>,
    self_collision: SelfCollision,
    /// The colliders' sharp edges kept out of the cloth.
    sharp_contacts: SharpContacts,
    /// XPBD's accuracy check ([`crate::accuracy`]).
    accuracy: AccuracyCheck,
    /// Collider moves waiting for the next step ([`Simulation::move_collider`]).
    collider_moves: Vec<Vec3>,
    /// The states between the halves of a step taken again for its self-contacts
    /// ([`crate::contact_step`]), one per halving.
    halves: Vec<State>,
}

impl Simulation {
    /// Starts a simulation of `blueprint` with `pins` fixed and free particles moving at
    /// `velocity`.
    pub fn new(blueprint: Blueprint, pins: &PinSpec, velocity: Vec3, integrator: IntegratorKind) -> Result<Self, BuildError> {
        let Blueprint { mut model, positions } = blueprint;
        let pin_indices = pins.resolve(model.topology, &positions)?;
        model.set_fixed(&pin_indices, &positions, &positions);
        let mut state = State::new(positions, velocity);
        for &i in &pin_indices {
            state.velocities[i as usize] = Vec3::ZERO;
        }
        let mut faces = Vec::new();
        normals::update(&model, &state.positions, &mut state.normals, &mut faces);
        let control = Control { pins: pins_at(&pin_indices, &state.positions), ..Control::default() };
        Ok(Simulation {
            model,
            backup: state.clone(),
            initial_state: state.clone(),
            state,
            control,
            params: IntegrationParameters::default(),
            limits: SafetyLimits::default(),
            grab_settings: GrabSettings::default(),
            integrator: integrator.create(),
            initial_pins: pin_indices,
            time: 0.0,
            steps: 0,
            failure: None,
            last_stats: StepStats::default(),
            faces,
            self_collision: SelfCollision::default(),
            sharp_contacts: SharpContacts::default(),
            accuracy: AccuracyCheck::default(),
            collider_moves: Vec::new(),
            halves: (0..MOST_HALVINGS).map(|_| State::new(Vec::new(), Vec3::ZERO)).collect(),
        })
    }

    /// Advances by `dt` seconds; see the type's documentation for what happens.
    pub fn step(&mut self, dt: f32) -> Result<StepStats, SimError> {
        if let Some(failure) = &self.failure {
            return Err(failure.clone());
        }
        if !(dt > 0.0 && dt.is_finite()) {
            return Err(SimError::InvalidTimeStep(dt));
        }
        self.backup.copy_from(&self.state);
        if self.control.turn_rate != 0.0 {
            self.control.rotate_pins(self.control.turn_rate * dt);
        }
        self.move_colliders(dt);
        for pin in &self.control.pins {
            let i = pin.particle as usize;
            self.state.velocities[i] = (pin.target - self.state.positions[i]) / dt;
        }
        if self.control.wind.enabled {
            let centre = diagnostics::center_of_mass(&self.model, &self.state.positions);
            self.control.wind_velocity = self.control.wind.velocity(self.time as f32, centre);
        } else {
            self.control.wind_velocity = Vec3::ZERO;
        }
        let xpbd = self.integrator.kind() == IntegratorKind::Xpbd;
        // XPBD left to choose its substeps meets the tolerance by itself ([`crate::accuracy`]).
        let adapt = self.xpbd_adapts().then_some(self.params.tolerance);
        if xpbd {
            self.accuracy.before_step(self.time, dt, &self.backup, adapt);
        }
        let params = &IntegrationParameters { substeps: self.params.substeps.max(1) * self.substep_factor(), ..self.params };
        let (integrator, model, state, control) = (&mut self.integrator, &self.model, &mut self.state, &self.control);
        let (limits, faces, start, self_collision) = (&self.limits, &mut self.faces, &self.backup, &mut self.self_collision);
        let sharp = &mut self.sharp_contacts;
        let (accuracy, time, halves) = (&mut self.accuracy, self.time, &mut self.halves);
        // The integrator's step and self-collision (in halves where contacts stay passed
        // through), the pins, the check and the normals: inside the thread pool (one
        // hand-over per step), or on the calling thread for small cloths, which never start a
        // parallel loop.
        let mut step = || {
            if let Some(held) = integrator.held_contacts() {
                self_collision.hold(model, &state.positions, held);
                sharp.hold(model, &state.positions, held);
            }
            if let Some(planes) = integrator.given_planes() {
                planes.clear();
                sharp.planes(model, &state.positions, planes);
            }
            let check = xpbd.then_some(Check { accuracy, time, adapt });
            let mut stage =
                Stage { integrator: integrator.as_mut(), self_collision, sharp, model, control, params, check, limits, retaken: 0 };
            let mut stats = stage.advance(state, start, dt, halves);
            stats.retaken = stage.retaken;
            for pin in &control.pins {
                state.positions[pin.particle as usize] = pin.target;
            }
            let (fault, stretch) = safety::inspect(model, state, limits, control.grab.map(|g| g.particle));
            if adapt.is_some() {
                accuracy.note_stretch(stretch);
            }
            if fault.is_none() {
                normals::update(model, &state.positions, &mut state.normals, faces);
            }
            (stats, fault)
        };
        let (stats, fault) = if model.springs.len() < parallel::PARALLEL_MIN_ITEMS { step() } else { parallel::in_pool(step) };
        if let Some(fault) = fault {
            self.state.copy_from(&self.backup);
            let error = SimError::Unstable { time: self.time, step: self.steps, integrator: self.integrator.kind().name(), fault };
            self.failure = Some(error.clone());
            return Err(error);
        }
        self.time += dt as f64;
        self.steps += 1;
        self.last_stats = stats;
        Ok(stats)
    }

    /// The integrator in use.
    pub fn integrator(&self) -> IntegratorKind {
        self.integrator.kind()
    }

    /// Switches integrator; the state carries over.
    pub fn set_integrator(&mut self, kind: IntegratorKind) {
        if kind != self.integrator.kind() {
            self.integrator = kind.create();
            self.accuracy.forget();
        }
    }

    /// How many times its least substeps XPBD takes while it chooses its own
    /// ([`crate::accuracy`]): a power of two up to [`Self::most_substep_factor`], 1 otherwise.
    pub fn substep_factor(&self) -> u32 {
        if self.xpbd_adapts() { self.accuracy.factor() } else { 1 }
    }

    /// The most times its least substeps XPBD choosing its own may take at the present step
    /// ([`crate::accuracy::most_factor`]: substeps no shorter than
    /// [`crate::accuracy::SHORTEST_SUBSTEP`]).
    pub fn most_substep_factor(&self) -> u32 {
        self.accuracy.most()
    }

    /// Whether the method is XPBD choosing its own substeps.
    fn xpbd_adapts(&self) -> bool {
        self.integrator.kind() == IntegratorKind::Xpbd && self.params.xpbd_adapts()
    }

    /// Simulated time, s.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Steps taken since the start or the last reset.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Moves collider `index` of [`crate::Environment::colliders`] by `delta` over the next
    /// step: during it the collider moves at delta / dt, which friction and restitution act
    /// relative to. Ignored for an index out of range.
    pub fn move_collider(&mut self, index: usize, delta: Vec3) {
        let count = self.model.environment.colliders.len();
        if index < count {
            self.collider_moves.resize(count, Vec3::ZERO);
            self.collider_moves[index] += delta;
        }
    }

    /// Applies the pending collider moves for a step of `dt`; colliders not moved are at rest.
    fn move_colliders(&mut self, dt: f32) {
        let colliders = &mut self.model.environment.colliders;
        self.collider_moves.resize(colliders.len(), Vec3::ZERO);
        for (collider, delta) in colliders.iter_mut().zip(&mut self.collider_moves) {
            collider.velocity = *delta / dt;
            collider.translate(*delta);
            *delta = Vec3::ZERO;
        }
    }

    /// Self-contacts (vertex–face and edge–edge pairs) the last step resolved.
    pub fn self_contacts(&self) -> usize {
        self.self_collision.last_contacts
    }

    /// Contacts of the colliders' sharp edges and corners with the cloth the last step
    /// resolved ([`crate::sharp_contact`]).
    pub fn sharp_contacts(&self) -> usize {
        self.sharp_contacts.last_contacts()
    }

    /// What the last successful step did.
    pub fn last_stats(&self) -> StepStats {
        self.last_stats
    }

    /// The failure that stopped the simulation, if any (cleared by [`reset`](Self::reset)).
    pub fn failure(&self) -> Option<&SimError> {
        self.failure.as_ref()
    }

    /// Energies, stretch, centre of mass of the current state.
    pub fn diagnostics(&self) -> Diagnostics {
        diagnostics::diagnose(&self.model, &self.state.positions, &self.state.velocities)
    }

    /// Back to the initial positions, velocities and pins; clears a failure and the grab.
    /// Materials, environment, wind and solver settings stay as they are.
    pub fn reset(&mut self) {
        self.state.copy_from(&self.initial_state);
        self.model.set_fixed(&self.initial_pins, &self.initial_state.positions, &self.initial_state.positions);
        self.control.pins = pins_at(&self.initial_pins, &self.state.positions);
        self.control.grab = None;
        self.time = 0.0;
        self.steps = 0;
        self.failure = None;
        self.last_stats = StepStats::default();
        self.accuracy.forget();
        self.self_collision.forget();
        self.sharp_contacts.forget();
    }

    /// Changes which particles are fixed; newly fixed particles stay where they are now.
    pub fn set_pins(&mut self, pins: &PinSpec) -> Result<(), BuildError> {
        let indices = pins.resolve(self.model.topology, &self.state.positions)?;
        self.model.set_fixed(&indices, &self.initial_state.positions, &self.state.positions);
        for &i in &indices {
            self.state.velocities[i as usize] = Vec3::ZERO;
        }
        self.control.pins = pins_at(&indices, &self.state.positions);
        if self.control.grab.is_some_and(|g| self.model.fixed[g.particle as usize]) {
            self.control.grab = None;
        }
        Ok(())
    }

    /// Unpins everything: the cloth drops.
    pub fn drop_cloth(&mut self) {
        self.model.set_fixed(&[], &[], &[]);
        self.control.pins.clear();
    }

    /// Moves the fixed particles' targets by `delta`.
    pub fn translate_pins(&mut self, delta: Vec3) {
        self.control.translate_pins(delta);
    }

    /// Rotates the fixed particles' targets about the vertical through their centre
    /// (counter-clockwise seen from above for positive `angle`, radians).
    pub fn rotate_pins(&mut self, angle: f32) {
        self.control.rotate_pins(angle);
    }

    /// What of the cloth `ray` meets first (see [`pick::pick`]; ropes: the particle nearest
    /// the ray within two spring lengths), without grabbing it.
    pub fn pick(&self, ray: Ray) -> Option<Pick> {
        let radius = 2.0 * self.model.springs.first().map_or(0.05, |s| s.rest);
        pick::pick(&self.model, &self.state.positions, ray, radius)
    }

    /// Grabs the free particle under `ray` (see [`pick::pick`]); the grab target starts at the
    /// particle. Returns what was picked, or `None` (and no grab) on a miss or a fixed particle.
    pub fn grab(&mut self, ray: Ray) -> Option<Pick> {
        let hit = self.pick(ray)?;
        if self.model.fixed[hit.particle as usize] {
            return None;
        }
        let GrabSettings { stiffness, damping } = self.grab_settings;
        let target = self.state.positions[hit.particle as usize];
        self.control.grab = Some(Grab { particle: hit.particle, target, stiffness, damping });
        Some(hit)
    }

    /// Moves the grab target (no effect without a grab).
    pub fn move_grab(&mut self, target: Vec3) {
        if let Some(g) = &mut self.control.grab {
            g.target = target;
        }
    }

    /// Lets go.
    pub fn release(&mut self) {
        self.control.grab = None;
    }
}

fn pins_at(indices: &[u32], positions: &[Vec3]) -> Vec<Pin> {
    indices.iter().map(|&i| Pin { particle: i, target: positions[i as usize] }).collect()
}

#[cfg(test)]
mod tests {
    use glam::{Vec2, Vec3};

    use crate::{Collider, ColliderShape, ContactMaterial, GridSpec, IntegratorKind, PinSpec, Plane, Simulation};

    /// A sheet dropped over a box: once a step has found contacts with the box's edges, the
    /// next step hands them to XPBD and the explicit methods to hold inside their substeps.
    /// (What holding does is the integrators' tests; this is the wiring, whose loss the
    /// sheet-over-a-box test's bounds do not catch for the explicit methods. The implicit
    /// methods' planes are taken into their solves and cleared there; without them the
    /// table's corners under BDF2 stayed stretched by the chords.)
    #[test]
    fn the_last_steps_sharp_contacts_are_held_by_the_methods_of_many_substeps() {
        let kinds = [IntegratorKind::Xpbd, IntegratorKind::ForwardEuler, IntegratorKind::AdaptiveEuler, IntegratorKind::SymplecticEuler];
        for kind in kinds {
            let spec =
                GridSpec { size: Vec2::splat(0.6), columns: 8, rows: 8, mass: 0.05, center: Vec3::new(0.0, 0.45, 0.0), plane: Plane::Xz };
            let mut sim = Simulation::new(spec.build().unwrap(), &PinSpec::None, Vec3::ZERO, kind).unwrap();
            let env = &mut sim.model.environment;
            (env.sphere.enabled, env.ground.enabled) = (false, false);
            let shape = ColliderShape::Box { center: Vec3::new(0.0, 0.2, 0.0), half_extents: Vec3::new(0.2, 0.2, 0.15), rotation: 0.0 };
            env.colliders = vec![Collider::new(shape, ContactMaterial { friction: 0.5, restitution: 0.0 })];
            let mut found = false;
            for _ in 0..240 {
                sim.step(1.0 / 240.0).unwrap();
                if found {
                    break;
                }
                found = sim.sharp_contacts() > 0;
            }
            assert!(found, "{kind}: the sheet meets the box's edges");
            let held = sim.integrator.held_contacts().is_some_and(|held| !held.is_empty());
            assert!(held, "{kind}: the last step's contacts with the box's edges were not handed to the integrator");
        }
    }
}
