//! A collider's sharp convex features: edges where its surface turns between two faces (a
//! table's rim, a box's edges) and corners where three or more such edges meet.
//!
//! Particle contacts keep every particle a thickness h off the surface, but a cloth triangle
//! spanning a sharp edge is a chord across it: with particles s apart draped over a right
//! angle, the chord passes about s / (2√2) − h inside the corner (8 mm for the `table`
//! preset's 3.3 cm grid and h = 4 mm), and the edge shows through the cloth. The edges found
//! here are kept out of the cloth's own edges, and the corners out of its triangles, by
//! [`crate::sharp_contact`] — the edge–edge and vertex–face contact pairs of Bridson, Fedkiw &
//! Anderson (2002) with the collider as one side.

use glam::Vec3;
use parry3d::bounding_volume::Aabb;
use parry3d::math::Vector;
use parry3d::partitioning::{Bvh, BvhBuildStrategy};

/// Faces meeting at a turn of more than this (radians between their normals) make a sharp
/// edge: a chord of a grid spacing s across a turn θ at a thickness h clears it when
/// s sin(θ/2) / 2 ≲ h; at 20° that is s ≲ 11 h (4.6 cm at the default 4 mm), finer than the
/// presets' grids, so smaller turns (a tessellated curved surface) are left to the particles.
pub const SHARP_TURN: f32 = 20.0 * std::f32::consts::PI / 180.0;

/// A convex edge between two faces, with the faces' outward normals.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SharpEdge {
    /// One end.
    pub a: Vec3,
    /// The other end.
    pub b: Vec3,
    /// The outward unit normals of the two faces (a rim's: its face's, both ways).
    pub normals: [Vec3; 2],
    /// An open mesh's boundary edge, a knife edge solid on neither side: the unit direction
    /// from it into its one face, perpendicular to it.
    pub rim: Option<Vec3>,
}

impl SharpEdge {
    /// The edge moved by `delta`.
    pub fn translated(self, delta: Vec3) -> Self {
        SharpEdge { a: self.a + delta, b: self.b + delta, ..self }
    }

    /// Where a point at offset `u` from its closest point on the edge (a point between the
    /// ends) is: its signed distance from the edge and the direction that distance is
    /// measured along — outside, in the wedge of directions nearest the edge itself, |u| along
    /// u; inside the solid (behind both faces), −|u| along −u: the way out through the edge
    /// (a solid's wedge is convex, so the ray from inside through the edge leaves it there),
    /// which for a cloth edge cutting the corner is also the shortest way to carry it over.
    /// `None` elsewhere (over a face: the particles' contacts answer there).
    ///
    /// Beyond a rim (a knife edge, [`Self::rim`]) every direction not over its face is
    /// nearest the edge; nothing is inside one (see [`Self::chord_separation`]).
    pub fn separation(&self, u: Vec3) -> Option<(f32, Vec3)> {
        if let Some(into) = self.rim {
            return (u.dot(into) <= 0.0).then(|| radial(u, -into));
        }
        let [n1, n2] = self.normals;
        if u.dot(n1) < 0.0 && u.dot(n2) < 0.0 {
            let (depth, normal) = radial(-u, n1 + n2);
            return Some((-depth, normal));
        }
        // The directions into each face from the edge, perpendicular to it.
        let along = (self.b - self.a).normalize_or_zero();
        let into = |n: Vec3, other: Vec3| {
            let e = along.cross(n);
            if e.dot(other) > 0.0 { -e } else { e }
        };
        if u.dot(into(n1, n2)) > 0.0 || u.dot(into(n2, n1)) > 0.0 {
            return None;
        }
        Some(radial(u, n1 + n2))
    }

