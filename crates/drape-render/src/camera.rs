//! An orbit camera: looks at a target from a distance, yaw and pitch, as in 3D tools.

use glam::{Mat4, Vec2, Vec3};
use serde::{Deserialize, Serialize};

/// Orbit camera in a y-up world.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct OrbitCamera {
    /// Point looked at, m.
    pub target: Vec3,
    /// Distance from the target, m.
    pub distance: f32,
    /// Rotation about +y, radians (0 looks along −z from +z).
    pub yaw: f32,
    /// Elevation, radians (positive looks down from above).
    pub pitch: f32,
    /// Vertical field of view, radians.
    pub fov_y: f32,
}

impl Default for OrbitCamera {
    fn default() -> Self {
        OrbitCamera { target: Vec3::new(0.0, 1.0, 0.0), distance: 3.6, yaw: 0.55, pitch: 0.32, fov_y: 45f32.to_radians() }
    }
}

/// Closest and farthest distance the camera may orbit at, m.
const DISTANCE_RANGE: (f32, f32) = (0.2, 60.0);
/// Pitch limit, just short of straight up or down.
const PITCH_LIMIT: f32 = 1.55;

impl OrbitCamera {
    /// Camera position.
    pub fn eye(&self) -> Vec3 {
        let (sy, cy) = self.yaw.sin_cos();
        let (sp, cp) = self.pitch.sin_cos();
        self.target + self.distance * Vec3::new(sy * cp, sp, cy * cp)
    }

    /// Unit vector from the eye to the target.
    pub fn forward(&self) -> Vec3 {
        (self.target - self.eye()).normalize()
    }

    /// Unit vector to the right of the view, horizontal.
    pub fn right(&self) -> Vec3 {
        self.forward().cross(Vec3::Y).normalize_or(Vec3::X)
    }

    /// Unit vector up in the view.
    pub fn up(&self) -> Vec3 {
        self.right().cross(self.forward())
    }

    /// World-to-clip matrix for a viewport of `aspect` = width / height (depth 0..1).
    pub fn view_proj(&self, aspect: f32) -> Mat4 {
        // wgpu's clip space is DirectX's: z in [0, 1], y up.
        let proj = glam::camera::rh::proj::directx::perspective(self.fov_y, aspect.max(1e-3), 0.02, 200.0);
        proj * glam::camera::rh::view::look_at_mat4(self.eye(), self.target, Vec3::Y)
    }

    /// Rotates by `delta` radians of yaw (x) and pitch (y).
    pub fn orbit(&mut self, delta: Vec2) {
        self.yaw -= delta.x;
        self.pitch = (self.pitch + delta.y).clamp(-PITCH_LIMIT, PITCH_LIMIT);
    }

    /// Moves the target (and eye) in the view plane by `delta` of the view's height.
    pub fn pan(&mut self, delta: Vec2) {
        let scale = 2.0 * self.distance * (0.5 * self.fov_y).tan();
        self.target += (-delta.x * self.right() + delta.y * self.up()) * scale;
    }

    /// Zooms by a factor (< 1 moves closer).
    pub fn zoom(&mut self, factor: f32) {
        self.distance = (self.distance * factor).clamp(DISTANCE_RANGE.0, DISTANCE_RANGE.1);
    }

    /// Moves the camera and target by `delta` metres: x along the view's right, y world up,
    /// z along the view direction flattened (forward = −z, as "inward").
    pub fn translate(&mut self, delta: Vec3) {
        let forward = self.forward().with_y(0.0).normalize_or(Vec3::NEG_Z);
        self.target += delta.x * self.right() + delta.y * Vec3::Y - delta.z * forward;
    }

    /// The world-space ray through `pixel` of a viewport `size` pixels (origin top left).
    pub fn ray(&self, pixel: Vec2, size: Vec2) -> (Vec3, Vec3) {
        let ndc = Vec2::new(2.0 * pixel.x / size.x - 1.0, 1.0 - 2.0 * pixel.y / size.y);
        let inverse = self.view_proj(size.x / size.y).inverse();
        let near = inverse.project_point3(ndc.extend(0.0));
        let far = inverse.project_point3(ndc.extend(1.0));
        (near, (far - near).normalize())
    }

    /// Frames a bounding box: target at its centre, distance to fit it.
    pub fn frame(&mut self, lo: Vec3, hi: Vec3) {
        self.target = 0.5 * (lo + hi);
        let radius = 0.5 * (hi - lo).length().max(0.1);
        self.distance = (1.4 * radius / (0.5 * self.fov_y).sin()).clamp(DISTANCE_RANGE.0, DISTANCE_RANGE.1);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ray_through_the_centre_points_at_the_target() {
        let camera = OrbitCamera::default();
        let (origin, direction) = camera.ray(Vec2::new(400.0, 300.0), Vec2::new(800.0, 600.0));
        let to_target = (camera.target - origin).normalize();
        assert!(direction.dot(to_target) > 0.9999, "{direction} vs {to_target}");
    }

    #[test]
    fn orbit_keeps_distance_and_clamps_pitch() {
        let mut camera = OrbitCamera::default();
        camera.orbit(Vec2::new(1.0, 10.0));
        assert!(camera.pitch <= PITCH_LIMIT);
        assert!((camera.eye().distance(camera.target) - camera.distance).abs() < 1e-4);
    }
}
