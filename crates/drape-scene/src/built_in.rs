//! The preset scenes of `scenes/` and the mesh files they use, built into the program: the web
//! page has no folder to read them from. A scene opened from here has [`FOLDER`] as its base
//! folder, and its relative mesh paths are looked up in [`FILES`] instead of on disk.

use std::path::{Path, PathBuf};

use crate::{Scene, SceneErrors, SceneFile};

/// The base folder of a built-in scene (not a folder on disk).
pub const FOLDER: &str = "<built-in>";

macro_rules! scenes {
    ($($name:literal),* $(,)?) => {
        &[$(($name, include_str!(concat!("../../../scenes/", $name, ".toml")))),*]
    };
}

/// Every preset of `scenes/`, by name (the file's stem), in the folder's order.
pub const SCENES: &[(&str, &str)] = scenes!(
    "bench-hang",
    "cape",
    "catenary",
    "corners",
    "curtain",
    "default",
    "flag",
    "heap",
    "rope",
    "round-tablecloth",
    "table",
    "tablecloth",
    "twist",
);

/// The files the presets refer to, by their path relative to `scenes/`.
pub const FILES: &[(&str, &[u8])] = &[
    ("meshes/round-tablecloth.obj", include_bytes!("../../../scenes/meshes/round-tablecloth.obj")),
    ("meshes/table.obj", include_bytes!("../../../scenes/meshes/table.obj")),
];

/// The built-in preset `name`, validated, as if opened from `scenes/NAME.toml`.
pub fn scene(name: &str) -> Option<Result<SceneFile, SceneErrors>> {
    let (name, text) = SCENES.iter().find(|(n, _)| *n == name)?;
    let origin = format!("{name}.toml");
    Some(Scene::parse(text, &origin).map(|scene| SceneFile { scene, origin, base_dir: PathBuf::from(FOLDER) }))
}

/// The built-in file at `path` (one under [`FOLDER`]), if it is one.
pub fn file(path: &Path) -> Option<&'static [u8]> {
    let relative = path.strip_prefix(FOLDER).ok()?;
    FILES.iter().find(|(name, _)| Path::new(name) == relative).map(|(_, bytes)| *bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_preset_of_the_folder_is_built_in_and_builds() {
        let folder = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes");
        let mut on_disk: Vec<String> = std::fs::read_dir(&folder)
            .unwrap()
            .filter_map(|e| e.ok()?.path().file_stem().map(|s| s.to_string_lossy().into_owned()))
            .filter(|stem| folder.join(format!("{stem}.toml")).is_file())
            .collect();
        on_disk.sort();
        let built_in: Vec<String> = SCENES.iter().map(|(n, _)| n.to_string()).collect();
        assert_eq!(built_in, on_disk, "scenes/ and the built-in presets list the same scenes");
        for (name, _) in SCENES {
            let file = scene(name).unwrap().unwrap_or_else(|e| panic!("{name}: {e}"));
            file.simulation().unwrap_or_else(|e| panic!("{name} builds from the built-in files: {e}"));
        }
        assert!(scene("no-such").is_none());
    }

    #[test]
    fn built_in_files_are_the_folder_s() {
        let folder = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes");
        for (name, bytes) in FILES {
            assert_eq!(std::fs::read(folder.join(name)).unwrap(), *bytes, "{name}");
            assert_eq!(file(&Path::new(FOLDER).join(name)), Some(*bytes));
        }
        assert_eq!(file(Path::new("meshes/table.obj")), None, "only paths under the built-in folder");
    }
}
