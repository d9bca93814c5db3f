//! The colliders' sharp edges and corners kept a thickness h out of the cloth's triangles.
//!
//! Particle contacts ([`crate::contact`]) keep each particle h off a collider, but the cloth
//! between particles is made of flat triangles, and over a sharp edge — a table's rim, a
//! box's edges — a triangle is a chord that cuts the corner and lets the edge show through
//! ([`crate::colliders::sharp`]). Here each cloth edge is tested against the colliders' sharp
//! edges near it and each cloth triangle against their sharp corners (a `parry3d`
//! bounding-volume hierarchy over a mesh's, a box's twelve and eight), the edge–edge and
//! vertex–face contacts of Bridson, Fedkiw & Anderson (2002, §6) with the collider as the side
//! that does not move: where the closest points are interior to both features and the
//! cloth's is less than h outside the solid, or inside it, the contact is the inequality
//! constraint C = n · (Σ_k b_k x_k − p) − h ≥ 0 (p the collider's point, b the barycentric
//! weights of the cloth's, n the direction the distance is measured along,
//! [`SharpEdge::separation`], [`SharpCorner::separation`]), projected with the inverse masses
//! (Müller et al. 2007) [`ITERATIONS`] Gauss–Seidel sweeps in a fixed order; then each
//! contact's approach velocity relative to the collider is removed and its tangential
//! velocity reduced by up to μ times that change (Coulomb friction, the collider's μ).
//!
//! Run once per step after the integrator (and self-collision), serially over the contacts in
//! cloth order: results do not depend on the thread count. The methods of many substeps (XPBD
//! and the explicit ones) also hold the last step's contacts inside their substeps
//! ([`SharpContacts::hold`]), as they hold their self-contacts: their stiff springs otherwise
//! pulled each step's chord back into the corner the response had lifted it off, a few
//! millimetres every step, and the fight heaped the cloth on the table's corners 73 %
//! stretched under XPBD, 41 % under symplectic Euler.

use glam::Vec3;

use crate::colliders::sharp::{SharpCorner, SharpEdge};
use crate::contact::{self, RestingPlane};
use crate::model::Model;
use crate::self_collision::{HeldContacts, Other};

/// Gauss–Seidel sweeps over a step's contacts (neighbouring cloth edges across one collider
/// edge share particles).
pub const ITERATIONS: usize = 4;

/// Closest points this close (in edge parameter) to an end of either edge are the particle's
/// or the corner's, not an edge–edge contact.
const END: f32 = 1e-4;

/// A cloth edge across a collider edge, or a cloth triangle over a collider corner.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Contact {
    /// The cloth edge's particles (the third repeats the second) or the triangle's.
    particles: [u32; 3],
    /// The barycentric weights of the cloth's closest point.
    weights: [f32; 3],
    /// The collider edge's closest point.
    point: Vec3,
    /// Where the collider's centre was then (a collider moved since carries the point).
    anchor: Vec3,
    /// The direction the cloth is kept out along.
    normal: Vec3,
    /// Which collider.
    collider: u32,
}

/// A last step's contact still near its collider ([`SharpContacts::near`]).
struct Near<'a> {
    contact: &'a Contact,
    collider: &'a crate::colliders::Collider,
    /// The collider's point, moved with it.
    point: Vec3,
    particles: [usize; 3],
    /// The cloth's point minus the collider's.
    apart: Vec3,
}

/// The cloth's edges and a step's contacts with the colliders' sharp edges.
#[derive(Debug, Default)]
pub struct SharpContacts {
    /// Each edge of the cloth's triangles once.
    edges: Vec<[u32; 2]>,
    /// How many triangles `edges` was made from.
    built_for: usize,
    /// The collider edges near one cloth edge (scratch).
    near: Vec<SharpEdge>,
    /// The collider corners near one cloth triangle (scratch).
    corners: Vec<SharpCorner>,
    contacts: Vec<Contact>,
    /// The particles of the step's contacts, each once, in order.
    moved: Vec<u32>,
}

