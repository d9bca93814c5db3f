//! No particle ends a step inside a collider.

mod common;

use common::*;
use drape_sim::glam::Vec3;
use drape_sim::{PinSpec, Plane};

/// A tablecloth dropped on the sphere: after every step every free particle is above the
/// ground and outside the sphere (to 1e-5 m), for every integrator.
#[test]
fn no_particle_ends_a_step_inside_ground_or_sphere() {
    for kind in ALL {
        let mut sim = sim_of(grid(12, Plane::Xz, Vec3::new(0.0, 1.2, 0.6)), PinSpec::None, kind);
        sim.params.substeps = safe_substeps(&sim, 1.0 / 120.0).max(2);
        let env = sim.model.environment.clone();
        let mut touched_sphere = false;
        for _ in 0..240 {
            sim.step(1.0 / 120.0).unwrap_or_else(|e| panic!("{kind}: {e}"));
            for (i, p) in sim.state.positions.iter().enumerate() {
                assert!(p.y >= env.ground.height - 1e-5, "{kind}: particle {i} below ground at {p}");
                let d = p.distance(env.sphere.center);
                assert!(d >= env.sphere.radius - 1e-5, "{kind}: particle {i} inside sphere ({d})");
                touched_sphere |= d < env.sphere.radius + 0.01;
            }
        }
        assert!(touched_sphere, "{kind}: the cloth reached the sphere");
    }
}
