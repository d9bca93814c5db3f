//! How a scene looks: converting a scene file's `[view]` to the renderer's settings and back.

use std::path::{Path, PathBuf};

use drape_render::{BuiltinTexture, DrawMode, OrbitCamera, SpringColoring, ViewSettings};
use drape_scene::schema;
use drape_sim::glam::Vec3;
use image::RgbaImage;

/// Which texture the cloth wears.
#[derive(Clone, Debug, PartialEq)]
pub enum TextureChoice {
    /// A built-in pattern.
    Builtin(BuiltinTexture),
    /// An image file.
    File(PathBuf),
}

impl TextureChoice {
    /// The texture's pixels (a file may fail to load).
    pub fn image(&self) -> Result<RgbaImage, drape_render::TextureError> {
        match self {
            TextureChoice::Builtin(b) => Ok(b.image()),
            TextureChoice::File(path) => drape_render::load_texture(path),
        }
    }
}

/// The view settings a scene's `[view]` asks for.
pub fn view_settings(v: &schema::View) -> ViewSettings {
    ViewSettings {
        camera: OrbitCamera {
            target: v.camera_target,
            distance: v.camera_distance,
            yaw: v.camera_yaw.to_radians(),
            pitch: v.camera_pitch.to_radians(),
            ..OrbitCamera::default()
        },
        draw_mode: match v.draw_mode {
            schema::DrawMode::Cloth => DrawMode::Cloth,
            schema::DrawMode::Springs => DrawMode::Springs,
            schema::DrawMode::Particles => DrawMode::Particles,
        },
        spring_coloring: match v.spring_colors {
            schema::SpringColors::Kind => SpringColoring::Kind,
            schema::SpringColors::Strain => SpringColoring::Strain,
        },
        light: drape_render::Light { position: v.light_position, color: v.light_color.to_array(), intensity: v.light_intensity },
        ..ViewSettings::default()
    }
}

/// The `[view]` section describing `view` and `texture` (`previous` keeps a file path as written).
pub fn scene_view(view: &ViewSettings, texture: &TextureChoice, previous: &str) -> schema::View {
    let c = &view.camera;
    schema::View {
        draw_mode: match view.draw_mode {
            DrawMode::Cloth => schema::DrawMode::Cloth,
            DrawMode::Springs => schema::DrawMode::Springs,
            DrawMode::Particles => schema::DrawMode::Particles,
        },
        spring_colors: match view.spring_coloring {
            SpringColoring::Kind => schema::SpringColors::Kind,
            SpringColoring::Strain => schema::SpringColors::Strain,
        },
        texture: match texture {
            TextureChoice::Builtin(b) => b.name().to_string(),
            TextureChoice::File(p)
                if BuiltinTexture::ALL.iter().all(|b| b.name() != previous) && Path::new(previous).file_name() == p.file_name() =>
            {
                previous.to_string()
            }
            TextureChoice::File(p) => p.display().to_string(),
        },
        camera_target: c.target,
        camera_distance: c.distance,
        camera_yaw: c.yaw.to_degrees().rem_euclid(360.0).min(359.999),
        camera_pitch: c.pitch.to_degrees().clamp(-89.0, 89.0),
        light_position: view.light.position,
        light_color: Vec3::from_array(view.light.color),
        light_intensity: view.light.intensity,
    }
}

/// A built-in texture by name, or else a file relative to the scene's folder.
pub fn texture_choice(name: &str, base_dir: &Path) -> TextureChoice {
    match BuiltinTexture::ALL.iter().find(|b| b.name() == name) {
        Some(&b) => TextureChoice::Builtin(b),
        None => TextureChoice::File(base_dir.join(name)),
    }
}
