//! Forward Euler with the substep count chosen from a stability bound.

use super::explicit::{Explicit, Scheme};
use super::{IntegrationParameters, Integrator, IntegratorKind, StepStats};
use crate::control::Control;
use crate::model::Model;
use crate::state::State;

/// Fraction of the stability bound actually used.
const SAFETY: f32 = 0.8;

/// Forward Euler whose substep h is the largest that keeps every particle's local
/// oscillator stable (times a safety factor 0.8), capped at `max_substeps` per step.
#[derive(Debug, Default)]
pub struct AdaptiveEuler {
    explicit: Explicit,
}

impl Integrator for AdaptiveEuler {
    fn kind(&self) -> IntegratorKind {
        IntegratorKind::AdaptiveEuler
    }

    fn step(&mut self, model: &Model, state: &mut State, control: &Control, params: &IntegrationParameters, dt: f32) -> StepStats {
        let bound = SAFETY * explicit_step_bound(model, control);
        let wanted = (dt / bound).ceil();
        let substeps = if wanted.is_finite() { (wanted as u32).clamp(1, params.max_substeps.max(1)) } else { params.max_substeps.max(1) };
        self.explicit.run(model, state, control, Scheme::Forward, dt, substeps);
        StepStats { substeps, ..StepStats::default() }
    }
}

/// Largest forward-Euler step that keeps every particle's local damped oscillator stable.
///
/// For particle i with Σks = K and Σkd = D over its springs, Gershgorin's theorem bounds the
/// stiffness and damping eigenvalues of M⁻¹K and M⁻¹D by ω² = 2K/m and c = 2D/m (+ air and
/// grab terms). Forward Euler on x'' + c x' + ω² x = 0 is stable iff |1 + hλ| ≤ 1 for both
/// roots λ: underdamped (c² < 4ω²) that is h ≤ c / ω²; overdamped h ≤ 2 / |λ_max| with
/// |λ_max| = c/2 + sqrt(c²/4 - ω²). An undamped spring (c = 0) is unstable at any h, and
/// the bound is then 0. Returns infinity when nothing limits the step.
pub fn explicit_step_bound(model: &Model, control: &Control) -> f32 {
    let incidence = model.spring_incidence();
    let mut bound = f32::INFINITY;
    for i in 0..model.particle_count() {
        if model.fixed[i] {
            continue;
        }
        let (mut k, mut d) = (0.0f32, 0.0f32);
        for e in incidence.of(i) {
            let m = model.materials.get(model.springs[e.element as usize].kind);
            k += m.stiffness;
            d += m.damping;
        }
        let mass = model.mass[i];
        let (mut omega2, mut c) = (2.0 * k / mass, 2.0 * d / mass + model.environment.air.damping);
        if let Some(g) = control.grab.filter(|g| g.particle as usize == i) {
            omega2 += g.stiffness / mass;
            c += g.damping / mass;
        }
        bound = bound.min(oscillator_bound(omega2, c));
    }
    bound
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
}
