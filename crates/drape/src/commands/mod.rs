//! The subcommands.

pub mod bench;
pub mod check;
pub mod driver;
pub mod render;
pub mod run;

use anyhow::Result;
use drape_scene::SceneFile;
use std::path::Path;

/// Loads `path`, or the built-in scene when `None`.
pub fn load_scene(path: Option<&Path>) -> Result<SceneFile> {
    match path {
        Some(p) => SceneFile::load(p).map_err(|e| anyhow::anyhow!("{e}")),
        None => Ok(SceneFile::built_in()),
    }
}
