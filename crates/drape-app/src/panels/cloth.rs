//! Cloth: size and resolution (rebuild), pins, materials, texture, draw mode, controls.

use std::path::PathBuf;

use drape_render::{BuiltinTexture, DrawMode, SpringColoring};
use drape_scene::Shape;
use drape_sim::{PinSpec, SpringKind};
use egui::Ui;

use super::slider;
use crate::session::{ControlTarget, Session, TextureChoice};

/// The Cloth section.
pub fn ui(ui: &mut Ui, session: &mut Session) {
    if session.file.scene.cloth.shape == Shape::Grid {
        let edit = &mut session.cloth_edit;
        ui.horizontal(|ui| {
            let label = ui.label("Resolution");
            ui.add(egui::DragValue::new(&mut edit.resolution[0]).range(2..=512))
                .labelled_by(label.id)
                .on_hover_text("Particles per row: 2 to 512");
            ui.label("×");
            ui.add(egui::DragValue::new(&mut edit.resolution[1]).range(2..=512)).labelled_by(label.id).on_hover_text("Rows: 2 to 512");
        });
        ui.horizontal(|ui| {
            let label = ui.label("Size");
            ui.add(egui::DragValue::new(&mut edit.size[0]).speed(0.01).range(0.05..=20.0).suffix(" m")).labelled_by(label.id);
            ui.label("×");
            ui.add(egui::DragValue::new(&mut edit.size[1]).speed(0.01).range(0.05..=20.0).suffix(" m")).labelled_by(label.id);
        });
        let cloth = &session.file.scene.cloth;
        let pending = edit.resolution != cloth.resolution || edit.size != cloth.size.to_array();
        if ui
            .add_enabled(pending, egui::Button::new("Rebuild cloth"))
            .on_hover_text("Apply resolution and size (restarts the cloth)")
            .clicked()
        {
            session.rebuild();
        }
    }
    ui.horizontal(|ui| {
        ui.label("Pins");
        if ui.button("Upper corners").clicked() {
            session.set_pins(PinSpec::UpperCorners);
        }
        if ui.button("Upper edge").clicked() {
            session.set_pins(PinSpec::UpperEdge);
        }
        if ui.button("Drop").clicked() {
            session.sim.drop_cloth();
        }
    });
    if session.file.scene.cloth.shape != Shape::Rope {
        let current = session.file.scene.cloth.fabric.clone();
        let mut chosen = current.clone();
        egui::ComboBox::from_label("Fabric").selected_text(current.as_deref().unwrap_or("custom springs")).show_ui(ui, |ui| {
            ui.selectable_value(&mut chosen, None, "custom springs");
            for f in drape_sim::FABRICS {
                ui.selectable_value(&mut chosen, Some(f.name.to_string()), f.name).on_hover_text(format!(
                    "{} kg/m², stretch {} N/m, shear {} N/m, bending {:.1e} N·m",
                    f.density, f.stretch, f.shear, f.bending
                ));
            }
        });
        if chosen != current {
            session.set_fabric(chosen);
        }
    }
    ui.label("Springs");
    for kind in SpringKind::ALL {
        let m = session.sim.model.materials.get_mut(kind);
        ui.horizontal(|ui| {
            ui.label(format!("{:<10}", kind.name()));
        });
        slider(ui, "ks", &mut m.stiffness, 0.0..=100_000.0, "N/m", true);
        slider(ui, "kd", &mut m.damping, 0.0..=50.0, "N s/m", true);
    }
    ui.separator();
    texture_ui(ui, session);
    ui.horizontal(|ui| {
        ui.label("Draw");
        for mode in DrawMode::ALL {
            ui.radio_value(&mut session.view.draw_mode, mode, mode.name());
        }
    });
    if session.view.draw_mode == DrawMode::Springs {
        ui.horizontal(|ui| {
            ui.label("Colour by");
            ui.radio_value(&mut session.view.spring_coloring, SpringColoring::Kind, "kind");
            ui.radio_value(&mut session.view.spring_coloring, SpringColoring::Strain, "strain");
        });
    }
}

fn texture_ui(ui: &mut Ui, session: &mut Session) {
    let current = match &session.texture {
        TextureChoice::Builtin(b) => b.name().to_string(),
        TextureChoice::File(p) => p.file_name().map_or("file".into(), |n| n.to_string_lossy().into_owned()),
    };
    let mut choice = None;
    egui::ComboBox::from_label("Texture").selected_text(current).show_ui(ui, |ui| {
        for b in BuiltinTexture::ALL {
            if ui.selectable_label(session.texture == TextureChoice::Builtin(b), b.name()).clicked() {
                choice = Some(TextureChoice::Builtin(b));
            }
        }
    });
    if crate::platform::HAS_FILES {
        ui.horizontal(|ui| {
            ui.add(egui::TextEdit::singleline(&mut session.texture_path).hint_text("image.png or .jpg").desired_width(150.0));
            if ui.button("Load image").on_hover_text("Load a PNG or JPEG file as the cloth texture").clicked() {
                choice = Some(TextureChoice::File(PathBuf::from(session.texture_path.trim())));
            }
        });
    } else {
        #[cfg(target_arch = "wasm32")]
        if ui.button("Load image…").on_hover_text("Use a PNG or JPEG from this computer as the cloth texture").clicked() {
            crate::dropped::pick("image/png,image/jpeg,.png,.jpg,.jpeg");
        }
        ui.small("Or drop a PNG or JPEG on the page.");
    }
    if let Some(choice) = choice {
        session.set_texture(choice);
    }
}

/// The Controls section: what the keys move, grab mode, shortcuts.
pub fn controls_ui(ui: &mut Ui, session: &mut Session) {
    ui.horizontal_wrapped(|ui| {
        ui.label("Keys move");
        for t in ControlTarget::ALL {
            ui.radio_value(&mut session.target, t, t.label());
        }
    });
    let mut grab = session.grab_mode;
    let hint = "G. Hold the left mouse button on the cloth to drag it; right click or G leaves";
    if ui.checkbox(&mut grab, "Grab mode").on_hover_text(hint).changed() {
        session.grab_mode = grab;
        if !grab {
            session.sim.release();
        }
    }
    ui.small("W/S up/down · A/D left/right · Q/E in/out · Z/C turn the pins · Space pause · R reset · G grab");
    ui.small("Mouse: left drag orbit (grab mode: the cloth or a collider) · right/middle or shift-drag pan · wheel zoom");
}
