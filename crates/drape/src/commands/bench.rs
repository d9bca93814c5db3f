//! `drape bench`: throughput of every integrator on the standard benchmark scene.
//!
//! Each integrator runs at the 60 Hz frame step at its default setting, except XPBD: backward
//! Euler with one substep and CG allowed 25 N iterations; BDF2 at its tolerance, choosing its
//! substeps; the explicit methods with the substeps their stability bound asks for; XPBD with
//! tethers to the pins and substeps growing with the resolution (its Gauss-Seidel sweeps need
//! more of them to keep a large cloth from stretching at its pins), raised on fast frames by
//! its CFL rule.

use std::time::Instant;

use anyhow::{Result, bail};
use drape_scene::SceneFile;
use drape_sim::integrators::symplectic_step_bound;
use drape_sim::{IntegratorKind, Simulation};
use serde::Serialize;

use crate::cli::BenchArgs;
use drape_run::export::atomic;
use drape_run::progress::{Progress, Verbosity};

/// One run's result.
#[derive(Debug, Serialize)]
pub struct Row {
    /// Grid side N.
    pub n: u64,
    /// Integrator.
    pub integrator: String,
    /// N².
    pub particles: usize,
    /// Springs.
    pub springs: usize,
    /// Step, s.
    pub dt: f64,
    /// Substeps per step (adaptive Euler: the last step's).
    pub substeps: u32,
    /// Simulated seconds reached.
    pub sim_seconds: f64,
    /// Wall seconds per simulated second.
    pub wall_per_sim_second: f64,
    /// Particles × substeps per wall second.
    pub particle_substeps_per_second: f64,
    /// Largest structural stretch at the end.
    pub final_stretch: f32,
    /// Largest structural stretch at any frame.
    pub peak_stretch: f32,
    /// Lowest z of the centre of mass (an undamped swing reaches −0.99).
    pub swing_reach: f32,
    /// The worst error a step was left with: BDF2's estimated error (`solver.tolerance`'s
    /// measure), XPBD's measured strain error (`drape_sim::accuracy`, the same measure),
    /// backward Euler's relative CG residual; `null` for the methods that have none.
    pub residual: Option<f32>,
    /// Against the converged reference (with `--reference`; `null` for the reference itself).
    pub versus_reference: Option<Versus>,
    /// Finished without instability.
    pub stable: bool,
    /// Stopped at --max-seconds before the end.
    pub partial: bool,
}

/// A run against the converged reference of the same size.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Versus {
    /// Final structural stretch over the reference's.
    pub final_ratio: f32,
    /// Peak structural stretch over the reference's.
    pub peak_ratio: f32,
    /// Swing reach minus the reference's, m.
    pub reach_error: f32,
}

impl Versus {
    fn of(row: &Row, reference: &Row) -> Self {
        Versus {
            final_ratio: row.final_stretch / reference.final_stretch,
            peak_ratio: row.peak_stretch / reference.peak_stretch,
            reach_error: row.swing_reach - reference.swing_reach,
        }
    }
}

/// The reference's substeps per step: this many times what symplectic Euler's stability bound
/// asks for. On the benchmark at N = 32 doubling it again moves the swing reach by 2e-4 m;
/// the stretch of this undamped, ringing cloth moves by up to 20 % (its waves never settle),
/// so compare stretch ratios to that spread.
pub const REFERENCE_REFINEMENT: u32 = 4;

/// The whole report.
#[derive(Debug, Serialize)]
pub struct Report {
    /// CPU model.
    pub cpu: String,
    /// Worker threads.
    pub threads: usize,
    /// Vector instructions of the vectorised loops ("AVX2" or "SSE2").
    pub vectors: String,
    /// Simulated seconds asked for per run.
    pub duration: f64,
    /// The runs.
    pub rows: Vec<Row>,
}

