//! An intersection counter independent of the solver: triangle pairs sharing no vertex whose
//! interiors cross, found by testing each triangle's edges against the other triangle
//! (Möller & Trumbore 1997 segment–triangle test), with a sort-and-sweep broad phase on x.

use drape_sim::glam::Vec3;

/// Number of pairs of triangles that share no vertex and intersect.
pub fn crossing_pairs(positions: &[Vec3], triangles: &[[u32; 3]]) -> usize {
    let boxes: Vec<(Vec3, Vec3)> = triangles
        .iter()
        .map(|t| {
            let p = t.map(|i| positions[i as usize]);
            (p[0].min(p[1]).min(p[2]), p[0].max(p[1]).max(p[2]))
        })
        .collect();
    let mut order: Vec<usize> = (0..triangles.len()).collect();
    order.sort_by(|&a, &b| boxes[a].0.x.total_cmp(&boxes[b].0.x));
    let mut count = 0;
    for (k, &a) in order.iter().enumerate() {
        for &b in &order[k + 1..] {
            if boxes[b].0.x > boxes[a].1.x {
                break;
            }
            let overlap = boxes[a].0.cmple(boxes[b].1).all() && boxes[b].0.cmple(boxes[a].1).all();
            if !overlap || triangles[a].iter().any(|i| triangles[b].contains(i)) {
                continue;
            }
            let (ta, tb) = (triangles[a].map(|i| positions[i as usize]), triangles[b].map(|i| positions[i as usize]));
            if edges_cross(&ta, &tb) || edges_cross(&tb, &ta) {
                count += 1;
            }
        }
    }
    count
}

/// Number of (segment, triangle) pairs where one of `segments` — a collider's edges — passes
/// through a triangle of the cloth: where a collider's edge shows through the cloth, it leaves
/// the cloth's surface through one triangle and goes back under through another.
pub fn segments_through(positions: &[Vec3], triangles: &[[u32; 3]], segments: &[[Vec3; 2]]) -> usize {
    let mut count = 0;
    for t in triangles {
        let corners = t.map(|i| positions[i as usize]);
        let (lo, hi) = (corners[0].min(corners[1]).min(corners[2]), corners[0].max(corners[1]).max(corners[2]));
        for &[p, q] in segments {
            let meets = p.min(q).cmple(hi).all() && lo.cmple(p.max(q)).all();
            if meets && segment_hits_triangle(p, q, &corners) {
                count += 1;
            }
        }
    }
    count
}

/// Whether an edge of `a` passes through the interior of `b`.
fn edges_cross(a: &[Vec3; 3], b: &[Vec3; 3]) -> bool {
    (0..3).any(|k| segment_hits_triangle(a[k], a[(k + 1) % 3], b))
}

/// Möller–Trumbore, restricted to the segment p → q.
fn segment_hits_triangle(p: Vec3, q: Vec3, t: &[Vec3; 3]) -> bool {
    let direction = q - p;
    let (e1, e2) = (t[1] - t[0], t[2] - t[0]);
    let h = direction.cross(e2);
    let det = e1.dot(h);
    if det.abs() < 1e-12 {
        return false;
    }
    let inv = 1.0 / det;
    let s = p - t[0];
    let u = inv * s.dot(h);
    if !(0.0..=1.0).contains(&u) {
        return false;
    }
    let qv = s.cross(e1);
    let v = inv * direction.dot(qv);
    if v < 0.0 || u + v > 1.0 {
        return false;
    }
    let along = inv * e2.dot(qv);
    (0.0..=1.0).contains(&along)
}
