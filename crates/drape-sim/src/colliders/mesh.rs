//! Triangle-mesh colliders: closest-point queries on a bounding-volume hierarchy (`parry3d`'s
//! `TriMesh`), inside and outside told by angle-weighted pseudo-normals (Bærentzen & Aanæs
//! 2005), which give the sign of the distance exactly for a closed, consistently wound mesh.
//!
//! A closed mesh is a solid. An open one (a sheet with boundary edges) is solid on the side
//! facing away from the cloth's start ([`MeshCollider::orient_towards`]), and only within a
//! band of its surface, so that the space behind a sheet's edge is not solid.

use std::collections::HashMap;
use std::sync::Arc;

use glam::Vec3;
use parry3d::math::Vector;
use parry3d::query::PointQueryWithLocation;
use parry3d::shape::{TriMesh, TriMeshFlags, TrianglePointLocation};

use super::Surface;
use super::sharp::{SharpCorner, SharpEdge, SharpFeatures, boundary_of};

/// Most triangles in one collider mesh.
pub const MAX_TRIANGLES: usize = 2_000_000;

/// A triangle mesh a collider is made of. Cheap to clone (the mesh is shared).
#[derive(Clone)]
pub struct MeshCollider {
    mesh: Arc<TriMesh>,
    /// Translation since the mesh was built, m.
    offset: Vec3,
    /// Centre of the mesh's bounds when built.
    origin: Vec3,
    /// Where the scene placed the file's origin when built (kept for saving the scene).
    placed_at: Vec3,
    /// Whether some edge has one triangle only.
    open: bool,
    /// Open meshes: the solid side is in front of the pseudo-normals instead of behind.
    flipped: bool,
    /// The sharp convex edges and corners, solid behind the faces as wound and (open meshes)
    /// in front.
    sharp: Arc<[SharpFeatures; 2]>,
    /// Open meshes: per triangle, which of its edges and corners lie on the boundary
    /// ([`boundary_of`]).
    rims: Arc<[u8]>,
}

impl std::fmt::Debug for MeshCollider {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MeshCollider")
            .field("triangles", &self.triangle_count())
            .field("offset", &self.offset)
            .field("open", &self.open)
            .field("flipped", &self.flipped)
            .finish()
    }
}

impl PartialEq for MeshCollider {
    fn eq(&self, other: &Self) -> bool {
        Arc::ptr_eq(&self.mesh, &other.mesh) && self.offset == other.offset && self.flipped == other.flipped
    }
}

/// What is wrong with a collider mesh; `triangle` and `vertex` are 0-based.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum MeshError {
    /// No triangles.
    #[error("has no triangles")]
    Empty,
    /// More triangles than [`MAX_TRIANGLES`].
    #[error("has {0} triangles, over the limit of {MAX_TRIANGLES}")]
    TooLarge(usize),
    /// A coordinate is NaN or infinite.
    #[error("vertex {0} has a coordinate that is not a finite number")]
    NotFinite(usize),
    /// A triangle names a vertex that does not exist.
    #[error("triangle {triangle} refers to vertex {vertex}, but there are {count} vertices")]
    BadIndex {
        /// Which triangle.
        triangle: usize,
        /// The index it gives.
        vertex: u32,
        /// How many vertices there are.
        count: usize,
    },
    /// An edge shared by more than two triangles.
    #[error("is not manifold: triangle {triangle} is the third on the edge between vertices {a} and {b}")]
    NonManifold {
        /// The third triangle on the edge.
        triangle: usize,
        /// One end of the edge.
        a: u32,
        /// The other end.
        b: u32,
    },
    /// The geometry crate refused it (all triangles degenerate, for example).
    #[error("cannot be used: {0}")]
    Geometry(String),
}

impl MeshError {
    /// The triangle the error is about, if it is about one.
    pub fn triangle(&self) -> Option<usize> {
        match self {
            MeshError::BadIndex { triangle, .. } | MeshError::NonManifold { triangle, .. } => Some(*triangle),
            _ => None,
        }
    }
}

