//! How close a method that measures no error of its own comes to the material's cloth.
//!
//! XPBD's result depends on its substeps, sweeps and tethers: a stiff cloth is left several
//! times as stretched as the material with few substeps, and held far stiffer than it with
//! tethers and many. Nothing in its sweeps says which, so every [`CHECK_PERIOD`] of simulated
//! time (and on the first step) its result is measured against the equations the material
//! obeys: the largest change of a structural spring's strain that one Newton correction of
//! the backward Euler equations over the last [`CHECK_SPAN`] would make to it
//! ([`Implicit::strain_error`]), in the units of [`crate::IntegrationParameters::tolerance`]
//! (0.003 is 0.3 points of stretch). For a cloth at rest it is the strain between it and the
//! material's equilibrium; in motion it also counts backward Euler's own damping of fast
//! stretch waves over the span, so it is an upper estimate there. One check costs about one
//! BDF2 Newton iteration.

use crate::control::Control;
use crate::integrators::{Implicit, StepStats};
use crate::model::Model;
use crate::state::State;

/// Simulated time between two checks, s: twice a second, as often as a person reads the panel.
pub const CHECK_PERIOD: f64 = 0.5;

/// The least time the checked equations span, s (one frame at 60 Hz): the correction of a
/// step h is (M + h² K)⁻¹ times the residual, so over a short step the inertia M, not the
/// springs, would set it, and a cloth hanging slowly wrong would look nearly right. A check
/// therefore measures the steps of the last `CHECK_SPAN` (or the one step, when it is longer)
/// as one step of backward Euler.
pub const CHECK_SPAN: f64 = 1.0 / 60.0;

/// The check, the state it measures from and its last measurement.
#[derive(Debug)]
pub struct AccuracyCheck {
    equations: Implicit,
    /// The state at the start of the span being measured, and its time.
    start: Option<(f64, State)>,
    last: Option<f32>,
}

impl Default for AccuracyCheck {
    fn default() -> Self {
        // BDF2's system: drag and wind at the iterate, as the material feels them.
        AccuracyCheck { equations: Implicit::bdf2(), start: None, last: None }
    }
}

impl AccuracyCheck {
    /// Before a step from `time` to `time + dt` from `state`: keeps the state when the span
    /// of the next check starts here.
    pub fn before_step(&mut self, time: f64, dt: f32, state: &State) {
        let next = (time.div_euclid(CHECK_PERIOD) + 1.0) * CHECK_PERIOD;
        let starts_span = self.last.is_none() || time + CHECK_SPAN >= next - 1e-9 || self.due(time, dt);
        if self.start.is_none() && starts_span {
            self.start = Some((time, state.clone()));
        }
    }

    /// After the step from `time`: measures the span up to `end` when a check is due — the
    /// first step, and the first to reach each multiple of [`CHECK_PERIOD`] — and puts the
    /// last measurement into `stats`.
    pub fn apply(&mut self, time: f64, dt: f32, model: &Model, control: &Control, end: &State, stats: &mut StepStats) {
        if self.last.is_none() || self.due(time, dt) {
            let (started, start) = self.start.take().unwrap_or_else(|| (time, end.clone()));
            let span = ((time + dt as f64 - started) as f32).max(dt);
            self.last = Some(self.equations.strain_error(model, control, &start, &end.positions, span));
            stats.measured = true;
        }
        stats.residual = self.last.unwrap_or(0.0);
    }

    /// Whether the step from `time` reaches the next multiple of [`CHECK_PERIOD`].
    fn due(&self, time: f64, dt: f32) -> bool {
        (time + dt as f64).div_euclid(CHECK_PERIOD) > time.div_euclid(CHECK_PERIOD)
    }

    /// Forgets the last measurement and the span begun (after a reset or a change of method).
    pub fn forget(&mut self) {
        self.last = None;
        self.start = None;
    }
}
