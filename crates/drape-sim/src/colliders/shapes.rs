//! Signed distances of the analytic shapes (closed forms, as in Quilez's distance functions).

use glam::{Quat, Vec3};

use super::Surface;

/// A ball: φ = |x − c| − r.
pub(super) fn sphere(x: Vec3, center: Vec3, radius: f32) -> Surface {
    let offset = x - center;
    let length = offset.length();
    let normal = if length > 0.0 { offset / length } else { Vec3::Y };
    Surface { distance: length - radius, normal }
}

/// A capsule: the ball about the closest point of the axis segment.
pub(super) fn capsule(x: Vec3, start: Vec3, end: Vec3, radius: f32) -> Surface {
    let axis = end - start;
    let t = if axis.length_squared() > 0.0 { ((x - start).dot(axis) / axis.length_squared()).clamp(0.0, 1.0) } else { 0.0 };
    let closest = start + axis * t;
    let mut surface = sphere(x, closest, radius);
    if x == closest {
        // On the axis itself: any direction across the axis is outward.
        surface.normal = axis.any_orthonormal_vector();
    }
    surface
}

/// A box turned by `rotation` about +y: in its own frame q, with d = |q| − e,
/// φ = |max(d, 0)| + min(max_i d_i, 0).
pub(super) fn cuboid(x: Vec3, center: Vec3, half_extents: Vec3, rotation: f32) -> Surface {
    let turn = Quat::from_rotation_y(rotation);
    let q = turn.inverse() * (x - center);
    let d = q.abs() - half_extents;
    let outside = d.max(Vec3::ZERO);
    let sign = Vec3::select(q.cmplt(Vec3::ZERO), Vec3::NEG_ONE, Vec3::ONE);
    if outside.length_squared() > 0.0 {
        let length = outside.length();
        return Surface { distance: length, normal: turn * (outside * sign / length) };
    }
    // Inside: out through the nearest face.
    let axis = if d.x >= d.y && d.x >= d.z {
        0
    } else if d.y >= d.z {
        1
    } else {
        2
    };
    let mut normal = Vec3::ZERO;
    normal[axis] = sign[axis];
    Surface { distance: d[axis], normal: turn * normal }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_distance_outside_an_edge_is_the_distance_to_the_edge() {
        let s = cuboid(Vec3::new(2.0, 2.0, 0.0), Vec3::ZERO, Vec3::ONE, 0.0);
        assert!((s.distance - 2f32.sqrt()).abs() < 1e-6);
        assert!((s.normal - Vec3::new(1.0, 1.0, 0.0).normalize()).length() < 1e-6);
    }

    #[test]
    fn turned_box_inside_point_leaves_through_the_nearest_face() {
        // Turned 90° about y: its local x runs along world −z.
        let s = cuboid(Vec3::new(0.0, 0.0, -0.9), Vec3::ZERO, Vec3::new(1.0, 1.0, 2.0), std::f32::consts::FRAC_PI_2);
        assert!((s.distance + 0.1).abs() < 1e-5, "{s:?}");
        assert!((s.normal - Vec3::NEG_Z).length() < 1e-5, "{s:?}");
    }

    #[test]
    fn capsule_distance_is_to_the_axis_minus_the_radius() {
        let s = capsule(Vec3::new(0.5, 0.3, 0.0), Vec3::ZERO, Vec3::X, 0.1);
        assert!((s.distance - 0.2).abs() < 1e-6);
        assert!((s.normal - Vec3::Y).length() < 1e-6);
        let past_end = capsule(Vec3::new(1.5, 0.0, 0.0), Vec3::ZERO, Vec3::X, 0.1);
        assert!((past_end.distance - 0.4).abs() < 1e-6);
    }
}
