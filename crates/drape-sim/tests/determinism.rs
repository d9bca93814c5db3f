//! Bit-identical results: twice in a row, and with one or two threads, on the grid fast paths
//! and on the generic (mesh) paths. Every run must have progressed — all its steps taken
//! without a fault and the cloth moved — before two runs are compared, so that identical
//! copies of the initial state can never pass for identical results.

mod common;

use common::*;
use drape_sim::glam::Vec3;
use drape_sim::{IntegratorKind, Material, Materials, MeshSpec, PinSpec, Plane, Simulation, State};

const STEPS: usize = 10;
const DT: f32 = 1.0 / 240.0;

/// Particles a side: 16 900 in all, more than every threshold of the parallel paths
/// (`parallel::PARALLEL_MIN_ITEMS`, `solver::diagonal::PARALLEL_PARTICLES`).
const SIDE: usize = 130;

/// A SIDE × SIDE cloth.
fn grid_cloth(kind: IntegratorKind) -> Simulation {
    sim_of(grid(SIDE, Plane::Xy, Vec3::new(0.0, 1.5, 0.0)), PinSpec::UpperCorners, kind)
}

/// The same cloth's triangles as a mesh: its springs are the mesh's edges and bends, not a
/// grid's families, so every integrator takes its generic path.
fn mesh_cloth(kind: IntegratorKind) -> Simulation {
    let built = grid(SIDE, Plane::Xy, Vec3::new(0.0, 1.5, 0.0));
    let mesh = MeshSpec { positions: built.positions, triangles: built.model.triangles, uv: Vec::new(), mass: 0.2 };
    sim_of(mesh.build().unwrap(), PinSpec::UpperCorners, kind)
}

/// `STEPS` steps in gusty wind, each of which must succeed; the explicit method takes the
/// substeps its stability bound asks for (the springs' damping is light, so that the bound
/// asks for tens of substeps, not the tens of thousands the default 5 N s/m on 6 mg
/// particles would). Asserts the cloth moved: some particle fell by at least a tenth of
/// ½ g t² (the pins hold the cloth, so less than free fall).
fn simulate(make: fn(IntegratorKind) -> Simulation, kind: IntegratorKind) -> State {
    let mut sim = make(kind);
    sim.model.materials = Materials::uniform(Material { stiffness: 486.0, damping: 0.01 });
    sim.control.wind.enabled = true;
    sim.control.wind.gusts = 0.5;
    sim.params.auto_substeps = true;
    let start = sim.state.positions.clone();
    for step in 0..STEPS {
        sim.step(DT).unwrap_or_else(|e| panic!("{kind}: step {step} failed: {e}"));
    }
    assert_eq!(sim.steps(), STEPS as u64, "{kind}");
    let t = STEPS as f32 * DT;
    let fell = start.iter().zip(&sim.state.positions).map(|(a, b)| a.y - b.y).fold(0.0f32, f32::max);
    assert!(fell > 0.1 * 0.5 * 9.81 * t * t, "{kind}: the cloth did not move (largest drop {fell} m)");
    sim.state
}

fn assert_bit_identical(make: fn(IntegratorKind) -> Simulation, what: &str) {
    for kind in [IntegratorKind::BackwardEuler, IntegratorKind::Bdf2, IntegratorKind::Xpbd, IntegratorKind::SymplecticEuler] {
        let first = simulate(make, kind);
        let second = simulate(make, kind);
        let one_thread = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap().install(|| simulate(make, kind));
        let two_threads = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap().install(|| simulate(make, kind));
        for (other, name) in [(&second, "a second run"), (&one_thread, "one thread"), (&two_threads, "two threads")] {
            let same = first
                .positions
                .iter()
                .chain(&first.velocities)
                .zip(other.positions.iter().chain(&other.velocities))
                .all(|(a, b)| a.to_array().map(f32::to_bits) == b.to_array().map(f32::to_bits));
            assert!(same, "{what}, {kind}: {name} differs from the first run");
        }
    }
}

#[test]
fn a_grid_gives_bit_identical_results_for_any_thread_count() {
    assert_bit_identical(grid_cloth, "grid");
}

#[test]
fn a_mesh_gives_bit_identical_results_for_any_thread_count() {
    assert_bit_identical(mesh_cloth, "mesh");
}

/// A SIDE × SIDE sheet lying 5 mm over a turned box, so that its edges and corners meet the
/// cloth's within the first steps (the sharp features' contacts, `sharp_contact`).
fn cloth_on_a_box(kind: IntegratorKind) -> Simulation {
    let mut sim = sim_of(grid(SIDE, Plane::Xz, Vec3::new(0.0, 0.505, 0.0)), PinSpec::None, kind);
    let env = &mut sim.model.environment;
    (env.ground.enabled, env.sphere.enabled) = (false, false);
    let shape = drape_sim::ColliderShape::Box { center: Vec3::new(0.0, 0.25, 0.0), half_extents: Vec3::new(0.3, 0.25, 0.2), rotation: 0.4 };
    env.colliders = vec![drape_sim::Collider::new(shape, drape_sim::ContactMaterial { friction: 0.5, restitution: 0.0 })];
    sim
}

#[test]
fn a_cloth_on_a_box_gives_bit_identical_results_for_any_thread_count() {
    let mut sim = cloth_on_a_box(IntegratorKind::Bdf2);
    let contacts: usize = (0..STEPS).map(|_| sim.step(DT).map(|_| sim.sharp_contacts()).unwrap()).sum();
    assert!(contacts > 0, "the box's edges met the cloth");
    assert_bit_identical(cloth_on_a_box, "cloth on a box");
}