impl MeshCollider {
    /// A collider from world-space `vertices` and `triangles`. A closed mesh wound inwards is
    /// turned outwards (its signed volume says which).
    pub fn new(vertices: Vec<Vec3>, mut triangles: Vec<[u32; 3]>) -> Result<Self, MeshError> {
        if triangles.is_empty() {
            return Err(MeshError::Empty);
        }
        if triangles.len() > MAX_TRIANGLES {
            return Err(MeshError::TooLarge(triangles.len()));
        }
        if let Some(bad) = vertices.iter().position(|v| !v.is_finite()) {
            return Err(MeshError::NotFinite(bad));
        }
        for (t, tri) in triangles.iter().enumerate() {
            if let Some(&vertex) = tri.iter().find(|&&i| i as usize >= vertices.len()) {
                return Err(MeshError::BadIndex { triangle: t, vertex, count: vertices.len() });
            }
        }
        let open = check_manifold(&triangles)?;
        if !open && signed_volume(&vertices, &triangles) < 0.0 {
            for t in &mut triangles {
                t.swap(1, 2);
            }
        }
        let (lo, hi) = bounds_of(&vertices);
        let points = vertices.iter().map(|v| Vector::new(v.x, v.y, v.z)).collect();
        let flags = TriMeshFlags::ORIENTED | TriMeshFlags::MERGE_DUPLICATE_VERTICES | TriMeshFlags::DELETE_DEGENERATE_TRIANGLES;
        let mesh = TriMesh::with_flags(points, triangles, flags).map_err(|e| MeshError::Geometry(e.to_string()))?;
        let merged: Vec<Vec3> = mesh.vertices().iter().map(|v| Vec3::new(v.x, v.y, v.z)).collect();
        let rims: Arc<[u8]> = if open { boundary_of(mesh.indices()) } else { Vec::new() }.into();
        let sides =
            [false, true].map(|flipped| SharpFeatures::of(&merged, if open || !flipped { mesh.indices() } else { &[] }, flipped, &rims));
        let (origin, placed_at, sharp) = (0.5 * (lo + hi), Vec3::ZERO, Arc::new(sides));
        Ok(MeshCollider { mesh: Arc::new(mesh), offset: Vec3::ZERO, origin, placed_at, open, flipped: false, sharp, rims })
    }

    /// Records where the scene placed the file's origin (see [`MeshCollider::placement`]).
    pub fn placed_at(mut self, position: Vec3) -> Self {
        self.placed_at = position;
        self
    }

    /// Where the file's origin is now: where it was placed, moved with the collider.
    pub fn placement(&self) -> Vec3 {
        self.placed_at + self.offset
    }

    /// Whether the mesh has boundary edges.
    pub fn is_open(&self) -> bool {
        self.open
    }

    /// Open meshes: makes the side `point` is on the free side (closed meshes are unchanged).
    pub fn orient_towards(&mut self, point: Vec3) {
        if self.open {
            self.flipped = false;
            if let Some((_, inside, ..)) = self.project(point, f32::MAX) {
                self.flipped = inside;
            }
        }
    }

    /// The surface near `x`, `None` beyond `band` of an open mesh. Over a face the normal is
    /// the face's own and the distance is measured along it (exact to rounding, where the
    /// direction to a closest point a few ulps away would be noise); at an edge or a corner,
    /// the direction from the closest point. A point whose closest point lies on an open
    /// mesh's boundary is outside: the solid is a band behind the faces, and whatever is
    /// nearest the rim lies beyond it (the pseudo-normal of a boundary edge is its one face's,
    /// which would put the space below and beyond a sheet's rim inside it, and lift a cloth
    /// hanging there back over the rim).
    ///
    /// An open mesh is a two-sided sheet: a point behind it (within the band) is inside only
    /// if it came from in front, from `start` (it passed through the sheet since contacts last
    /// held it: inside at any depth up to that motion, pushed back to the front); one that was
    /// behind already at `start` is on the back side, its distance measured from there and
    /// its normal the other way (the band behind the sheet does not throw what comes from
    /// behind, a cloth hanging past a rim swinging back under it, out through the sheet).
    pub(super) fn surface(&self, x: Vec3, start: Vec3, band: f32) -> Option<Surface> {
        let (distance, normal, closest) = self.front_surface(x, start, band)?;
        if self.open && distance < 0.0 && normal.dot(start - closest) < 0.0 {
            return Some(Surface { distance: -distance, normal: -normal });
        }
        Some(Surface { distance, normal })
    }

