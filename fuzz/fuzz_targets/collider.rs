//! Collider meshes: parsing and building never panic; a mesh that builds answers distance
//! queries with finite values at points around it.
#![no_main]

use drape_sim::glam::Vec3;
use drape_sim::{Collider, ColliderShape, ContactMaterial};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(mesh) = drape_scene::mesh_file::parse_collider(data, "fuzz.obj", 1.0, 0.3, Vec3::ZERO) {
        let collider = Collider::new(ColliderShape::Mesh(mesh), ContactMaterial { friction: 0.5, restitution: 0.0 });
        for p in [Vec3::ZERO, Vec3::ONE, Vec3::new(-0.5, 0.2, 3.0)] {
            if let Some(surface) = collider.surface(p, 0.01) {
                assert!(surface.distance.is_finite() && surface.normal.is_finite(), "{surface:?} at {p}");
            }
        }
    }
});
