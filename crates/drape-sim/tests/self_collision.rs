//! Self-collision: a cloth dropped in a heap never passes through itself.

mod common;

use common::crossings::crossing_pairs;
use drape_sim::glam::{Vec2, Vec3};
use drape_sim::{GridSpec, IntegratorKind, PinSpec, Plane, Simulation};

/// A vertical N × N sheet, 1 m square, its lower edge `clearance` above the ground, free.
fn heap(n: usize, kind: IntegratorKind, self_collision: bool) -> Simulation {
    let grid = GridSpec { size: Vec2::ONE, columns: n, rows: n, mass: 0.2, center: Vec3::new(0.0, 0.55, 0.0), plane: Plane::Xy };
    let mut sim = Simulation::new(grid.build().unwrap(), &PinSpec::None, Vec3::ZERO, kind).unwrap();
    sim.model.environment.sphere.enabled = false;
    sim.model.environment.collision.self_collision = self_collision;
    // A small tilt so that the sheet folds over instead of standing on its edge.
    let tilt = drape_sim::glam::Quat::from_rotation_x(0.3);
    let centre = Vec3::new(0.0, 0.55, 0.0);
    for p in &mut sim.state.positions {
        *p = centre + tilt * (*p - centre);
    }
    sim
}

/// Dropped in a heap with self-collision on, the cloth never crosses itself in any frame
/// (counted by the solver-independent helper), where without it the same drop crosses in
/// hundreds of triangle pairs. XPBD and backward Euler; 2 s at 60 frames per second.
#[test]
fn a_heap_never_crosses_itself_with_self_collision_on() {
    for kind in [IntegratorKind::Xpbd, IntegratorKind::BackwardEuler, IntegratorKind::Bdf2] {
        let mut sim = heap(32, kind, true);
        let mut worst = 0;
        for _ in 0..120 {
            for _ in 0..4 {
                sim.step(1.0 / 240.0).unwrap_or_else(|e| panic!("{kind}: {e}"));
            }
            worst = worst.max(crossing_pairs(&sim.state.positions, &sim.model.triangles));
        }
        assert_eq!(worst, 0, "{kind}: the heap crossed itself");
        let low = sim.state.positions.iter().map(|p| p.y).fold(f32::MAX, f32::min);
        assert!(low >= sim.model.environment.ground_level() - 1e-4, "{kind}: {low} below the thickness over the ground");
    }
    let mut without = heap(32, IntegratorKind::Xpbd, false);
    let mut crossed = 0;
    for _ in 0..60 {
        for _ in 0..4 {
            without.step(1.0 / 240.0).unwrap();
        }
        crossed = crossed.max(crossing_pairs(&without.state.positions, &without.model.triangles));
    }
    assert!(crossed > 100, "without self-collision the heap crosses itself ({crossed} pairs): the test sees crossings");
}

/// Self-collision gives bit-identical results with one thread and with two (XPBD choosing its
/// own substeps from its accuracy checks, which decide the same on both).
#[test]
fn self_collision_is_bit_identical_for_any_thread_count() {
    let simulate = || {
        let mut sim = heap(48, IntegratorKind::Xpbd, true);
        let mut contacts = 0;
        for _ in 0..180 {
            sim.step(1.0 / 240.0).unwrap();
            contacts += sim.self_contacts();
        }
        (sim.state.positions, contacts)
    };
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap().install(simulate);
    let two = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap().install(simulate);
    assert!(one.1 > 100, "the run had self-contacts to resolve ({})", one.1);
    assert_eq!(one.1, two.1, "contact counts");
    assert!(one.0.iter().zip(&two.0).all(|(a, b)| a.to_array().map(f32::to_bits) == b.to_array().map(f32::to_bits)), "positions differ");
}
