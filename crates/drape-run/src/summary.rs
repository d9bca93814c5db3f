//! The JSON summary `drape run` writes (a contract: see the README).

use serde::Serialize;

/// Everything a run reports.
#[derive(Debug, Serialize)]
pub struct Summary {
    /// Scene name.
    pub scene: String,
    /// Integrator used.
    pub integrator: String,
    /// Particle count.
    pub particles: usize,
    /// Spring count.
    pub springs: usize,
    /// Triangle count.
    pub triangles: usize,
    /// Frames written or reached, including frame 0.
    pub frames: u64,
    /// Steps taken.
    pub steps: u64,
    /// Substeps per step (the last step's, for adaptive Euler).
    pub substeps: u32,
    /// Step length actually used, s.
    pub dt: f64,
    /// Frames per simulated second.
    pub fps: f64,
    /// Simulated time reached, s.
    pub sim_seconds: f64,
    /// Wall-clock time spent stepping the physics, s.
    pub wall_seconds: f64,
    /// Wall-clock time of the whole run including export, s.
    pub total_seconds: f64,
    /// Whether the run finished without instability.
    pub stable: bool,
    /// Stopped early by Ctrl-C (the files written are whole).
    pub interrupted: bool,
    /// What went wrong, when `stable` is false.
    pub failure: Option<Failure>,
    /// The last good state.
    #[serde(rename = "final")]
    pub last: Final,
    /// Largest structural stretch seen at any frame.
    pub peak_stretch: f32,
    /// Lowest z reached by the centre of mass at any frame, m (the swing reach of the benchmark).
    pub min_center_of_mass_z: f32,
    /// Solver iterations summed over the run (backward Euler: CG iterations; BDF2: Newton
    /// iterations; XPBD: constraint sweeps).
    pub solver_iterations: u64,
    /// Conjugate-gradient iterations summed over the run (backward Euler and BDF2).
    pub linear_iterations: u64,
    /// Worst relative CG residual of any step (backward Euler; 0 for the other methods).
    pub worst_cg_residual: f32,
    /// BDF2's and XPBD's accuracy: the tolerance asked for (`solver.tolerance`), the worst
    /// error any step was estimated to be left with (BDF2: the README's definition of the
    /// tolerance; XPBD: the strain error measured every few steps, `drape_sim::accuracy`), and
    /// how many steps ended above the tolerance (BDF2: at their `max_iterations`; XPBD: of
    /// the measured steps); the other methods report `null`.
    pub accuracy: Option<Accuracy>,
    /// Mean substeps per step over the run.
    pub mean_substeps: f64,
    /// Most substeps any step took.
    pub most_substeps: u32,
    /// Pieces of steps taken again as two halves because self-collision left contacts passed
    /// through (`drape_sim::contact_step`; 0 without self-collision, and under XPBD).
    pub halved_for_contacts: u64,
}

/// How close a BDF2 or XPBD run came to the tolerance.
#[derive(Debug, Serialize)]
pub struct Accuracy {
    /// `solver.tolerance`: the error a step may leave.
    pub tolerance: f32,
    /// The worst error any step was estimated to be left with.
    pub worst_residual: f32,
    /// Steps that ended above the tolerance.
    pub unconverged_steps: u64,
}

/// The failure of an unstable run.
#[derive(Debug, Serialize)]
pub struct Failure {
    /// Simulated time of the failed step, s.
    pub time: f64,
    /// Index of the failed step.
    pub step: u64,
    /// Human-readable cause.
    pub message: String,
}

/// Diagnostics of the final state.
#[derive(Debug, Serialize)]
pub struct Final {
    /// m.
    pub center_of_mass: [f32; 3],
    /// Largest l / L0 − 1 over structural springs.
    pub max_stretch: f32,
    /// J.
    pub kinetic_energy: f64,
    /// Kinetic + gravitational + elastic, J.
    pub total_energy: f64,
    /// Lowest particle, m.
    pub min_height: f32,
}

impl Final {
    /// From the simulation's diagnostics.
    pub fn of(d: &drape_sim::Diagnostics) -> Self {
        Final {
            center_of_mass: d.center_of_mass.to_array(),
            max_stretch: d.max_stretch,
            kinetic_energy: d.kinetic_energy,
            total_energy: d.total_energy(),
            min_height: d.min_height,
        }
    }
}
