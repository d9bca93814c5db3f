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
//!
//! With its substeps left to it (`solver.substeps = "auto"`), XPBD meets the tolerance by
//! itself. It starts at the most substeps, a substep of [`SHORTEST_SUBSTEP`]: the first check
//! measures a cloth that has hardly moved, which says nothing of the fall or swing to come,
//! and a cloth started at few substeps overshot by several times the material's stretch in
//! the tenth of a second before a check caught it. So the first check may only raise; a later
//! check below a quarter of the tolerance halves the substeps and checks again [`RECHECK`]
//! later (one halving raises the error about 3×, so it stays under the tolerance); a check
//! above it multiplies them by the power of two that the measured convergence asks for (its
//! error falls as substeps^−[`ORDER`]), up to the most, and checks again
//! [`RECHECK`] later. Between checks,
//! a cloth whose largest structural stretch moves by more than [`STRETCH_TRIGGER`] tolerances
//! from the last check's is checked one span later (not at the most substeps, where a check
//! could change nothing): a cloth let fall from flat or hit by a gust goes wrong within a
//! tenth of a second, long before the next periodic check.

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

/// The least rate at which XPBD's measured error falls with its substeps: error ∝
/// substeps^−ORDER (1.65–1.85 measured on the two-corner hang at N = 12, from 1 to 16
/// substeps; the lower bound taken, so a raise is never too small).
pub const ORDER: f32 = 1.6;

/// Most times the scene's substeps adaptive XPBD takes at a step of 1/240 s (BDF2's own
/// limit at any step).
pub const MOST_FACTOR: u32 = 64;

/// The shortest substep adaptive XPBD takes, s: [`MOST_FACTOR`] substeps of 1/240 s, at any
/// step. A limit on the substeps' count alone made the accuracy XPBD can reach depend on the
/// scene's step: at 1/60 s, 64 substeps left the `tablecloth` preset at 3.7 % stretch, 7×
/// above the tolerance, where substeps of this length give it 2.4 % (the converged
/// reference: 1.7 %).
pub const SHORTEST_SUBSTEP: f64 = 1.0 / (240.0 * MOST_FACTOR as f64);

/// The most substeps adaptive XPBD takes in a step of `dt`: the power of two that makes them
/// at least [`SHORTEST_SUBSTEP`] long, at least 1 — within 0.1 %, so that a step written as
/// 0.0041667 s (1/240 s to five figures, 8 × 10⁻⁶ long) takes 64, not 128.
pub fn most_factor(dt: f32) -> u32 {
    let substeps = (dt as f64 / SHORTEST_SUBSTEP * (1.0 - 1e-3)).ceil();
    if substeps.is_finite() && substeps >= 1.0 { (substeps.min(f64::from(1u32 << 20)) as u32).next_power_of_two() } else { 1 }
}

/// Simulated time from a check that changed the substeps to the next, s: a few times the
/// span, so that the cloth has moved to what the new substeps make of it.
pub const RECHECK: f64 = 0.1;

/// How many tolerances the largest structural stretch may move from the last check's before
/// adaptive XPBD checks again: an error above the tolerance that the last check did not see
/// needs the strain to have moved by about a tolerance, and two keep a cloth swinging calmly
/// from checking at every chance (on the default scene 2 left a peak stretch of 3.7 % before
/// the substeps rose, 10 left 7.2 %, for the same cost).
pub const STRETCH_TRIGGER: f32 = 2.0;

/// The check, the state it measures from, its last measurement and adaptive XPBD's factor.
#[derive(Debug)]
pub struct AccuracyCheck {
    equations: Implicit,
    /// The state at the start of the span being measured, and its time.
    start: Option<(f64, State)>,
    last: Option<f32>,
    /// The time of the next check (0: the first step).
    next: f64,
    /// How many times its least substeps XPBD takes when adapting, a power of two (0 before
    /// its first step: it starts at the most).
    factor: u32,
    /// The most it may take at the step last begun ([`most_factor`]).
    most: u32,
    /// The largest structural stretch at the last check and after the last step.
    stretch_checked: f32,
    stretch_now: f32,
}

impl Default for AccuracyCheck {
    fn default() -> Self {
        // BDF2's system: drag and wind at the iterate, as the material feels them.
        AccuracyCheck {
            equations: Implicit::bdf2(),
            start: None,
            last: None,
            next: 0.0,
            factor: 0,
            most: MOST_FACTOR,
            stretch_checked: 0.0,
            stretch_now: 0.0,
        }
    }
}

