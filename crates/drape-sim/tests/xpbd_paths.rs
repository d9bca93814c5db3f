//! XPBD's two sweeps (vectorised grid sweep and generic coloured sweep) solve the same
//! constraints, and tethers keep a hanging cloth from sagging past its material's stretch.

mod common;

use common::*;
use drape_sim::glam::Vec3;
use drape_sim::integrators::Xpbd;
use drape_sim::{Integrator, IntegratorKind, MeshSpec, PinSpec, Plane, Simulation};

/// The benchmark cloth (1 m, 0.2 kg, ks = 5000 N/m) at N × N, flat at 1 m, two corners pinned.
fn hanging(n: usize, substeps: u32) -> Simulation {
    hanging_from(n, substeps, PinSpec::UpperCorners)
}

/// [`hanging`] with other pins.
fn hanging_from(n: usize, substeps: u32, pins: PinSpec) -> Simulation {
    let mut sim = sim_of(grid(n, Plane::Xz, Vec3::new(0.0, 1.0, 0.0)), pins, IntegratorKind::Xpbd);
    no_air_no_colliders(&mut sim);
    let stiff = drape_sim::Material { stiffness: 5000.0, damping: 0.2 };
    sim.model.materials =
        drape_sim::Materials { structural: stiff, shear: stiff, bending: drape_sim::Material { stiffness: 500.0, damping: 0.02 } };
    sim.params.substeps = substeps;
    sim.params.tethers = true;
    sim
}

/// Steps `integrator` directly on `sim`'s model (pins stay put, so no pin targets move).
fn run_with(sim: &Simulation, integrator: &mut Xpbd, steps: usize) -> drape_sim::State {
    let mut state = sim.state.clone();
    for _ in 0..steps {
        integrator.step(&sim.model, &mut state, &sim.control, &sim.params, 1.0 / 60.0);
    }
    state
}

#[test]
fn grid_sweep_and_generic_sweep_agree_on_a_hanging_cloth() {
    let sim = hanging(24, 8);
    let mut fast = Xpbd::default();
    let mut generic = Xpbd::generic();
    let a = run_with(&sim, &mut fast, 60);
    let b = run_with(&sim, &mut generic, 60);
    assert!(fast.uses_grid_sweep() && !generic.uses_grid_sweep());
    let (da, db) = (
        drape_sim::diagnostics::diagnose(&sim.model, &a.positions, &a.velocities),
        drape_sim::diagnostics::diagnose(&sim.model, &b.positions, &b.velocities),
    );
    // Same constraints, same starting state, different Gauss-Seidel order: the order changes
    // only what each sweep leaves unconverged, the springs' stretch. The model: to first order
    // the two motions differ by that stretch carried along the cloth from the pins, so with
    // every spring within ε_a and ε_b of its rest length a particle lands at most
    // (ε_a + ε_b) times its distance from the nearest pin away from its twin, and the centres
    // of mass at most (ε_a + ε_b) R̄ apart, R̄ the mean rest distance
    // from the nearest pin (the cloth's straight-line distance: the shortest path along a grid
    // with diagonal springs). And the orders converge at the same rate per sweep (every spring
    // projected once per sweep): their stretches agree to within half the larger.
    let pins: Vec<Vec3> = sim.control.pins.iter().map(|p| p.target).collect();
    let reach = sim.state.positions.iter().map(|x| pins.iter().map(|p| p.distance(*x)).fold(f32::INFINITY, f32::min)).sum::<f32>()
        / sim.model.particle_count() as f32;
    let bound = (da.max_stretch + db.max_stretch) * reach;
    assert!(da.center_of_mass.distance(db.center_of_mass) < bound, "{} vs {} (bound {bound} m)", da.center_of_mass, db.center_of_mass);
    assert!((da.max_stretch - db.max_stretch).abs() < 0.5 * da.max_stretch.max(db.max_stretch), "{} vs {}", da.max_stretch, db.max_stretch);
    assert!(a.positions.iter().all(|p| p.is_finite()));
}

