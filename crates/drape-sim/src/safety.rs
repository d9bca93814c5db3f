//! Detecting a step that went wrong, at the step where it happens.

use glam::Vec3;

use crate::model::Model;
use crate::spring::SpringKind;
use crate::state::State;

/// Limits beyond which a state is declared unstable.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SafetyLimits {
    /// Largest plausible particle speed, m/s (a runaway-energy guard: a cloth particle's
    /// kinetic energy is then bounded by ½ m v²).
    pub max_speed: f32,
    /// Largest plausible distance from the origin, m.
    pub max_distance: f32,
    /// Largest plausible structural stretch l / L0 − 1 (1 = doubled in length) of a spring
    /// between free particles: beyond it the cloth is torn garbage, whatever the integrator says.
    pub max_stretch: f32,
}

impl Default for SafetyLimits {
    fn default() -> Self {
        SafetyLimits { max_speed: 200.0, max_distance: 1.0e4, max_stretch: 1.0 }
    }
}

/// What was wrong with a state.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum Fault {
    /// A position or velocity became NaN or infinite.
    NonFinite {
        /// The first offending particle.
        particle: u32,
    },
    /// A particle moves faster than the speed limit (energy blow-up).
    Runaway {
        /// The fastest particle.
        particle: u32,
        /// Its speed, m/s.
        speed: f32,
        /// The limit, m/s.
        limit: f32,
    },
    /// A structural spring stretched beyond the stretch limit (a solve that did not converge,
    /// or an explosion in the making).
    Overstretched {
        /// The most stretched spring.
        spring: u32,
        /// Its stretch l / L0 − 1.
        stretch: f32,
        /// The limit.
        limit: f32,
    },
    /// A particle flew beyond the distance limit.
    Escaped {
        /// The offending particle.
        particle: u32,
        /// Its distance from the origin, m.
        distance: f32,
    },
}

impl std::fmt::Display for Fault {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            Fault::NonFinite { particle } => write!(f, "particle {particle} has a non-finite position or velocity"),
            Fault::Runaway { particle, speed, limit } => {
                write!(f, "energy blow-up: particle {particle} moves at {speed:.3e} m/s (limit {limit} m/s)")
            }
            Fault::Escaped { particle, distance } => write!(f, "particle {particle} flew {distance:.3e} m from the origin"),
            Fault::Overstretched { spring, stretch, limit } => write!(
                f,
                "structural spring {spring} is stretched by {:.0} % (limit {:.0} %): the cloth tore (a collider moved into it, or the solve did not hold it together)",
                100.0 * stretch,
                100.0 * limit
            ),
        }
    }
}

/// The first fault in `state`, if any: non-finite values, escape, runaway speed, or a
/// structural spring stretched past the limit. Springs touching a fixed particle or the
/// `grabbed` one are left out of the stretch check: the user moves those, and a quick pin
/// or mouse move may stretch them for an instant.
pub fn check(model: &Model, state: &State, limits: &SafetyLimits, grabbed: Option<u32>) -> Option<Fault> {
    inspect(model, state, limits, grabbed).0
}

/// [`check`], and the largest structural stretch l / L0 − 1 of the state over every
/// structural spring, those to commanded particles included (0 when a particle's fault
/// stopped the check before the springs), from the same pass over the springs.
pub fn inspect(model: &Model, state: &State, limits: &SafetyLimits, grabbed: Option<u32>) -> (Option<Fault>, f32) {
    match check_particles(state, limits) {
        Some(fault) => (Some(fault), 0.0),
        None => check_stretch(model, &state.positions, limits.max_stretch, grabbed),
    }
}

fn check_stretch(model: &Model, x: &[Vec3], limit: f32, grabbed: Option<u32>) -> (Option<Fault>, f32) {
    let commanded = |i: u32| model.fixed[i as usize] || grabbed == Some(i);
    // Compared squared first, so that only springs near or past the limit pay a square root
    // (the prefilter is a little loose, so that rounding never hides one).
    let slack = (1.0 + limit) * (1.0 + limit) * (1.0 - 1.0e-5);
    let mut worst: Option<(u32, f32)> = None;
    let mut largest_ratio = 0.0f32;
    for (i, s) in model.springs.iter().enumerate() {
        if s.kind != SpringKind::Structural || s.rest <= 0.0 {
            continue;
        }
        let ratio = (x[s.b as usize] - x[s.a as usize]).length_squared() / (s.rest * s.rest);
        largest_ratio = largest_ratio.max(ratio);
        if ratio <= slack || commanded(s.a) || commanded(s.b) {
            continue;
        }
        let stretch = x[s.a as usize].distance(x[s.b as usize]) / s.rest - 1.0;
        if stretch > limit && worst.is_none_or(|(_, w)| stretch > w) {
            worst = Some((i as u32, stretch));
        }
    }
    let largest = if largest_ratio > 0.0 { largest_ratio.sqrt() - 1.0 } else { 0.0 };
    (worst.map(|(spring, stretch)| Fault::Overstretched { spring, stretch, limit }), largest)
}

