//! `drape run`: simulate a scene headless, exporting frames and a summary.

use std::time::Instant;

use anyhow::Result;
use drape_sim::{IntegratorKind, SimError, Simulation};

use super::driver::{self, Outcome, Timeline};
use crate::cli::RunArgs;
use crate::export::{Exporter, atomic};
use crate::progress::Verbosity;
use crate::summary::{Accuracy, Failure, Final, Summary};

/// Runs the scene. Instability is not an error here: the summary says `stable: false`.
pub fn run(args: &RunArgs, verbosity: Verbosity) -> Result<Summary> {
    let started = Instant::now();
    let driver::Prepared { scene, mut sim, .. } = driver::prepare(&args.scene)?;
    let timeline = Timeline::new(args.time.duration, args.time.fps, scene.solver.dt as f64);
    timeline.note_adjusted(scene.solver.dt, args.time.fps, verbosity);
    let mut exporter = match &args.out {
        Some(dir) => Some(Exporter::new(dir, &args.format, timeline.frames + 1, sim.model.particle_count(), &scene.name)?),
        None => None,
    };
    let outcome = driver::drive(&mut sim, &timeline, verbosity, |sim, frame| match &mut exporter {
        Some(e) => e.frame(sim, frame),
        None => Ok(()),
    })?;
    if let Some(e) = &exporter {
        e.finish(&sim)?;
    }
    let summary = summarise(&scene.name, &sim, &timeline, args.time.fps, outcome, started.elapsed().as_secs_f64());
    if let Some(path) = &args.summary {
        write_summary(path, &summary)?;
    }
    Ok(summary)
}

/// Writes the summary as JSON to `path` ("-" is standard output).
pub fn write_summary(path: &std::path::Path, summary: &Summary) -> Result<()> {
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
        accuracy: (sim.integrator() == IntegratorKind::Bdf2).then_some(Accuracy {
            tolerance: sim.params.tolerance,
            worst_residual: outcome.worst_residual,
            unconverged_steps: outcome.unconverged_steps,
        }),
        mean_substeps: if sim.steps() > 0 { outcome.substeps as f64 / sim.steps() as f64 } else { 0.0 },
        most_substeps: outcome.most_substeps,
    }
}
