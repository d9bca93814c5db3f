//! Errors of the simulation.

use crate::safety::Fault;

/// A step was refused or failed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SimError {
    /// The step produced an unusable state; the state before the step was kept.
    #[error("simulation unstable at t = {time:.4} s (step {step}) with {integrator}: {fault}")]
    Unstable {
        /// Simulated time at the start of the failed step, s.
        time: f64,
        /// Index of the failed step.
        step: u64,
        /// Integrator in use.
        integrator: &'static str,
        /// What went wrong.
        fault: Fault,
    },
    /// The time step is not a positive finite number.
    #[error("time step must be positive and finite, got {0}")]
    InvalidTimeStep(f32),
}