    /// The surface as seen from the solid's free side (the front of an open mesh): distance,
    /// normal and the closest point; `None` beyond `band` plus the motion from `start` of an
    /// open mesh.
    fn front_surface(&self, x: Vec3, start: Vec3, band: f32) -> Option<(f32, Vec3, Vec3)> {
        let reach = if self.open { band + (x - start).length() } else { f32::MAX };
        let (closest, inside, triangle, location) = self.project(x, reach)?;
        let solid = inside != self.flipped && !self.on_rim(triangle, &location);
        let outward = |n: Vec3| if self.flipped { -n } else { n };
        let face = self.mesh.triangle(triangle).normal().map(|n| outward(Vec3::new(n.x, n.y, n.z)));
        let offset = x - closest;
        let on_face = matches!(location, TrianglePointLocation::OnFace(..) | TrianglePointLocation::OnSolid);
        if let (true, Some(normal)) = (on_face, face) {
            return Some((normal.dot(offset), normal, closest));
        }
        let length = offset.length();
        let normal = match face {
            Some(n) if length <= 1e-6 => n,
            _ if length > 0.0 => {
                if solid {
                    -offset / length
                } else {
                    offset / length
                }
            }
            _ => Vec3::Y,
        };
        Some((if solid { -length } else { length }, normal, closest))
    }

    /// Whether `location` on `triangle` is on an open mesh's boundary.
    fn on_rim(&self, triangle: u32, location: &TrianglePointLocation) -> bool {
        let bit = match location {
            TrianglePointLocation::OnEdge(e, _) => *e,
            TrianglePointLocation::OnVertex(v) => 3 + *v,
            _ => return false,
        };
        self.rims.get(triangle as usize).is_some_and(|mask| mask >> bit & 1 == 1)
    }

    /// Closest point (world) within `max_distance` of `x`, whether `x` is behind the
    /// pseudo-normals there, and the triangle and feature of the closest point.
    fn project(&self, x: Vec3, max_distance: f32) -> Option<(Vec3, bool, u32, TrianglePointLocation)> {
        let local = x - self.offset;
        let (projection, (triangle, location)) =
            self.mesh.project_local_point_and_get_location_with_max_dist(Vector::new(local.x, local.y, local.z), false, max_distance)?;
        let p = projection.point;
        Some((Vec3::new(p.x, p.y, p.z) + self.offset, projection.is_inside, triangle, location))
    }

    /// World bounds.
    pub(super) fn bounds(&self) -> (Vec3, Vec3) {
        let aabb = self.mesh.local_aabb();
        let (lo, hi) = (aabb.mins, aabb.maxs);
        (Vec3::new(lo.x, lo.y, lo.z) + self.offset, Vec3::new(hi.x, hi.y, hi.z) + self.offset)
    }

    /// Where the middle of the mesh's bounds is now.
    pub fn position(&self) -> Vec3 {
        self.origin + self.offset
    }

    pub(super) fn translate(&mut self, delta: Vec3) {
        self.offset += delta;
    }