fn check_particles(state: &State, limits: &SafetyLimits) -> Option<Fault> {
    let max_speed2 = limits.max_speed * limits.max_speed;
    let max_distance2 = limits.max_distance * limits.max_distance;
    let mut fastest: Option<(u32, f32)> = None;
    for (i, (x, v)) in state.positions.iter().zip(&state.velocities).enumerate() {
        let particle = i as u32;
        if !(x.is_finite() && v.is_finite()) {
            return Some(Fault::NonFinite { particle });
        }
        let distance2 = x.length_squared();
        if distance2 > max_distance2 {
            return Some(Fault::Escaped { particle, distance: distance2.sqrt() });
        }
        let speed2 = v.length_squared();
        if speed2 > max_speed2 && fastest.is_none_or(|(_, s)| speed2 > s) {
            fastest = Some((particle, speed2));
        }
    }
    fastest.map(|(particle, s2)| Fault::Runaway { particle, speed: s2.sqrt(), limit: limits.max_speed })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::build::RopeSpec;

    #[test]
    fn the_first_broken_and_the_lowest_index_among_the_worst_are_reported() {
        let cloth = crate::build::GridSpec { columns: 100, rows: 100, ..crate::build::GridSpec::default() }.build().unwrap();
        let limits = SafetyLimits::default();
        let mut state = State::new(cloth.positions.clone(), Vec3::ZERO);
        assert_eq!(check(&cloth.model, &state, &limits, None), None);
        // Equal speeds over the limit: the lower index is reported.
        state.velocities[7000] = Vec3::new(300.0, 0.0, 0.0);
        state.velocities[5000] = Vec3::new(0.0, 300.0, 0.0);
        assert!(matches!(check(&cloth.model, &state, &limits, None), Some(Fault::Runaway { particle: 5000, .. })));
        // A broken particle wins over speed, and the first one in index order is reported.
        state.positions[9000].x = f32::NAN;
        state.positions[3000] = Vec3::splat(1.0e5);
        assert!(matches!(check(&cloth.model, &state, &limits, None), Some(Fault::Escaped { particle: 3000, .. })));
        state.velocities[2000].y = f32::INFINITY;
        assert_eq!(check(&cloth.model, &state, &limits, None), Some(Fault::NonFinite { particle: 2000 }));
    }

    #[test]
    fn a_spring_just_past_the_limit_is_caught_and_one_just_within_is_not() {
        let rope = RopeSpec { segments: 4, ..RopeSpec::default() }.build().unwrap();
        let limits = SafetyLimits { max_stretch: 0.5, ..SafetyLimits::default() };
        let rest = rope.model.springs.iter().find(|s| s.a == 3 || s.b == 3).map(|s| s.rest).unwrap();
        for (factor, caught) in [(1.5001, true), (1.4999, false)] {
            let mut state = State::new(rope.positions.clone(), Vec3::ZERO);
            // Stretch the last segment to `factor` of its rest length.
            let direction = (state.positions[4] - state.positions[3]).normalize();
            state.positions[4] = state.positions[3] + direction * rest * factor;
            let fault = check(&rope.model, &state, &limits, None);
            assert_eq!(matches!(fault, Some(Fault::Overstretched { .. })), caught, "{factor}: {fault:?}");
        }
    }

    #[test]
    fn torn_springs_are_a_fault() {
        let rope = RopeSpec { segments: 4, ..RopeSpec::default() }.build().unwrap();
        let mut state = State::new(rope.positions.clone(), Vec3::ZERO);
        assert_eq!(check(&rope.model, &state, &SafetyLimits::default(), None), None);
        state.positions[4].x += 1.0; // the last 0.25 m segment becomes 1.25 m long
        match check(&rope.model, &state, &SafetyLimits::default(), None) {
            Some(Fault::Overstretched { spring: 3, stretch, .. }) => assert!((stretch - 4.0).abs() < 1e-4),
            other => panic!("{other:?}"),
        }
    }
}
