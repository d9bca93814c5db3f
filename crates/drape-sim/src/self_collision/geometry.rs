//! Closest points and barycentric weights for the narrow phase of self-collision (Ericson,
//! "Real-Time Collision Detection", §5.1).

use glam::Vec3;

/// Parameters (u, w) of the closest points p + u (q − p) and r + w (s − r) of two segments
/// (Ericson, "Real-Time Collision Detection", §5.1.9).
pub(crate) fn closest_on_segments(p: Vec3, q: Vec3, r: Vec3, s: Vec3) -> (f32, f32) {
    let (d1, d2, between) = (q - p, s - r, p - r);
    let (a, e, f) = (d1.dot(d1), d2.dot(d2), d2.dot(between));
    if a <= 1e-20 && e <= 1e-20 {
        return (0.0, 0.0);
    }
    if a <= 1e-20 {
        return (0.0, (f / e).clamp(0.0, 1.0));
    }
    let c = d1.dot(between);
    if e <= 1e-20 {
        return ((-c / a).clamp(0.0, 1.0), 0.0);
    }
    let b = d1.dot(d2);
    let denominator = a * e - b * b;
    let mut u = if denominator > 0.0 { ((b * f - c * e) / denominator).clamp(0.0, 1.0) } else { 0.0 };
    let mut w = (b * u + f) / e;
    if w < 0.0 {
        w = 0.0;
        u = (-c / a).clamp(0.0, 1.0);
    } else if w > 1.0 {
        w = 1.0;
        u = ((b - c) / a).clamp(0.0, 1.0);
    }
    (u, w)
}

/// How far outside a triangle (in barycentric weight) a particle still counts as over it:
/// neighbouring triangles overlap a little, so that a particle over the cloth at an edge or a
/// corner — a particle right over a particle of a layer below, as where a grid lies folded on
/// itself — is over every triangle around it, not (by the rounding of its weights) over none.
pub(super) const OVERLAP: f32 = 1e-3;

/// Barycentric weights of the projection of `p` onto the plane of abc.
pub(super) fn plane_weights(p: Vec3, a: Vec3, b: Vec3, c: Vec3) -> Vec3 {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d00, d01, d11, d20, d21) = (ab.dot(ab), ab.dot(ac), ac.dot(ac), ap.dot(ab), ap.dot(ac));
    let det = d00 * d11 - d01 * d01;
    if det <= 0.0 {
        return Vec3::splat(-1.0);
    }
    let v = (d11 * d20 - d01 * d21) / det;
    let w = (d00 * d21 - d01 * d20) / det;
    Vec3::new(1.0 - v - w, v, w)
}

/// The closest point of triangle abc to `p` and its barycentric weights (Ericson,
/// "Real-Time Collision Detection", §5.1.5).
pub fn closest_on_triangle(p: Vec3, a: Vec3, b: Vec3, c: Vec3) -> (Vec3, Vec3) {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return (a, Vec3::X);
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return (b, Vec3::Y);
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let t = d1 / (d1 - d3);
        return (a + ab * t, Vec3::new(1.0 - t, t, 0.0));
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return (c, Vec3::Z);
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let t = d2 / (d2 - d6);
        return (a + ac * t, Vec3::new(1.0 - t, 0.0, t));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && d4 - d3 >= 0.0 && d5 - d6 >= 0.0 {
        let t = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (b + (c - b) * t, Vec3::new(0.0, 1.0 - t, t));
    }
    let denominator = 1.0 / (va + vb + vc);
    let (v, w) = (vb * denominator, vc * denominator);
    (a + ab * v + ac * w, Vec3::new(1.0 - v - w, v, w))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closest_point_weights_rebuild_the_point() {
        let (a, b, c) = (Vec3::ZERO, Vec3::X, Vec3::Y);
        for p in [Vec3::new(0.2, 0.3, 1.0), Vec3::new(2.0, 2.0, 0.0), Vec3::new(-1.0, 0.5, 0.0), Vec3::new(0.5, -1.0, 0.3)] {
            let (q, w) = closest_on_triangle(p, a, b, c);
            assert!((a * w.x + b * w.y + c * w.z - q).length() < 1e-6);
            assert!(w.min_element() >= 0.0 && (w.element_sum() - 1.0).abs() < 1e-6);
        }
        let (q, _) = closest_on_triangle(Vec3::new(0.2, 0.3, 1.0), a, b, c);
        assert!((q - Vec3::new(0.2, 0.3, 0.0)).length() < 1e-6);
    }
}
