//! Picking a particle under a ray (for the mouse grab).

use glam::Vec3;

use crate::model::Model;

/// A ray origin + t · direction, t ≥ 0.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    /// Origin.
    pub origin: Vec3,
    /// Direction (need not be unit length).
    pub direction: Vec3,
}

/// What a ray hit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pick {
    /// The particle nearest the hit point.
    pub particle: u32,
    /// Where the ray met the cloth.
    pub point: Vec3,
    /// Ray parameter of the hit.
    pub t: f32,
}

/// The closest triangle the ray crosses (either side; Möller & Trumbore 1997), and the corner
/// of it nearest the hit. Cloths without triangles (ropes) pick the particle nearest the ray
/// within `radius`.
pub fn pick(model: &Model, positions: &[Vec3], ray: Ray, radius: f32) -> Option<Pick> {
    if model.triangles.is_empty() {
        return pick_nearest_to_ray(positions, ray, radius);
    }
    let mut best: Option<(f32, [u32; 3])> = None;
    for tri in &model.triangles {
        let [a, b, c] = tri.map(|i| positions[i as usize]);
        if let Some(t) = intersect(ray, a, b, c)
            && best.is_none_or(|(bt, _)| t < bt)
        {
            best = Some((t, *tri));
        }
    }
    let (t, tri) = best?;
    let point = ray.origin + ray.direction * t;
    let particle = *tri
        .iter()
        .min_by(|&&i, &&j| point.distance_squared(positions[i as usize]).total_cmp(&point.distance_squared(positions[j as usize])))?;
    Some(Pick { particle, point, t })
}

/// Ray parameter where the ray crosses triangle abc, if it does.
pub fn intersect(ray: Ray, a: Vec3, b: Vec3, c: Vec3) -> Option<f32> {
    let (e1, e2) = (b - a, c - a);
    let p = ray.direction.cross(e2);
    let det = e1.dot(p);
    if det.abs() < 1e-12 {
        return None;
    }
    let inv = 1.0 / det;
    let s = ray.origin - a;
    let u = s.dot(p) * inv;
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let q = s.cross(e1);
    let v = ray.direction.dot(q) * inv;
    if v < 0.0 || u + v > 1.0 {
        return None;
    }
    let t = e2.dot(q) * inv;
    (t >= 0.0).then_some(t)
}

/// Ray parameter where the ray first meets the ball of `radius` about `center` (0 when the
/// origin is inside it), if it does.
pub fn ray_ball(ray: Ray, center: Vec3, radius: f32) -> Option<f32> {
    let (a, to) = (ray.direction.length_squared(), ray.origin - center);
    let (b, c) = (to.dot(ray.direction), to.length_squared() - radius * radius);
    if c <= 0.0 {
        return Some(0.0);
    }
    let discriminant = b * b - a * c;
    if a <= 0.0 || discriminant < 0.0 || b > 0.0 {
        return None;
    }
    Some((-b - discriminant.sqrt()) / a)
}

/// Ray parameter where the ray first meets the solid whose signed distance (exact, or a lower
/// bound of the distance outside) is `distance`, by sphere tracing (Hart 1996): from each
/// point the ray may advance by the distance to the surface without crossing it. Gives up
/// beyond `far` (ray parameters) or after 256 steps; a start inside is a hit at 0.
pub fn ray_march(ray: Ray, far: f32, distance: impl Fn(Vec3) -> f32) -> Option<f32> {
    let speed = ray.direction.length();
    if speed.is_nan() || speed <= 0.0 {
        return None;
    }
    let mut t = 0.0f32;
    for _ in 0..256 {
        let d = distance(ray.origin + ray.direction * t);
        if d <= 1e-4 {
            return Some(t);
        }
        t += d / speed;
        if t.is_nan() || t > far {
            return None;
        }
    }
    None
}

fn pick_nearest_to_ray(positions: &[Vec3], ray: Ray, radius: f32) -> Option<Pick> {
    let dir = ray.direction.try_normalize()?;
    positions
        .iter()
        .enumerate()
        .filter_map(|(i, &p)| {
            let t = (p - ray.origin).dot(dir).max(0.0);
            let d = (ray.origin + dir * t).distance(p);
            (d <= radius).then_some((d, i, t))
        })
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, i, t)| Pick { particle: i as u32, point: positions[i], t: t / ray.direction.length() })
}
