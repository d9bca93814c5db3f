//! Micro-benchmarks: the force pass, one step of each integrator and a CG solve, on the
//! benchmark cloth (64 × 64, 1 m, 0.2 kg, ks = 5000 N/m) hanging from two corners.
//! Run with `cargo bench -p drape-sim`.

use criterion::{Criterion, criterion_group, criterion_main};
use drape_sim::forces::{self, ForceBuffers, ForceSet};
use drape_sim::glam::{Vec2, Vec3};
use drape_sim::soa::Soa;
use drape_sim::solver::Operator;
use drape_sim::solver::multigrid::{Hierarchy, SystemScale};
use drape_sim::solver::pcg::{self, PcgWorkspace};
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
    let model = &sim.model;
    let h = 1.0 / 60.0f32;
    let scale = SystemScale { inertia: 1.0, damping: h, stiffness: h * h };
    let mut x = Soa::default();
    x.load(&sim.state.positions);
    let mut operator = Operator::for_model(model);
    operator.assemble(model, &x, None, scale, None);
    operator.diagonal_mut().finish(|i| model.mass[i]);
    let mut hierarchy = Hierarchy::build(model, &operator).expect("a grid has coarse levels");
    hierarchy.assemble(&operator, scale);
    let mut b = Soa::default();
    b.load(
        &(0..model.particle_count())
            .map(|i| if model.fixed[i] { Vec3::ZERO } else { Vec3::new(0.0, -9.81 * model.mass[i] * h * h, 0.0) })
            .collect::<Vec<_>>(),
    );
    let mut workspace = PcgWorkspace::default();
    let mut group = c.benchmark_group("CG solve 64x64 (to 1e-4)");
    group.bench_function("block Jacobi", |bench| {
        bench.iter(|| {
            let mut dx = Soa::default();
            dx.zero(b.x.len());
            let mut apply = |p: &Soa, q: &mut Soa| operator.apply(model, p, q);
            let mut jacobi = |r: &Soa, z: &mut Soa| operator.diagonal().jacobi(1.0, r, z);
            pcg::solve(&mut apply, &mut jacobi, &b, &mut dx, 1e-4, 0.0, 2000, &mut workspace)
        })
    });
    group.bench_function("multigrid", |bench| {
        bench.iter(|| {
            let mut dx = Soa::default();
            dx.zero(b.x.len());
            let mut apply = |p: &Soa, q: &mut Soa| operator.apply(model, p, q);
            let mut v_cycle = |r: &Soa, z: &mut Soa| hierarchy.precondition(model, &operator, r, z);
            pcg::solve(&mut apply, &mut v_cycle, &b, &mut dx, 1e-4, 0.0, 2000, &mut workspace)
        })
    });
    group.finish();
}

criterion_group!(benches, force_pass, integrator_steps, cg_solve);
criterion_main!(benches);
