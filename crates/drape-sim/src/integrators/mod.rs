//! Time integrators, all behind one trait so that switching is swapping a value.
//!
//! | name | method | stability |
//! |---|---|---|
//! | `forward-euler` | explicit Euler, substeps from the stability bound unless fixed | damped modes below the bound; undamped ones grow at any h |
//! | `adaptive-euler` | explicit Euler, substeps from that bound at every step | as forward Euler |
//! | `symplectic-euler` | semi-implicit Euler, substeps from its own bound unless fixed | h < the bound; energy bounded |
//! | `backward-euler` | linearised implicit Euler (Baraff & Witkin 1998), multigrid-preconditioned CG | unconditionally |
//! | `xpbd` | extended position-based dynamics, small steps (Macklin et al. 2016, 2019): the fast method | unconditionally |
//! | `bdf2` | BDF2, Newton iterations to a tolerance with multigrid-preconditioned CG: the faithful method | unconditionally |
//!
//! Every integrator advances free particles under forces, moves fixed particles
//! kinematically with the velocity set on them by [`crate::Simulation`] (so they reach
//! their targets at the end of the step), and finishes every substep with
//! [`crate::contact::resolve`].

pub(crate) mod contact_filter;
mod explicit;
mod explicit_euler;
mod implicit;
mod xpbd;
mod xpbd_grid;
mod xpbd_particles;
mod xpbd_passes;

pub use explicit_euler::{ExplicitEuler, explicit_step_bound, symplectic_step_bound};
pub use implicit::{Implicit, Method};
pub use xpbd::Xpbd;
pub(crate) use xpbd::{constraint_delta, grab_delta};

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use crate::contact;
use crate::control::Control;
use crate::model::Model;
use crate::self_collision::HeldContacts;
use crate::state::State;

/// Settings shared by the integrators (one struct, as rapier's `IntegrationParameters`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct IntegrationParameters {
    /// Substeps per step for fixed-substep methods (forward, symplectic, backward Euler, XPBD).
    pub substeps: u32,
    /// Constraint sweeps per substep (XPBD).
    pub iterations: u32,
    /// Relative residual at which conjugate gradients stop (backward Euler).
    pub cg_tolerance: f32,
    /// Most CG iterations per solve.
    pub cg_max_iterations: u32,
    /// Most substeps adaptive Euler may take in one step.
    pub max_substeps: u32,
    /// Forward and symplectic Euler take the substeps their stability bound asks for (at
    /// least `substeps`); off, they take exactly `substeps`. (Adaptive Euler always follows
    /// the bound; BDF2 always adapts its substeps to its tolerance, at least `substeps`.)
    pub auto_substeps: bool,
    /// XPBD chooses its own substeps to meet `tolerance` ([`crate::accuracy`]) while
    /// `substeps` is 1: a scene's `solver.substeps = "auto"`. Off for a count given, 1
    /// included, which XPBD then takes exactly.
    #[serde(default = "adapting_by_default")]
    pub adapt_substeps: bool,
    /// XPBD: long-range attachments to the pins (see [`crate::tethers`]). Off by default:
    /// they forbid any stretch away from the pins, right for nearly inextensible cloth (a few
    /// percent of stretch) and wrong for an elastic one.
    pub tethers: bool,
    /// BDF2: the error a substep's Newton iterations may leave, estimated from their last two
    /// corrections (Aitken) in two measures: the largest structural strain still to change,
    /// and the largest particle correction still to come over the substep's motion (at least
    /// h² |g|), which may be 10 times larger. See the `implicit` module and the README.
    pub tolerance: f32,
    /// BDF2: most Newton iterations per substep; past it the next steps take more substeps.
    /// Default [`DEFAULT_MAX_ITERATIONS`].
    pub max_iterations: u32,
}

/// Default of [`IntegrationParameters::adapt_substeps`] for settings saved without it.
fn adapting_by_default() -> bool {
    true
}

/// Default [`IntegrationParameters::tolerance`].
pub const DEFAULT_TOLERANCE: f32 = 0.003;