impl SharpContacts {
    /// Contacts found in the last step.
    pub fn last_contacts(&self) -> usize {
        self.contacts.len()
    }

    /// Forgets the last step's contacts (the cloth was reset or rebuilt).
    pub fn forget(&mut self) {
        self.contacts.clear();
        self.moved.clear();
    }

    /// The particles of the last step's contacts, each once, in order.
    pub fn particles(&self) -> &[u32] {
        &self.moved
    }

    /// Carries the last step's contacts into the next step's substeps (`held`, already started by
    /// self-collision), each as the constraint n · (Σ b_k x_k − p) ≥ h (or the gap at the
    /// step's start where smaller; p moved with its collider, which moves before the step),
    /// for those whose points are still within 2 h at `x`.
    pub fn hold(&self, model: &Model, x: &[Vec3], held: &mut HeldContacts) {
        for Near { contact: c, collider, point, particles, apart } in self.near(model, x) {
            let [a, b, d] = particles;
            let [wa, wb, wd] = c.weights;
            let other = Other { point, velocity: collider.velocity, friction: collider.contact.friction };
            held.push_against([a, b, d, d], [wa, wb, wd, 0.0], c.normal, other, c.normal.dot(apart), &model.inv_mass);
        }
    }

    /// The last step's contacts as planes for an implicit method's next solve
    /// ([`crate::integrators`]' contact filter): each free particle of a contact whose point
    /// is still within 2 h at `x` is kept from moving towards the collider's edge or corner,
    /// n · x_k ≥ n · x_k now (what the gap lacks of h is the stage's after the step).
    pub fn planes(&self, model: &Model, x: &[Vec3], planes: &mut Vec<(u32, RestingPlane)>) {
        for Near { contact: c, collider, particles, .. } in self.near(model, x) {
            for (k, &i) in particles.iter().enumerate() {
                // The edges' third particle repeats the second with weight 0.
                if c.weights[k] > 0.0 && model.inv_mass[i] > 0.0 {
                    let level = c.normal.dot(x[i]);
                    let plane = RestingPlane { normal: c.normal, level, velocity: collider.velocity, material: collider.contact };
                    planes.push((i as u32, plane));
                }
            }
        }
    }

