//! Aerodynamic drag on triangles.

use glam::Vec3;

use crate::environment::Air;

/// One triangle's drag and its damping, from one evaluation of its geometry.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TriangleDrag {
    /// The force on the whole triangle ([`triangle_drag`]); a third goes to each corner.
    pub force: Vec3,
    /// The unit normal n.
    pub normal: Vec3,
    /// The damping coefficient c of [`triangle_drag_damping`], N s/m.
    pub damping: f32,
}

/// Drag and damping of one triangle with corners `x` moving with corner velocities `v`
/// through air moving at `wind` (see [`triangle_drag`] and [`triangle_drag_damping`]);
/// `None` for a degenerate triangle.
#[inline]
pub fn triangle_drag_terms(x: [Vec3; 3], v: [Vec3; 3], wind: Vec3, air: Air) -> Option<TriangleDrag> {
    let cross = (x[1] - x[0]).cross(x[2] - x[0]);
    let twice_area = cross.length();
    if twice_area == 0.0 {
        return None;
    }
    let normal = cross / twice_area;
    let u = relative_air(v, wind);
    Some(TriangleDrag { force: drag_force(normal, twice_area, u, air), normal, damping: drag_damping(twice_area, u, air) })
}

/// The damping coefficient of [`triangle_drag_damping`] for twice the area 2A and the
/// relative velocity u: c = ½ rho c_d 2A |u|.
#[inline(always)]
pub fn drag_damping(twice_area: f32, u: Vec3, air: Air) -> f32 {
    0.5 * air.density * air.drag * twice_area * u.length()
}

/// The velocity of a triangle with corner velocities `v` relative to the air moving at
/// `wind`: u = mean(v) − wind.
#[inline(always)]
pub fn relative_air(v: [Vec3; 3], wind: Vec3) -> Vec3 {
    (v[0] + v[1] + v[2]) / 3.0 - wind
}

/// The drag of [`triangle_drag`] on a triangle of unit normal n and twice the area 2A moving
/// at u relative to the air: f = −¼ rho c_d 2A |u| (u·n) n (zero for A = 0, n = 0).
#[inline(always)]
pub fn drag_force(normal: Vec3, twice_area: f32, u: Vec3, air: Air) -> Vec3 {
    -0.25 * air.density * air.drag * twice_area * u.length() * u.dot(normal) * normal
}

/// Drag on one triangle with corners `x` moving with corner velocities `v` through air moving
/// at `wind`: f = -1/2 rho |u|² c_d a n, with u = mean(v) - wind, n the unit normal and
/// a = area (û·n) the area facing the flow; so f = -1/2 rho c_d area |u| (u·n) n.
///
/// Returns the force on the whole triangle; a third goes to each corner.
#[inline]
pub fn triangle_drag(x: [Vec3; 3], v: [Vec3; 3], wind: Vec3, air: Air) -> Vec3 {
    triangle_drag_terms(x, v, wind, air).map_or(Vec3::ZERO, |t| t.force)
}

/// The triangle's unit normal n and a damping coefficient c (N s/m) such that c n nᵀ bounds
/// the drag's Jacobian -∂f/∂u in the normal direction: from f = -1/2 rho c_d area |u| (u·n) n,
/// ∂f/∂u = -1/2 rho c_d area (|u| n nᵀ + (u·n) n ûᵀ), whose normal-normal part is at most
/// rho c_d area |u| (reached for u along n). `None` for a degenerate triangle.
#[inline]
pub fn triangle_drag_damping(x: [Vec3; 3], v: [Vec3; 3], wind: Vec3, air: Air) -> Option<(Vec3, f32)> {
    triangle_drag_terms(x, v, wind, air).map(|t| (t.normal, t.damping))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn drag_opposes_normal_motion_with_quadratic_magnitude() {
        let air = Air { density: 1.2, drag: 1.0, damping: 0.0 };
        let x = [Vec3::ZERO, Vec3::X, Vec3::Z];
        let v = [Vec3::new(0.0, -2.0, 0.0); 3];
        let f = triangle_drag(x, v, Vec3::ZERO, air);
        // area 0.5, |u|² = 4: |f| = 0.5 · 1.2 · 4 · 1 · 0.5 = 1.2, pointing up.
        assert!((f - Vec3::new(0.0, 1.2, 0.0)).length() < 1e-5, "{f}");
        let edge_on = triangle_drag(x, [Vec3::new(3.0, 0.0, 0.0); 3], Vec3::ZERO, air);
        assert!(edge_on.length() < 1e-6);
    }

    #[test]
    fn drag_damping_is_the_normal_derivative_of_the_drag() {
        let air = Air { density: 1.2, drag: 1.0, damping: 0.0 };
        let x = [Vec3::ZERO, Vec3::X, Vec3::Z];
        let v = [Vec3::new(0.0, -2.0, 0.0); 3];
        let (n, c) = triangle_drag_damping(x, v, Vec3::ZERO, air).unwrap();
        // -∂(f·n)/∂(u·n) by central differences, u = s n at s = 2 (n = -y here).
        let e = 1e-3;
        let f = |s: f32| triangle_drag(x, [n * s; 3], Vec3::ZERO, air).dot(n);
        let derivative = -(f(2.0 + e) - f(2.0 - e)) / (2.0 * e);
        assert!((c - derivative).abs() < 1e-2 * c, "{c} against {derivative}");
    }
}
