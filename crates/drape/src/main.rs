//! `drape`: the interactive app (no subcommand) and the command line.

mod cli;
mod commands;

use std::process::ExitCode;

use clap::Parser;

use cli::{Cli, Command};
use drape_run::Verbosity;

fn main() -> ExitCode {
    quiet_vulkan_device_select();
    let cli = Cli::parse();
    let verbosity = match (cli.quiet, cli.verbose) {
        (true, _) => Verbosity::Quiet,
        (_, true) => Verbosity::Verbose,
        _ => Verbosity::Normal,
    };
    match cli.command {
        None => open_app(None),
        Some(Command::App(args)) => open_app(args.scene),
        Some(Command::Check(args)) => {
            if commands::check::check(&args.scenes, verbosity) == 0 {
                ExitCode::SUCCESS
            } else {
                ExitCode::from(2)
            }
        }
        Some(Command::Run(args)) => {
            commands::driver::install_interrupt_handler();
            report(commands::run::run(&args, verbosity), verbosity)
        }
        Some(Command::Bench(args)) => {
            commands::driver::install_interrupt_handler();
            match commands::bench::bench(&args, verbosity) {
                Ok(_) => ExitCode::SUCCESS,
                Err(e) => {
                    eprintln!("error: {e:#}");
                    ExitCode::from(2)
                }
            }
        }
        Some(Command::Render(args)) => {
            commands::driver::install_interrupt_handler();
            report(commands::render::render(&args, verbosity), verbosity)
        }
    }
}

/// How close a BDF2 or XPBD run came to the tolerance, for the closing line.
fn accuracy_note(summary: &drape_run::Summary) -> String {
    let xpbd = summary.integrator == drape_sim::IntegratorKind::Xpbd.name();
    match &summary.accuracy {
        Some(a) if xpbd && a.unconverged_steps == 0 && a.worst_residual > a.tolerance => format!(
            "; measured strain error up to {:.2e} (tolerance {:.2e}: each check above it raised the substeps)",
            a.worst_residual, a.tolerance
        ),
        Some(a) if a.unconverged_steps == 0 => {
            format!("; estimated error at most {:.2e} (tolerance {:.2e})", a.worst_residual, a.tolerance)
        }
        Some(a) if xpbd => format!(
            "; measured strain error up to {:.2e}, above the tolerance {:.2e} in {} checks (bdf2 meets it)",
            a.worst_residual, a.tolerance, a.unconverged_steps
        ),
        Some(a) => format!(
            "; estimated error up to {:.2e}, above the tolerance {:.2e} in {} of {} steps (raise solver.max_iterations or substeps)",
            a.worst_residual, a.tolerance, a.unconverged_steps, summary.steps
        ),
        None => String::new(),
    }
}

/// Prints the outcome of a simulating command and picks the exit code: 0 done, 1 unstable,
/// 2 bad input or I/O error, 130 interrupted.
fn report(result: anyhow::Result<drape_run::Summary>, verbosity: Verbosity) -> ExitCode {
    match result {
        Ok(summary) if summary.interrupted => {
            eprintln!("interrupted at t = {:.3} s after {} frames; the files written are complete", summary.sim_seconds, summary.frames);
            ExitCode::from(130)
        }
        Ok(summary) if summary.stable => {
            if verbosity != Verbosity::Quiet {
                eprintln!(
                    "done: {} frames, {} steps of {} ({} particles) in {:.3} s of physics ({:.3} s wall per simulated second); final stretch {:.4}",
                    summary.frames,
                    summary.steps,
                    summary.integrator,
                    summary.particles,
                    summary.wall_seconds,
                    summary.wall_seconds / summary.sim_seconds.max(1e-12),
                    summary.last.max_stretch
                );
                let halved = match summary.halved_for_contacts {
                    0 => String::new(),
                    n => format!("; {n} step pieces taken again in halves for self-contacts"),
                };
                eprintln!(
                    "      substeps per step: mean {:.1}, most {}{halved}{}",
                    summary.mean_substeps,
                    summary.most_substeps,
                    accuracy_note(&summary)
                );
            }
            ExitCode::SUCCESS
        }
        Ok(summary) => {
            let message = summary.failure.as_ref().map_or("unknown failure", |f| f.message.as_str());
            eprintln!("error: {message}");
            ExitCode::from(1)
        }
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}

fn open_app(scene: Option<std::path::PathBuf>) -> ExitCode {
    match commands::load_scene(scene.as_deref()).and_then(drape_app::run_native) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}

/// Mesa's device-select Vulkan layer probes for a Wayland session when a Vulkan instance is
/// made and, in a shell without `XDG_RUNTIME_DIR` (headless, ssh, CI), prints
/// "error: XDG_RUNTIME_DIR is invalid or not set in the environment." twice — which a user
/// reads as a failure of `drape render`. Without that variable there is no Wayland session
/// for it to find, so the layer is turned off (`NODEVICE_SELECT=1`, Mesa's own switch); wgpu
/// ranks the adapters itself. A user's own `NODEVICE_SELECT` is left alone.
fn quiet_vulkan_device_select() {
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() && std::env::var_os("NODEVICE_SELECT").is_none() {
        // SAFETY: called first in `main`, before any thread exists, so nothing reads or
        // writes the environment concurrently.
        unsafe { std::env::set_var("NODEVICE_SELECT", "1") };
    }
}
