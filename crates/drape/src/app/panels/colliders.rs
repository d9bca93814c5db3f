//! Colliders: ground and sphere.

use egui::Ui;

use super::{slider, vec3_edit};
use crate::app::session::Session;

/// The Colliders section.
pub fn ui(ui: &mut Ui, session: &mut Session) {
    let env = &mut session.sim.model.environment;
    ui.checkbox(&mut env.ground.enabled, "Ground");
    ui.add_enabled_ui(env.ground.enabled, |ui| {
        slider(ui, "friction", &mut env.ground.contact.friction, 0.0..=2.0, "", false);
        slider(ui, "elasticity", &mut env.ground.contact.restitution, 0.0..=1.0, "", false);
        slider(ui, "height", &mut env.ground.height, -2.0..=2.0, "m", false);
    });
    ui.checkbox(&mut env.sphere.enabled, "Sphere");
    ui.add_enabled_ui(env.sphere.enabled, |ui| {
        slider(ui, "friction", &mut env.sphere.contact.friction, 0.0..=2.0, "", false);
        slider(ui, "elasticity", &mut env.sphere.contact.restitution, 0.0..=1.0, "", false);
        slider(ui, "radius", &mut env.sphere.radius, 0.02..=3.0, "m", false);
        vec3_edit(ui, "centre", &mut env.sphere.center, 100.0);
    });
}
