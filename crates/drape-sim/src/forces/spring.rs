//! Spring-damper forces and their Jacobians.

use glam::{Mat3, Vec3};

/// Geometry of a spring at the current positions.
#[derive(Clone, Copy, Debug)]
pub struct SpringFrame {
    /// Unit direction e = (x_b - x_a) / l (zero when the ends coincide).
    pub dir: Vec3,
    /// Current length l.
    pub length: f32,
}

impl SpringFrame {
    /// Frame of the spring from `xa` to `xb`.
    #[inline]
    pub fn new(xa: Vec3, xb: Vec3) -> Self {
        let d = xb - xa;
        let length = d.length();
        let dir = if length > 0.0 { d / length } else { Vec3::ZERO };
        SpringFrame { dir, length }
    }
}

/// The force on the first particle of a spring, f_a = ks (l − L0) e − kd ((v_a − v_b)·e) e
/// (the second gets −f_a), as a multiple of d = x_b − x_a: f_a = t d with
/// t = (ks (l − L0) + kd (d/l)·(v_b − v_a)) / l = (ks (l − L0) l + kd d·(v_b − v_a)) / l², on
/// plain `f32` components and without branches so that loops over springs vectorise; a
/// zero-length spring exerts no force. The square root and the one division depend only on
/// l², so they run side by side instead of one after the other.
#[inline(always)]
pub fn spring_force_scale(d: [f32; 3], dv: [f32; 3], rest: f32, ks: f32, kd: f32) -> f32 {
    let length_squared = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
    let length = length_squared.sqrt();
    let reciprocal = 1.0 / length_squared;
    let opening = d[0] * dv[0] + d[1] * dv[1] + d[2] * dv[2];
    let t = (ks * (length - rest) * length + kd * opening) * reciprocal;
    if length_squared > 0.0 { t } else { 0.0 }
}

/// Stiffness block K with ∂f_a/∂x_a = -K and ∂f_a/∂x_b = K:
/// K = ks [ e eᵀ + max(0, 1 - L0 / l) (I - e eᵀ) ].
///
/// The transverse term is exact for a stretched spring; for a compressed one it is clamped to
/// zero (Choi & Ko 2002) so that the implicit system stays symmetric positive definite.
#[inline]
pub fn stiffness_block(frame: SpringFrame, rest: f32, ks: f32) -> Mat3 {
    let eet = outer(frame.dir);
    let transverse = if frame.length > 0.0 { (1.0 - rest / frame.length).max(0.0) } else { 0.0 };
    (eet + (Mat3::IDENTITY - eet) * transverse) * ks
}

/// Damping block D with ∂f_a/∂v_a = -D and ∂f_a/∂v_b = D: D = kd e eᵀ (exact).
#[inline]
pub fn damping_block(frame: SpringFrame, kd: f32) -> Mat3 {
    outer(frame.dir) * kd
}

/// e eᵀ.
#[inline]
pub fn outer(e: Vec3) -> Mat3 {
    Mat3::from_cols(e * e.x, e * e.y, e * e.z)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spring::Material;

    /// f_a of a spring of rest length 1.
    fn force_at(xa: Vec3, xb: Vec3, va: Vec3, vb: Vec3, m: Material) -> Vec3 {
        let d = xb - xa;
        d * spring_force_scale(d.to_array(), (vb - va).to_array(), 1.0, m.stiffness, m.damping)
    }

    #[test]
    fn stretched_spring_pulls_ends_together_and_damper_resists_closing() {
        let m = Material { stiffness: 10.0, damping: 0.0 };
        let f = force_at(Vec3::ZERO, Vec3::new(1.5, 0.0, 0.0), Vec3::ZERO, Vec3::ZERO, m);
        assert!((f - Vec3::new(5.0, 0.0, 0.0)).length() < 1e-6);
        let d = Material { stiffness: 0.0, damping: 2.0 };
        let f = force_at(Vec3::ZERO, Vec3::X, Vec3::new(1.0, 0.0, 0.0), Vec3::ZERO, d);
        assert!((f - Vec3::new(-2.0, 0.0, 0.0)).length() < 1e-6);
    }

    #[test]
    fn stiffness_block_matches_finite_differences_of_the_force() {
        let m = Material { stiffness: 7.0, damping: 0.0 };
        let xa = Vec3::new(0.1, -0.2, 0.3);
        let xb = Vec3::new(1.2, 0.4, -0.5);
        let k = stiffness_block(SpringFrame::new(xa, xb), 1.0, m.stiffness);
        let eps = 1e-3;
        for axis in 0..3 {
            let mut dx = Vec3::ZERO;
            dx[axis] = eps;
            let fp = force_at(xa + dx, xb, Vec3::ZERO, Vec3::ZERO, m);
            let fm = force_at(xa - dx, xb, Vec3::ZERO, Vec3::ZERO, m);
            let column = (fp - fm) / (2.0 * eps);
            assert!((column + k.col(axis)).length() < 1e-3, "axis {axis}: {column} vs {}", -k.col(axis));
        }
    }
}