    /// [`Self::separation`] of the cloth edge p–q whose closest point to this edge's `point`
    /// is its point at parameter `t`. A rim has no inside, but a cloth edge that passes
    /// through the rim's face near it — its ends on the two sides of the face's plane, the
    /// plane met over the face (on the face's side of the rim, between the rim's ends) — is
    /// a chord cutting under the rim (cloth folded round a sheet's edge more tightly than its
    /// spacing): inside, −|u| along −u (u the offset of the closest points), the way out
    /// round the rim, as for a solid's edge.
    pub fn chord_separation(&self, point: Vec3, p: Vec3, q: Vec3, t: f32) -> Option<(f32, Vec3)> {
        let u = p + t * (q - p) - point;
        let Some(into) = self.rim.filter(|into| u.dot(*into) > 0.0) else { return self.separation(u) };
        let n = self.normals[0];
        let (dp, dq) = (n.dot(p - point), n.dot(q - point));
        if (dp > 0.0) == (dq > 0.0) || dp == dq {
            return None;
        }
        let meets = p + (q - p) * (dp / (dp - dq));
        let along = self.b - self.a;
        let between = (0.0..=along.length_squared()).contains(&(meets - self.a).dot(along));
        (between && (meets - point).dot(into) > 0.0).then(|| {
            let (depth, normal) = radial(-u, -into);
            (-depth, normal)
        })
    }
}

/// |w| and the direction of `w` (of `fallback` where w is too short to have one).
fn radial(w: Vec3, fallback: Vec3) -> (f32, Vec3) {
    let length = w.length();
    (length, if length > 1e-9 { w / length } else { fallback.normalize_or_zero() })
}

/// Most faces and edges a corner keeps (a vertex where more sharp edges meet keeps these).
const MOST_AT_CORNER: usize = 6;

/// A convex corner where three or more sharp edges meet.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SharpCorner {
    /// Where it is.
    pub point: Vec3,
    /// The outward unit normals of its faces (the first `faces`).
    normals: [Vec3; MOST_AT_CORNER],
    faces: u8,
    /// The unit directions of its edges, away from it (the first `edge_count`).
    edges: [Vec3; MOST_AT_CORNER],
    edge_count: u8,
    /// The direction a cloth point at the corner itself is kept out along: the mean of the
    /// faces' normals, or for a rim's corner (whose faces' normals cancel), out of its face
    /// along the bisector of its two rims.
    out: Vec3,
}

impl SharpCorner {
    /// The corner moved by `delta`.
    pub fn translated(self, delta: Vec3) -> Self {
        SharpCorner { point: self.point + delta, ..self }
    }

    /// Where a point at offset `u` from the corner is, as [`SharpEdge::separation`]:
    /// outside, in the cone of directions nearest the corner itself (no edge leads towards
    /// it), |u| along u; inside the solid (behind every face), −|u| along −u, the way out
    /// through the corner (for a triangle the corner pierces, its own normal). `None`
    /// elsewhere (an edge or a face is nearer: their contacts answer there).
    pub fn separation(&self, u: Vec3) -> Option<(f32, Vec3)> {
        let normals = &self.normals[..self.faces as usize];
        if normals.iter().all(|n| u.dot(*n) < 0.0) {
            let (depth, normal) = radial(-u, self.out);
            return Some((-depth, normal));
        }
        if self.edges[..self.edge_count as usize].iter().any(|e| u.dot(*e) > 0.0) {
            return None;
        }
        Some(radial(u, self.out))
    }

    /// A corner at `point` with the faces' outward `normals` and the edges' directions away
    /// from it (each list cut to its first [`MOST_AT_CORNER`]).
    fn new(point: Vec3, normals: &[Vec3], edges: &[Vec3]) -> Self {
        let mean = normals.iter().copied().sum::<Vec3>().normalize_or_zero();
        let out = if mean == Vec3::ZERO { -edges.iter().copied().sum::<Vec3>().normalize_or_zero() } else { mean };
        let (no_faces, no_edges) = ([Vec3::ZERO; MOST_AT_CORNER], [Vec3::ZERO; MOST_AT_CORNER]);
        let mut corner = SharpCorner { point, normals: no_faces, faces: 0, edges: no_edges, edge_count: 0, out };
        for (slot, n) in corner.normals.iter_mut().zip(normals) {
            *slot = *n;
            corner.faces += 1;
        }
        for (slot, e) in corner.edges.iter_mut().zip(edges) {
            *slot = *e;
            corner.edge_count += 1;
        }
        corner
    }

