//! The control: what the user changes between steps (wind, pin targets, the grab).

use glam::Vec3;
use serde::{Deserialize, Serialize};

/// Ambient wind blowing from a source point towards the cloth.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Wind {
    /// "Howling" (true) or "calm" (false).
    pub enabled: bool,
    /// Mean speed, m/s.
    pub speed: f32,
    /// Where the wind blows from; its direction is from here to the cloth's centre of mass.
    pub source: Vec3,
    /// Gust strength in [0, 1]: the speed varies smoothly by up to ± `gusts` × `speed`.
    pub gusts: f32,
}

impl Default for Wind {
    fn default() -> Self {
        Wind { enabled: false, speed: 4.0, source: Vec3::new(0.0, 1.5, 3.0), gusts: 0.0 }
    }
}

impl Wind {
    /// Wind velocity at time `t` for a cloth centred at `target`.
    ///
    /// Gusts modulate the speed by a sum of three incommensurate sines (periods ≈ 3.1, 1.3 and
    /// 0.7 s), deterministic in `t`, bounded by ± `gusts`.
    pub fn velocity(&self, t: f32, target: Vec3) -> Vec3 {
        if !self.enabled || self.speed == 0.0 {
            return Vec3::ZERO;
        }
        let direction = (target - self.source).normalize_or_zero();
        let wobble = (0.5 * (2.03 * t).sin() + 0.3 * (4.87 * t + 1.3).sin() + 0.2 * (9.11 * t + 0.4).sin()) * self.gusts;
        direction * self.speed * (1.0 + wobble)
    }
}

/// A fixed particle and where the user wants it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pin {
    /// Particle index.
    pub particle: u32,
    /// Commanded position, m; the particle reaches it at the end of the next step.
    pub target: Vec3,
}

/// A user dragging one particle towards a point with a spring-damper.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Grab {
    /// Grabbed particle.
    pub particle: u32,
    /// Where the mouse wants it, m.
    pub target: Vec3,
    /// Spring stiffness, N/m.
    pub stiffness: f32,
    /// Damping on the particle's velocity, N s/m.
    pub damping: f32,
}

/// Everything the user steers between steps.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Control {
    /// Ambient wind settings.
    pub wind: Wind,
    /// Wind velocity in force for the next step (resolved by [`crate::Simulation`] from
    /// [`Wind::velocity`]; set it directly when driving integrators by hand).
    pub wind_velocity: Vec3,
    /// Targets of the fixed particles, one per fixed particle.
    pub pins: Vec<Pin>,
    /// The particle being dragged, if any.
    pub grab: Option<Grab>,
    /// Rate the pins turn at about the vertical through their centroid, rad/s
    /// (counter-clockwise seen from above); applied by [`crate::Simulation::step`].
    pub turn_rate: f32,
}

impl Control {
    /// Moves every pin target by `delta`.
    pub fn translate_pins(&mut self, delta: Vec3) {
        for pin in &mut self.pins {
            pin.target += delta;
        }
    }

    /// Rotates every pin target by `angle` radians about the vertical (y) axis through the
    /// targets' centroid; positive is counter-clockwise seen from above.
    pub fn rotate_pins(&mut self, angle: f32) {
        if self.pins.is_empty() {
            return;
        }
        let centre = self.pins.iter().map(|p| p.target).sum::<Vec3>() / self.pins.len() as f32;
        let rotation = glam::Quat::from_rotation_y(angle);
        for pin in &mut self.pins {
            pin.target = centre + rotation * (pin.target - centre);
        }
    }
}
