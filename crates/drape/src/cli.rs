//! Command-line interface definition.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};
use drape_sim::IntegratorKind;

/// Drape: a real-time mass-spring cloth simulator.
#[derive(Debug, Parser)]
#[command(name = "drape", version, about, long_about = None)]
pub struct Cli {
    /// Print only errors.
    #[arg(short, long, global = true, conflicts_with = "verbose")]
    pub quiet: bool,
    /// Print more detail (per-frame diagnostics).
    #[arg(short, long, global = true)]
    pub verbose: bool,
    /// What to do; without a subcommand the app opens on the built-in scene.
    #[command(subcommand)]
    pub command: Option<Command>,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Open the interactive app on a scene (the built-in default when omitted).
    App(AppArgs),
    /// Simulate a scene without a window, writing per-frame meshes and a JSON summary.
    Run(RunArgs),
    /// Render a scene's frames offscreen to PNG (any GPU or software adapter).
    Render(RenderArgs),
    /// Measure throughput on the standard benchmark scene (scenes/bench-hang.toml).
    Bench(BenchArgs),
    /// Validate a scene file and print what it describes.
    Check(CheckArgs),
}

/// The scene and the overrides every simulating command takes.
#[derive(Debug, Args)]
pub struct SceneArgs {
    /// Scene file (TOML); the built-in default scene when omitted.
    pub scene: Option<PathBuf>,
    /// Override the scene's integrator: forward-euler, adaptive-euler, symplectic-euler,
    /// backward-euler, xpbd or bdf2.
    #[arg(long, value_parser = parse_integrator)]
    pub integrator: Option<IntegratorKind>,
    /// Override the scene's substeps per step (the least: explicit methods take more where
    /// their stability bound asks, BDF2 where its tolerance does; XPBD takes a count given
    /// exactly, and without one chooses its own to meet solver.tolerance).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=100_000))]
    pub substeps: Option<u32>,
    /// Override a grid's resolution with N x N particles.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(2..=2048))]
    pub resolution: Option<u64>,
}

/// Simulated time and frame rate.
#[derive(Debug, Args)]
pub struct TimeArgs {
    /// Simulated seconds.
    #[arg(long, default_value_t = 2.0, value_parser = parse_duration)]
    pub duration: f64,
    /// Frames per simulated second (frame k is the state at t = k / fps).
    #[arg(long, default_value_t = 60.0, value_parser = parse_fps)]
    pub fps: f64,
}

/// `drape run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// Scene and overrides.
    #[command(flatten)]
    pub scene: SceneArgs,
    /// Duration and frame rate.
    #[command(flatten)]
    pub time: TimeArgs,
    /// Write the frames into this folder (frame_00000.* is the initial state).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Mesh formats to write with --out: obj and ply one file per frame, gltf one animated
    /// animation.glb; comma-separated.
    #[arg(long, value_enum, value_delimiter = ',', default_value = "obj")]
    pub format: Vec<drape_run::Format>,
    /// Write the JSON summary to this file ("-" for standard output).
    #[arg(long, value_name = "FILE")]
    pub summary: Option<PathBuf>,
    /// Run the vectorised loops with SSE2 only, even where the CPU has AVX2: four lanes, as
    /// WebAssembly's SIMD in the browser build has (the results are the same bits).
    #[arg(long)]
    pub no_avx: bool,
}

/// `drape render`.
#[derive(Debug, Args)]
pub struct RenderArgs {
    /// Scene and overrides.
    #[command(flatten)]
    pub scene: SceneArgs,
    /// Duration and frame rate.
    #[command(flatten)]
    pub time: TimeArgs,
    /// Folder for frame_00000.png, frame_00001.png, ...
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Image size, WIDTHxHEIGHT pixels (each 16 to 8192).
    #[arg(long, default_value = "1280x720", value_parser = parse_size)]
    pub size: (u32, u32),
    /// Also encode the frames into this video with ffmpeg (which must be on PATH).
    #[arg(long, value_name = "FILE.mp4")]
    pub video: Option<PathBuf>,
    /// Write the JSON summary to this file ("-" for standard output).
    #[arg(long, value_name = "FILE")]
    pub summary: Option<PathBuf>,
}

/// `drape bench`.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Grid resolutions N (N x N particles), comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "32,64,128,256", value_parser = clap::value_parser!(u64).range(2..=2048))]
    pub sizes: Vec<u64>,
    /// Integrators to run: "all" or a comma-separated list of names.
    #[arg(long, default_value = "all")]
    pub integrators: String,
    /// Simulated seconds per run.
    #[arg(long, default_value_t = 2.0, value_parser = parse_duration)]
    pub duration: f64,
    /// Stop a run after this many wall seconds and report its partial throughput.
    #[arg(long, default_value_t = 120.0, value_parser = parse_duration)]
    pub max_seconds: f64,
    /// Worker threads (default: all cores).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub threads: Option<u32>,
    /// Override the substeps every integrator uses (adaptive Euler ignores it).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=100_000))]
    pub substeps: Option<u32>,
    /// Run the vectorised loops with SSE2 only, even where the CPU has AVX2 (to measure what
    /// AVX2 brings; the results are the same bits).
    #[arg(long)]
    pub no_avx: bool,
    /// Also write the results as JSON to this file.
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
    /// Also run the converged reference at each size (symplectic Euler at a quarter of its
    /// stability bound, without tethers) and report each method's stretch and swing reach
    /// against it. Slow: about a minute at N = 64 and ten at N = 128 on two cores.
    #[arg(long)]
    pub reference: bool,
}

/// `drape app`.
#[derive(Debug, Args)]
pub struct AppArgs {
    /// Scene file (TOML).
    pub scene: Option<PathBuf>,
}

/// `drape check`.
#[derive(Debug, Args)]
pub struct CheckArgs {
    /// Scene files to validate.
    #[arg(required = true)]
    pub scenes: Vec<PathBuf>,
}

fn parse_integrator(s: &str) -> Result<IntegratorKind, String> {
    s.parse().map_err(|e: drape_sim::integrators::UnknownIntegrator| e.to_string())
}

fn parse_duration(s: &str) -> Result<f64, String> {
    bounded(s, 0.0, 1.0e6, "seconds")
}

fn parse_fps(s: &str) -> Result<f64, String> {
    let v = bounded(s, 0.0, 10_000.0, "frames per second")?;
    if v == 0.0 { Err("must be greater than 0".into()) } else { Ok(v) }
}

fn bounded(s: &str, min: f64, max: f64, unit: &str) -> Result<f64, String> {
    let v: f64 = s.parse().map_err(|_| format!("`{s}` is not a number"))?;
    if v.is_finite() && (min..=max).contains(&v) { Ok(v) } else { Err(format!("must be between {min} and {max} {unit}, got {s}")) }
}

fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(|| format!("`{s}` is not WIDTHxHEIGHT (e.g. 1280x720)"))?;
    let side = |v: &str| v.trim().parse::<u32>().ok().filter(|n| (16..=8192).contains(n));
    match (side(w), side(h)) {
        (Some(w), Some(h)) => Ok((w, h)),
        _ => Err(format!("`{s}`: width and height must each be between 16 and 8192 pixels")),
    }
}
