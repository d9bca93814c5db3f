//! # drape-run: headless runs of Drape scenes
//!
//! What the command line's `drape run` and the Python package's `drape.run` share: the frame
//! loop that maps frames onto steps and stops early on instability or on request
//! ([`frames`]), the mesh exports written whole or not at all ([`export`]), the JSON summary
//! ([`summary`]) and the run that ties them together ([`run::run`]).

pub mod export;
pub mod frames;
pub mod progress;
pub mod run;
pub mod summary;

pub use export::{Exporter, Format};
pub use frames::{Outcome, Timeline};
pub use progress::Verbosity;
pub use run::{RunOptions, run, summarise, write_summary};
pub use summary::Summary;
