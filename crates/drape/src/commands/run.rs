//! `drape run`: simulate a scene headless, exporting frames and a summary.

use std::time::Instant;

use anyhow::Result;
use drape_sim::{SimError, Simulation};

use crate::cli::RunArgs;
use crate::export::{Exporter, atomic};
use crate::progress::{Progress, Verbosity};
use crate::summary::{Failure, Final, Summary};

/// How the run's frames map onto steps.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Timeline {
    /// Frame intervals (frames written = this + 1).
    pub frames: u64,
    /// Steps per frame.
    pub steps_per_frame: u64,
    /// Step length, s: the scene's dt adjusted so that frames fall on steps.
    pub dt: f64,
}

impl Timeline {
    /// `duration` s at `fps`, with steps as close to `dt` as lets every frame land on a step.
    pub fn new(duration: f64, fps: f64, dt: f64) -> Self {
        let frame = 1.0 / fps;
        let steps_per_frame = (frame / dt).round().max(1.0) as u64;
        Timeline { frames: (duration * fps).round() as u64, steps_per_frame, dt: frame / steps_per_frame as f64 }
    }
}

/// Runs the scene. Instability is not an error here: the summary says `stable: false`.
pub fn run(args: &RunArgs, verbosity: Verbosity) -> Result<Summary> {
    let started = Instant::now();
    let file = super::load_scene(args.scene.as_deref())?;
    let mut scene = file.scene.clone();
    if let Some(n) = args.resolution {
        scene.set_resolution(n);
    }
    if let Some(kind) = args.integrator {
        scene.solver.integrator = kind;
    }
    if let Some(substeps) = args.substeps {
        scene.solver.substeps = substeps as u64;
    }
    let mut sim = scene.simulation(&file.base_dir, &file.origin).map_err(|e| anyhow::anyhow!("{e}"))?;
    let timeline = Timeline::new(args.duration, args.fps, scene.solver.dt as f64);
    if verbosity != Verbosity::Quiet && (timeline.dt / scene.solver.dt as f64 - 1.0).abs() > 0.01 {
        eprintln!(
            "note: using dt = {:.6} s (scene says {} s) so that every frame at {} fps falls on a step",
            timeline.dt, scene.solver.dt, args.fps
        );
    }
    let mut exporter = match &args.out {
        Some(dir) => Some(Exporter::new(dir, &args.format, timeline.frames + 1, &scene.name)?),
        None => None,
    };
    if let Some(e) = &mut exporter {
        e.frame(&sim, 0)?;
    }

    let mut progress = Progress::new(timeline.frames, "frames", verbosity);
    let mut tracker = Tracker::new(&sim);
    let mut physics = 0.0f64;
    let mut failure = None;
    let mut frame = 0;
    'frames: while frame < timeline.frames {
        let t0 = Instant::now();
        for _ in 0..timeline.steps_per_frame {
            match sim.step(timeline.dt as f32) {
                Ok(stats) => tracker.iterations += stats.iterations as u64,
                Err(e) => {
                    physics += t0.elapsed().as_secs_f64();
                    failure = Some(e);
                    break 'frames;
                }
            }
        }
        physics += t0.elapsed().as_secs_f64();
        frame += 1;
        tracker.observe(&sim);
        if verbosity == Verbosity::Verbose {
            let d = sim.diagnostics();
            progress.println(&format!(
                "frame {frame}: t = {:.4} s, stretch {:.4}, kinetic {:.4e} J, total {:.4e} J",
                sim.time(),
                d.max_stretch,
                d.kinetic_energy,
                d.total_energy()
            ));
        }
        if let Some(e) = &mut exporter {
            e.frame(&sim, frame)?;
        }
        progress.set(frame);
    }
    progress.finish();
    if let Some(e) = &exporter {
        e.finish(&sim)?;
    }

    let summary = summarise(&scene.name, &sim, &timeline, args.fps, frame, physics, started.elapsed().as_secs_f64(), failure, &tracker);
    if let Some(path) = &args.summary {
        let json = serde_json::to_string_pretty(&summary)?;
        if path.as_os_str() == "-" {
            println!("{json}");
        } else {
            atomic::write(path, |w| writeln!(w, "{json}"))?;
        }
    }
    Ok(summary)
}

/// Extremes over the run's frames.
struct Tracker {
    peak_stretch: f32,
    min_com_z: f32,
    iterations: u64,
}

impl Tracker {
    fn new(sim: &Simulation) -> Self {
        let d = sim.diagnostics();
        Tracker { peak_stretch: d.max_stretch, min_com_z: d.center_of_mass.z, iterations: 0 }
    }

    fn observe(&mut self, sim: &Simulation) {
        let d = sim.diagnostics();
        self.peak_stretch = self.peak_stretch.max(d.max_stretch);
        self.min_com_z = self.min_com_z.min(d.center_of_mass.z);
    }
}

#[allow(clippy::too_many_arguments)]
fn summarise(
    name: &str,
    sim: &Simulation,
    timeline: &Timeline,
    fps: f64,
    frame: u64,
    physics: f64,
    total: f64,
    failure: Option<SimError>,
    tracker: &Tracker,
) -> Summary {
    let failure = failure.map(|e| match &e {
        SimError::Unstable { time, step, .. } => Failure { time: *time, step: *step, message: e.to_string() },
        other => Failure { time: sim.time(), step: sim.steps(), message: other.to_string() },
    });
    Summary {
        scene: name.to_string(),
        integrator: sim.integrator().to_string(),
        particles: sim.model.particle_count(),
        springs: sim.model.springs.len(),
        triangles: sim.model.triangles.len(),
        frames: frame + 1,
        steps: sim.steps(),
        substeps: sim.last_stats().substeps,
        dt: timeline.dt,
        fps,
        sim_seconds: sim.time(),
        wall_seconds: physics,
        total_seconds: total,
        stable: failure.is_none(),
        failure,
        last: Final::of(&sim.diagnostics()),
        peak_stretch: tracker.peak_stretch,
        min_center_of_mass_z: tracker.min_com_z,
        solver_iterations: tracker.iterations,
    }
}

#[cfg(test)]
mod tests {
    use super::Timeline;

    #[test]
    fn frames_fall_on_steps() {
        let t = Timeline::new(2.0, 60.0, 0.0041667);
        assert_eq!((t.frames, t.steps_per_frame), (120, 4));
        assert!((t.dt * 4.0 - 1.0 / 60.0).abs() < 1e-12);
        let coarse = Timeline::new(1.0, 60.0, 0.1);
        assert_eq!(coarse.steps_per_frame, 1);
    }
}