/// Default [`IntegrationParameters::max_iterations`]: a substep that runs out doubles the
/// following substeps, which costs more than a few more iterations, so the budget is set
/// where larger ones stopped saving work on the benchmark (figures in the commit log). The
/// price: fewer, longer substeps damp an undamped cloth's stretch waves more.
pub const DEFAULT_MAX_ITERATIONS: u32 = 16;

impl Default for IntegrationParameters {
    fn default() -> Self {
        IntegrationParameters {
            substeps: 1,
            iterations: 1,
            cg_tolerance: 1e-4,
            cg_max_iterations: 200,
            max_substeps: 20_000,
            auto_substeps: true,
            adapt_substeps: true,
            tethers: false,
            tolerance: DEFAULT_TOLERANCE,
            max_iterations: DEFAULT_MAX_ITERATIONS,
        }
    }
}

impl IntegrationParameters {
    /// Whether XPBD chooses its own substeps to meet the tolerance ([`crate::accuracy`]): the
    /// substeps are left to it (`adapt_substeps`, a count of 1) and `auto_substeps` is on.
    pub fn xpbd_adapts(&self) -> bool {
        self.adapt_substeps && self.auto_substeps && self.substeps <= 1
    }

    /// The setting `drape bench` runs `kind` at on its N × N benchmark cloth (at 1/60 s):
    /// each method at its default — the explicit methods at the substeps their stability
    /// bound asks for, BDF2 at its tolerance, backward Euler at one substep — except XPBD,
    /// which takes substeps growing with N (its Gauss–Seidel sweeps need them to keep a large
    /// cloth from stretching at its pins): with tethers, the sweep along columns in row order
    /// and the CFL rule, 3 N / 32 keep the final stretch near 5 % and the peak under 11 % over
    /// 2.5 s at N = 64–256, where 5 N / 64 let the peak reach 19 % at N = 256. Backward
    /// Euler's CG may take 25 N iterations (it stops at its tolerance, so small N pay nothing).
    pub fn for_benchmark(&mut self, kind: IntegratorKind, n: usize) {
        self.substeps = match kind {
            IntegratorKind::Xpbd => (3 * n as u32).div_ceil(32).max(4),
            _ => 1,
        };
        self.auto_substeps = true;
        self.adapt_substeps = false;
        self.max_substeps = 100_000;
        if kind == IntegratorKind::BackwardEuler {
            self.cg_max_iterations = self.cg_max_iterations.max(25 * n as u32);
        }
    }
}

/// What one step did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepStats {
    /// Substeps taken.
    pub substeps: u32,
    /// Solver iterations summed over substeps (CG iterations or constraint sweeps).
    pub iterations: u32,
    /// Worst residual of the step: backward Euler's relative CG residual, BDF2's estimated
    /// error ([`IntegrationParameters::tolerance`]), XPBD's strain error measured by
    /// [`crate::accuracy`] (the last measurement, on steps between two); 0 for the explicit
    /// methods.
    pub residual: f32,
    /// Whether `residual` was measured in this step (backward Euler and BDF2: every step;
    /// XPBD: every [`crate::accuracy::CHECK_PERIOD`] of simulated time).
    pub measured: bool,
    /// Conjugate-gradient iterations summed over substeps (backward Euler and BDF2).
    pub linear_iterations: u32,
    /// XPBD left to choose its substeps: this step's check measured above the tolerance and
    /// raised the substeps to meet it (an error being acted on, not one left).
    pub raised: bool,
    /// Pieces of the step taken again as two halves because self-collision left contacts
    /// passed through ([`crate::contact_step`]); their work is in the counts above.
    pub retaken: u32,
}

/// Advances a cloth by one step.
pub trait Integrator: Send + Sync {
    /// Which method this is.
    fn kind(&self) -> IntegratorKind;

    /// Advances `state` by `dt` seconds. Fixed particles move with their current velocity.
    fn step(&mut self, model: &Model, state: &mut State, control: &Control, params: &IntegrationParameters, dt: f32) -> StepStats;

