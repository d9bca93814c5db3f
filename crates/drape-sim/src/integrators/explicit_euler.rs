//! The explicit Euler methods — forward Euler with fixed or bounded substeps, adaptive Euler,
//! and symplectic Euler — on the shared explicit loop ([`super::explicit`]).

use super::explicit::{Explicit, Scheme};
use super::{IntegrationParameters, Integrator, IntegratorKind, StepStats};
use crate::control::Control;
use crate::model::Model;
use crate::state::State;

/// Fraction of the forward-Euler bound that forward and adaptive Euler use. Forward Euler has
/// no stable step at all for a mode without damping — the transverse sway of a stretched
/// spring has only the air's — which grows by a factor 1 + (h ω)² / 2 per substep whatever h;
/// at 0.8 of the bound the benchmark cloth stays finite over its run, at 0.9 it does not at
/// N = 64 (measured). The damped modes are stable up to the bound itself.
const FORWARD_FRACTION: f32 = 0.8;

/// Fraction of the symplectic bound used: the bound is rigorous for the linearised system at
/// every state (each spring's stiffness block is at most ks I, so Gershgorin's bound holds
/// however the cloth deforms), and 1 % covers the rounding of the substep count.
const SYMPLECTIC_FRACTION: f32 = 0.99;

/// An explicit Euler method.
#[derive(Debug)]
pub struct ExplicitEuler {
    kind: IntegratorKind,
    explicit: Explicit,
}

impl ExplicitEuler {
    /// `kind`: forward, adaptive or symplectic Euler.
    pub fn new(kind: IntegratorKind) -> Self {
        assert!(matches!(kind, IntegratorKind::ForwardEuler | IntegratorKind::AdaptiveEuler | IntegratorKind::SymplecticEuler));
        ExplicitEuler { kind, explicit: Explicit::default() }
    }

    /// The substeps a step of `dt` takes: adaptive Euler always, and forward and symplectic
    /// Euler with `auto_substeps`, take the count their stability bound asks for; otherwise
    /// the scene's `substeps` exactly.
    pub fn substeps(&self, model: &Model, control: &Control, params: &IntegrationParameters, dt: f32) -> u32 {
        let bound = match self.kind {
            IntegratorKind::AdaptiveEuler => FORWARD_FRACTION * explicit_step_bound(model, control),
            _ if !params.auto_substeps => return params.substeps.max(1),
            IntegratorKind::SymplecticEuler => SYMPLECTIC_FRACTION * symplectic_step_bound(model, control),
            _ => FORWARD_FRACTION * explicit_step_bound(model, control),
        };
        let wanted = (dt / bound).ceil();
        let most = params.max_substeps.max(1);
        let least = if self.kind == IntegratorKind::AdaptiveEuler { 1 } else { params.substeps.max(1) };
        if wanted.is_finite() { (wanted as u32).clamp(least, most.max(least)) } else { most }
    }
}

impl Integrator for ExplicitEuler {
    fn kind(&self) -> IntegratorKind {
        self.kind
    }

    fn step(&mut self, model: &Model, state: &mut State, control: &Control, params: &IntegrationParameters, dt: f32) -> StepStats {
        let substeps = self.substeps(model, control, params, dt);
        let scheme = if self.kind == IntegratorKind::SymplecticEuler { Scheme::Symplectic } else { Scheme::Forward };
        self.explicit.run(model, state, control, scheme, dt, substeps);
        StepStats { substeps, ..StepStats::default() }
    }

    fn held_contacts(&mut self) -> Option<&mut crate::self_collision::HeldContacts> {
        Some(&mut self.explicit.held)
    }
}

/// Each free particle's local oscillator: Gershgorin bounds ω² ≤ 2K/m and c ≤ 2D/m + air (+
/// the grab) on the stiffness and damping eigenvalues of M⁻¹K and M⁻¹D, with K = Σks and
/// D = Σkd over its springs.
fn oscillators<'a>(model: &'a Model, control: &'a Control) -> impl Iterator<Item = (f32, f32)> + 'a {
    let incidence = model.spring_incidence();
    let grab = control.grab;
    (0..model.particle_count()).filter(|&i| !model.fixed[i]).map(move |i| {
        let (mut k, mut d) = (0.0f32, 0.0f32);
        for e in incidence.of(i) {
            let m = model.materials.get(model.springs[e.element as usize].kind);
            k += m.stiffness;
            d += m.damping;
        }
        let mass = model.mass[i];
        let (mut omega2, mut c) = (2.0 * k / mass, 2.0 * d / mass + model.environment.air.damping);
        if let Some(g) = grab.filter(|g| g.particle as usize == i) {
            omega2 += g.stiffness / mass;
            c += g.damping / mass;
        }
        (omega2, c)
    })
}