#[test]
fn a_cloth_pinned_at_its_last_row_hangs_like_its_mirror_image() {
    // Pinned at the corners of its last row (z = +0.5) instead of its first (z = −0.5), the
    // cloth is the mirror image z → −z of the usual one. The grid sweep runs along columns
    // from row 0 whichever edge holds the pins (towards them here, away from them usually):
    // both orders carry a correction along the whole column, so the two cloths hang alike.
    let n = 64;
    let first = hanging(n, 6);
    let last_row = (n * (n - 1)) as u32;
    let last = hanging_from(n, 6, PinSpec::Indices(vec![last_row, last_row + n as u32 - 1]));
    let a = run_with(&first, &mut Xpbd::default(), 120);
    let b = run_with(&last, &mut Xpbd::default(), 120);
    let (da, db) = (
        drape_sim::diagnostics::diagnose(&first.model, &a.positions, &a.velocities),
        drape_sim::diagnostics::diagnose(&last.model, &b.positions, &b.velocities),
    );
    let mirrored = db.center_of_mass * Vec3::new(1.0, 1.0, -1.0);
    assert!(da.center_of_mass.distance(mirrored) < 0.005, "{} vs mirrored {mirrored}", da.center_of_mass);
    assert!((da.max_stretch - db.max_stretch).abs() < 0.01, "stretch {} vs {}", da.max_stretch, db.max_stretch);
    assert!(da.max_stretch.max(db.max_stretch) < 0.08, "stretch {} and {}", da.max_stretch, db.max_stretch);
}

#[test]
fn tethers_hold_a_large_cloth_near_its_material_stretch() {
    // ks = 5000 N/m holds 0.2 kg at about 1 % stretch; without tethers eight substeps of one
    // sweep leave a 48 × 48 cloth sagging far past that.
    let mut sim = hanging(48, 8);
    let with = run_with(&sim, &mut Xpbd::default(), 120);
    sim.params.tethers = false;
    let without = run_with(&sim, &mut Xpbd::default(), 120);
    let stretch = |s: &drape_sim::State| drape_sim::diagnostics::diagnose(&sim.model, &s.positions, &s.velocities).max_stretch;
    assert!(stretch(&with) < 0.05, "with tethers: {}", stretch(&with));
    assert!(stretch(&without) > 2.0 * stretch(&with), "without {} vs with {}", stretch(&without), stretch(&with));
}

#[test]
fn a_cloth_given_as_a_mesh_takes_the_generic_sweep_and_stays_deterministic() {
    let blueprint = grid(100, Plane::Xy, Vec3::new(0.0, 1.5, 0.0));
    let mesh = MeshSpec { positions: blueprint.positions.clone(), triangles: blueprint.model.triangles.clone(), uv: Vec::new(), mass: 0.2 };
    let simulate = || {
        let mut sim = sim_of(mesh.build().unwrap(), PinSpec::Indices(vec![0, 99]), IntegratorKind::Xpbd);
        let stiff = drape_sim::Material { stiffness: 5000.0, damping: 0.2 };
        sim.model.materials = drape_sim::Materials::uniform(stiff);
        sim.params.substeps = 8;
        sim.params.tethers = true;
        assert_eq!(sim.model.tethers().len(), 2 * (100 * 100 - 2), "tethers from both pins along the mesh");
        for _ in 0..10 {
            sim.step(1.0 / 60.0).unwrap();
        }
        sim.state.positions
    };
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap().install(simulate);
    let two = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap().install(simulate);
    assert!(one.iter().zip(&two).all(|(a, b)| a.to_array().map(f32::to_bits) == b.to_array().map(f32::to_bits)));
}

