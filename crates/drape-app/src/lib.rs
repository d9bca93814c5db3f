//! # drape-app: Drape's interactive app
//!
//! A 3D viewport and a control panel (eframe + egui on wgpu), the same code on the desktop
//! ([`run_native`], the `drape` binary) and in the browser (the `drape-web` crate).

mod dropped;
mod history;
mod hue_wheel;
mod input;
pub mod look;
mod messages;
#[cfg(not(target_arch = "wasm32"))]
mod native;
pub mod panels;
mod platform;
pub mod session;
mod viewport;

use web_time::Instant;

use drape_render::Overlay;
use drape_render::gpu::DeviceWatch;
use egui::{Color32, RichText};

#[cfg(not(target_arch = "wasm32"))]
pub use native::run_native;

use messages::Level;
use panels::simulation::FrameStats;
use session::Session;
use viewport::Viewport;

/// Test hook: destroy the GPU device after this many frames, to exercise device loss.
const LOSE_DEVICE_VARIABLE: &str = "DRAPE_LOSE_DEVICE_AFTER_FRAMES";

/// The app.
pub struct DrapeApp {
    session: Session,
    viewport: Viewport,
    drag: input::Drag,
    presets: Vec<panels::scenes::Preset>,
    /// The notices last mirrored to the page ([`platform::mirror_notices`]).
    mirrored: Vec<String>,
    /// Whether the first frame's presentation was noted ([`platform::note_first_frame`]).
    first_frame_noted: bool,
    last_frame: Instant,
    fps: f32,
    /// Notices a lost GPU device.
    watch: DeviceWatch,
    /// Frames drawn so far.
    frames: u64,
    /// From [`LOSE_DEVICE_VARIABLE`].
    lose_device_after: Option<u64>,
    /// The window was asked to close after a device loss.
    closing: bool,
}

impl DrapeApp {
    /// The app on `session`, drawing through eframe's wgpu renderer; `watch` notices a lost
    /// device.
    pub fn new(
        cc: &eframe::CreationContext<'_>,
        session: Session,
        watch: DeviceWatch,
    ) -> Result<Self, Box<dyn std::error::Error + Send + Sync>> {
        let state = cc.wgpu_render_state.as_ref().ok_or("Drape needs the wgpu renderer, which could not start")?;
        watch.arm(&state.device);
        Ok(DrapeApp {
            watch,
            frames: 0,
            closing: false,
            lose_device_after: std::env::var(LOSE_DEVICE_VARIABLE).ok().and_then(|v| v.parse().ok()),
            session,
            viewport: Viewport::new(state),
            drag: input::Drag::default(),
            presets: panels::scenes::presets(),
            mirrored: Vec::new(),
            first_frame_noted: false,
            last_frame: Instant::now(),
            fps: 0.0,
        })
    }
}

impl eframe::App for DrapeApp {
    fn ui(&mut self, ui: &mut egui::Ui, frame: &mut eframe::Frame) {
        let now = Instant::now();
        let real_dt = now.duration_since(self.last_frame).as_secs_f64();
        self.last_frame = now;
        if real_dt > 0.0 {
            self.fps = 0.9 * self.fps + 0.1 / real_dt as f32;
        }
        let ctx = ui.ctx().clone();
        if !self.first_frame_noted && ctx.cumulative_frame_nr() >= 1 {
            // The first frame, cloth and panel, has been presented.
            platform::note_first_frame();
            self.first_frame_noted = true;
        }
        if self.device_lost(&ctx, frame) {
            return;
        }
        input::keyboard(&ctx, &mut self.session);
        dropped::handle(&ctx, &mut self.session);
        self.session.advance(real_dt);
        self.session.messages.expire();
        // Compared in place: no allocation on the frames (nearly all) where nothing changed.
        if !self.mirrored.iter().eq(self.session.messages.list.iter().map(|m| &m.text)) {
            self.mirrored = self.session.messages.list.iter().map(|m| m.text.clone()).collect();
            platform::mirror_notices(&self.mirrored);
        }

        let stats = FrameStats { fps: self.fps, render_ms: self.viewport.render_ms };
        // The panel keeps at least half of a narrow window (a phone, a small browser tab) for
        // the viewport.
        let width = ui.available_width();
        let panel =
            egui::Panel::right("controls").resizable(true).default_size(350.0f32.min(0.45 * width)).max_size(0.5 * width.max(400.0));
        panel.show(ui, |ui| {
            // Both ways: in a window too narrow for the panel's rows, they scroll sideways
            // within the panel instead of spilling out of it, under the viewport and past
            // the window's edge.
            egui::ScrollArea::both().show(ui, |ui| control_panel(ui, &mut self.session, stats, &self.presets));
        });
        egui::CentralPanel::default().frame(egui::Frame::NONE).show(ui, |ui| {
            let Some(state) = frame.wgpu_render_state() else { return };
            let rect = ui.available_rect_before_wrap();
            let response = ui.allocate_rect(rect, egui::Sense::click_and_drag());
            input::mouse(&response, &mut self.session, &mut self.drag);
            let ppp = ctx.pixels_per_point();
            let size = ((rect.width() * ppp).round() as u32, (rect.height() * ppp).round() as u32);
            let overlay =
                Overlay { grab: self.session.sim.control.grab.map(|g| (self.session.sim.state.positions[g.particle as usize], g.target)) };
            let texture = self.viewport.draw(state, &mut self.session, &overlay, size);
            let uv = egui::Rect::from_min_max(egui::pos2(0.0, 0.0), egui::pos2(1.0, 1.0));
            ui.painter().image(texture, rect, uv, Color32::WHITE);
            overlays(ui, rect, &mut self.session);
        });
        ctx.request_repaint();
    }
}

