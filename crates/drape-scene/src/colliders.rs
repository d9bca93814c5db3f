//! `[[collider]]` keys to the library's colliders, and back.

use std::path::Path;

use drape_sim::{Collider, ColliderShape, ContactMaterial};
use glam::Vec3;

use crate::mesh_file;
use crate::schema::{ColliderKeys, ColliderKind};

/// The collider `keys` describe (validated keys; a mesh's path resolves against `base_dir`).
pub(crate) fn build(keys: &ColliderKeys, base_dir: &Path) -> Result<Collider, String> {
    let rotation = keys.rotation.unwrap_or(0.0).to_radians();
    let shape = match keys.shape {
        ColliderKind::Sphere => ColliderShape::Sphere { center: keys.center.unwrap_or_default(), radius: keys.radius.unwrap_or(1.0) },
        ColliderKind::Capsule => ColliderShape::Capsule {
            start: keys.start.unwrap_or_default(),
            end: keys.end.unwrap_or_default(),
            radius: keys.radius.unwrap_or(1.0),
        },
        ColliderKind::Box => {
            ColliderShape::Box { center: keys.center.unwrap_or_default(), half_extents: keys.half_extents.unwrap_or(Vec3::ONE), rotation }
        }
        ColliderKind::Mesh => {
            let path = base_dir.join(keys.path.as_deref().unwrap_or_default());
            let mesh = mesh_file::load_collider(&path, keys.scale.unwrap_or(1.0), rotation, keys.position.unwrap_or_default())?;
            ColliderShape::Mesh(mesh)
        }
    };
    Ok(Collider::new(shape, ContactMaterial { friction: keys.friction, restitution: keys.restitution }))
}

/// Writes where the colliders are now (they may have been moved) and their materials back
/// into `keys`, one to one.
pub(crate) fn capture(keys: &mut [ColliderKeys], colliders: &[Collider]) {
    for (k, c) in keys.iter_mut().zip(colliders) {
        k.friction = c.contact.friction;
        k.restitution = c.contact.restitution;
        match &c.shape {
            ColliderShape::Sphere { center, radius } => (k.center, k.radius) = (Some(*center), Some(*radius)),
            ColliderShape::Capsule { start, end, radius } => (k.start, k.end, k.radius) = (Some(*start), Some(*end), Some(*radius)),
            ColliderShape::Box { center, half_extents, rotation } => {
                (k.center, k.half_extents, k.rotation) = (Some(*center), Some(*half_extents), Some(rotation.to_degrees()))
            }
            ColliderShape::Mesh(mesh) => {
                k.position = Some(mesh.placement());
            }
        }
    }
}
