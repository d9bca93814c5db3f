//! Scene files: parsing and validation never panic; a scene that validates serialises back
//! to TOML that parses to the same scene, and (when small) builds and steps without panicking.
#![no_main]

use drape_scene::Scene;
use drape_scene::schema::Shape;
use libfuzzer_sys::fuzz_target;

/// Largest cloth the target builds and steps (bigger ones only parse, to keep runs fast).
const MAX_STEPPED_PARTICLES: u64 = 400;

fuzz_target!(|data: &[u8]| {
    let Ok(source) = std::str::from_utf8(data) else { return };
    let Ok(scene) = Scene::parse(source, "fuzz.toml") else { return };
    let again = Scene::parse(&scene.to_toml(), "round-trip.toml").expect("a valid scene's TOML is valid");
    assert_eq!(again, scene, "TOML round trip changed the scene");
    let particles = match scene.cloth.shape {
        Shape::Grid => scene.cloth.resolution[0].saturating_mul(scene.cloth.resolution[1]),
        Shape::Rope => scene.cloth.segments.saturating_add(1),
        Shape::Mesh => 0,
    };
    if particles > MAX_STEPPED_PARTICLES {
        return;
    }
    // Mesh paths are resolved against an empty folder: the file is missing, which must be an error.
    if let Ok(mut sim) = scene.simulation(std::path::Path::new("/nonexistent-fuzz-dir"), "fuzz.toml") {
        for _ in 0..3 {
            let _ = sim.step(scene.solver.dt);
        }
    }
});
