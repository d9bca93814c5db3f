//! Micro-benchmarks: the force pass, one step of each integrator and a CG solve, on the
//! benchmark cloth (64 × 64, 1 m, 0.2 kg, ks = 5000 N/m) hanging from two corners.
//! Run with `cargo bench -p drape-sim`.

use criterion::{Criterion, criterion_group, criterion_main};
use drape_sim::forces::spring::{SpringFrame, stiffness_block};
use drape_sim::forces::{self, ForceBuffers, ForceSet};
use drape_sim::glam::{Mat3, Vec2, Vec3};
use drape_sim::solver::cg::{self, CgWorkspace, Problem};
use drape_sim::solver::{BlockSystem, Row};
use drape_sim::{GridSpec, IntegratorKind, Material, Materials, PinSpec, Plane, Simulation};

const N: usize = 64;

/// The cloth a sixth of a second into its fall (springs stretched), then switched to `kind`.
fn cloth(kind: IntegratorKind) -> Simulation {
    let grid = GridSpec { size: Vec2::ONE, columns: N, rows: N, mass: 0.2, center: Vec3::new(0.0, 1.0, 0.0), plane: Plane::Xz };
    let mut sim = Simulation::new(grid.build().unwrap(), &PinSpec::UpperCorners, Vec3::ZERO, IntegratorKind::BackwardEuler).unwrap();
    let stiff = Material { stiffness: 5000.0, damping: 0.2 };
    sim.model.materials = Materials { structural: stiff, shear: stiff, bending: Material { stiffness: 500.0, damping: 0.02 } };
    sim.model.environment.air.density = 0.0;
    sim.model.environment.sphere.enabled = false;
    sim.params.substeps = 4;
    for _ in 0..10 {
        sim.step(1.0 / 60.0).unwrap();
    }
    sim.set_integrator(kind);
    sim.params.substeps = 1;
    sim
}

fn force_pass(c: &mut Criterion) {
    let sim = cloth(IntegratorKind::SymplecticEuler);
    let mut buffers = ForceBuffers::default();
    c.bench_function("force pass 64x64", |b| {
        b.iter(|| forces::accumulate(&sim.model, &sim.state.positions, &sim.state.velocities, &sim.control, ForceSet::ALL, &mut buffers))
    });
}

fn integrator_steps(c: &mut Criterion) {
    let mut group = c.benchmark_group("one step 64x64");
    for kind in IntegratorKind::ALL {
        let mut sim = cloth(kind);
        // Explicit methods at a step they are stable at; the others at 1/240 s.
        let dt = if kind.unconditionally_stable() { 1.0 / 240.0 } else { 2e-5 };
        group.bench_function(kind.name(), |b| {
            b.iter(|| {
                if sim.step(dt).is_err() {
                    sim.reset();
                }
            })
        });
    }
    group.finish();
}

fn cg_solve(c: &mut Criterion) {
    let sim = cloth(IntegratorKind::BackwardEuler);
    let (model, x) = (&sim.model, &sim.state.positions);
    let h = 1.0 / 60.0f32;
    let mut system = BlockSystem::default();
    system.fit(model.particle_count(), model.springs.len());
    for (s, block) in model.springs.iter().zip(&mut system.coupling) {
        let k = stiffness_block(SpringFrame::new(x[s.a as usize], x[s.b as usize]), s.rest, model.materials.get(s.kind).stiffness);
        *block = k * (h * h);
    }
    for i in 0..model.particle_count() {
        let mut diagonal = Mat3::from_diagonal(Vec3::splat(model.mass[i]));
        for e in model.spring_incidence().of(i) {
            diagonal += system.coupling[e.element as usize];
        }
        system.rows[i] = if model.fixed[i] { Row::default() } else { Row { diagonal, inverse: diagonal.inverse() } };
    }
    let b: Vec<Vec3> = (0..model.particle_count()).map(|i| Vec3::new(0.0, -9.81 * model.mass[i] * h, 0.0)).collect();
    let problem = Problem { system: &system, incidence: model.spring_incidence(), springs: &model.springs, constrained: &model.fixed };
    let mut workspace = CgWorkspace::default();
    c.bench_function("CG solve 64x64 (to 1e-4)", |bench| {
        bench.iter(|| {
            let mut dv = vec![Vec3::ZERO; b.len()];
            cg::solve(&problem, &b, &mut dv, 1e-4, 0.0, 500, &mut workspace)
        })
    });
}

criterion_group!(benches, force_pass, integrator_steps, cg_solve);
criterion_main!(benches);
