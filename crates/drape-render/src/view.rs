//! What to draw and how: draw mode, colouring, light, camera.

use glam::Vec3;
use serde::{Deserialize, Serialize};

use crate::camera::OrbitCamera;

/// How the cloth is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DrawMode {
    /// Particles only (fixed ones red).
    Particles,
    /// Springs only, coloured by kind or strain.
    Springs,
    /// Textured, lit, smooth-shaded cloth.
    Cloth,
}

impl DrawMode {
    /// All modes, in menu order.
    pub const ALL: [DrawMode; 3] = [DrawMode::Cloth, DrawMode::Springs, DrawMode::Particles];

    /// Menu name.
    pub fn name(self) -> &'static str {
        match self {
            DrawMode::Particles => "particles",
            DrawMode::Springs => "springs",
            DrawMode::Cloth => "cloth",
        }
    }
}

/// How springs are coloured in [`DrawMode::Springs`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SpringColoring {
    /// Structural blue, shear green, bending orange.
    Kind,
    /// Blue (compressed) through white (rest) to red (stretched by 5 % or more).
    Strain,
}

/// A point light.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Light {
    /// Position, m.
    pub position: Vec3,
    /// Linear RGB colour in [0, 1].
    pub color: [f32; 3],
    /// Brightness multiplier.
    pub intensity: f32,
}

impl Default for Light {
    fn default() -> Self {
        Light { position: Vec3::new(-0.9, 2.2, 0.6), color: [1.0, 0.96, 0.9], intensity: 1.0 }
    }
}

/// Everything about the picture that is not simulation state.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ViewSettings {
    /// The camera.
    pub camera: OrbitCamera,
    /// Draw mode.
    pub draw_mode: DrawMode,
    /// Spring colouring.
    pub spring_coloring: SpringColoring,
    /// The light.
    pub light: Light,
    /// Draw the light and wind-source gizmos.
    pub gizmos: bool,
    /// Base size of particle dots, pixels.
    pub point_size: f32,
    /// Background colour, linear RGB.
    pub background: [f32; 3],
}

impl Default for ViewSettings {
    fn default() -> Self {
        ViewSettings {
            camera: OrbitCamera::default(),
            draw_mode: DrawMode::Cloth,
            spring_coloring: SpringColoring::Kind,
            light: Light::default(),
            gizmos: true,
            point_size: 6.0,
            background: [0.045, 0.05, 0.065],
        }
    }
}
