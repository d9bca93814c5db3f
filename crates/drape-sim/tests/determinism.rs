//! Bit-identical results: twice in a row, and with one or two threads.

mod common;

use common::*;
use drape_sim::glam::Vec3;
use drape_sim::{PinSpec, Plane, State};

/// A 100 × 100 cloth (large enough for the parallel paths) in wind, 10 steps.
fn simulate(kind: drape_sim::IntegratorKind) -> State {
    let mut sim = sim_of(grid(100, Plane::Xy, Vec3::new(0.0, 1.5, 0.0)), PinSpec::UpperCorners, kind);
    sim.control.wind.enabled = true;
    sim.control.wind.gusts = 0.5;
    sim.params.substeps = safe_substeps(&sim, 1.0 / 240.0).min(4);
    for _ in 0..10 {
        let _ = sim.step(1.0 / 240.0);
    }
    sim.state
}

#[test]
fn same_scene_gives_bit_identical_results_for_any_thread_count() {
    for kind in [drape_sim::IntegratorKind::BackwardEuler, drape_sim::IntegratorKind::Xpbd, drape_sim::IntegratorKind::SymplecticEuler] {
        let first = simulate(kind);
        let second = simulate(kind);
        let one_thread = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap().install(|| simulate(kind));
        let two_threads = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap().install(|| simulate(kind));
        for other in [&second, &one_thread, &two_threads] {
            let same =
                first.positions.iter().zip(&other.positions).all(|(a, b)| a.to_array().map(f32::to_bits) == b.to_array().map(f32::to_bits));
            assert!(same, "{kind}: positions differ between runs");
        }
    }
}