    /// Where a method that takes many substeps of its own (XPBD, the explicit methods) holds
    /// the last step's self-contacts and sharp-feature contacts inside them
    /// ([`crate::self_collision::HeldContacts`]); `None` (the default) for methods that leave
    /// contact to the stage after their step.
    fn held_contacts(&mut self) -> Option<&mut HeldContacts> {
        None
    }

    /// Where an implicit method takes planes its next step's particles are constrained to
    /// stay above in its solve, besides the surfaces they rest on (the last step's sharp-edge
    /// contacts, [`crate::sharp_contact::SharpContacts::planes`]); `None` (the default) for
    /// methods that do not constrain their solves.
    fn given_planes(&mut self) -> Option<&mut Vec<(u32, crate::contact::RestingPlane)>> {
        None
    }
}

/// The available integrators, by scene-file name.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum IntegratorKind {
    /// Explicit Euler with fixed substeps.
    ForwardEuler,
    /// Explicit Euler with substeps chosen from a stability bound.
    AdaptiveEuler,
    /// Semi-implicit (symplectic) Euler.
    SymplecticEuler,
    /// Linearised backward Euler solved by preconditioned conjugate gradients.
    BackwardEuler,
    /// Small-step XPBD.
    Xpbd,
    /// BDF2 with Newton iterations to a tolerance and a multigrid-preconditioned linear solve:
    /// the method that gives the material's own cloth (not real time at large N).
    Bdf2,
}

impl IntegratorKind {
    /// All kinds in documentation order.
    pub const ALL: [IntegratorKind; 6] = [
        IntegratorKind::ForwardEuler,
        IntegratorKind::AdaptiveEuler,
        IntegratorKind::SymplecticEuler,
        IntegratorKind::BackwardEuler,
        IntegratorKind::Xpbd,
        IntegratorKind::Bdf2,
    ];

    /// Scene-file name.
    pub fn name(self) -> &'static str {
        match self {
            IntegratorKind::ForwardEuler => "forward-euler",
            IntegratorKind::AdaptiveEuler => "adaptive-euler",
            IntegratorKind::SymplecticEuler => "symplectic-euler",
            IntegratorKind::BackwardEuler => "backward-euler",
            IntegratorKind::Xpbd => "xpbd",
            IntegratorKind::Bdf2 => "bdf2",
        }
    }

    /// True for methods that stay finite at any step size.
    pub fn unconditionally_stable(self) -> bool {
        matches!(self, IntegratorKind::BackwardEuler | IntegratorKind::Xpbd | IntegratorKind::Bdf2)
    }

    /// A fresh integrator of this kind.
    pub fn create(self) -> Box<dyn Integrator> {
        match self {
            IntegratorKind::ForwardEuler | IntegratorKind::AdaptiveEuler | IntegratorKind::SymplecticEuler => {
                Box::new(ExplicitEuler::new(self))
            }
            IntegratorKind::BackwardEuler => Box::new(Implicit::backward_euler()),
            IntegratorKind::Xpbd => Box::new(Xpbd::default()),
            IntegratorKind::Bdf2 => Box::new(Implicit::bdf2()),
        }
    }
}

impl fmt::Display for IntegratorKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// An unknown integrator name.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown integrator `{0}`; expected one of forward-euler, adaptive-euler, symplectic-euler, backward-euler, xpbd, bdf2")]
pub struct UnknownIntegrator(pub String);

impl FromStr for IntegratorKind {
    type Err = UnknownIntegrator;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        IntegratorKind::ALL.into_iter().find(|k| k.name() == s).ok_or_else(|| UnknownIntegrator(s.to_string()))
    }
}

/// What tells impacts from resting contact ([`contact::Impacts`]) after a substep `h` over
/// which positions moved at the new velocity for `step` (h, or BDF2's h_e): approach speeds
/// below what gravity adds over two substeps, 2 |g| h, count as resting.
pub(crate) fn impacts(model: &Model, h: f32, step: f32) -> contact::Impacts {
    contact::Impacts { resting_speed: 2.0 * model.environment.gravity.length() * h, step }
}