    /// The convex corners of an open mesh's outline where two of its `rims` meet (ends equal
    /// to the bit) at a turn of more than [`SHARP_TURN`]: a sheet's corner, which pokes
    /// through a cloth draped over it as a solid's corner does.
    fn of_rims(rims: &[SharpEdge]) -> Vec<SharpCorner> {
        type Meeting = Vec<(Vec3, Vec3, Vec3)>;
        let mut at: std::collections::BTreeMap<[u32; 3], Meeting> = std::collections::BTreeMap::new();
        for e in rims {
            let (into, normal) = (e.rim.unwrap_or(Vec3::ZERO), e.normals[0]);
            at.entry(e.a.to_array().map(f32::to_bits)).or_default().push(((e.b - e.a).normalize_or_zero(), into, normal));
            at.entry(e.b.to_array().map(f32::to_bits)).or_default().push(((e.a - e.b).normalize_or_zero(), into, normal));
        }
        let cos_sharp = SHARP_TURN.cos();
        at.into_iter()
            .filter_map(|(key, meeting)| {
                let [(e1, into1, n1), (e2, _, n2)] = meeting[..] else { return None };
                // Convex: the second rim leads to the first's face side; sharp: not nearly straight on.
                (e2.dot(into1) > 0.0 && -e1.dot(e2) < cos_sharp).then(|| {
                    let normals: &[Vec3] = if n1.dot(n2) > 0.9999 { &[n1, -n1] } else { &[n1, -n1, n2, -n2] };
                    SharpCorner::new(Vec3::from_array(key.map(f32::from_bits)), normals, &[e1, e2])
                })
            })
            .collect()
    }

    /// The corners where three or more of `edges` meet (ends equal to the bit).
    fn of(edges: &[SharpEdge]) -> Vec<SharpCorner> {
        let mut at: std::collections::BTreeMap<[u32; 3], Vec<(Vec3, [Vec3; 2])>> = std::collections::BTreeMap::new();
        for e in edges {
            at.entry(e.a.to_array().map(f32::to_bits)).or_default().push((e.b - e.a, e.normals));
            at.entry(e.b.to_array().map(f32::to_bits)).or_default().push((e.a - e.b, e.normals));
        }
        at.into_iter()
            .filter(|(_, meeting)| meeting.len() >= 3)
            .map(|(key, meeting)| {
                let mut normals: Vec<Vec3> = Vec::new();
                for n in meeting.iter().flat_map(|(_, n)| *n) {
                    if !normals.iter().any(|m| m.dot(n) > 0.9999) {
                        normals.push(n);
                    }
                }
                let edges: Vec<Vec3> = meeting.iter().map(|(along, _)| along.normalize_or_zero()).collect();
                SharpCorner::new(Vec3::from_array(key.map(f32::from_bits)), &normals, &edges)
            })
            .collect()
    }
}

/// A mesh's sharp edges and corners, in the mesh's own coordinates, each with a
/// bounding-volume hierarchy (`parry3d`'s) for the queries of [`SharpFeatures::edges_near`] and
/// [`SharpFeatures::corners_near`].
#[derive(Clone)]
pub struct SharpFeatures {
    edges: Vec<SharpEdge>,
    bvh: Bvh,
    corners: Vec<SharpCorner>,
    corner_bvh: Bvh,
}

fn aabb(lo: Vec3, hi: Vec3) -> Aabb {
    Aabb::new(Vector::new(lo.x, lo.y, lo.z), Vector::new(hi.x, hi.y, hi.z))
}

