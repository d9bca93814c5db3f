//! Detecting a step that went wrong, at the step where it happens.

use glam::Vec3;
use rayon::prelude::*;

use crate::model::Model;
use crate::parallel::{CHUNK, PARALLEL_MIN_ITEMS};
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
    let stretch_of = |i: usize| {
        let s = &model.springs[i];
        if s.kind != SpringKind::Structural || s.rest <= 0.0 || commanded(s.a) || commanded(s.b) {
            return None;
        }
        let stretch = x[s.a as usize].distance(x[s.b as usize]) / s.rest - 1.0;
        (stretch > limit).then_some((i as u32, stretch))
    };
    worst(model.springs.len(), stretch_of).map(|(spring, stretch)| Fault::Overstretched { spring, stretch, limit })
}

fn check_particles(state: &State, limits: &SafetyLimits) -> Option<Fault> {
    let max_speed2 = limits.max_speed * limits.max_speed;
    let max_distance2 = limits.max_distance * limits.max_distance;
    let (x, v) = (&state.positions, &state.velocities);
    let broken = |i: usize| !(x[i].is_finite() && v[i].is_finite()) || x[i].length_squared() > max_distance2;
    let first_broken = if x.len() < PARALLEL_MIN_ITEMS {
        (0..x.len()).find(|&i| broken(i))
    } else {
        (0..x.len()).into_par_iter().with_min_len(CHUNK).find_first(|&i| broken(i))
    };
    if let Some(i) = first_broken {
        let particle = i as u32;
        return Some(if !(x[i].is_finite() && v[i].is_finite()) {
            Fault::NonFinite { particle }
        } else {
            Fault::Escaped { particle, distance: x[i].length() }
        });
    }
    let speeding = |i: usize| {
        let speed2 = v[i].length_squared();
        (speed2 > max_speed2).then_some((i as u32, speed2))
    };
    worst(x.len(), speeding).map(|(particle, s2)| Fault::Runaway { particle, speed: s2.sqrt(), limit: limits.max_speed })
}

/// The largest value of `f` over 0..n with its index (the lowest index among equal ones, as a
/// sequential scan keeping the first maximum finds), in parallel for large n.
fn worst(n: usize, f: impl Fn(usize) -> Option<(u32, f32)> + Sync + Send) -> Option<(u32, f32)> {
    let pick = |a: (u32, f32), b: (u32, f32)| if b.1 > a.1 || (b.1 == a.1 && b.0 < a.0) { b } else { a };
    if n < PARALLEL_MIN_ITEMS {
        (0..n).filter_map(f).reduce(pick)
    } else {
        (0..n).into_par_iter().with_min_len(CHUNK).filter_map(f).reduce_with(pick)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::build::RopeSpec;

    #[test]
    fn a_large_cloth_reports_the_first_broken_and_the_worst_particle_as_a_scan_would() {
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