/// Runs the benchmark and prints the table.
pub fn bench(args: &BenchArgs, verbosity: Verbosity) -> Result<Report> {
    if let Some(threads) = args.threads {
        rayon::ThreadPoolBuilder::new().num_threads(threads as usize).build_global().ok();
    }
    drape_sim::simd::set_wide(!args.no_avx);
    let (cpu, threads, vectors) = (cpu_model(), rayon::current_num_threads(), drape_sim::simd::describe().to_string());
    let kinds: Vec<IntegratorKind> = if args.integrators == "all" {
        IntegratorKind::ALL.to_vec()
    } else {
        args.integrators
            .split(',')
            .map(|s| s.trim().parse())
            .collect::<Result<_, _>>()
            .map_err(|e| anyhow::anyhow!("--integrators: {e}"))?
    };
    if kinds.is_empty() {
        bail!("--integrators names no integrator");
    }
    let mut rows = Vec::new();
    if verbosity != Verbosity::Quiet {
        println!("# {cpu}, {threads} threads, {vectors} vectors");
        println!("{}", header());
    }
    for &n in &args.sizes {
        let reference = if args.reference { Some(run_reference(n, args, verbosity)?) } else { None };
        if let Some(r) = &reference
            && verbosity != Verbosity::Quiet
        {
            println!("{}", format_row(r));
        }
        for &kind in &kinds {
            if crate::commands::driver::interrupted() {
                break;
            }
            let (sim, dt) = setup(n, kind, args.substeps)?;
            let mut row = run_one(n, sim, dt, kind.to_string(), args, verbosity)?;
            row.versus_reference = reference.as_ref().filter(|r| !r.partial && r.stable).map(|r| Versus::of(&row, r));
            if verbosity != Verbosity::Quiet {
                println!("{}", format_row(&row));
            }
            rows.push(row);
        }
        rows.extend(reference);
    }
    let report = Report { cpu, threads, vectors, duration: args.duration, rows };
    if let Some(path) = &args.json {
        let json = serde_json::to_string_pretty(&report)?;
        atomic::write(path, |w| writeln!(w, "{json}"))?;
    }
    Ok(report)
}

/// The benchmark cloth at N × N with `kind` at its benchmark setting.
pub fn setup(n: u64, kind: IntegratorKind, substeps: Option<u32>) -> Result<(Simulation, f64)> {
    let mut file = SceneFile::bench();
    file.scene.set_resolution(n);
    file.scene.solver.integrator = kind;
    let mut sim = file.simulation().map_err(|e| anyhow::anyhow!("{e}"))?;
    let dt = 1.0 / 60.0;
    sim.params.for_benchmark(kind, n as usize);
    if let Some(substeps) = substeps {
        // Exactly what the user asked for.
        sim.params.substeps = substeps;
        sim.params.auto_substeps = false;
    }
    Ok((sim, dt))
}

/// The converged reference at N × N: symplectic Euler at [`REFERENCE_REFINEMENT`] times the
/// substeps its stability bound asks for (the material alone: no tethers).
fn run_reference(n: u64, args: &BenchArgs, verbosity: Verbosity) -> Result<Row> {
    let (mut sim, dt) = setup(n, IntegratorKind::SymplecticEuler, Some(1))?;
    let bound = symplectic_step_bound(&sim.model, &sim.control);
    sim.params.substeps = ((dt as f32 / bound).ceil() as u32 * REFERENCE_REFINEMENT).clamp(1, 1_000_000);
    sim.params.max_substeps = sim.params.substeps;
    sim.params.auto_substeps = false;
    run_one(n, sim, dt, format!("reference ({REFERENCE_REFINEMENT}x bound)"), args, verbosity)
}

