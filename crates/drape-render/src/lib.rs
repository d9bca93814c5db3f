//! # drape-render: drawing Drape scenes with wgpu
//!
//! [`Renderer`] owns its pipelines and buffers and draws a [`drape_sim::Simulation`] as the
//! user asked ([`ViewSettings`]: draw mode, spring colouring, light, camera) in two steps —
//! [`Renderer::prepare`] uploads the frame's data, [`Renderer::render`] records the draw
//! commands — into a [`RenderTarget`] (4× MSAA, depth, sRGB), which the app shows as a
//! texture and [`render_image`] reads back for offscreen rendering on any adapter, software
//! included.

mod buffer;
pub mod camera;
mod geometry;
pub mod gpu;
mod renderer;
pub mod target;
pub mod texture;
pub mod view;

pub use camera::OrbitCamera;
pub use geometry::{Overlay, kind_color, strain_color};
pub use gpu::{Gpu, GpuError};
pub use renderer::Renderer;
pub use target::RenderTarget;
pub use texture::{BuiltinTexture, TextureError, load_texture};
pub use view::{DrawMode, Light, SpringColoring, ViewSettings};

/// Renders one frame of `sim` offscreen at `width × height` and returns it.
pub fn render_image(
    gpu: &Gpu,
    renderer: &mut Renderer,
    sim: &drape_sim::Simulation,
    view: &ViewSettings,
    width: u32,
    height: u32,
) -> Result<image::RgbaImage, GpuError> {
    let target = RenderTarget::new(&gpu.device, width, height);
    renderer.draw(&gpu.device, &gpu.queue, &target, sim, view, &Overlay::default());
    target.read(&gpu.device, &gpu.queue)
}
