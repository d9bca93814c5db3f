//! Lumped masses: each particle carries the mass of the part of the cloth around it.
//!
//! A cloth of uniform areal density ρ = mass / area gives each particle ρ times its share of
//! the area (Baraff & Witkin 1998 §2.2; the lumped mass matrix of linear triangles): a third
//! of every triangle it is a corner of. Grids use a quarter of every quad it is a corner of —
//! the average of the barycentric thirds over the quad's two possible diagonals — so that
//! the alternating diagonals of [`super::GridSpec`] do not make a checkerboard of heavy and
//! light particles. A rope gives each particle half of each segment it ends (ρ per metre).
//! Edge and corner particles thus carry half and a quarter of an interior one's mass, and a
//! mesh with small triangles in one place is no heavier there per square metre.

use glam::Vec3;

/// Particle masses of a triangle mesh of total mass `mass`: ρ · (area of its triangles) / 3.
///
/// Vertices in no triangle (stray points of an OBJ file) get the mean share, and the whole is
/// scaled back to `mass`, so that every particle has a positive mass.
pub fn by_triangle_area(positions: &[Vec3], triangles: &[[u32; 3]], mass: f32) -> Vec<f32> {
    let mut share = vec![0.0f64; positions.len()];
    for t in triangles {
        let [a, b, c] = t.map(|i| positions[i as usize]);
        let third = (b - a).cross(c - a).length() as f64 / 6.0;
        for &i in t {
            share[i as usize] += third;
        }
    }
    normalise(share, mass)
}

/// Particle masses of a `columns × rows` grid at `positions` of total mass `mass`:
/// ρ · (area of its quads) / 4.
pub fn by_quad_area(positions: &[Vec3], columns: usize, rows: usize, mass: f32) -> Vec<f32> {
    let mut share = vec![0.0f64; positions.len()];
    let id = |r: usize, c: usize| r * columns + c;
    for r in 0..rows - 1 {
        for c in 0..columns - 1 {
            let corners = [id(r, c), id(r, c + 1), id(r + 1, c + 1), id(r + 1, c)];
            let [p, q, s, t] = corners.map(|i| positions[i]);
            // The quad's area as half the cross product of its diagonals (exact when planar).
            let quarter = (s - p).cross(t - q).length() as f64 / 8.0;
            for i in corners {
                share[i] += quarter;
            }
        }
    }
    normalise(share, mass)
}

/// Particle masses of a chain with segment lengths `segments` and total mass `mass`:
/// ρ · (half of each segment it ends), ρ per metre.
pub fn by_segment_length(segments: &[f32], mass: f32) -> Vec<f32> {
    let mut share = vec![0.0f64; segments.len() + 1];
    for (i, &l) in segments.iter().enumerate() {
        share[i] += 0.5 * l as f64;
        share[i + 1] += 0.5 * l as f64;
    }
    normalise(share, mass)
}

/// Scales the shares to sum to `mass`; shares of zero get the mean positive share first.
fn normalise(mut share: Vec<f64>, mass: f32) -> Vec<f32> {
    let positive: Vec<f64> = share.iter().copied().filter(|&s| s > 0.0).collect();
    let mean = if positive.is_empty() { 1.0 } else { positive.iter().sum::<f64>() / positive.len() as f64 };
    for s in &mut share {
        if s.is_nan() || *s <= 0.0 {
            *s = mean;
        }
    }
    let total: f64 = share.iter().sum();
    share.iter().map(|&s| (s / total * mass as f64) as f32).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_corners_edges_and_interior_carry_a_quarter_a_half_and_all_of_a_quad() {
        let (columns, rows) = (4, 3);
        let positions: Vec<Vec3> = (0..rows).flat_map(|r| (0..columns).map(move |c| Vec3::new(c as f32, r as f32, 0.0))).collect();
        let m = by_quad_area(&positions, columns, rows, 6.0); // 6 quads of 1 m², 1 kg/m²
        let expected = [0.25, 0.5, 0.5, 0.25, 0.5, 1.0, 1.0, 0.5, 0.25, 0.5, 0.5, 0.25];
        for (i, (&got, want)) in m.iter().zip(expected).enumerate() {
            assert!((got - want).abs() < 1e-6, "particle {i}: {got} kg, expected {want}");
        }
    }

    #[test]
    fn a_mesh_of_uneven_triangles_has_uniform_density() {
        // A unit square split into one big triangle and two small ones: the vertex where the
        // small ones meet carries a third of their area, no more.
        let positions = [Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y, Vec3::new(0.5, 0.5, 0.0)];
        let triangles = [[0, 1, 2], [0, 2, 4], [2, 3, 4], [0, 4, 3]];
        let m = by_triangle_area(&positions, &triangles, 1.0);
        let total: f32 = m.iter().sum();
        assert!((total - 1.0).abs() < 1e-6);
        // Areas: 0.5, 0.125, 0.125, 0.25 (the last three meet at vertex 4).
        assert!((m[4] - (0.125 + 0.125 + 0.25) / 3.0).abs() < 1e-6, "{}", m[4]);
        assert!((m[1] - 0.5 / 3.0).abs() < 1e-6, "{}", m[1]);
    }

    #[test]
    fn rope_ends_carry_half_a_segment_and_stray_vertices_still_get_mass() {
        let m = by_segment_length(&[1.0, 1.0, 2.0], 4.0);
        assert_eq!(m, vec![0.5, 1.0, 1.5, 1.0]);
        let stray = by_triangle_area(&[Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z], &[[0, 1, 2]], 1.0);
        assert!(stray.iter().all(|&m| m > 0.0) && (stray.iter().sum::<f32>() - 1.0).abs() < 1e-6, "{stray:?}");
    }
}
