//! Collider meshes: parsing and building never panic; a mesh that builds answers distance
//! queries (from a point at rest and from one coming from elsewhere, which an open mesh's
//! two sides tell apart) with finite values at points around it, and its sharp edges, rims
//! and corners measure a cloth edge or point near them with finite values.
#![no_main]

use drape_sim::glam::Vec3;
use drape_sim::{Collider, ColliderShape, ContactMaterial};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(mesh) = drape_scene::mesh_file::parse_collider(data, "fuzz.obj", 1.0, 0.3, Vec3::ZERO) {
        let collider = Collider::new(ColliderShape::Mesh(mesh), ContactMaterial { friction: 0.5, restitution: 0.0 });
        let finite = |s: Option<(f32, Vec3)>| s.is_none_or(|(d, n)| d.is_finite() && n.is_finite());
        for p in [Vec3::ZERO, Vec3::ONE, Vec3::new(-0.5, 0.2, 3.0)] {
            for start in [p, p + Vec3::new(0.01, 0.02, -0.01)] {
                if let Some(surface) = collider.surface_from(p, start, 0.01) {
                    assert!(surface.distance.is_finite() && surface.normal.is_finite(), "{surface:?} at {p} from {start}");
                }
            }
        }
        let (lo, hi) = collider.bounds();
        let (mut edges, mut corners) = (Vec::new(), Vec::new());
        collider.sharp_edges_near(lo, hi, &mut edges);
        collider.sharp_corners_near(lo, hi, &mut corners);
        for e in edges.iter().take(64) {
            let point = 0.5 * (e.a + e.b);
            let (p, q) = (point + Vec3::new(0.01, 0.004, -0.003), point - Vec3::new(0.01, 0.02, 0.002));
            assert!(finite(e.chord_separation(point, p, q, 0.5)), "{e:?}");
        }
        for c in corners.iter().take(64) {
            assert!(finite(c.separation(Vec3::ZERO)) && finite(c.separation(Vec3::splat(0.003))), "{c:?}");
        }
    }
});
