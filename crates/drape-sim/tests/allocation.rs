//! A step allocates nothing once its buffers exist (checked with a counting allocator).

mod common;

use common::*;
use drape_sim::glam::Vec3;
use drape_sim::{PinSpec, Plane, Ray};

#[global_allocator]
static GLOBAL: drape_sim::alloc_count::Counting = drape_sim::alloc_count::Counting;

use drape_sim::alloc_count::allocations;

/// Every integrator, with wind, contacts and a grab active: after two warm-up steps, further
/// steps make no allocation on the stepping thread (small cloths run on it entirely).
#[test]
fn steps_allocate_nothing_after_warm_up() {
    for kind in ALL {
        let mut sim = sim_of(grid(16, Plane::Xy, Vec3::new(0.0, 1.0, 0.4)), PinSpec::UpperCorners, kind);
        sim.control.wind.enabled = true;
        sim.control.wind.gusts = 0.5;
        sim.params.substeps = safe_substeps(&sim, 1.0 / 240.0);
        sim.grab(Ray { origin: Vec3::new(0.0, 0.8, 3.0), direction: Vec3::NEG_Z }).expect("grab");
        sim.move_grab(Vec3::new(0.2, 0.8, 0.8));
        run(&mut sim, 1.0 / 240.0, 2);
        let before = allocations();
        run(&mut sim, 1.0 / 240.0, 20);
        let made = allocations() - before;
        assert_eq!(made, 0, "{kind}: {made} allocations in 20 steps");
    }
}