    /// Each triangle's corners (world, m), wound outwards, for drawing (no allocation).
    pub fn triangles(&self) -> impl Iterator<Item = [Vec3; 3]> + '_ {
        let vertices = self.mesh.vertices();
        self.mesh.indices().iter().map(move |t| {
            t.map(|i| {
                let v = vertices[i as usize];
                Vec3::new(v.x, v.y, v.z) + self.offset
            })
        })
    }

    /// The sharp features of the side that is solid now.
    fn sharp(&self) -> &SharpFeatures {
        &self.sharp[usize::from(self.flipped)]
    }

    /// The sharp convex edges ([`super::sharp`]) whose bounding boxes meet the box
    /// `lo`..`hi` (world), appended to `found` in a fixed order.
    pub fn sharp_edges_near(&self, lo: Vec3, hi: Vec3, found: &mut Vec<SharpEdge>) {
        let start = found.len();
        self.sharp().edges_near(lo - self.offset, hi - self.offset, found);
        for edge in &mut found[start..] {
            *edge = edge.translated(self.offset);
        }
    }

    /// Whether the mesh has sharp edges (as the solid side is now).
    pub fn has_sharp_features(&self) -> bool {
        !self.sharp().is_empty()
    }

    /// The sharp corners within the box `lo`..`hi` (world), appended to `found` in a fixed
    /// order.
    pub fn sharp_corners_near(&self, lo: Vec3, hi: Vec3, found: &mut Vec<SharpCorner>) {
        let start = found.len();
        self.sharp().corners_near(lo - self.offset, hi - self.offset, found);
        for corner in &mut found[start..] {
            *corner = corner.translated(self.offset);
        }
    }

    /// Number of triangles (after degenerate ones were dropped).
    pub fn triangle_count(&self) -> usize {
        self.mesh.indices().len()
    }
}

/// Checks that no edge has more than two triangles; returns whether some edge has one.
fn check_manifold(triangles: &[[u32; 3]]) -> Result<bool, MeshError> {
    let mut edges: HashMap<(u32, u32), u8> = HashMap::with_capacity(triangles.len() * 3 / 2);
    for (t, tri) in triangles.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (tri[k], tri[(k + 1) % 3]);
            if a == b {
                continue;
            }
            let count = edges.entry((a.min(b), a.max(b))).or_insert(0);
            *count += 1;
            if *count > 2 {
                return Err(MeshError::NonManifold { triangle: t, a: a.min(b), b: a.max(b) });
            }
        }
    }
    Ok(edges.values().any(|&c| c == 1))
}

/// Six times the volume enclosed (positive when wound outwards).
fn signed_volume(vertices: &[Vec3], triangles: &[[u32; 3]]) -> f32 {
    triangles.iter().map(|t| vertices[t[0] as usize].dot(vertices[t[1] as usize].cross(vertices[t[2] as usize]))).sum()
}

