//! Scenes: open, save, presets.

use std::path::PathBuf;

use egui::Ui;

use crate::platform;
use crate::session::Session;

/// A preset scene: a file in `scenes/` next to the working directory (desktop), or a copy
/// built into the page (browser, which has no folder to read).
#[derive(Clone, Debug, PartialEq)]
pub enum Preset {
    /// A scene file.
    File(PathBuf),
    /// A scene compiled in ([`drape_scene::built_in`]), by name.
    BuiltIn(&'static str),
}

impl Preset {
    /// What the menu shows.
    pub fn name(&self) -> String {
        match self {
            Preset::File(p) => p.file_stem().map_or_else(|| p.display().to_string(), |s| s.to_string_lossy().into_owned()),
            Preset::BuiltIn(name) => name.to_string(),
        }
    }
}

/// The presets: `scenes/*.toml` on the desktop, where the working directory has that folder
/// (edits to its files show); otherwise, and in the browser, the copies built into the
/// program ([`drape_scene::built_in`]).
pub fn presets() -> Vec<Preset> {
    let mut found: Vec<PathBuf> = if cfg!(target_arch = "wasm32") {
        Vec::new()
    } else {
        std::fs::read_dir("scenes")
            .into_iter()
            .flatten()
            .flatten()
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|e| e == "toml"))
            .collect()
    };
    found.sort();
    if found.is_empty() {
        return drape_scene::built_in::SCENES.iter().map(|(name, _)| Preset::BuiltIn(name)).collect();
    }
    found.into_iter().map(Preset::File).collect()
}

/// The Scenes section.
pub fn ui(ui: &mut Ui, session: &mut Session, presets: &[Preset]) {
    ui.label(format!("Scene: {}", session.file.scene.name));
    ui.horizontal(|ui| {
        ui.add(egui::TextEdit::singleline(&mut session.scene_path).desired_width(170.0).hint_text("scene.toml"));
        if platform::HAS_FILES && ui.button("Open").clicked() {
            let path = PathBuf::from(session.scene_path.trim());
            session.open_scene(Some(&path));
        }
        let save = if platform::HAS_FILES { "Save" } else { "Download" };
        if ui.button(save).clicked() {
            let path = PathBuf::from(session.scene_path.trim());
            session.save_scene(&path);
        }
    });
    #[cfg(target_arch = "wasm32")]
    if ui.button("Open file…").on_hover_text("Open a scene file (.toml) from this computer").clicked() {
        crate::dropped::pick(".toml");
    }
    if !platform::HAS_FILES {
        ui.small("Or drop a scene file (.toml) or a PNG/JPEG texture on the page.");
    }
    egui::ComboBox::from_label("Presets").selected_text("choose…").show_ui(ui, |ui| {
        if ui.selectable_label(false, "built-in default").clicked() {
            session.open_scene(None);
        }
        for preset in presets {
            if ui.selectable_label(false, preset.name()).clicked() {
                match preset {
                    Preset::File(path) => {
                        session.scene_path = path.display().to_string();
                        session.open_scene(Some(path));
                    }
                    Preset::BuiltIn(name) => {
                        session.scene_path = format!("{name}.toml");
                        session.open_built_in(name);
                    }
                }
            }
        }
    });
}