    /// The last step's contacts whose cloth point is still within 2 h of its collider's point
    /// at `x` (moved with the collider since), with what holding them needs.
    fn near<'a>(&'a self, model: &'a Model, x: &'a [Vec3]) -> impl Iterator<Item = Near<'a>> + 'a {
        let env = &model.environment;
        let h = env.collision.thickness;
        self.contacts.iter().filter_map(move |c| {
            let in_range = c.particles.iter().all(|&p| (p as usize) < x.len());
            let collider = env.colliders.get(c.collider as usize).filter(|_| in_range)?;
            let point = c.point + (collider.center() - c.anchor);
            let (particles, _, _) = stencil(model, c);
            let apart = blend(c, x, particles) - point;
            (apart.length() <= 2.0 * h).then_some(Near { contact: c, collider, point, particles, apart })
        })
    }

    /// Keeps the colliders' sharp edges h out of the cloth at the end of a step of length
    /// `dt`: positions `x`, velocities `v`.
    pub fn resolve(&mut self, model: &Model, x: &mut [Vec3], v: &mut [Vec3], dt: f32) {
        self.contacts.clear();
        self.moved.clear();
        let env = &model.environment;
        let h = env.collision.thickness;
        if env.colliders.is_empty() || model.triangles.is_empty() || h.is_nan() || h <= 0.0 || dt.is_nan() || dt <= 0.0 {
            return;
        }
        if self.built_for != model.triangles.len() {
            self.edges = crate::self_collision::edges_of(&model.triangles);
            self.built_for = model.triangles.len();
        }
        self.detect(model, x, h);
        if self.contacts.is_empty() {
            return;
        }
        for _ in 0..ITERATIONS {
            for c in &self.contacts {
                separate(model, x, c, h);
            }
        }
        for c in &self.contacts {
            let collider = &env.colliders[c.collider as usize];
            stop_approach(model, v, c, collider.velocity, collider.contact.friction);
        }
        self.answer_the_solids(model, x, v, dt);
    }

    /// Contacts with the solids again for the particles of the step's contacts: one pushed
    /// off an edge may have been pushed into another solid (the ground, a ball beside a box).
    fn answer_the_solids(&mut self, model: &Model, x: &mut [Vec3], v: &mut [Vec3], dt: f32) {
        let env = &model.environment;
        self.moved.extend(self.contacts.iter().flat_map(|c| c.particles));
        self.moved.sort_unstable();
        self.moved.dedup();
        let resting = crate::integrators::impacts(model, dt, dt);
        for &i in &self.moved {
            let i = i as usize;
            if model.inv_mass[i] > 0.0 && contact::may_touch(env, x[i]) {
                contact::resolve_particle(env, &mut x[i], &mut v[i], resting);
            }
        }
    }

    /// Every cloth edge within h of a collider edge or across it, then every cloth triangle
    /// within h of a collider corner or across it: collider by collider, in cloth order.
    fn detect(&mut self, model: &Model, x: &[Vec3], h: f32) {
        let free = |p: &[u32]| p.iter().any(|&i| model.inv_mass[i as usize] > 0.0);
        for (k, collider) in model.environment.colliders.iter().enumerate() {
            if !collider.has_sharp_features() {
                continue;
            }
            let (lo, hi) = collider.bounds();
            let (lo, hi) = (lo - h, hi + h);
            let boxed = |p: &[u32]| {
                let (elo, ehi) = p.iter().fold((Vec3::MAX, Vec3::MIN), |(l, u), &i| (l.min(x[i as usize]), u.max(x[i as usize])));
                let (elo, ehi) = (elo - h, ehi + h);
                (!(ehi.cmplt(lo).any() || elo.cmpgt(hi).any()) && free(p)).then_some((elo, ehi))
            };
            let (collider_id, anchor) = (k as u32, collider.center());
            for &[i, j] in &self.edges {
                let Some((elo, ehi)) = boxed(&[i, j]) else { continue };
                self.near.clear();
                collider.sharp_edges_near(elo, ehi, &mut self.near);
                for edge in &self.near {
                    if let Some((t, point, normal)) = crossing(edge, x[i as usize], x[j as usize], h) {
                        let (particles, weights) = ([i, j, j], [1.0 - t, t, 0.0]);
                        self.contacts.push(Contact { particles, weights, point, anchor, normal, collider: collider_id });
                    }
                }
            }
            for &triangle in &model.triangles {
                let Some((tlo, thi)) = boxed(&triangle) else { continue };
                self.corners.clear();
                collider.sharp_corners_near(tlo, thi, &mut self.corners);
                for corner in &self.corners {
                    if let Some((weights, normal)) = over_corner(corner, triangle.map(|i| x[i as usize]), h) {
                        let point = corner.point;
                        self.contacts.push(Contact { particles: triangle, weights, point, anchor, normal, collider: collider_id });
                    }
                }
            }
        }
    }
}

/// Where the cloth edge p–q meets the collider edge within h or across it: the cloth edge's
/// parameter, the collider edge's closest point and the direction to keep the cloth out
/// along. Inside the solid it counts only as deep as the cloth edge is long (a chord across
/// the edge, not cloth somewhere inside a solid).
fn crossing(edge: &SharpEdge, p: Vec3, q: Vec3, h: f32) -> Option<(f32, Vec3, Vec3)> {
    let (s, t) = crate::self_collision::closest_on_segments(edge.a, edge.b, p, q);
    if !(END..=1.0 - END).contains(&s) || !(END..=1.0 - END).contains(&t) {
        return None;
    }
    let point = edge.a + s * (edge.b - edge.a);
    let (distance, normal) = edge.chord_separation(point, p, q, t)?;
    (distance < h && -distance <= (q - p).length()).then_some((t, point, normal))
}

