//! Colliders beyond the ground plane: spheres, capsules, boxes and triangle meshes, each a
//! solid the cloth is kept out of by [`crate::contact`].
//!
//! Each shape answers one query, [`Collider::surface`]: the signed distance φ(x) from a point
//! to its surface (negative inside) and the outward normal ∇φ there, the closest-point form
//! of contact that position-level collision response needs (Bridson, Fedkiw & Anderson 2002,
//! §6; Müller et al. 2007, §3.5). A collider may move: [`Collider::velocity`] is the velocity
//! of its surface, which friction and restitution act relative to.

pub(crate) mod mesh;
mod shapes;
pub mod sharp;

use glam::Vec3;

pub use mesh::{MAX_TRIANGLES, MeshCollider, MeshError};

use crate::environment::ContactMaterial;

/// A solid the cloth meets, with its contact material and the velocity it moves at.
#[derive(Clone, Debug, PartialEq)]
pub struct Collider {
    /// The solid's geometry.
    pub shape: ColliderShape,
    /// Friction and restitution.
    pub contact: ContactMaterial,
    /// Velocity of the solid, m/s (set by whoever moves it; zero for a static one).
    pub velocity: Vec3,
}

/// A collider's geometry, in world coordinates (m).
#[derive(Clone, Debug, PartialEq)]
pub enum ColliderShape {
    /// A ball.
    Sphere {
        /// Centre.
        center: Vec3,
        /// Radius (> 0).
        radius: f32,
    },
    /// The points within `radius` of the segment from `start` to `end`.
    Capsule {
        /// One end of the axis.
        start: Vec3,
        /// The other end.
        end: Vec3,
        /// Radius (> 0).
        radius: f32,
    },
    /// A box turned about the vertical.
    Box {
        /// Centre.
        center: Vec3,
        /// Half the size along each of its own axes (each > 0).
        half_extents: Vec3,
        /// Turn about +y, radians (counter-clockwise seen from above).
        rotation: f32,
    },
    /// A triangle mesh (see [`MeshCollider`]).
    Mesh(MeshCollider),
}

/// Where a point is relative to a collider's surface.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Surface {
    /// Signed distance to the surface, m: positive outside, negative inside.
    pub distance: f32,
    /// Outward unit normal of the surface at the closest point.
    pub normal: Vec3,
}

impl Collider {
    /// A static collider.
    pub fn new(shape: ColliderShape, contact: ContactMaterial) -> Self {
        Collider { shape, contact, velocity: Vec3::ZERO }
    }

    /// The surface near `x`: `None` when `x` is farther than `band` outside (cheaply decided
    /// by the bounding box first). An open mesh is a two-sided sheet here: a point behind it
    /// is on its back side ([`Self::surface_from`]).
    pub fn surface(&self, x: Vec3, band: f32) -> Option<Surface> {
        self.surface_from(x, x, band)
    }

    /// [`Self::surface`] for a point that came to `x` from `start` (relative to the collider)
    /// since contacts last held it. Only an open mesh uses `start`: a point behind it that
    /// was in front at `start` passed through it and is inside, at any depth up to its
    /// motion; one that was behind it already is on its back side, the distance measured
    /// from there ([`MeshCollider`]).
    pub fn surface_from(&self, x: Vec3, start: Vec3, band: f32) -> Option<Surface> {
        let surface = match &self.shape {
            ColliderShape::Mesh(mesh) => {
                let motion = if mesh.is_open() { (x - start).length() } else { 0.0 };
                if !self.may_reach(x, band + motion) {
                    return None;
                }
                mesh.surface(x, start, band)?
            }
            _ if !self.may_reach(x, band) => return None,
            ColliderShape::Sphere { center, radius } => shapes::sphere(x, *center, *radius),
            ColliderShape::Capsule { start, end, radius } => shapes::capsule(x, *start, *end, *radius),
            ColliderShape::Box { center, half_extents, rotation } => shapes::cuboid(x, *center, *half_extents, *rotation),
        };
        (surface.distance <= band).then_some(surface)
    }

    /// Whether `x` lies within `band` of the bounding box ([`Self::bounds`]): outside it,
    /// [`Self::surface`] finds nothing.
    #[inline]
    pub fn may_reach(&self, x: Vec3, band: f32) -> bool {
        let (lo, hi) = self.bounds();
        !(x.cmplt(lo - band).any() || x.cmpgt(hi + band).any())
    }

