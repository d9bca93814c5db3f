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

/// What two Gauss–Seidel orders of the same constraints may leave apart, from the same
/// starting state. The order changes only what each sweep leaves unconverged, the springs'
/// stretch. To first order the two motions differ by that stretch carried along the cloth
/// from the pins, so with every spring within ε_a and ε_b of its rest length a particle lands
/// at most (ε_a + ε_b) times its rest distance from the nearest pin away from its twin, and
/// the centres of mass at most (ε_a + ε_b) R̄ apart, R̄ the mean rest distance from the nearest
/// pin (the cloth's straight-line distance: the shortest path along a grid with diagonal
/// springs). And the orders converge at the same rate per sweep (every spring projected once
/// per sweep): their stretches agree to within half the larger.
struct SweepOrderBound {
    strain: f32,
    pins: Vec<Vec3>,
    rest: Vec<Vec3>,
}

impl SweepOrderBound {
    fn of(sim: &Simulation, a: &drape_sim::Diagnostics, b: &drape_sim::Diagnostics) -> Self {
        let pins = sim.control.pins.iter().map(|p| p.target).collect();
        SweepOrderBound { strain: a.max_stretch + b.max_stretch, pins, rest: sim.state.positions.clone() }
    }

    /// (ε_a + ε_b) times the rest distance of particle `i` from the nearest pin.
    fn particle(&self, i: usize) -> f32 {
        self.strain * self.pins.iter().map(|p| p.distance(self.rest[i])).fold(f32::INFINITY, f32::min)
    }

    fn check_particles(&self, i: usize, a: Vec3, b: Vec3) {
        assert!(a.distance(b) <= self.particle(i), "particle {i}: {a} vs {b} (bound {} m)", self.particle(i));
    }

    fn check_centres(&self, a: Vec3, b: Vec3) {
        let bound = (0..self.rest.len()).map(|i| self.particle(i)).sum::<f32>() / self.rest.len() as f32;
        assert!(a.distance(b) <= bound, "centres of mass {a} vs {b} (bound {bound} m)");
    }

    fn check_stretches(&self, a: f32, b: f32) {
        assert!((a - b).abs() <= 0.5 * a.max(b), "stretches {a} vs {b}");
    }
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
    let bound = SweepOrderBound::of(&sim, &da, &db);
    bound.check_centres(da.center_of_mass, db.center_of_mass);
    bound.check_stretches(da.max_stretch, db.max_stretch);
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
    // The mirror image of the other cloth's run: its sweep runs towards the pins where the
    // first one's runs away from them, another order of the same constraints.
    let mirror = Vec3::new(1.0, 1.0, -1.0);
    let bound = SweepOrderBound::of(&first, &da, &db);
    bound.check_centres(da.center_of_mass, db.center_of_mass * mirror);
    bound.check_stretches(da.max_stretch, db.max_stretch);
    let lowest = |s: &drape_sim::State| (0..s.positions.len()).min_by(|&i, &j| s.positions[i].y.total_cmp(&s.positions[j].y)).unwrap();
    let i = lowest(&a);
    bound.check_particles(i, a.positions[i], b.positions[i % n + n * (n - 1 - i / n)] * mirror);
}

/// How far past its tether (one of those to `anchor`, or any) the farthest particle hangs, m
/// (negative: every tether slack), and the largest coordinate.
fn tether_excess(sim: &Simulation, state: &drape_sim::State, anchor: Option<u32>) -> (f32, f32) {
    let x = &state.positions;
    let excess = sim
        .model
        .tethers()
        .iter()
        .filter(|(_, a, _)| anchor.is_none_or(|k| k == *a))
        .map(|(i, a, l)| x[i as usize].distance(x[a as usize]) - l)
        .fold(f32::NEG_INFINITY, f32::max);
    (excess, x.iter().map(|p| p.abs().max_element()).fold(0.0, f32::max))
}

/// Tethers are projected last in every substep, slot after slot: a particle further than L
/// from its anchor a is put at a + (x − a) L / |x − a|, so after a step it is within the
/// rounding of that projection (a few ulp of the coordinates: 8 ε max |x| allowed) of its
/// last slot's tether — of every tether where each particle has one (more pins than
/// [`drape_sim::tethers::MAX_ANCHORS_EACH`]: each particle hangs from its nearest). Without
/// them the cloth hangs past them: one XPBD sweep per substep gives each constraint the
/// compliance α + h² (w_a + w_b) (Macklin et al. 2016, eq. 18 with λ reset each substep), here
/// 1/5000 + 0.1 m/N instead of 1/5000, so the springs near the pins, carrying a column's
/// weight (0.04 N), stretch by some 20 %; the test asks a hundredth of that, 0.2 % of the
/// shortest tether, of the farthest particle.
#[test]
fn tethers_keep_every_particle_within_its_rest_distance_of_the_pins() {
    for (pins, slots) in [(PinSpec::UpperEdge, 1), (PinSpec::UpperCorners, 2)] {
        let mut sim = hanging_from(48, 8, pins.clone());
        assert_eq!(sim.model.tethers().slots.len(), slots, "{pins:?}");
        let last = (slots > 1).then(|| *sim.model.tethers().anchors.last().unwrap());
        let with = run_with(&sim, &mut Xpbd::default(), 120);
        let (excess, largest) = tether_excess(&sim, &with, last);
        assert!(excess <= 8.0 * f32::EPSILON * largest, "{pins:?}: with tethers a particle is {excess:e} m past its tether");
        sim.params.tethers = false;
        let without = run_with(&sim, &mut Xpbd::default(), 120);
        let (excess, _) = tether_excess(&sim, &without, None);
        let shortest = sim.model.tethers().iter().map(|(_, _, l)| l).fold(f32::INFINITY, f32::min);
        assert!(excess > 0.002 * shortest, "{pins:?}: without tethers the farthest particle is only {excess} m past its tether");
    }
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
    let bound = SweepOrderBound::of(&sim, &da, &db);
    bound.check_centres(da.center_of_mass, db.center_of_mass);
    bound.check_stretches(da.max_stretch, db.max_stretch);
    let corner = |s: &drape_sim::State| s.positions[64 * 64 - 1];
    bound.check_particles(64 * 64 - 1, corner(&one), corner(&generic));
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
