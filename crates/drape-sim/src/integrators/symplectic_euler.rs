//! Semi-implicit (symplectic) Euler.

use super::explicit::{Explicit, Scheme};
use super::{IntegrationParameters, Integrator, IntegratorKind, StepStats};
use crate::control::Control;
use crate::model::Model;
use crate::state::State;

/// v_{n+1} = v_n + h M⁻¹ f(x_n, v_n), x_{n+1} = x_n + h v_{n+1}.
///
/// Symplectic for conservative forces: energy oscillates but does not drift, provided
/// h < 2 / ω_max.
#[derive(Debug, Default)]
pub struct SymplecticEuler {
    explicit: Explicit,
}

impl Integrator for SymplecticEuler {
    fn kind(&self) -> IntegratorKind {
        IntegratorKind::SymplecticEuler
    }

    fn step(&mut self, model: &Model, state: &mut State, control: &Control, params: &IntegrationParameters, dt: f32) -> StepStats {
        self.explicit.run(model, state, control, Scheme::Symplectic, dt, params.substeps);
        StepStats { substeps: params.substeps.max(1), ..StepStats::default() }
    }
}
