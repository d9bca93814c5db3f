//! Wind: howling or calm, speed, gusts, source.

use egui::Ui;

use super::{slider, vec3_edit};
use crate::session::Session;

/// The Wind section.
pub fn ui(ui: &mut Ui, session: &mut Session) {
    let wind = &mut session.sim.control.wind;
    ui.horizontal(|ui| {
        ui.selectable_value(&mut wind.enabled, true, "Howling");
        ui.selectable_value(&mut wind.enabled, false, "Calm");
    });
    slider(ui, "speed", &mut wind.speed, 0.0..=40.0, "m/s", false);
    slider(ui, "gusts", &mut wind.gusts, 0.0..=1.0, "", false);
    vec3_edit(ui, "source", &mut wind.source, 100.0);
    ui.small("Blows from the source towards the cloth's centre.");
}
