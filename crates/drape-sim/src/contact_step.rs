//! A step limited by its self-contacts: a step after which self-collision leaves contacts
//! passed through, or whose response stretched a spring by more than [`MOST_STRAIN_ADDED`],
//! is taken again as two halves, each with its own detection and response, down to pieces of
//! 2^−[`MOST_HALVINGS`] of the step.
//!
//! Self-collision answers a step's motion with at most [`MOST_DETECTION_ROUNDS`] rounds of
//! detection and response. The farther the layers move in one
//! step, the more pairs meet at once and the more a response makes new contacts; a pair its
//! last round leaves on the wrong side of its plane stays tangled, since every later step
//! takes the sides it starts on. Shorter steps where that happens keep each response's work
//! small (as adaptive steps limited by collisions do: Bridson, Fedkiw & Anderson 2002 §7 cut
//! the step where their impact zones fail; here the step is halved, which needs nothing of
//! the integrator but to take a shorter step). Steps whose contacts all resolve cost nothing
//! more.
//!
//! XPBD holds the last step's contacts inside its substeps ([`crate::self_collision::HeldContacts`])
//! and measures and adapts its substeps step by step ([`crate::accuracy`]); its steps are not
//! halved, and its response takes at most [`DETECTION_ROUNDS`] rounds.

use crate::accuracy::AccuracyCheck;
use crate::control::Control;
use crate::integrators::{IntegrationParameters, Integrator, StepStats};
use crate::model::Model;
use crate::safety::{self, SafetyLimits};
use crate::self_collision::{DETECTION_ROUNDS, MOST_DETECTION_ROUNDS, SelfCollision};
use crate::sharp_contact::SharpContacts;
use crate::state::State;

/// Most times a step is halved for its self-contacts (pieces down to an eighth of it).
pub const MOST_HALVINGS: usize = 3;

/// A piece whose response stretched a structural spring by more than this (strain, beyond
/// where the integrator left it) is taken again as two halves: the layers then meet less
/// deep in each piece, and the springs carry part of the response's push between them. The
/// heap at N = 80 under BDF2 peaked at 55 % stretch (N = 128: 91 %, or torn) from responses
/// adding up to 25 points in one step; with this bound, 18 % (40 %).
pub const MOST_STRAIN_ADDED: f32 = 0.1;

/// XPBD's accuracy check, run on its step before self-collision.
pub(crate) struct Check<'a> {
    pub accuracy: &'a mut AccuracyCheck,
    /// Simulated time at the start of the step.
    pub time: f64,
    /// The tolerance XPBD adapts its substeps to, when it chooses them.
    pub adapt: Option<f32>,
}

/// What the pieces of a step act with besides the state.
pub(crate) struct Stage<'a> {
    pub integrator: &'a mut dyn Integrator,
    pub self_collision: &'a mut SelfCollision,
    /// The colliders' sharp edges against the cloth's.
    pub sharp: &'a mut SharpContacts,
    pub model: &'a Model,
    pub control: &'a Control,
    pub params: &'a IntegrationParameters,
    /// XPBD's check (its steps are then never halved).
    pub check: Option<Check<'a>>,
    /// What counts as unstable: a piece that is ([`crate::safety`]) fails the step whole,
    /// so it is not taken again.
    pub limits: &'a SafetyLimits,
    /// Pieces taken again as two halves, so far.
    pub retaken: u32,
}

impl Stage<'_> {
    /// Advances `state`, equal to `start`, by `dt`: the integrator's step, XPBD's check and
    /// self-collision. Where that leaves contacts passed through, or its response stretched a
    /// spring by more than [`MOST_STRAIN_ADDED`], and `scratch` holds a state for one more
    /// halving, the state goes back to `start` and the piece is taken as two halves.
    pub fn advance(&mut self, state: &mut State, start: &State, dt: f32, scratch: &mut [State]) -> StepStats {
        let mut stats = self.integrator.step(self.model, state, self.control, self.params, dt);
        if let Some(check) = &mut self.check {
            // The particles the last step's sharp-edge contacts hold in this step's substeps
            // are held in the check's equations too, as those touching a collider are.
            let held = self.sharp.particles();
            check.accuracy.apply(check.time, dt, self.model, self.control, state, &mut stats, check.adapt, held);
        }
        let rounds = if self.check.is_some() { DETECTION_ROUNDS } else { MOST_DETECTION_ROUNDS };
        self.self_collision.resolve(self.model, &start.positions, &mut state.positions, &mut state.velocities, dt, rounds);
        self.sharp.resolve(self.model, &mut state.positions, &mut state.velocities, dt);
        let tangled = self.self_collision.passed_through() > 0;
        let strained = || self.self_collision.strain_added(self.model, &state.positions) > MOST_STRAIN_ADDED;
        let halve = self.check.is_none() && !scratch.is_empty() && (tangled || strained()) && self.sound(state);
        let Some((middle, deeper)) = scratch.split_first_mut().filter(|_| halve) else {
            return stats;
        };
        self.retaken += 1;
        state.copy_from(start);
        let first = self.advance(state, start, dt / 2.0, deeper);
        middle.copy_from(state);
        let second = self.advance(state, middle, dt / 2.0, deeper);
        combined(stats, first, second)
    }

    /// Whether `state` passes the safety check (a blowing-up cloth passes through itself
    /// everywhere, and halving its steps would only cost time before the check stops it).
    fn sound(&self, state: &State) -> bool {
        let grabbed = self.control.grab.map(|g| g.particle);
        safety::inspect(self.model, state, self.limits, grabbed).0.is_none()
    }
}

/// The statistics of a piece taken again as two halves: the work of all three (the substeps
/// and iterations of the attempt given up included), the residual of the two halves kept.
fn combined(attempt: StepStats, first: StepStats, second: StepStats) -> StepStats {
    let pieces = [attempt, first, second];
    StepStats {
        substeps: pieces.iter().map(|s| s.substeps).sum(),
        iterations: pieces.iter().map(|s| s.iterations).sum(),
        linear_iterations: pieces.iter().map(|s| s.linear_iterations).sum(),
        residual: first.residual.max(second.residual),
        measured: first.measured || second.measured,
        raised: first.raised || second.raised,
        retaken: 0,
    }
}
