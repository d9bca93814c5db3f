//! What `run`, `render` and `bench` share: scene set-up with command-line overrides, and
//! Ctrl-C. The frame loop itself is [`drape_run::frames`].

use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::Result;
use drape_scene::{Scene, SceneFile};
use drape_sim::Simulation;

use crate::cli::SceneArgs;

static INTERRUPTED: AtomicBool = AtomicBool::new(false);

/// Installs the Ctrl-C handler: the running command finishes its current frame, writes what
/// it has (whole files only) and stops.
pub fn install_interrupt_handler() {
    let _ = ctrlc::set_handler(|| INTERRUPTED.store(true, Ordering::SeqCst));
}

/// Whether Ctrl-C was pressed.
pub fn interrupted() -> bool {
    INTERRUPTED.load(Ordering::SeqCst)
}

/// A scene with the command line's overrides applied, and its simulation.
pub struct Prepared {
    /// The scene file as loaded.
    pub file: SceneFile,
    /// The scene after overrides.
    pub scene: Scene,
    /// Ready to step.
    pub sim: Simulation,
}

/// Loads the scene (built-in when none) and applies `--resolution`, `--integrator`, `--substeps`.
pub fn prepare(args: &SceneArgs) -> Result<Prepared> {
    let file = super::load_scene(args.scene.as_deref())?;
    let mut scene = file.scene.clone();
    if let Some(n) = args.resolution {
        scene.set_resolution(n);
    }
    if let Some(kind) = args.integrator {
        scene.solver.integrator = kind;
    }
    if let Some(substeps) = args.substeps {
        scene.solver.substeps = drape_scene::Substeps::Count(substeps as u64);
    }
    let sim = scene.simulation(&file.base_dir, &file.origin).map_err(|e| anyhow::anyhow!("{e}"))?;
    Ok(Prepared { file, scene, sim })
}