impl SharpFeatures {
    /// The convex edges of `triangles` (wound outwards, indices into `vertices`, duplicate
    /// vertices merged) whose faces turn by more than [`SHARP_TURN`], with the corners where
    /// three or more meet; with `flipped`, as if every face were wound the other way (an
    /// open mesh solid on its other side). And an open mesh's boundary edges, as rims, from
    /// `boundary` ([`boundary_of`]; empty for a closed mesh).
    pub fn of(vertices: &[Vec3], triangles: &[[u32; 3]], flipped: bool, boundary: &[u8]) -> Self {
        let mut edges = sharp_edges(vertices, triangles, flipped);
        let mut corners = SharpCorner::of(&edges);
        let rims = rim_edges(vertices, triangles, boundary);
        corners.extend(SharpCorner::of_rims(&rims));
        edges.extend(rims);
        let boxes: Vec<Aabb> = edges.iter().map(|e| aabb(e.a.min(e.b), e.a.max(e.b))).collect();
        let points: Vec<Aabb> = corners.iter().map(|c| aabb(c.point, c.point)).collect();
        let build = |leaves: &[Aabb]| Bvh::from_leaves(BvhBuildStrategy::default(), leaves);
        SharpFeatures { bvh: build(&boxes), edges, corner_bvh: build(&points), corners }
    }

    /// The corners within the box `lo`..`hi` (mesh coordinates), in a fixed order.
    pub fn corners_near(&self, lo: Vec3, hi: Vec3, found: &mut Vec<SharpCorner>) {
        query(&self.corner_bvh, &self.corners, lo, hi, found, |c| c.point);
    }

    /// Number of sharp edges.
    pub fn len(&self) -> usize {
        self.edges.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.edges.is_empty()
    }

    /// The edges whose bounding boxes meet the box `lo`..`hi` (mesh coordinates), in a fixed
    /// order.
    pub fn edges_near(&self, lo: Vec3, hi: Vec3, found: &mut Vec<SharpEdge>) {
        query(&self.bvh, &self.edges, lo, hi, found, |e| e.a);
    }
}

/// The `items` whose leaves of `bvh` meet the box `lo`..`hi`, appended to `found` sorted by
/// `key`: the hierarchy's order depends on how it was built, the response's must not.
fn query<T: Copy>(bvh: &Bvh, items: &[T], lo: Vec3, hi: Vec3, found: &mut Vec<T>, key: fn(&T) -> Vec3) {
    if items.is_empty() {
        return;
    }
    let start = found.len();
    found.extend(bvh.intersect_aabb(&aabb(lo, hi)).map(|i| items[i as usize]));
    found[start..].sort_by(|p, q| key(p).to_array().partial_cmp(&key(q).to_array()).unwrap_or(std::cmp::Ordering::Equal));
}

/// The convex edges whose faces turn by more than [`SHARP_TURN`].
fn sharp_edges(vertices: &[Vec3], triangles: &[[u32; 3]], flipped: bool) -> Vec<SharpEdge> {
    let sign = if flipped { -1.0 } else { 1.0 };
    let normal = |t: &[u32; 3]| {
        let [a, b, c] = t.map(|i| vertices[i as usize]);
        sign * (b - a).cross(c - a).normalize_or_zero()
    };
    let mut first: std::collections::HashMap<(u32, u32), usize> = std::collections::HashMap::with_capacity(triangles.len() * 3 / 2);
    let mut edges = Vec::new();
    let cos_sharp = SHARP_TURN.cos();
    for (f, tri) in triangles.iter().enumerate() {
        for k in 0..3 {
            let (i, j) = (tri[k], tri[(k + 1) % 3]);
            let key = (i.min(j), i.max(j));
            let Some(other) = first.insert(key, f) else { continue };
            let (n1, n2) = (normal(&triangles[other]), normal(tri));
            if n1 == Vec3::ZERO || n2 == Vec3::ZERO || n1.dot(n2) > cos_sharp {
                continue;
            }
            // Convex: the second face's far corner lies behind the first face.
            let far = tri.iter().copied().find(|&p| p != i && p != j).map(|p| vertices[p as usize]);
            let (a, b) = (vertices[i as usize], vertices[j as usize]);
            if far.is_some_and(|c| n1.dot(c - a) < 0.0) {
                edges.push(SharpEdge { a, b, normals: [n1, n2], rim: None });
            }
        }
    }
    edges
}

