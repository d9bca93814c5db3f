//! Shared set-up for the physics tests.
#![allow(dead_code)]

pub mod crossings;

use drape_sim::glam::{Vec2, Vec3};
use drape_sim::{Blueprint, GridSpec, IntegratorKind, Material, Materials, PinSpec, Plane, RopeSpec, Simulation};

/// Gravity off, air off, colliders off.
pub fn vacuum(sim: &mut Simulation) {
    let env = &mut sim.model.environment;
    env.gravity = Vec3::ZERO;
    env.air.density = 0.0;
    env.air.damping = 0.0;
    env.ground.enabled = false;
    env.sphere.enabled = false;
}

/// No air, no colliders, gravity on.
pub fn no_air_no_colliders(sim: &mut Simulation) {
    let env = &mut sim.model.environment;
    env.air.density = 0.0;
    env.air.damping = 0.0;
    env.ground.enabled = false;
    env.sphere.enabled = false;
}

/// A simulation whose substeps are exactly (explicit methods) or at least (the others) the
/// `params.substeps` the test sets: the explicit methods' automatic substeps are off, so that
/// tests of a scheme at a given step see that step.
pub fn sim_of(blueprint: Blueprint, pins: PinSpec, kind: IntegratorKind) -> Simulation {
    let mut sim = Simulation::new(blueprint, &pins, Vec3::ZERO, kind).expect("valid test scene");
    sim.params.auto_substeps = false;
    sim
}

/// A single spring of rest length `rest` from a pinned particle 0 to a free particle 1.
pub fn spring_mass(rest: f32, particle_mass: f32, material: Material, kind: IntegratorKind) -> Simulation {
    let rope = RopeSpec { start: Vec3::ZERO, end: Vec3::new(rest, 0.0, 0.0), segments: 1, length: None, mass: 2.0 * particle_mass };
    let mut sim = sim_of(rope.build().unwrap(), PinSpec::First, kind);
    vacuum(&mut sim);
    sim.model.materials = Materials::uniform(material);
    sim
}

pub fn grid(columns: usize, plane: Plane, center: Vec3) -> Blueprint {
    GridSpec { size: Vec2::ONE, columns, rows: columns, mass: 0.2, center, plane }.build().unwrap()
}

/// Steps `steps` times, panicking with the error on failure.
pub fn run(sim: &mut Simulation, dt: f32, steps: usize) {
    for _ in 0..steps {
        sim.step(dt).unwrap_or_else(|e| panic!("{}: {e}", sim.integrator()));
    }
}

/// Every integrator (the tests that run them all choose their substeps with [`safe_substeps`]).
pub const ALL: [IntegratorKind; 6] = IntegratorKind::ALL;

/// Deterministic pseudo-random numbers in [-1, 1).
pub struct Lcg(pub u64);

impl Lcg {
    pub fn next(&mut self) -> f32 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((self.0 >> 40) as f32 / (1u64 << 23) as f32) - 1.0
    }

    pub fn vec3(&mut self) -> Vec3 {
        Vec3::new(self.next(), self.next(), self.next())
    }
}

/// Substeps per step that keep an explicit method inside the forward-Euler stability bound
/// (1 for the unconditionally stable methods, which the caller may raise).
pub fn safe_substeps(sim: &Simulation, dt: f32) -> u32 {
    if sim.integrator().unconditionally_stable() {
        return 1;
    }
    let bound = drape_sim::integrators::explicit_step_bound(&sim.model, &sim.control);
    (dt / (0.8 * bound)).ceil().max(1.0) as u32
}