    /// Axis-aligned bounding box (lower and upper corners).
    pub fn bounds(&self) -> (Vec3, Vec3) {
        match &self.shape {
            ColliderShape::Sphere { center, radius } => (*center - *radius, *center + *radius),
            ColliderShape::Capsule { start, end, radius } => (start.min(*end) - *radius, start.max(*end) + *radius),
            ColliderShape::Box { center, half_extents, rotation } => {
                let (s, c) = rotation.sin_cos();
                let reach = Vec3::new(
                    c.abs() * half_extents.x + s.abs() * half_extents.z,
                    half_extents.y,
                    s.abs() * half_extents.x + c.abs() * half_extents.z,
                );
                (*center - reach, *center + reach)
            }
            ColliderShape::Mesh(mesh) => mesh.bounds(),
        }
    }

    /// Whether it has sharp edges or corners ([`sharp`]): a box, a mesh with any.
    pub fn has_sharp_features(&self) -> bool {
        match &self.shape {
            ColliderShape::Sphere { .. } | ColliderShape::Capsule { .. } => false,
            ColliderShape::Box { .. } => true,
            ColliderShape::Mesh(mesh) => mesh.has_sharp_features(),
        }
    }

    /// The sharp convex edges ([`sharp`]) whose bounding boxes meet the box `lo`..`hi`,
    /// appended to `found` in a fixed order: a box's twelve, a mesh's between faces turning
    /// by more than [`sharp::SHARP_TURN`]; a ball or a capsule has none.
    pub fn sharp_edges_near(&self, lo: Vec3, hi: Vec3, found: &mut Vec<sharp::SharpEdge>) {
        match &self.shape {
            ColliderShape::Sphere { .. } | ColliderShape::Capsule { .. } => {}
            ColliderShape::Box { center, half_extents, rotation } => {
                let meets = |e: &sharp::SharpEdge| !(e.a.max(e.b).cmplt(lo).any() || e.a.min(e.b).cmpgt(hi).any());
                found.extend(sharp::box_edges(*center, *half_extents, *rotation).into_iter().filter(meets));
            }
            ColliderShape::Mesh(mesh) => mesh.sharp_edges_near(lo, hi, found),
        }
    }

    /// The sharp convex corners ([`sharp`]) within the box `lo`..`hi`, appended to `found`
    /// in a fixed order: a box's eight, a mesh's where three or more sharp edges meet.
    pub fn sharp_corners_near(&self, lo: Vec3, hi: Vec3, found: &mut Vec<sharp::SharpCorner>) {
        match &self.shape {
            ColliderShape::Sphere { .. } | ColliderShape::Capsule { .. } => {}
            ColliderShape::Box { center, half_extents, rotation } => {
                let inside = |c: &sharp::SharpCorner| !(c.point.cmplt(lo).any() || c.point.cmpgt(hi).any());
                found.extend(sharp::box_corners(*center, *half_extents, *rotation).into_iter().filter(inside));
            }
            ColliderShape::Mesh(mesh) => mesh.sharp_corners_near(lo, hi, found),
        }
    }

    /// A point that moves with the collider (its centre, or the middle of its bounds).
    pub fn center(&self) -> Vec3 {
        match &self.shape {
            ColliderShape::Sphere { center, .. } | ColliderShape::Box { center, .. } => *center,
            ColliderShape::Capsule { start, end, .. } => 0.5 * (*start + *end),
            ColliderShape::Mesh(mesh) => mesh.position(),
        }
    }

    /// Moves the collider by `delta` (its velocity is not changed).
    pub fn translate(&mut self, delta: Vec3) {
        match &mut self.shape {
            ColliderShape::Sphere { center, .. } | ColliderShape::Box { center, .. } => *center += delta,
            ColliderShape::Capsule { start, end, .. } => {
                *start += delta;
                *end += delta;
            }
            ColliderShape::Mesh(mesh) => mesh.translate(delta),
        }
    }

    /// The ray parameter where `ray` first meets the collider (for picking it with the mouse),
    /// if within `far`: exactly for a ball, by the triangles for a mesh, and by sphere tracing
    /// its signed distance for a capsule or a box.
    pub fn ray_hit(&self, ray: crate::Ray, far: f32) -> Option<f32> {
        let t = match &self.shape {
            ColliderShape::Sphere { center, radius } => crate::pick::ray_ball(ray, *center, *radius)?,
            ColliderShape::Mesh(mesh) => {
                mesh.triangles().filter_map(|[a, b, c]| crate::pick::intersect(ray, a, b, c)).fold(f32::INFINITY, f32::min)
            }
            _ => crate::pick::ray_march(ray, far, |x| self.surface(x, f32::MAX).map_or(f32::MAX, |s| s.distance))?,
        };
        (t <= far).then_some(t)
    }

    /// The scene-file name of the shape.
    pub fn shape_name(&self) -> &'static str {
        match self.shape {
            ColliderShape::Sphere { .. } => "sphere",
            ColliderShape::Capsule { .. } => "capsule",
            ColliderShape::Box { .. } => "box",
            ColliderShape::Mesh(_) => "mesh",
        }
    }
}