/// The boundary edges of `triangles` as knife-edge rims: bit k of `rims[t]` marks the edge
/// from corner k of triangle t to corner k + 1 (mod 3) as on the boundary.
fn rim_edges(vertices: &[Vec3], triangles: &[[u32; 3]], rims: &[u8]) -> Vec<SharpEdge> {
    let mut edges = Vec::new();
    for (tri, mask) in triangles.iter().zip(rims) {
        for k in (0..3).filter(|k| mask >> k & 1 == 1) {
            let [a, b, c] = [tri[k], tri[(k + 1) % 3], tri[(k + 2) % 3]].map(|v| vertices[v as usize]);
            let normal = (b - a).cross(c - a).normalize_or_zero();
            let along = (b - a).normalize_or_zero();
            let into = ((c - a) - along * along.dot(c - a)).normalize_or_zero();
            if normal != Vec3::ZERO && into != Vec3::ZERO {
                edges.push(SharpEdge { a, b, normals: [normal, -normal], rim: Some(into) });
            }
        }
    }
    edges
}

/// Per triangle, which of its edges lie on the boundary (are edges of it alone): bit k for
/// the edge from corner k to corner k + 1 (mod 3), parry's order of a triangle's edges; and
/// bits 3 + k for corner k on the boundary.
pub(super) fn boundary_of(triangles: &[[u32; 3]]) -> Vec<u8> {
    let key = |t: &[u32; 3], k: usize| (t[k].min(t[(k + 1) % 3]), t[k].max(t[(k + 1) % 3]));
    let mut uses: std::collections::HashMap<(u32, u32), u32> = std::collections::HashMap::with_capacity(triangles.len() * 3 / 2);
    for t in triangles {
        for k in 0..3 {
            *uses.entry(key(t, k)).or_insert(0) += 1;
        }
    }
    let on_rim: std::collections::HashSet<u32> = uses.iter().filter(|(_, n)| **n == 1).flat_map(|(&(a, b), _)| [a, b]).collect();
    triangles
        .iter()
        .map(|t| {
            let edges = (0..3).filter(|&k| uses[&key(t, k)] == 1).fold(0u8, |m, k| m | 1 << k);
            (0..3).filter(|&k| on_rim.contains(&t[k])).fold(edges, |m, k| m | 1 << (3 + k))
        })
        .collect()
}

/// A box's own axes turned by `rotation` (radians) about +y.
fn box_axes(rotation: f32) -> [Vec3; 3] {
    let (s, c) = rotation.sin_cos();
    [Vec3::new(c, 0.0, -s), Vec3::Y, Vec3::new(s, 0.0, c)]
}

/// The twelve edges of a box centred at `center` with half sizes `half`, turned by
/// `rotation` (radians) about +y.
pub fn box_edges(center: Vec3, half: Vec3, rotation: f32) -> [SharpEdge; 12] {
    let axes = box_axes(rotation);
    let corner = |signs: [f32; 3]| center + axes[0] * (signs[0] * half.x) + axes[1] * (signs[1] * half.y) + axes[2] * (signs[2] * half.z);
    let mut edges = [SharpEdge { a: Vec3::ZERO, b: Vec3::ZERO, normals: [Vec3::ZERO; 2], rim: None }; 12];
    let mut k = 0;
    for along in 0..3 {
        let (p, q) = ((along + 1) % 3, (along + 2) % 3);
        for (sp, sq) in [(-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)] {
            let mut lo = [0.0; 3];
            lo[along] = -1.0;
            lo[p] = sp;
            lo[q] = sq;
            let mut hi = lo;
            hi[along] = 1.0;
            edges[k] = SharpEdge { a: corner(lo), b: corner(hi), normals: [axes[p] * sp, axes[q] * sq], rim: None };
            k += 1;
        }
    }
    edges
}