impl AccuracyCheck {
    /// Before a step from `time` to `time + dt` from `state`: keeps the state when the span
    /// of the next check starts here.
    pub fn before_step(&mut self, time: f64, dt: f32, state: &State, adapt: Option<f32>) {
        if adapt.is_some() {
            self.most = most_factor(dt);
            self.factor = if self.factor == 0 { self.most } else { self.factor.min(self.most) };
        }
        if let Some(tolerance) = adapt
            && self.factor < self.most
            && (self.stretch_now - self.stretch_checked).abs() > STRETCH_TRIGGER * tolerance
        {
            self.next = self.next.min(time + CHECK_SPAN);
        }
        let starts_span = self.last.is_none() || time + CHECK_SPAN >= self.next - 1e-9 || self.due(time, dt);
        if self.start.is_none() && starts_span {
            self.start = Some((time, state.clone()));
        }
    }

    /// After the step from `time`: measures the span up to `end` when a check is due — the
    /// first step, the first to reach each multiple of [`CHECK_PERIOD`], and [`RECHECK`] after a
    /// change of the substeps — puts the last measurement into `stats` and, when `adapt`, sets the factor of
    /// the substeps from it against `tolerance`.
    #[allow(clippy::too_many_arguments)]
    pub fn apply(
        &mut self,
        time: f64,
        dt: f32,
        model: &Model,
        control: &Control,
        end: &State,
        stats: &mut StepStats,
        adapt: Option<f32>,
        also_held: &[u32],
    ) {
        if self.last.is_none() || self.due(time, dt) {
            let first = self.last.is_none();
            let (started, start) = self.start.take().unwrap_or_else(|| (time, end.clone()));
            let span = ((time + dt as f64 - started) as f32).max(dt);
            let measured = self.equations.strain_error(model, control, &start, &end.positions, span, also_held);
            self.last = Some(measured);
            self.stretch_checked = self.stretch_now;
            stats.measured = true;
            let now = time + dt as f64;
            self.next = (now.div_euclid(CHECK_PERIOD) + 1.0) * CHECK_PERIOD;
            if let Some(tolerance) = adapt {
                let factor = adapted(self.factor, measured, tolerance, self.most);
                // The first check, of a cloth that has hardly moved, may only raise them.
                let factor = if first { factor.max(self.factor) } else { factor };
                if factor != self.factor {
                    self.next = self.next.min(now + RECHECK);
                }
                stats.raised = factor > self.factor;
                self.factor = factor;
            }
        }
        stats.residual = self.last.unwrap_or(0.0);
    }

    /// After a step of adaptive XPBD: the largest structural stretch it left.
    pub fn note_stretch(&mut self, stretch: f32) {
        self.stretch_now = stretch;
    }

    /// How many times its least substeps XPBD takes now.
    pub fn factor(&self) -> u32 {
        self.factor.max(1)
    }

    /// The most times its least substeps XPBD may take at the step last begun.
    pub fn most(&self) -> u32 {
        self.most
    }

    /// Whether the step from `time` reaches the next check.
    fn due(&self, time: f64, dt: f32) -> bool {
        time + dt as f64 >= self.next - 1e-9
    }

    /// Forgets the last measurement and the span begun, and starts the factor again at the
    /// most (after a reset or a change of method).
    pub fn forget(&mut self) {
        self.last = None;
        self.start = None;
        self.next = 0.0;
        self.factor = 0;
        (self.stretch_checked, self.stretch_now) = (0.0, 0.0);
    }
}

/// The factor of the substeps after a check measured `measured` at `factor`, at most `most`
/// (see the module documentation).
fn adapted(factor: u32, measured: f32, tolerance: f32, most: u32) -> u32 {
    if !(measured.is_finite() && tolerance > 0.0) {
        return factor;
    }
    if measured > tolerance {
        let wanted = (factor as f32 * (measured / tolerance).powf(1.0 / ORDER)).min(most as f32);
        (wanted.ceil() as u32).next_power_of_two().clamp(factor.min(most), most)
    } else if measured < 0.25 * tolerance {
        (factor / 2).max(1)
    } else {
        factor
    }
}
