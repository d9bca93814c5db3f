//! Scenes: open, save, presets.

use std::path::{Path, PathBuf};

use egui::Ui;

use crate::app::session::Session;

/// Preset scene files next to the working directory (`scenes/*.toml`).
pub fn presets() -> Vec<PathBuf> {
    let mut found: Vec<PathBuf> = std::fs::read_dir("scenes")
        .into_iter()
        .flatten()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    found.sort();
    found
}

/// The Scenes section.
pub fn ui(ui: &mut Ui, session: &mut Session, presets: &[PathBuf]) {
    ui.label(format!("Scene: {}", session.file.scene.name));
    ui.horizontal(|ui| {
        ui.add(egui::TextEdit::singleline(&mut session.scene_path).desired_width(170.0).hint_text("scene.toml"));
        if ui.button("Open").clicked() {
            let path = PathBuf::from(session.scene_path.trim());
            session.open_scene(Some(&path));
        }
        if ui.button("Save").clicked() {
            let path = PathBuf::from(session.scene_path.trim());
            session.save_scene(&path);
        }
    });
    egui::ComboBox::from_label("Presets").selected_text("choose…").show_ui(ui, |ui| {
        if ui.selectable_label(false, "built-in default").clicked() {
            session.open_scene(None);
        }
        for p in presets {
            let name = p.file_stem().map_or_else(|| p.display().to_string(), |s| s.to_string_lossy().into_owned());
            if ui.selectable_label(false, name).clicked() {
                session.scene_path = p.display().to_string();
                session.open_scene(Some(Path::new(p)));
            }
        }
    });
}
