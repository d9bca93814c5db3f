//! The frame loop: frames mapped onto steps, progress, stopping early, and the run's extremes.

use std::time::Instant;

use anyhow::Result;
use drape_sim::{SimError, Simulation};

use crate::progress::{Progress, Verbosity};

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

    /// Says so when the step had to change to fit the frame rate.
    pub fn note_adjusted(&self, scene_dt: f32, fps: f64, verbosity: Verbosity) {
        if verbosity != Verbosity::Quiet && (self.dt / scene_dt as f64 - 1.0).abs() > 0.01 {
            eprintln!("note: using dt = {:.6} s (scene says {scene_dt} s) so that every frame at {fps} fps falls on a step", self.dt);
        }
    }
}

/// What the loop saw.
#[derive(Debug)]
pub struct Outcome {
    /// Frames reached after frame 0.
    pub frames: u64,
    /// Wall time spent stepping physics, s.
    pub physics_seconds: f64,
    /// The failure that stopped it, if any.
    pub failure: Option<SimError>,
    /// Stopped by `should_stop` (Ctrl-C).
    pub interrupted: bool,
    /// Largest structural stretch over the frames.
    pub peak_stretch: f32,
    /// Lowest z of the centre of mass over the frames.
    pub min_center_of_mass_z: f32,
    /// Solver iterations summed.
    pub iterations: u64,
    /// Linear-solver (CG) iterations summed.
    pub linear_iterations: u64,
    /// Worst relative residual of any step ([`drape_sim::StepStats::residual`]).
    pub worst_residual: f32,
    /// Substeps summed over the steps, and the most any step took.
    pub substeps: u64,
    pub most_substeps: u32,
    /// Steps whose residual stayed above the tolerance (BDF2), or XPBD's checks above it that
    /// did not raise its substeps (at its most substeps, or with a count of them given).
    pub unconverged_steps: u64,
    /// Pieces of steps taken again as two halves for their self-contacts
    /// ([`drape_sim::StepStats::retaken`]).
    pub halved: u64,
}

/// Runs `timeline`, calling `on_frame(sim, k)` for k = 0 (the initial state) and after every
/// frame's steps; stops early on instability, or when `should_stop()` (asked before each
/// frame: Ctrl-C on the command line, a signal in Python) says so.
pub fn drive(
    sim: &mut Simulation,
    timeline: &Timeline,
    verbosity: Verbosity,
    should_stop: &dyn Fn() -> bool,
    mut on_frame: impl FnMut(&Simulation, u64) -> Result<()>,
) -> Result<Outcome> {
    let d = sim.diagnostics();
    let mut outcome = Outcome {
        frames: 0,
        physics_seconds: 0.0,
        failure: None,
        interrupted: false,
        peak_stretch: d.max_stretch,
        min_center_of_mass_z: d.center_of_mass.z,
        iterations: 0,
        linear_iterations: 0,
        worst_residual: 0.0,
        substeps: 0,
        most_substeps: 0,
        unconverged_steps: 0,
        halved: 0,
    };
    let tolerance = sim.params.tolerance;
    on_frame(sim, 0)?;
    let mut progress = Progress::new(timeline.frames, "frames", verbosity);
    'frames: while outcome.frames < timeline.frames {
        if should_stop() {
            outcome.interrupted = true;
            break;
        }
        let started = Instant::now();
        for _ in 0..timeline.steps_per_frame {
            match sim.step(timeline.dt as f32) {
                Ok(stats) => {
                    outcome.iterations += stats.iterations as u64;
                    outcome.linear_iterations += stats.linear_iterations as u64;
                    outcome.worst_residual = outcome.worst_residual.max(stats.residual);
                    outcome.substeps += stats.substeps as u64;
                    outcome.most_substeps = outcome.most_substeps.max(stats.substeps);
                    outcome.halved += stats.retaken as u64;
                    if measures_accuracy(sim.integrator()) && stats.measured && stats.residual > tolerance && !stats.raised {
                        outcome.unconverged_steps += 1;
                    }
                }
                Err(e) => {
                    outcome.physics_seconds += started.elapsed().as_secs_f64();
                    outcome.failure = Some(e);
                    break 'frames;
                }
            }
        }
        outcome.physics_seconds += started.elapsed().as_secs_f64();
        outcome.frames += 1;
        let d = sim.diagnostics();
        outcome.peak_stretch = outcome.peak_stretch.max(d.max_stretch);
        outcome.min_center_of_mass_z = outcome.min_center_of_mass_z.min(d.center_of_mass.z);
        if verbosity == Verbosity::Verbose {
            progress.println(&format!(
                "frame {}: t = {:.4} s, stretch {:.4}, kinetic {:.4e} J, total {:.4e} J",
                outcome.frames,
                sim.time(),
                d.max_stretch,
                d.kinetic_energy,
                d.total_energy()
            ));
        }
        on_frame(sim, outcome.frames)?;
        progress.set(outcome.frames);
    }
    progress.finish();
    warn_of_inaccuracy(sim, &outcome, outcome.frames * timeline.steps_per_frame, verbosity);
    Ok(outcome)
}

/// Whether `kind`'s steps carry an error to hold against `solver.tolerance` (BDF2's own
/// estimate, XPBD's measured one; see [`drape_sim::accuracy`]).
pub fn measures_accuracy(kind: drape_sim::IntegratorKind) -> bool {
    matches!(kind, drape_sim::IntegratorKind::Bdf2 | drape_sim::IntegratorKind::Xpbd)
}

/// Tells the user when the implicit solve fell short of what the scene asked for.
fn warn_of_inaccuracy(sim: &Simulation, outcome: &Outcome, steps: u64, verbosity: Verbosity) {
    if verbosity == Verbosity::Quiet {
        return;
    }
    if sim.integrator() == drape_sim::IntegratorKind::Bdf2 && outcome.unconverged_steps > 0 {
        eprintln!(
            "warning: {} of {} steps ended above solver.tolerance = {:.1e} (worst estimated error {:.1e}) at the \
             most substeps BDF2 may take; raise solver.max_iterations or the scene's substeps",
            outcome.unconverged_steps, steps, sim.params.tolerance, outcome.worst_residual
        );
    }
    if sim.integrator() == drape_sim::IntegratorKind::Xpbd && outcome.unconverged_steps > 0 {
        let left = if sim.params.xpbd_adapts() {
            format!("at its most substeps ({} a step, the shortest it takes)", sim.most_substep_factor())
        } else {
            format!("at the {} substeps given (solver.substeps = \"auto\" lets it meet the tolerance)", sim.params.substeps)
        };
        eprintln!(
            "warning: XPBD's cloth was measured up to {:.1e} in strain from the material's (solver.tolerance = {:.1e}) \
             in {} of its checks {left}; the integrator bdf2 meets the tolerance",
            outcome.worst_residual, sim.params.tolerance, outcome.unconverged_steps,
        );
    }
    let tolerance = sim.params.cg_tolerance;
    if sim.integrator() == drape_sim::IntegratorKind::BackwardEuler && outcome.worst_residual > 10.0 * tolerance {
        eprintln!(
            "warning: conjugate gradients stopped at their limit of {} iterations with a residual of {:.1e} (tolerance {tolerance:.0e}); \
             the implicit solve is inaccurate: raise solver.cg_max_iterations or shorten the step",
            sim.params.cg_max_iterations, outcome.worst_residual
        );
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