fn bounds_of(points: &[Vec3]) -> (Vec3, Vec3) {
    points.iter().fold((Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)), |(lo, hi), &p| (lo.min(p), hi.max(p)))
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// The unit cube [0, 1]³, wound outwards (or inwards when `inward`).
    pub(crate) fn cube(inward: bool) -> MeshCollider {
        let v: Vec<Vec3> = (0..8).map(|i| Vec3::new((i & 1) as f32, ((i >> 1) & 1) as f32, ((i >> 2) & 1) as f32)).collect();
        let quads = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
        let mut t: Vec<[u32; 3]> = quads.iter().flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]]).collect();
        if inward {
            t.iter_mut().for_each(|t| t.swap(1, 2));
        }
        MeshCollider::new(v, t).unwrap()
    }

    #[test]
    fn a_closed_cube_is_solid_inside_whichever_way_it_is_wound() {
        for inward in [false, true] {
            let cube = cube(inward);
            assert!(!cube.is_open());
            let inside = cube.surface(Vec3::new(0.5, 0.9, 0.5), Vec3::new(0.5, 0.9, 0.5), 0.01).unwrap();
            assert!((inside.distance + 0.1).abs() < 1e-5, "{inside:?}");
            assert!((inside.normal - Vec3::Y).length() < 1e-5);
            let outside = cube.surface(Vec3::new(0.5, 1.2, 0.5), Vec3::new(0.5, 1.2, 0.5), 1.0).unwrap();
            assert!((outside.distance - 0.2).abs() < 1e-5 && (outside.normal - Vec3::Y).length() < 1e-5, "{outside:?}");
        }
    }

    #[test]
    fn an_open_sheet_is_a_two_sided_surface_solid_from_the_side_a_point_came_from() {
        let v = vec![Vec3::new(-1.0, 0.0, -1.0), Vec3::new(1.0, 0.0, -1.0), Vec3::new(1.0, 0.0, 1.0), Vec3::new(-1.0, 0.0, 1.0)];
        let near = |s: Surface, distance: f32, normal: Vec3| (s.distance - distance).abs() < 1e-6 && (s.normal - normal).length() < 1e-4;
        for triangles in [vec![[0, 2, 1], [0, 3, 2]], vec![[0, 1, 2], [0, 2, 3]]] {
            let mut sheet = MeshCollider::new(v.clone(), triangles).unwrap();
            assert!(sheet.is_open());
            sheet.orient_towards(Vec3::new(0.0, 1.0, 0.0));
            let (x, above) = (Vec3::new(0.2, -0.01, 0.3), Vec3::new(0.2, 0.01, 0.3));
            // Come through it from above: inside, 1 cm deep, pushed back up.
            let through = sheet.surface(x, above, 0.005).unwrap();
            assert!(near(through, -0.01, Vec3::Y), "{through:?}");
            // Deeper than the band, through it in one move of 11 cm: still inside.
            let deep = sheet.surface(Vec3::new(0.2, -0.1, 0.3), above, 0.005).unwrap();
            assert!(near(deep, -0.1, Vec3::Y), "{deep:?}");
            // Behind it already: on its back side, 1 cm from it (none within a band of 5 mm).
            let behind = sheet.surface(x, x - Vec3::Y * 0.001, 0.05).unwrap();
            assert!(near(behind, 0.01, -Vec3::Y), "{behind:?}");
            assert!(sheet.surface(x, x, 0.005).is_none());
            assert!(sheet.surface(Vec3::new(0.2, -0.5, 0.3), Vec3::new(0.2, -0.5, 0.3), 0.05).is_none(), "beyond the band is free");
            // Beyond the rim (an edge, a corner), a little below the sheet's plane, from above:
            // outside, the rim the nearest (the rim's one pseudo-normal, its face's, put them
            // inside and lifted a cloth hanging past the rim back over it).
            for (x, rim) in
                [(Vec3::new(1.003, -0.002, 0.3), Vec3::new(1.0, 0.0, 0.3)), (Vec3::new(1.003, -0.002, 1.001), Vec3::ONE.with_y(0.0))]
            {
                let s = sheet.surface(x, x + Vec3::Y * 0.004, 0.05).unwrap();
                assert!(near(s, (x - rim).length(), (x - rim).normalize()), "{x}: {s:?}");
            }
        }
    }

    #[test]
    fn bad_meshes_are_refused_with_what_is_wrong() {
        let v = vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z, Vec3::ONE];
        assert_eq!(MeshCollider::new(v.clone(), vec![]).unwrap_err(), MeshError::Empty);
        let fin = MeshCollider::new(vec![Vec3::ZERO, Vec3::X, Vec3::new(f32::NAN, 0.0, 0.0)], vec![[0, 1, 2]]).unwrap_err();
        assert_eq!(fin, MeshError::NotFinite(2));
        let fan = vec![[0, 1, 2], [0, 1, 3], [1, 0, 4]];
        assert_eq!(MeshCollider::new(v.clone(), fan).unwrap_err(), MeshError::NonManifold { triangle: 2, a: 0, b: 1 });
        assert!(matches!(MeshCollider::new(v, vec![[0, 1, 9]]).unwrap_err(), MeshError::BadIndex { triangle: 0, vertex: 9, .. }));
    }
}
