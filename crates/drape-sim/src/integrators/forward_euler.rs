//! Forward (explicit) Euler with a fixed number of substeps ("oversampling").

use super::explicit::{Explicit, Scheme};
use super::{IntegrationParameters, Integrator, IntegratorKind, StepStats};
use crate::control::Control;
use crate::model::Model;
use crate::state::State;

/// x_{n+1} = x_n + h v_n, v_{n+1} = v_n + h M⁻¹ f(x_n, v_n), repeated `substeps` times per step.
///
/// Only conditionally stable: an undamped spring gains energy every step, and the step must
/// stay below roughly kd / ks per spring (see [`super::explicit_step_bound`]).
#[derive(Debug, Default)]
pub struct ForwardEuler {
    explicit: Explicit,
}

impl Integrator for ForwardEuler {
    fn kind(&self) -> IntegratorKind {
        IntegratorKind::ForwardEuler
    }

    fn step(&mut self, model: &Model, state: &mut State, control: &Control, params: &IntegrationParameters, dt: f32) -> StepStats {
        self.explicit.run(model, state, control, Scheme::Forward, dt, params.substeps);
        StepStats { substeps: params.substeps.max(1), ..StepStats::default() }
    }
}
