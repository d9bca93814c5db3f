//! Light: hue wheel, intensity, position.

use egui::Ui;

use super::{slider, vec3_edit};
use crate::hue_wheel::hue_wheel;
use crate::session::Session;

/// The Light section.
pub fn ui(ui: &mut Ui, session: &mut Session) {
    let light = &mut session.view.light;
    ui.horizontal(|ui| {
        hue_wheel(ui, &mut light.color, 110.0);
        ui.vertical(|ui| {
            if ui.button("White").clicked() {
                light.color = [1.0, 0.96, 0.9];
            }
            slider(ui, "intensity", &mut light.intensity, 0.0..=4.0, "", false);
        });
    });
    vec3_edit(ui, "position", &mut light.position, 100.0);
    ui.checkbox(&mut session.view.gizmos, "Show light and wind gizmos");
}
