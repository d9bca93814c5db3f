//! Progress for long commands: a bar on a terminal, a few plain lines otherwise.

use std::io::IsTerminal;
use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};

/// How much to print.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verbosity {
    /// Errors only.
    Quiet,
    /// Progress and a one-line result.
    Normal,
    /// Plus per-frame diagnostics.
    Verbose,
}

/// Reports progress over `total` units of work.
pub struct Progress {
    bar: Option<ProgressBar>,
    total: u64,
    next_log: u64,
    started: Instant,
    log: bool,
}

impl Progress {
    /// A bar when standard error is a terminal (and not under CI), log lines at every 10 %
    /// otherwise, nothing when quiet.
    pub fn new(total: u64, unit: &str, verbosity: Verbosity) -> Self {
        let interactive = std::io::stderr().is_terminal() && std::env::var_os("CI").is_none();
        let bar = (verbosity != Verbosity::Quiet && interactive).then(|| {
            let bar = ProgressBar::new(total);
            let template = format!("{{bar:40}} {{pos}}/{{len}} {unit} · {{per_sec}} · {{eta}} left");
            bar.set_style(ProgressStyle::with_template(&template).expect("valid template"));
            bar
        });
        let log = verbosity != Verbosity::Quiet && !interactive;
        Progress { bar, total, next_log: 0, started: Instant::now(), log }
    }

    /// `done` units finished.
    pub fn set(&mut self, done: u64) {
        if let Some(bar) = &self.bar {
            bar.set_position(done);
        } else if self.log && self.total > 0 && done >= self.next_log {
            let elapsed = self.started.elapsed().as_secs_f64();
            let left = if done > 0 { elapsed * (self.total - done) as f64 / done as f64 } else { f64::NAN };
            eprintln!(
                "progress: {done}/{} ({:.0} %), {elapsed:.1} s elapsed, {left:.1} s left",
                self.total,
                100.0 * done as f64 / self.total as f64
            );
            self.next_log = done + self.total.div_ceil(10);
        }
    }

    /// Prints a line without breaking the bar.
    pub fn println(&self, line: &str) {
        match &self.bar {
            Some(bar) => bar.println(line),
            None => eprintln!("{line}"),
        }
    }

    /// Removes the bar.
    pub fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}