fn run_one(n: u64, mut sim: Simulation, dt: f64, name: String, args: &BenchArgs, verbosity: Verbosity) -> Result<Row> {
    let steps = (args.duration / dt).round() as u64;
    let mut progress = Progress::new(steps, &format!("steps of {name} at N = {n}"), verbosity);
    let (mut peak, mut reach) = (0.0f32, f32::INFINITY);
    let (mut wall, mut substeps_done) = (0.0f64, 0u64);
    let mut residual = None::<f32>;
    let mut stable = true;
    let started = Instant::now();
    let kind = sim.integrator();
    for _ in 0..steps {
        let t0 = Instant::now();
        match sim.step(dt as f32) {
            Ok(stats) => {
                substeps_done += stats.substeps as u64;
                if matches!(kind, IntegratorKind::Bdf2 | IntegratorKind::BackwardEuler | IntegratorKind::Xpbd) {
                    residual = Some(residual.unwrap_or(0.0).max(stats.residual));
                }
            }
            Err(_) => {
                stable = false;
                break;
            }
        }
        wall += t0.elapsed().as_secs_f64();
        progress.set(sim.steps());
        let d = sim.diagnostics();
        peak = peak.max(d.max_stretch);
        reach = reach.min(d.center_of_mass.z);
        if started.elapsed().as_secs_f64() > args.max_seconds || crate::commands::driver::interrupted() {
            break;
        }
    }
    progress.finish();
    let sim_seconds = sim.time();
    let particles = sim.model.particle_count();
    Ok(Row {
        n,
        integrator: name,
        particles,
        springs: sim.model.springs.len(),
        dt,
        substeps: sim.last_stats().substeps,
        sim_seconds,
        wall_per_sim_second: if sim_seconds > 0.0 { wall / sim_seconds } else { f64::INFINITY },
        particle_substeps_per_second: if wall > 0.0 { particles as f64 * substeps_done as f64 / wall } else { 0.0 },
        final_stretch: sim.diagnostics().max_stretch,
        peak_stretch: peak,
        swing_reach: reach,
        residual,
        versus_reference: None,
        stable,
        partial: stable && sim_seconds < args.duration - 1e-6,
    })
}

fn header() -> String {
    format!(
        "{:>5} {:>8} {:>8} {:<21} {:>8} {:>11} {:>12} {:>8} {:>8} {:>7} {:>8} {:>7} {:>7} {:>8} {:>7}",
        "N",
        "particles",
        "springs",
        "integrator",
        "substeps",
        "wall/sim s",
        "Mpart-sub/s",
        "final %",
        "peak %",
        "reach",
        "residual",
        "final x",
        "peak x",
        "reach d",
        "stable"
    )
}

fn format_row(r: &Row) -> String {
    let stable = match (r.stable, r.partial) {
        (false, _) => "no".to_string(),
        (true, true) => format!("({:.2}s)", r.sim_seconds),
        (true, false) => "yes".to_string(),
    };
    let residual = r.residual.map_or("-".to_string(), |e| format!("{e:.1e}"));
    let (final_ratio, peak_ratio, reach_error) = match r.versus_reference {
        Some(v) => (format!("{:.2}", v.final_ratio), format!("{:.2}", v.peak_ratio), format!("{:+.4}", v.reach_error)),
        None => ("-".into(), "-".into(), "-".into()),
    };
    format!(
        "{:>5} {:>8} {:>8} {:<21} {:>8} {:>11.4} {:>12.1} {:>8.2} {:>8.2} {:>7.3} {:>8} {:>7} {:>7} {:>8} {:>7}",
        r.n,
        r.particles,
        r.springs,
        r.integrator,
        r.substeps,
        r.wall_per_sim_second,
        r.particle_substeps_per_second / 1e6,
        100.0 * r.final_stretch,
        100.0 * r.peak_stretch,
        r.swing_reach,
        residual,
        final_ratio,
        peak_ratio,
        reach_error,
        stable
    )
}

fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| s.lines().find(|l| l.starts_with("model name")).and_then(|l| l.split(':').nth(1)).map(|m| m.trim().to_string()))
        .unwrap_or_else(|| "unknown CPU".into())
}
