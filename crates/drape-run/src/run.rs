//! A headless run of a scene: frames stepped, exported and summarised — what `drape run` does
//! and what `drape.run` in Python does.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Result;
use drape_scene::Scene;
use drape_sim::{IntegratorKind, SimError, Simulation};

use crate::export::{Exporter, Format, atomic};
use crate::frames::{self, Outcome, Timeline};
use crate::progress::Verbosity;
use crate::summary::{Accuracy, Failure, Final, Summary};

/// What to run and what to write.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// Simulated seconds.
    pub duration: f64,
    /// Frames per simulated second (frame k is the state at t = k / fps).
    pub fps: f64,
    /// Folder for the frames (frame_00000.* is the initial state); none writes no frames.
    pub out: Option<PathBuf>,
    /// Mesh formats written into `out`.
    pub formats: Vec<Format>,
    /// JSON summary file ("-" is standard output).
    pub summary: Option<PathBuf>,
    /// How much to print on standard error.
    pub verbosity: Verbosity,
}

/// Runs `sim`, built from `scene`, for `options.duration` s: frames exported as they come,
/// `on_frame(sim, k)` called at every frame k (k = 0 is the initial state), the summary written.
/// Instability is not an error here: the summary says `stable: false`. `started` is when the
/// run began (scene loading included), for the summary's `total_seconds`.
pub fn run(
    scene: &Scene,
    sim: &mut Simulation,
    options: &RunOptions,
    started: Instant,
    should_stop: &dyn Fn() -> bool,
    mut on_frame: impl FnMut(&Simulation, u64),
) -> Result<Summary> {
    let timeline = Timeline::new(options.duration, options.fps, scene.solver.dt as f64);
    timeline.note_adjusted(scene.solver.dt, options.fps, options.verbosity);
    let mut exporter = match &options.out {
        Some(dir) => Some(Exporter::new(dir, &options.formats, timeline.frames + 1, sim.model.particle_count(), &scene.name)?),
        None => None,
    };
    let outcome = frames::drive(sim, &timeline, options.verbosity, should_stop, |sim, frame| {
        on_frame(sim, frame);
        match &mut exporter {
            Some(e) => e.frame(sim, frame),
            None => Ok(()),
        }
    })?;
    if let Some(e) = &exporter {
        e.finish(sim)?;
    }
    let summary = summarise(&scene.name, sim, &timeline, options.fps, outcome, started.elapsed().as_secs_f64());
    if let Some(path) = &options.summary {
        write_summary(path, &summary)?;
    }
    Ok(summary)
}

/// Writes the summary as JSON to `path` ("-" is standard output).
pub fn write_summary(path: &Path, summary: &Summary) -> Result<()> {
    let json = serde_json::to_string_pretty(summary)?;
    if path.as_os_str() == "-" {
        println!("{json}");
        Ok(())
    } else {
        atomic::write(path, |w| writeln!(w, "{json}"))
    }
}

/// The summary of a finished (or stopped) run.
pub fn summarise(name: &str, sim: &Simulation, timeline: &Timeline, fps: f64, outcome: Outcome, total: f64) -> Summary {
    let failure = outcome.failure.map(|e| match &e {
        SimError::Unstable { time, step, .. } => Failure { time: *time, step: *step, message: e.to_string() },
        other => Failure { time: sim.time(), step: sim.steps(), message: other.to_string() },
    });
    Summary {
        scene: name.to_string(),
        integrator: sim.integrator().to_string(),
        particles: sim.model.particle_count(),
        springs: sim.model.springs.len(),
        triangles: sim.model.triangles.len(),
        frames: outcome.frames + 1,
        steps: sim.steps(),
        substeps: sim.last_stats().substeps,
        dt: timeline.dt,
        fps,
        sim_seconds: sim.time(),
        wall_seconds: outcome.physics_seconds,
        total_seconds: total,
        stable: failure.is_none(),
        interrupted: outcome.interrupted,
        failure,
        last: Final::of(&sim.diagnostics()),
        peak_stretch: outcome.peak_stretch,
        min_center_of_mass_z: outcome.min_center_of_mass_z,
        solver_iterations: outcome.iterations,
        linear_iterations: outcome.linear_iterations,
        worst_cg_residual: if sim.integrator() == IntegratorKind::BackwardEuler { outcome.worst_residual } else { 0.0 },
        accuracy: crate::frames::measures_accuracy(sim.integrator()).then_some(Accuracy {
            tolerance: sim.params.tolerance,
            worst_residual: outcome.worst_residual,
            unconverged_steps: outcome.unconverged_steps,
        }),
        mean_substeps: if sim.steps() > 0 { outcome.substeps as f64 / sim.steps() as f64 } else { 0.0 },
        most_substeps: outcome.most_substeps,
        halved_for_contacts: outcome.halved,
    }
}
