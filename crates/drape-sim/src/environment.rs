//! Everything around the cloth: gravity, air and the colliders.

use glam::Vec3;
use serde::{Deserialize, Serialize};

use crate::colliders::Collider;

/// Gravity, air and colliders. Changeable between steps.
#[derive(Clone, Debug, PartialEq)]
pub struct Environment {
    /// Uniform gravitational acceleration, m/s² (y up).
    pub gravity: Vec3,
    /// Air: drag on triangles and viscous damping on particles.
    pub air: Air,
    /// The ground plane y = height.
    pub ground: Ground,
    /// A static sphere obstacle.
    pub sphere: Sphere,
    /// More colliders: spheres, capsules, boxes, meshes.
    pub colliders: Vec<Collider>,
    /// Thickness and self-collision.
    pub collision: Collision,
}

impl Default for Environment {
    fn default() -> Self {
        Environment {
            gravity: Vec3::new(0.0, -9.81, 0.0),
            air: Air::default(),
            ground: Ground::default(),
            sphere: Sphere::default(),
            colliders: Vec::new(),
            collision: Collision::default(),
        }
    }
}

impl Environment {
    /// Whether anything but the ground can be touched.
    pub fn has_solids(&self) -> bool {
        self.sphere.enabled || !self.colliders.is_empty()
    }

    /// Height below which a particle touches the ground (its height plus the thickness);
    /// −∞ without a ground.
    pub fn ground_level(&self) -> f32 {
        if self.ground.enabled { Ground::level(self.ground.height, self.collision.thickness) } else { f32::NEG_INFINITY }
    }
}

impl Ground {
    /// Height below which a particle of a cloth of `thickness` touches a ground at `height`:
    /// the contacts keep it there.
    pub fn level(height: f32, thickness: f32) -> f32 {
        height + thickness
    }
}

/// How the cloth's surface meets solids and itself.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Collision {
    /// The cloth's thickness h, m: particles are kept at least h from every collider surface,
    /// and non-neighbouring parts of the cloth at least h apart.
    pub thickness: f32,
    /// Whether the cloth collides with itself ([`crate::self_collision`]).
    pub self_collision: bool,
    /// Coulomb friction between layers of the cloth.
    pub self_friction: f32,
}

/// Default [`Collision::thickness`], m.
pub const DEFAULT_THICKNESS: f32 = 0.004;

impl Default for Collision {
    fn default() -> Self {
        Collision { thickness: DEFAULT_THICKNESS, self_collision: false, self_friction: 0.3 }
    }
}

/// Air properties.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Air {
    /// Density rho, kg/m³; 0 turns aerodynamic drag off.
    pub density: f32,
    /// Drag coefficient c_d of a triangle moving along its normal.
    pub drag: f32,
    /// Viscous damping c, 1/s: every free particle feels f = -c m v (relative to the air at rest).
    pub damping: f32,
}

impl Default for Air {
    fn default() -> Self {
        Air { density: 1.225, drag: 1.0, damping: 0.0 }
    }
}

/// How a collider responds to a particle touching it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ContactMaterial {
    /// Coulomb friction coefficient mu (tangential impulse <= mu × normal impulse).
    pub friction: f32,
    /// Coefficient of restitution e: the normal velocity leaves at -e times its arrival value.
    pub restitution: f32,
}

/// The ground plane y = `height`, solid below.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Ground {
    /// Whether particles collide with it.
    pub enabled: bool,
    /// Height of the plane, m.
    pub height: f32,
    /// Friction and restitution.
    pub contact: ContactMaterial,
}

impl Default for Ground {
    fn default() -> Self {
        Ground { enabled: true, height: 0.0, contact: ContactMaterial { friction: 0.5, restitution: 0.2 } }
    }
}

/// A solid static sphere.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sphere {
    /// Whether particles collide with it.
    pub enabled: bool,
    /// Centre, m.
    pub center: Vec3,
    /// Radius, m.
    pub radius: f32,
    /// Friction and restitution.
    pub contact: ContactMaterial,
}

impl Default for Sphere {
    fn default() -> Self {
        Sphere {
            enabled: true,
            center: Vec3::new(0.0, 0.6, 0.6),
            radius: 0.3,
            contact: ContactMaterial { friction: 0.5, restitution: 0.1 },
        }
    }
}