/// The eight corners of the box of [`box_edges`].
pub fn box_corners(center: Vec3, half: Vec3, rotation: f32) -> [SharpCorner; 8] {
    let axes = box_axes(rotation);
    std::array::from_fn(|k| {
        let signs = [0, 1, 2].map(|a| if (k >> a) & 1 == 1 { 1.0 } else { -1.0 });
        let normals: [Vec3; 3] = std::array::from_fn(|a| axes[a] * signs[a]);
        let point = center + normals[0] * half.x + normals[1] * half.y + normals[2] * half.z;
        SharpCorner::new(point, &normals, &normals.map(|n| -n))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rim() -> SharpEdge {
        // The edge along z of a solid below y = 0 and behind x = 0.
        SharpEdge { a: Vec3::new(0.0, 0.0, -1.0), b: Vec3::new(0.0, 0.0, 1.0), normals: [Vec3::Y, Vec3::X], rim: None }
    }

    #[test]
    fn a_point_off_the_rim_or_inside_it_is_measured_from_it() {
        let edge = rim();
        let (d, n) = edge.separation(Vec3::new(0.003, 0.004, 0.0)).unwrap();
        assert!((d - 0.005).abs() < 1e-7 && (n - Vec3::new(0.6, 0.8, 0.0)).length() < 1e-6, "{d} {n}");
        let (d, n) = edge.separation(Vec3::new(-0.003, -0.004, 0.0)).unwrap();
        assert!((d + 0.005).abs() < 1e-7 && (n - Vec3::new(0.6, 0.8, 0.0)).length() < 1e-6, "inside: out through the edge {d} {n}");
        assert_eq!(edge.separation(Vec3::new(-0.01, 0.002, 0.0)), None, "over the top face");
        assert_eq!(edge.separation(Vec3::new(0.002, -0.01, 0.0)), None, "beside the side face");
    }

    #[test]
    fn a_cube_has_twelve_sharp_edges_and_a_flat_diagonal_is_not_one() {
        let v: Vec<Vec3> = (0..8).map(|i| Vec3::new((i & 1) as f32, ((i >> 1) & 1) as f32, ((i >> 2) & 1) as f32)).collect();
        let quads = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
        let t: Vec<[u32; 3]> = quads.iter().flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]]).collect();
        let edges = SharpFeatures::of(&v, &t, false, &boundary_of(&t));
        assert_eq!(edges.len(), 12);
        for e in &edges.edges {
            assert_eq!((e.b - e.a).length(), 1.0, "an edge of the cube, not a diagonal: {e:?}");
            let middle = 0.5 * (e.a + e.b);
            let outward = (middle - Vec3::splat(0.5)).normalize();
            assert!(e.normals.iter().all(|n| n.dot(outward) > 0.7), "outward normals: {e:?}");
        }
        // Wound the other way round (solid outside), no edge is convex.
        assert_eq!(SharpFeatures::of(&v, &t, true, &boundary_of(&t)).len(), 0);
        let mut found = Vec::new();
        edges.edges_near(Vec3::new(0.4, 0.9, 0.9), Vec3::new(0.6, 1.1, 1.1), &mut found);
        assert_eq!(found.len(), 1, "the edge through (0.5, 1, 1): {found:?}");
        assert_eq!(edges.corners.len(), 8);
        let mut corners = Vec::new();
        edges.corners_near(Vec3::splat(0.9), Vec3::splat(1.1), &mut corners);
        assert_eq!(corners.len(), 1);
        let corner = corners[0];
        assert_eq!((corner.point, corner.faces, corner.edge_count), (Vec3::ONE, 3, 3));
        let (d, n) = corner.separation(Vec3::splat(0.002)).unwrap();
        assert!((d - 0.002 * 3f32.sqrt()).abs() < 1e-7 && (n - Vec3::ONE.normalize()).length() < 1e-6, "off the corner: {d} {n}");
        let (d, n) = corner.separation(Vec3::new(-0.002, -0.003, -0.006)).unwrap();
        assert!(
            (d + 0.007).abs() < 1e-7 && (n - Vec3::new(2.0, 3.0, 6.0) / 7.0).length() < 1e-6,
            "inside, out through the corner: {d} {n}"
        );
        assert_eq!(corner.separation(Vec3::new(0.002, 0.002, -0.01)), None, "beside an edge");
    }

    /// An open roof of two slopes meeting at a ridge along z, wound with its normals up: solid
    /// below, the ridge is a convex edge; solid above (flipped), it is a valley, not sharp.
    #[test]
    fn an_open_roof_has_its_ridge_sharp_on_the_solid_side_only() {
        let v = vec![
            Vec3::new(-1.0, 0.0, -1.0),
            Vec3::new(-1.0, 0.0, 1.0),
            Vec3::new(0.0, 0.5, -1.0),
            Vec3::new(0.0, 0.5, 1.0),
            Vec3::new(1.0, 0.0, -1.0),
            Vec3::new(1.0, 0.0, 1.0),
        ];
        let t = vec![[0, 1, 3], [0, 3, 2], [2, 3, 5], [2, 5, 4]];
        let up = |t: &[u32; 3]| (v[t[1] as usize] - v[t[0] as usize]).cross(v[t[2] as usize] - v[t[0] as usize]).y;
        assert!(t.iter().all(|t| up(t) > 0.0), "the slopes are wound with their normals up");
        let solid = |f: &SharpFeatures| f.edges.iter().filter(|e| e.rim.is_none()).copied().collect::<Vec<_>>();
        let ridge = solid(&SharpFeatures::of(&v, &t, false, &boundary_of(&t)));
        assert_eq!(ridge.len(), 1);
        assert_eq!((ridge[0].a.y, ridge[0].b.y), (0.5, 0.5), "the ridge, not a slope's diagonal");
        assert!(solid(&SharpFeatures::of(&v, &t, true, &boundary_of(&t))).is_empty(), "seen from below the ridge is a valley");
        assert_eq!(SharpFeatures::of(&v, &t, true, &boundary_of(&t)).len(), 6, "its six boundary edges are rims either way");
    }

    /// An open square sheet (two triangles) in y = 0: its four boundary edges are rims, each
    /// with the direction into the sheet, and its four corners are corners; a cloth edge
    /// from over the sheet to under it near a rim cuts under the rim (inside, out round it),
    /// one passing beyond the rim is measured from it, one on either side of the sheet or
    /// crossing its plane beyond the rim's end (past a corner) is left to others.
    #[test]
    fn an_open_square_has_four_rims_and_four_corners_and_a_chord_under_a_rim_is_inside() {
        let v = vec![Vec3::new(0.0, 0.0, 0.0), Vec3::new(1.0, 0.0, 0.0), Vec3::new(1.0, 0.0, 1.0), Vec3::new(0.0, 0.0, 1.0)];
        let t = [[0, 2, 1], [0, 3, 2]];
        let features = SharpFeatures::of(&v, &t, false, &boundary_of(&t));
        assert_eq!((features.len(), features.corners.len()), (4, 4));
        for e in &features.edges {
            let middle = 0.5 * (e.a + e.b);
            let into = e.rim.expect("a rim");
            assert!(into.dot(Vec3::new(0.5, 0.0, 0.5) - middle) > 0.0 && into.dot(e.b - e.a).abs() < 1e-6, "{e:?}");
            assert_eq!(e.normals[0].abs(), Vec3::Y);
        }
        let rim = *features.edges.iter().find(|e| e.a.x == 1.0 && e.b.x == 1.0).expect("the rim along x = 1");
        let point = Vec3::new(1.0, 0.0, 0.5);
        // From 4 mm over the sheet 1 cm in to 2 cm under it 1 cm out: under the rim.
        let (p, q) = (Vec3::new(0.99, 0.004, 0.5), Vec3::new(1.01, -0.02, 0.5));
        let (s, t) = crate::self_collision::closest_on_segments(rim.a, rim.b, p, q);
        let at = rim.a + s * (rim.b - rim.a);
        let (d, n) = rim.chord_separation(at, p, q, t).expect("a chord under the rim");
        let u = p + t * (q - p) - at;
        assert!(d < 0.0 && (d + u.length()).abs() < 1e-6 && n.x > 0.0 && (n + u.normalize()).length() < 1e-5, "{d} {n}");
        // Lifted 2 cm it passes over the rim, 7.7 mm from it.
        let lift = Vec3::Y * 0.02;
        let (s, t) = crate::self_collision::closest_on_segments(rim.a, rim.b, p + lift, q + lift);
        let at = rim.a + s * (rim.b - rim.a);
        let (d, n) = rim.chord_separation(at, p + lift, q + lift, t).expect("beyond the rim");
        assert!(d > 0.0 && n.x > 0.0 && n.y > 0.0, "over the rim and out from it, outside: {d} {n}");
        // Over the sheet, or under it, without crossing it: the particles' contacts.
        assert_eq!(rim.chord_separation(point, Vec3::new(0.99, 0.004, 0.5), Vec3::new(0.95, 0.004, 0.5), 0.0), None);
        assert_eq!(rim.chord_separation(point, Vec3::new(0.99, -0.004, 0.5), Vec3::new(0.95, -0.01, 0.5), 0.0), None);
        // Crossing the plane past the rim's end (beyond the sheet's corner at z = 1).
        let (p, q) = (Vec3::new(0.99, 0.004, 1.02), Vec3::new(0.995, -0.004, 1.02));
        assert_eq!(rim.chord_separation(Vec3::new(1.0, 0.0, 1.0), p, q, 0.5), None, "past the corner, not through the sheet");
        // A corner: off it, outside; a point over the sheet, its rims' or face's business.
        let mut found = Vec::new();
        features.corners_near(Vec3::new(0.9, -0.1, 0.9), Vec3::new(1.1, 0.1, 1.1), &mut found);
        let corner = found[0];
        assert_eq!(corner.point, Vec3::ONE.with_y(0.0));
        let (d, n) = corner.separation(Vec3::new(0.003, 0.004, 0.0)).unwrap();
        assert!((d - 0.005).abs() < 1e-7 && (n - Vec3::new(0.6, 0.8, 0.0)).length() < 1e-6, "{d} {n}");
        assert_eq!(corner.separation(Vec3::new(-0.01, 0.003, -0.01)), None, "over the sheet");
        let (d, n) = corner.separation(Vec3::ZERO).unwrap();
        assert!(d == 0.0 && (n - Vec3::new(1.0, 0.0, 1.0).normalize()).length() < 1e-6, "pierced: out along the bisector, {n}");
    }

    #[test]
    fn a_box_edges_are_its_corners_joined_along_each_axis() {
        let edges = box_edges(Vec3::new(1.0, 2.0, 3.0), Vec3::new(0.5, 0.25, 0.1), 0.3);
        let mut from_edges = SharpCorner::of(&edges);
        let mut corners = box_corners(Vec3::new(1.0, 2.0, 3.0), Vec3::new(0.5, 0.25, 0.1), 0.3).to_vec();
        let far = Vec3::new(0.01, 0.02, 0.03);
        for list in [&mut from_edges, &mut corners] {
            list.sort_by(|p, q| p.point.to_array().partial_cmp(&q.point.to_array()).unwrap());
        }
        assert_eq!(from_edges.len(), 8);
        for (p, q) in from_edges.iter().zip(&corners) {
            assert!((p.point - q.point).length() < 1e-6, "{p:?} {q:?}");
            for u in [far, -far, Vec3::new(0.003, -0.002, 0.001)] {
                assert_eq!(p.separation(u).map(|s| s.0), q.separation(u).map(|s| s.0), "{u}");
            }
        }
        for e in &edges {
            let [n1, n2] = e.normals;
            assert!(n1.dot(n2).abs() < 1e-6 && (n1.length() - 1.0).abs() < 1e-6);
            let along = e.b - e.a;
            assert!(along.dot(n1).abs() < 1e-6 && along.dot(n2).abs() < 1e-6, "{e:?}");
            // Both faces' planes pass through the edge, with the box's centre behind them.
            let centre = Vec3::new(1.0, 2.0, 3.0);
            assert!(e.normals.iter().all(|n| n.dot(centre - e.a) < 0.0), "{e:?}");
        }
    }
}
