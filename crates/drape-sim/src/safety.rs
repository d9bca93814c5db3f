//! Detecting a step that went wrong, at the step where it happens.

use glam::Vec3;

use crate::state::State;

/// Limits beyond which a state is declared unstable.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SafetyLimits {
    /// Largest plausible particle speed, m/s (a runaway-energy guard: a cloth particle's
    /// kinetic energy is then bounded by ½ m v²).
    pub max_speed: f32,
    /// Largest plausible distance from the origin, m.
    pub max_distance: f32,
}

impl Default for SafetyLimits {
    fn default() -> Self {
        SafetyLimits { max_speed: 200.0, max_distance: 1.0e4 }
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
        }
    }
}

/// The first fault in `state`, if any.
pub fn check(state: &State, limits: &SafetyLimits) -> Option<Fault> {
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

/// True if every component is finite.
pub fn all_finite(values: &[Vec3]) -> bool {
    values.iter().all(|v| v.is_finite())
}
