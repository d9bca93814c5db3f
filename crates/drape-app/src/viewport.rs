//! The 3D viewport: renders the scene into a texture at the panel's pixel size and shows it.

use drape_render::{Overlay, RenderTarget, Renderer};
use eframe::egui_wgpu::RenderState;

use super::session::Session;

/// GPU resources of the viewport.
pub struct Viewport {
    renderer: Renderer,
    target: Option<(RenderTarget, egui::TextureId)>,
    /// Milliseconds spent preparing and submitting the last frame.
    pub render_ms: f32,
}

impl Viewport {
    /// Creates the renderer on the app's device.
    pub fn new(state: &RenderState) -> Self {
        Viewport { renderer: Renderer::new(&state.device, &state.queue), target: None, render_ms: 0.0 }
    }

    /// Draws the session into a target of `size` physical pixels and returns the egui texture.
    pub fn draw(&mut self, state: &RenderState, session: &mut Session, overlay: &Overlay, size: (u32, u32)) -> egui::TextureId {
        let started = web_time::Instant::now();
        if let Some(image) = session.pending_texture.take() {
            self.renderer.set_texture(&state.device, &state.queue, &image);
        }
        let size = (size.0.clamp(1, 8192), size.1.clamp(1, 8192));
        if self.target.as_ref().is_none_or(|(t, _)| t.size != size) {
            let target = RenderTarget::new(&state.device, size.0, size.1);
            let mut egui_renderer = state.renderer.write();
            let id = match self.target.take() {
                Some((_, id)) => {
                    egui_renderer.update_egui_texture_from_wgpu_texture(&state.device, target.view(), wgpu::FilterMode::Linear, id);
                    id
                }
                None => egui_renderer.register_native_texture(&state.device, target.view(), wgpu::FilterMode::Linear),
            };
            self.target = Some((target, id));
        }
        let (target, id) = self.target.as_ref().expect("target just made");
        self.renderer.draw(&state.device, &state.queue, target, &session.sim, &session.view, overlay);
        self.render_ms = started.elapsed().as_secs_f32() * 1000.0;
        *id
    }
}