impl DrapeApp {
    /// True (and the window asked to close, the reason kept for `run_native` to report) once the GPU
    /// device is lost: nothing can be drawn any more, and drawing on a dead device must not
    /// be attempted.
    fn device_lost(&mut self, ctx: &egui::Context, frame: &eframe::Frame) -> bool {
        self.frames += 1;
        if self.lose_device_after.is_some_and(|n| self.frames > n)
            && let Some(state) = frame.wgpu_render_state()
        {
            self.lose_device_after = None;
            state.device.destroy();
        }
        let Some(reason) = self.watch.check() else { return false };
        if !self.closing {
            self.closing = true;
            eprintln!("drape: the GPU device was lost ({reason}); closing the window");
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
        }
        true
    }
}

/// The right-hand panel.
pub fn control_panel(ui: &mut egui::Ui, session: &mut Session, stats: FrameStats, presets: &[panels::scenes::Preset]) {
    ui.heading("Drape");
    let section = |ui: &mut egui::Ui, title: &str, open: bool, body: &mut dyn FnMut(&mut egui::Ui)| {
        egui::CollapsingHeader::new(RichText::new(title).strong()).default_open(open).show(ui, |ui| body(ui));
    };
    section(ui, "Simulation", true, &mut |ui| panels::simulation::ui(ui, session, stats));
    section(ui, "Controls", true, &mut |ui| panels::cloth::controls_ui(ui, session));
    section(ui, "Cloth", true, &mut |ui| panels::cloth::ui(ui, session));
    section(ui, "Wind", true, &mut |ui| panels::wind::ui(ui, session));
    section(ui, "Light", false, &mut |ui| panels::light::ui(ui, session));
    section(ui, "Contact", true, &mut |ui| panels::colliders::contact_ui(ui, session));
    section(ui, "Colliders", false, &mut |ui| panels::colliders::ui(ui, session));
    section(ui, "Scenes", false, &mut |ui| panels::scenes::ui(ui, session, presets));
}

/// The instability banner and the notices, drawn over the viewport.
fn overlays(ui: &mut egui::Ui, rect: egui::Rect, session: &mut Session) {
    if let Some(failure) = session.sim.failure().map(|e| e.to_string()) {
        let area = egui::Area::new(egui::Id::unique("failure")).fixed_pos(rect.left_top() + egui::vec2(12.0, 12.0));
        area.show(ui.ctx(), |ui| {
            egui::Frame::popup(ui.style()).fill(Color32::from_rgb(120, 24, 24)).show(ui, |ui| {
                ui.set_max_width(rect.width() - 40.0);
                ui.label(RichText::new("The simulation became unstable and was stopped").color(Color32::WHITE).strong());
                ui.label(RichText::new(failure).color(Color32::WHITE));
                ui.label(
                    RichText::new("Try a smaller time step, more substeps, or an implicit integrator.").color(Color32::from_gray(230)),
                );
                if ui.button("Reset").clicked() {
                    session.reset();
                }
            });
        });
    }
    let notices: Vec<(Level, String)> = session.messages.list.iter().map(|m| (m.level, m.text.clone())).collect();
    if notices.is_empty() {
        return;
    }
    let area = egui::Area::new(egui::Id::unique("notices")).anchor(egui::Align2::LEFT_BOTTOM, egui::vec2(rect.left() + 12.0, -12.0));
    area.show(ui.ctx(), |ui| {
        ui.set_max_width(rect.width() * 0.6);
        let mut dismiss = false;
        for (level, text) in &notices {
            let color = if *level == Level::Error { Color32::from_rgb(255, 140, 120) } else { Color32::from_gray(220) };
            egui::Frame::popup(ui.style()).show(ui, |ui| ui.label(RichText::new(text).color(color)));
        }
        if notices.iter().any(|(l, _)| *l == Level::Error) && ui.small_button("Dismiss").clicked() {
            dismiss = true;
        }
        if dismiss {
            session.messages.list.clear();
        }
    });
}

#[cfg(test)]
mod tests;
