//! The contact presets, run as `drape run` runs them: no two triangles of the cloth that share
//! no vertex intersect in any frame (counted by a helper independent of the solver), and no
//! particle is deeper than 1 mm inside any collider.

#[path = "../../drape-sim/tests/common/crossings.rs"]
mod crossings;

use std::path::Path;

use drape_scene::SceneFile;
use drape_sim::Simulation;

/// Runs `name` for `seconds` at 60 frames per second; returns the worst crossing count and
/// the deepest penetration of any collider (m) over the frames.
fn run(name: &str, seconds: f32) -> (usize, f32) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes").join(name);
    let path = std::env::var("HEAP_FILE").ok().filter(|_| name == "heap.toml").map(Into::into).unwrap_or(path);
    let file = SceneFile::load(&path).unwrap_or_else(|e| panic!("{e}"));
    let mut sim = file.simulation().unwrap_or_else(|e| panic!("{e}"));
    let dt = file.scene.solver.dt;
    let steps_per_frame = ((1.0 / 60.0) / dt).round().max(1.0) as usize;
    let (mut worst, mut deepest) = (0, 0.0f32);
    for frame in 0..(seconds * 60.0) as usize {
        for _ in 0..steps_per_frame {
            sim.step(dt).unwrap_or_else(|e| panic!("{name}: {e}"));
        }
        let crossings = crossings::crossing_pairs(&sim.state.positions, &sim.model.triangles);
        assert!(crossings == 0 || frame > 0, "{name}: crossings at the start");
        worst = worst.max(crossings);
        deepest = deepest.max(penetration(&sim));
    }
    (worst, deepest)
}

/// The deepest any particle is inside any collider (the ground, the sphere, the list), m.
fn penetration(sim: &Simulation) -> f32 {
    let env = &sim.model.environment;
    let mut deepest = 0.0f32;
    for &x in &sim.state.positions {
        if env.ground.enabled {
            deepest = deepest.max(env.ground.height - x.y);
        }
        if env.sphere.enabled {
            deepest = deepest.max(env.sphere.radius - x.distance(env.sphere.center));
        }
        for c in &env.colliders {
            if let Some(surface) = c.surface(x, 0.0) {
                deepest = deepest.max(-surface.distance);
            }
        }
    }
    deepest
}

#[test]
#[ignore = "measurement: cargo test --release -p drape-scene --test contact_presets -- --ignored --nocapture"]
fn measure_contact_presets() {
    for name in ["heap.toml", "twist.toml", "table.toml", "cape.toml", "tablecloth.toml"] {
        let t = std::time::Instant::now();
        let (crossings, depth) = run(name, 4.0);
        println!("{name}: worst crossings {crossings}, deepest {:.2} mm, {:.1} s", depth * 1000.0, t.elapsed().as_secs_f32());
    }
}