/// Largest forward-Euler step that keeps every particle's local damped oscillator stable.
///
/// Forward Euler on x'' + c x' + ω² x = 0 is stable iff |1 + hλ| ≤ 1 for both roots λ:
/// underdamped (c² < 4ω²) that is h ≤ c / ω²; overdamped h ≤ 2 / |λ_max| with
/// |λ_max| = c/2 + sqrt(c²/4 − ω²), over the bounds of the per-particle Gershgorin bounds. An undamped spring
/// (c = 0) is unstable at any h, and the bound is then 0. Infinity when nothing limits it.
pub fn explicit_step_bound(model: &Model, control: &Control) -> f32 {
    oscillators(model, control).map(|(omega2, c)| oscillator_bound(omega2, c)).fold(f32::INFINITY, f32::min)
}

/// Largest symplectic-Euler step that keeps every particle's local oscillator stable: the
/// update v ← v + h (−ω² x − c v), x ← x + h v has the characteristic polynomial
/// λ² − (2 − hc − h²ω²) λ + (1 − hc), whose roots lie in the unit disc iff hc < 2 and
/// h²ω² + 2hc < 4, that is h < (√(c² + 4ω²) − c) / ω² (2/ω undamped); both conditions only
/// tighten as ω² and c grow, so the Gershgorin upper bounds of the per-particle Gershgorin bounds give a safe h.
pub fn symplectic_step_bound(model: &Model, control: &Control) -> f32 {
    oscillators(model, control)
        .map(|(omega2, c)| {
            let h = if omega2 > 0.0 { ((c * c + 4.0 * omega2).sqrt() - c) / omega2 } else { f32::INFINITY };
            if c > 0.0 { h.min(2.0 / c) } else { h }
        })
        .fold(f32::INFINITY, f32::min)
}

/// Forward-Euler stability limit of x'' + c x' + ω² x = 0.
fn oscillator_bound(omega2: f32, c: f32) -> f32 {
    if omega2 <= 0.0 {
        return if c > 0.0 { 2.0 / c } else { f32::INFINITY };
    }
    let disc = 0.25 * c * c - omega2;
    if disc < 0.0 { c / omega2 } else { 2.0 / (0.5 * c + disc.sqrt()) }
}

#[cfg(test)]
mod tests {
    use super::oscillator_bound;

    /// |1 + hλ| for the worst root at step h.
    fn amplification(omega2: f32, c: f32, h: f32) -> f32 {
        let disc = 0.25 * c * c - omega2;
        if disc < 0.0 {
            let (re, im) = (-0.5 * c, (-disc).sqrt());
            ((1.0 + h * re).powi(2) + (h * im).powi(2)).sqrt()
        } else {
            [(-0.5 * c + disc.sqrt()), (-0.5 * c - disc.sqrt())].iter().map(|l| (1.0 + h * l).abs()).fold(0.0, f32::max)
        }
    }

    #[test]
    fn oscillator_bound_is_the_edge_of_forward_euler_stability() {
        for (omega2, c) in [(100.0f32, 1.0f32), (100.0, 50.0), (4.0, 0.1)] {
            let h = oscillator_bound(omega2, c);
            assert!(amplification(omega2, c, 0.99 * h) <= 1.0, "stable just below, ω²={omega2} c={c}");
            assert!(amplification(omega2, c, 1.01 * h) > 1.0, "unstable just above, ω²={omega2} c={c}");
        }
    }

    /// Spectral radius of the symplectic-Euler update of x'' + c x' + ω² x = 0 at step h.
    fn symplectic_radius(omega2: f32, c: f32, h: f32) -> f32 {
        let (trace, det) = (2.0 - h * c - h * h * omega2, 1.0 - h * c);
        let disc = trace * trace - 4.0 * det;
        if disc < 0.0 { det.abs().sqrt() } else { ((trace.abs() + disc.sqrt()) / 2.0).max(((trace.abs() - disc.sqrt()) / 2.0).abs()) }
    }

    #[test]
    fn symplectic_bound_is_the_edge_of_symplectic_euler_stability() {
        for (omega2, c) in [(100.0f32, 1.0f32), (1e4, 3.0), (4.0, 0.0)] {
            let h = if omega2 > 0.0 { ((c * c + 4.0 * omega2).sqrt() - c) / omega2 } else { f32::INFINITY };
            assert!(symplectic_radius(omega2, c, 0.99 * h) <= 1.0 + 1e-6, "stable just below, ω²={omega2} c={c}");
            assert!(symplectic_radius(omega2, c, 1.01 * h) > 1.0, "unstable just above, ω²={omega2} c={c}");
        }
    }
}
