//! Colliders: ground, sphere, the collider list, thickness and self-collision.

use egui::Ui;

use super::{slider, vec3_edit};
use crate::session::{ControlTarget, Session};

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

/// The Contact part of the Colliders section: thickness, self-collision, and the collider
/// list (material of each, and which one the keys move).
pub fn contact_ui(ui: &mut Ui, session: &mut Session) {
    let collision = &mut session.sim.model.environment.collision;
    slider(ui, "thickness", &mut collision.thickness, 0.0..=0.05, "m", false);
    ui.checkbox(&mut collision.self_collision, "Self-collision")
        .on_hover_text("Non-neighbouring parts of the cloth stay a thickness apart and never pass through each other");
    ui.add_enabled_ui(collision.self_collision, |ui| {
        slider(ui, "layer friction", &mut collision.self_friction, 0.0..=2.0, "", false);
    });
    if session.sim.model.environment.colliders.is_empty() {
        return;
    }
    ui.label("Colliders (the Collider target moves the one chosen; W/S A/D Q/E)");
    let count = session.sim.model.environment.colliders.len();
    for i in 0..count {
        let name = format!("{} {}", session.sim.model.environment.colliders[i].shape_name(), i + 1);
        ui.horizontal(|ui| {
            if ui.radio(session.collider == Some(i), name).clicked() {
                session.collider = Some(i);
                session.target = ControlTarget::Collider;
            }
        });
        let contact = &mut session.sim.model.environment.colliders[i].contact;
        ui.indent(i, |ui| {
            slider(ui, "friction", &mut contact.friction, 0.0..=2.0, "", false);
            slider(ui, "elasticity", &mut contact.restitution, 0.0..=1.0, "", false);
        });
    }
    if ui.radio(session.collider.is_none(), "sphere").clicked() {
        session.collider = None;
        session.target = ControlTarget::Collider;
    }
}
