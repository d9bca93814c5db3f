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
    check_particles(state, limits).or_else(|| check_stretch(model, &state.positions, limits.max_stretch, grabbed))
}

fn check_stretch(model: &Model, x: &[Vec3], limit: f32, grabbed: Option<u32>) -> Option<Fault> {
    let commanded = |i: u32| model.fixed[i as usize] || grabbed == Some(i);
    let mut worst: Option<(u32, f32)> = None;
    for (i, s) in model.springs.iter().enumerate() {
        if s.kind != SpringKind::Structural || s.rest <= 0.0 || commanded(s.a) || commanded(s.b) {
            continue;
        }
        let stretch = x[s.a as usize].distance(x[s.b as usize]) / s.rest - 1.0;
        if stretch > limit && worst.is_none_or(|(_, w)| stretch > w) {
            worst = Some((i as u32, stretch));
        }
    }
    worst.map(|(spring, stretch)| Fault::Overstretched { spring, stretch, limit })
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
