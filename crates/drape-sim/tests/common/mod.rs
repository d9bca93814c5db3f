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

/// Drops a two-particle body (a rope of one slack-free link) from 1 m above `surface` (the
/// height of the top the surface `setup` makes touch at, before the thickness) and returns the
/// bounce's apex over its drop, both measured from where it touches (surface + thickness).
pub fn bounce_apex(kind: IntegratorKind, setup: impl Fn(&mut drape_sim::Environment), surface: f32) -> f32 {
    let y = surface + 1.0;
    let rope = RopeSpec { start: Vec3::new(0.0, y, 0.0), end: Vec3::new(0.1, y, 0.0), segments: 1, length: None, mass: 0.1 };
    let mut sim = sim_of(rope.build().unwrap(), PinSpec::None, kind);
    sim.model.environment.air.density = 0.0;
    sim.model.environment.sphere.enabled = false;
    setup(&mut sim.model.environment);
    let touch = surface + sim.model.environment.collision.thickness;
    let drop = y - touch;
    let mut bounced = false;
    let mut apex = 0.0f32;
    for _ in 0..8000 {
        sim.step(1.0 / 4000.0).unwrap();
        let (height, vy) = (sim.state.positions[0].y - touch, sim.state.velocities[0].y);
        bounced |= height <= 1e-6;
        if bounced && vy > 0.0 {
            apex = apex.max(height);
        }
    }
    apex / drop
}

/// A 3 × 3 cloth lying on a surface at height `surface` (made by `setup`) and sliding at
/// 2 m/s along x for 0.3 s: its speed, and 2 − μ g t, what Coulomb friction leaves.
pub fn slide(kind: IntegratorKind, mu: f32, setup: impl Fn(&mut drape_sim::Environment), surface: f32) -> (f32, f32) {
    let blueprint = grid(3, Plane::Xz, Vec3::new(0.0, surface, 0.0));
    let mut sim = Simulation::new(blueprint, &PinSpec::None, Vec3::new(2.0, 0.0, 0.0), kind).unwrap();
    sim.model.environment.air.density = 0.0;
    sim.model.environment.sphere.enabled = false;
    setup(&mut sim.model.environment);
    sim.model.materials = Materials::uniform(Material { stiffness: 50.0, damping: 0.05 });
    sim.params.substeps = 8;
    run(&mut sim, 1.0 / 1000.0, 300);
    let v = sim.diagnostics().momentum.x / sim.model.total_mass();
    (v, 2.0 - mu * 9.81 * sim.time() as f32)
}