/// Where a cloth triangle meets a collider corner within h or across it: the barycentric
/// weights of its closest point and the direction to keep it out along (inside the solid,
/// only as deep as the triangle's longest edge).
fn over_corner(corner: &SharpCorner, [a, b, c]: [Vec3; 3], h: f32) -> Option<([f32; 3], Vec3)> {
    let (closest, weights) = crate::self_collision::closest_on_triangle(corner.point, a, b, c);
    let (distance, normal) = corner.separation(closest - corner.point)?;
    let longest = (b - a).length().max((c - b).length()).max((a - c).length());
    (distance < h && -distance <= longest).then_some((weights.to_array(), normal))
}

/// The contact's particles, the weights of its point and Σ_k b_k² w_k (w the inverse masses).
fn stencil(model: &Model, c: &Contact) -> ([usize; 3], [f32; 3], f32) {
    let particles = c.particles.map(|p| p as usize);
    let scaled: [f32; 3] = std::array::from_fn(|k| c.weights[k] * model.inv_mass[particles[k]]);
    let weight = (0..3).map(|k| c.weights[k] * scaled[k]).sum();
    (particles, scaled, weight)
}

/// The contact's point on the cloth: Σ_k b_k y_k.
fn blend(c: &Contact, y: &[Vec3], particles: [usize; 3]) -> Vec3 {
    (0..3).map(|k| c.weights[k] * y[particles[k]]).sum()
}

/// Projects one contact's constraint n · (Σ_k b_k x_k − p) ≥ h.
fn separate(model: &Model, x: &mut [Vec3], c: &Contact, h: f32) {
    let (particles, scaled, weight) = stencil(model, c);
    let gap = c.normal.dot(blend(c, x, particles) - c.point) - h;
    if gap >= 0.0 || weight <= 0.0 {
        return;
    }
    let push = c.normal * (-gap / weight);
    for k in 0..3 {
        x[particles[k]] += push * scaled[k];
    }
}

/// Removes the contact point's approach velocity relative to the collider along the normal,
/// and up to `mu` times that change of its tangential velocity.
fn stop_approach(model: &Model, v: &mut [Vec3], c: &Contact, collider_velocity: Vec3, mu: f32) {
    let (particles, scaled, weight) = stencil(model, c);
    let relative = blend(c, v, particles) - collider_velocity;
    let Some(change) = crate::self_collision::inelastic_change(relative, c.normal, mu).filter(|_| weight > 0.0) else { return };
    let change = change / weight;
    for k in 0..3 {
        v[particles[k]] += change * scaled[k];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rim() -> SharpEdge {
        SharpEdge { a: Vec3::new(0.0, 0.0, -1.0), b: Vec3::new(0.0, 0.0, 1.0), normals: [Vec3::Y, Vec3::X], rim: None }
    }

    #[test]
    fn a_chord_across_the_rim_is_found_and_one_clear_of_it_is_not() {
        let h = 0.004;
        // A cloth edge from 4 mm over the top to 4 mm beside the side, 3 cm apart: it passes
        // about 8 mm inside the corner.
        let (p, q) = (Vec3::new(-0.02, h, 0.1), Vec3::new(h, -0.02, 0.1));
        let (t, point, normal) = crossing(&rim(), p, q, h).expect("the chord cuts the rim");
        assert!((t - 0.5).abs() < 1e-4 && (point - Vec3::new(0.0, 0.0, 0.1)).length() < 1e-5, "{t} {point}");
        assert!((normal - Vec3::new(1.0, 1.0, 0.0).normalize()).length() < 1e-5, "out through the rim: {normal}");
        // Lifted well clear of the corner, the same edge is not a contact.
        let lift = Vec3::new(0.02, 0.02, 0.0);
        assert_eq!(crossing(&rim(), p + lift, q + lift, h), None);
        // Along the rim (parallel to it, over the top face) it is the particles' business.
        assert_eq!(crossing(&rim(), Vec3::new(-0.01, h, 0.0), Vec3::new(-0.01, h, 0.05), h), None);
    }
}
