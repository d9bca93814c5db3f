//! `drape run`: simulate a scene headless, exporting frames and a summary.

use std::time::Instant;

use anyhow::Result;
use drape_run::{RunOptions, Summary, Verbosity};

use super::driver;
use crate::cli::RunArgs;

/// Runs the scene. Instability is not an error here: the summary says `stable: false`.
pub fn run(args: &RunArgs, verbosity: Verbosity) -> Result<Summary> {
    drape_sim::simd::set_wide(!args.no_avx);
    let started = Instant::now();
    let driver::Prepared { scene, mut sim, .. } = driver::prepare(&args.scene)?;
    let options = RunOptions {
        duration: args.time.duration,
        fps: args.time.fps,
        out: args.out.clone(),
        formats: args.format.clone(),
        summary: args.summary.clone(),
        verbosity,
    };
    drape_run::run(&scene, &mut sim, &options, started, &driver::interrupted, |_, _| ())
}