#[test]
fn several_sweeps_with_tethers_and_a_grab_agree_across_sweeps_and_thread_counts() {
    // Three sweeps per substep (tethers between them), a grab pulling a free corner, a cloth
    // large enough to run its phases in parallel.
    let mut sim = hanging(64, 8);
    sim.params.iterations = 3;
    sim.control.grab = Some(drape_sim::Grab { particle: 64 * 64 - 1, target: Vec3::new(0.8, 0.5, 0.3), stiffness: 20.0, damping: 0.02 });
    let pool = |threads: usize| rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    let one = pool(1).install(|| run_with(&sim, &mut Xpbd::default(), 30));
    let two = pool(2).install(|| run_with(&sim, &mut Xpbd::default(), 30));
    let bits = |s: &drape_sim::State| s.positions.iter().flat_map(|p| p.to_array().map(f32::to_bits)).collect::<Vec<_>>();
    assert_eq!(bits(&one), bits(&two), "the grid path's result does not depend on the thread count");
    let generic = pool(2).install(|| run_with(&sim, &mut Xpbd::generic(), 30));
    let (da, db) = (
        drape_sim::diagnostics::diagnose(&sim.model, &one.positions, &one.velocities),
        drape_sim::diagnostics::diagnose(&sim.model, &generic.positions, &generic.velocities),
    );
    // The grid sweep runs along columns in row order, which carries the cloth's weight to the
    // pins faster than the colour order: with three sweeps per substep the generic sweep's
    // cloth sags about a centimetre more after half a second.
    assert!(da.center_of_mass.distance(db.center_of_mass) < 0.02, "{} vs {}", da.center_of_mass, db.center_of_mass);
    let corner = |s: &drape_sim::State| s.positions[64 * 64 - 1];
    assert!(corner(&one).distance(corner(&generic)) < 0.02, "{} vs {}", corner(&one), corner(&generic));
    // The grab pulled the corner towards its target (it started at (0.5, 1, 0.5)).
    assert!(corner(&one).distance(Vec3::new(0.8, 0.5, 0.3)) < Vec3::new(0.5, 1.0, 0.5).distance(Vec3::new(0.8, 0.5, 0.3)));
    assert!(one.positions.iter().all(|p| p.is_finite()));
}

#[test]
fn wide_vectors_change_no_bit_of_a_step() {
    // The vectorised loops run with AVX2 where the CPU has it; both builds of them must give
    // the same bits (nothing is contracted into fused multiply-adds).
    let bits =
        |s: &drape_sim::State| s.positions.iter().chain(&s.velocities).flat_map(|p| p.to_array().map(f32::to_bits)).collect::<Vec<_>>();
    let run = |kind: IntegratorKind| {
        let mut sim = hanging(40, 8);
        sim.control.grab =
            Some(drape_sim::Grab { particle: 40 * 40 - 1, target: Vec3::new(0.8, 0.5, 0.3), stiffness: 20.0, damping: 0.02 });
        sim.set_integrator(kind);
        if kind == IntegratorKind::SymplecticEuler {
            // Within the explicit stability bound, as the benchmark runs it.
            let bound = drape_sim::integrators::explicit_step_bound(&sim.model, &sim.control);
            sim.params.substeps = (1.0 / (60.0 * 0.8 * bound)).ceil() as u32;
        }
        for _ in 0..10 {
            sim.step(1.0 / 60.0).unwrap();
        }
        bits(&sim.state)
    };
    drape_sim::simd::set_wide(true);
    if drape_sim::simd::describe() != "AVX2" {
        // Both runs would take the SSE2 loops: the comparison would prove nothing.
        eprintln!("wide_vectors_change_no_bit_of_a_step: SKIPPED, this CPU has no AVX2 and FMA");
        return;
    }
    for kind in [IntegratorKind::Xpbd, IntegratorKind::SymplecticEuler, IntegratorKind::Bdf2] {
        drape_sim::simd::set_wide(false);
        let baseline = run(kind);
        drape_sim::simd::set_wide(true);
        assert_eq!(run(kind), baseline, "{kind:?} with {}", drape_sim::simd::describe());
    }
}
