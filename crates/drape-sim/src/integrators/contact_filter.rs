//! Resting contacts inside the implicit solve: constraints filtered out of the conjugate
//! gradients (Baraff & Witkin 1998, "Large steps in cloth simulation", §5.3).
//!
//! The implicit methods take a step of 1/60 s or so as one solve of the springs, and the
//! contacts after it ([`crate::contact`], [`crate::sharp_contact`]) put what the solve left
//! inside a surface's thickness back out. Over a flat face that costs a free fall, g h², a
//! step. Over a table's rim or corner it does not: the stiff springs, solved with nothing
//! there, take the shortcut through the corner — millimetres a step — and the contacts then
//! push only what was left inside back out, each particle along its own normal, while their
//! neighbours stay, so every step ends with the springs around the corner stretched by the
//! push over the spacing (the `table` preset under BDF2 hung at 15–19 % stretch at its
//! corners, with friction or without; with the particles' contacts in the solve and the
//! sharp edges' still after it, 20 %; with both in the solve, under 1 %).
//!
//! So each particle resting on a solid at the substep's start (the sphere or a collider; the
//! ground is flat and unbounded, with no corner to cut, and keeps its contacts after the
//! solve, which a heap's bottom layer pressed into it by the layers above lies still on) —
//! within the thickness of
//! the level n · x = c where the contacts keep it, not arriving faster than the resting speed
//! (impacts still bounce, after the solve) — and each particle of the last step's contacts
//! with a collider's sharp edges and corners (whose chord the stage lifted off the edge:
//! each of its particles kept from moving towards it, n · x ≥ n · x_start) is constrained in
//! the solve to end each Newton correction on or above that plane: its correction's normal
//! part is prescribed, Δx · n = c − n · x, and filtered out of every vector the conjugate
//! gradients form (S = I − Σ e eᵀ over an orthonormal basis of its normals), which leaves it
//! free to slide along the surface. The forces the constraints then exert, λ from
//! A Δx − b = Σ_k λ_k n_k (the residual the filter kept out, in the system's units of h_e²
//! times a force), bound its friction. Which constraints the solve takes is decided once a
//! substep: those whose plane the substep's forces and momentum press the particle into
//! ([`ContactFilter::select`]); one pulled off its plane is the contacts' after the solve. At most [`PLANES`] per particle (a face and
//! an edge; a corner of two faces), the deepest; any other is the contacts' after the solve.
//!
//! After the step each constraint that pushed leaves its particle with no velocity along its
//! normal relative to the surface, and its force, the contact's normal force, bounds Coulomb
//! friction: the tangential velocity relative to the surface is reduced by up to
//! μ h λ / (h_e² m), what that force allows over the substep h.

use glam::Vec3;

use crate::contact::{self, RestingPlane};
use crate::environment::ContactMaterial;
use crate::model::Model;
use crate::soa::Soa;
use crate::solver::diagonal::Diagonal;

/// How far above its plane (m) a first iterate still counts as on it: f32 rounding near 1 m.
const SLACK: f32 = 1.0e-5;

/// Most constraints on one particle.
pub const PLANES: usize = 2;

/// An unused slot of an entry.
const UNUSED: RestingPlane =
    RestingPlane { normal: Vec3::Y, level: 0.0, velocity: Vec3::ZERO, material: ContactMaterial { friction: 0.0, restitution: 0.0 } };

/// Normals closer to parallel than this (|n₁ · n₂|) make one constraint, the deeper.
const PARALLEL: f32 = 0.98;

/// One particle's constraints.
#[derive(Clone, Copy, Debug)]
struct Entry {
    particle: u32,
    planes: [RestingPlane; PLANES],
    /// How many of `planes` there are.
    count: u8,
    /// Which of them the solve holds the particle to (bit k: plane k).
    active: u8,
    /// Which of them held it in the last solve (its position then lies on their planes).
    solved: u8,
    /// (b − A z)_i before the filter (z the prescribed correction).
    unfiltered: Vec3,
    /// The last solve's λ_k (positive: pushing out).
    force: [f32; PLANES],
}

impl Entry {
    /// The active planes' normals.
    fn normals(&self) -> ([Vec3; PLANES], usize) {
        let mut normals = [Vec3::ZERO; PLANES];
        let mut count = 0;
        for (slot, k) in (0..self.count as usize).filter(|&k| self.active >> k & 1 == 1).enumerate() {
            normals[slot] = self.planes[k].normal;
            count = slot + 1;
        }
        (normals, count)
    }

    /// The coefficients a of Σ a_k n_k over the active normals with n_j · Σ a_k n_k = d_j
    /// (`d` over the active planes in order): the Gram system, 1 × 1 or 2 × 2.
    fn combine(&self, d: [f32; PLANES]) -> [f32; PLANES] {
        let (n, count) = self.normals();
        match count {
            1 => [d[0], 0.0],
            2 => {
                let c = n[0].dot(n[1]);
                let det = 1.0 - c * c;
                [(d[0] - c * d[1]) / det, (d[1] - c * d[0]) / det]
            }
            _ => [0.0; PLANES],
        }
    }

    /// An orthonormal basis of the active normals' span, and its size.
    fn basis(&self) -> ([Vec3; PLANES], usize) {
        let (n, count) = self.normals();
        let second = (n[1] - n[0] * n[0].dot(n[1])).normalize_or_zero();
        ([n[0], second], count)
    }

    /// Removes the active normals' span from `u`.
    fn filter(&self, u: Vec3) -> Vec3 {
        let (e, count) = self.basis();
        e[..count].iter().fold(u, |u, e| u - *e * e.dot(u))
    }
}

/// The resting contacts of a substep, as constraints of its solve.
#[derive(Debug, Default)]
pub(crate) struct ContactFilter {
    entries: Vec<Entry>,
    /// Planes given from outside for the next substep's particles (the sharp contacts').
    given: Vec<(u32, RestingPlane)>,
}

impl ContactFilter {
    /// Forgets them (a solve that holds its contact particles whole instead).
    pub fn clear(&mut self) {
        self.entries.clear();
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// The planes the next step's first substep takes besides the surfaces its particles
    /// rest on (cleared after it).
    pub fn given(&mut self) -> &mut Vec<(u32, RestingPlane)> {
        &mut self.given
    }

    /// Finds the particles resting on a solid (not the ground) at the substep's start `x`, `v` — within the
    /// thickness of where contacts keep them, approaching no faster than `resting_speed` —
    /// and takes the given planes: each particle's [`PLANES`] deepest.
    pub fn find(&mut self, model: &Model, x: &Soa, v: &Soa, resting_speed: f32) {
        self.entries.clear();
        let env = &model.environment;
        self.given.sort_by_key(|(i, _)| *i);
        let mut given = self.given.iter().peekable();
        let margin = env.collision.thickness;
        let solids = env.has_solids();
        for i in 0..model.particle_count() {
            let mut entry = Entry {
                particle: i as u32,
                planes: [UNUSED; PLANES],
                count: 0,
                active: 0,
                solved: 0,
                unfiltered: Vec3::ZERO,
                force: [0.0; PLANES],
            };
            let (xi, vi) = (x.get(i), v.get(i));
            let mut take = |plane: RestingPlane| {
                if !model.fixed[i] && (vi - plane.velocity).dot(plane.normal) >= -resting_speed {
                    // Kept from going deeper than it starts, not pushed out to the thickness:
                    // the solve's correction becomes velocity, (x − x̂) / h_e, and the
                    // contacts after it push the rest out as a position only.
                    let level = plane.level.min(plane.normal.dot(xi));
                    insert(&mut entry, RestingPlane { level, ..plane }, xi);
                }
            };
            if solids {
                contact::planes_near(env, xi, margin, false, &mut take);
            }
            while let Some((_, plane)) = given.next_if(|(p, _)| *p as usize <= i) {
                take(*plane);
            }
            if entry.count > 0 {
                entry.active = (1 << entry.count) - 1;
                self.entries.push(entry);
            }
        }
        self.given.clear();
    }

    /// Sets the active constraints' prescribed corrections in `z` at the iterate `x`: the
    /// z_i in the span of its normals with n_k · z_i = c_k − n_k · x_i (other rows untouched).
    pub fn prescribe(&self, x: &Soa, z: &mut Soa) {
        for e in &self.entries {
            let i = e.particle as usize;
            let xi = x.get(i);
            let mut d = [0.0; PLANES];
            for (slot, k) in (0..e.count as usize).filter(|&k| e.active >> k & 1 == 1).enumerate() {
                d[slot] = e.planes[k].level - e.planes[k].normal.dot(xi);
            }
            let (n, _) = e.normals();
            let a = e.combine(d);
            z.set(i, n[0] * a[0] + n[1] * a[1]);
        }
    }

    /// Gives each constrained particle's block of `diagonal` the inverse of its block on the
    /// directions its active constraints leave free ([`Diagonal::constrain`]), the smoother
    /// and preconditioner of the filtered system (after assembly, and whenever the active set
    /// changed).
    pub fn fit_diagonal(&self, diagonal: &mut Diagonal) {
        for e in &self.entries {
            let (basis, count) = e.basis();
            diagonal.constrain(e.particle as usize, &basis[..count]);
        }
    }

    /// Records the right-hand side `r` = b − A z at the constrained particles, before
    /// [`Self::filter`].
    pub fn record(&mut self, r: &Soa) {
        for e in &mut self.entries {
            e.unfiltered = r.get(e.particle as usize);
            e.solved = e.active;
        }
    }

    /// [`Self::filter`] on vectors of f64 (the plain reference solve, [`crate::reference`]).
    pub fn filter_f64(&self, v: &mut [glam::DVec3]) {
        for e in self.entries.iter().filter(|e| e.active != 0) {
            // The basis made orthonormal in f64, so that S is a projection to f64's rounding.
            let (normals, count) = e.normals();
            let first = normals[0].as_dvec3().normalize();
            let second = normals[1].as_dvec3();
            let second = (second - first * first.dot(second)).normalize_or_zero();
            let u = &mut v[e.particle as usize];
            for b in [first, second].iter().take(count) {
                *u -= *b * b.dot(*u);
            }
        }
    }

    /// Removes the active constraints' normals from `v`: S v.
    pub fn filter(&self, v: &mut Soa) {
        for e in self.entries.iter().filter(|e| e.active != 0) {
            let i = e.particle as usize;
            v.set(i, e.filter(v.get(i)));
        }
    }

    /// Takes up, of each particle's constraints, those whose plane the substep presses it
    /// into: its first iterate `x` not above the plane (BDF2's inertial prediction: a particle
    /// bouncing off is on its way out) and n · b_i < 0, with b the right-hand side of its first
    /// Newton system (backward Euler's h² f + h M v_n; BDF2's h_e² f − M (x − x̂ − h_e v̂));
    /// one that they carry or pull off its plane is left to the contacts after the solve
    /// (Baraff & Witkin 1998, §5: a constraint is released when it would pull). Decided once
    /// a substep, from numbers every path computes alike: released by the sign of the
    /// constraint's force between Newton iterations, a particle on the reference test's ball
    /// was released and taken up in turn for a hundred iterations, and inexact and exact
    /// solves released different particles.
    pub fn select(&mut self, x: &Soa, b: &Soa) {
        for e in &mut self.entries {
            let (xi, bi) = (x.get(e.particle as usize), b.get(e.particle as usize));
            let pressed = |p: &RestingPlane| p.normal.dot(bi) < 0.0 && p.normal.dot(xi) <= p.level + SLACK;
            e.active = (0..e.count as usize).filter(|&k| pressed(&e.planes[k])).fold(0, |mask, k| mask | 1 << k);
        }
    }

    /// After a solve whose free part was y (A y in `ay`): each active constraint's force λ
    /// from A Δx − b = A y − (b − A z) = Σ λ_k n_k (positive: pushing out).
    pub fn update(&mut self, ay: &Soa) {
        for e in &mut self.entries {
            let i = e.particle as usize;
            let residual = ay.get(i) - e.unfiltered;
            let (n, _) = e.normals();
            let lambda = e.combine([n[0].dot(residual), n[1].dot(residual)]);
            let (mut slot, held) = (0, e.active);
            for k in 0..e.count as usize {
                e.force[k] = if held >> k & 1 == 1 { lambda[slot] } else { 0.0 };
                slot += (held >> k & 1) as usize;
            }
        }
    }

    /// The contact response of the constraints that held their particles in the last solve,
    /// over a substep `h` of effective step `he`: each one's velocity along its normal
    /// relative to its surface set to zero (the particle ends on the plane; BDF2's v = (x − x̂) / h_e would
    /// carry the impulse that stopped it as a velocity out of the surface — particles lying
    /// on the floor under a heap left it at 0.02–0.04 m/s every step), and its tangential
    /// velocity reduced by up to μ h λ / (h_e² m) (Coulomb) where λ > 0. Calls `changed` with each particle
    /// whose velocity changed, its position and new velocity (BDF2 restarts its history).
    pub fn respond(&self, model: &Model, x: &Soa, v: &mut Soa, h: f32, he: f32, mut changed: impl FnMut(usize, Vec3, Vec3)) {
        for e in &self.entries {
            let i = e.particle as usize;
            let before = v.get(i);
            let mut u = before;
            for k in (0..e.count as usize).filter(|&k| e.solved >> k & 1 == 1) {
                let plane = &e.planes[k];
                let n = plane.normal;
                u -= n * n.dot(u - plane.velocity);
                let relative = u - plane.velocity;
                let tangential = relative - n * n.dot(relative);
                let speed = tangential.length();
                if speed > 0.0 && e.force[k] > 0.0 {
                    let allowed = plane.material.friction * h * e.force[k] / (he * he) * model.inv_mass[i];
                    u -= tangential * (allowed.min(speed) / speed);
                }
            }
            if u != before {
                v.set(i, u);
                changed(i, x.get(i), u);
            }
        }
    }
}

/// Adds `plane` to the particle's constraints at `x`: a plane nearly parallel to one it has
/// replaces it if deeper; beyond [`PLANES`], the shallowest goes.
fn insert(entry: &mut Entry, plane: RestingPlane, x: Vec3) {
    let height = |p: &RestingPlane| p.normal.dot(x) - p.level;
    let count = entry.count as usize;
    if let Some(k) = (0..count).find(|&k| entry.planes[k].normal.dot(plane.normal).abs() > PARALLEL) {
        if height(&plane) < height(&entry.planes[k]) {
            entry.planes[k] = plane;
            // Now perhaps parallel to the other (a chain of normals each nearly parallel to
            // the next): one constraint, the deeper.
            let other = 1 - k;
            if count == PLANES && entry.planes[other].normal.dot(plane.normal).abs() > PARALLEL {
                let deeper = if height(&entry.planes[other]) < height(&plane) { other } else { k };
                entry.planes[0] = entry.planes[deeper];
                entry.count = 1;
            }
        }
        return;
    }
    if count < PLANES {
        entry.planes[count] = plane;
        entry.count += 1;
        return;
    }
    let shallowest = (0..PLANES).max_by(|&a, &b| height(&entry.planes[a]).total_cmp(&height(&entry.planes[b]))).unwrap_or(0);
    if height(&plane) < height(&entry.planes[shallowest]) {
        entry.planes[shallowest] = plane;
    }
}
#[cfg(test)]
mod tests {
    use super::*;

    fn plane(normal: Vec3, level: f32) -> RestingPlane {
        RestingPlane {
            normal: normal.normalize(),
            level,
            velocity: Vec3::ZERO,
            material: ContactMaterial { friction: 0.5, restitution: 0.0 },
        }
    }

    fn entry(planes: &[RestingPlane]) -> Entry {
        let mut e =
            Entry { particle: 0, planes: [UNUSED; PLANES], count: 0, active: 0, solved: 0, unfiltered: Vec3::ZERO, force: [0.0; PLANES] };
        for p in planes {
            insert(&mut e, *p, Vec3::ZERO);
        }
        e.active = (1 << e.count) - 1;
        e
    }

    /// The filter leaves only the directions the constraints leave free, and the prescribed
    /// correction lands the particle on every active plane: one face, a face and an edge's
    /// slanted plane (not orthogonal: the Gram system), a corner's two faces.
    #[test]
    fn the_prescribed_correction_lands_on_the_planes_and_the_filter_keeps_the_rest_free() {
        let x = Vec3::new(0.3, -0.02, 0.1);
        for planes in [
            vec![plane(Vec3::Y, 0.0)],
            vec![plane(Vec3::Y, 0.0), plane(Vec3::new(1.0, 1.0, 0.0), 0.25)],
            vec![plane(Vec3::Y, 0.0), plane(Vec3::X, 0.4)],
        ] {
            let e = entry(&planes);
            let mut filter = ContactFilter { entries: vec![e], given: Vec::new() };
            filter.entries[0].particle = 0;
            let mut positions = Soa::default();
            positions.load(&[x]);
            let mut z = Soa::default();
            z.load(&[Vec3::ZERO]);
            filter.prescribe(&positions, &mut z);
            for p in &planes {
                let landed = p.normal.dot(x + z.get(0)) - p.level;
                assert!(landed.abs() < 1e-6, "{planes:?}: {landed} off a plane");
            }
            let mut v = Soa::default();
            let u = Vec3::new(0.7, -1.3, 0.4);
            v.load(&[u]);
            filter.filter(&mut v);
            for p in &planes {
                assert!(p.normal.dot(v.get(0)).abs() < 1e-6, "a constrained direction left in the filtered vector");
            }
            // What the constraints leave free passes unchanged.
            let free = v.get(0);
            filter.filter(&mut v);
            assert!((v.get(0) - free).length() < 1e-6, "the filter is a projection");
        }
    }

    /// A chain of normals each within the merging angle of the next makes one constraint,
    /// not two nearly parallel ones (whose Gram system is singular: backward Euler's step
    /// went non-finite on the table's rim).
    #[test]
    fn nearly_parallel_planes_make_one_constraint() {
        let tilted = |degrees: f32| Vec3::new(degrees.to_radians().sin(), degrees.to_radians().cos(), 0.0);
        // a and c 16° apart (cos 0.961), b between them, 8° from each (cos 0.990).
        let (a, b, c) = (plane(tilted(0.0), 0.8), plane(tilted(8.0), 0.9), plane(tilted(16.0), 0.8));
        assert!(a.normal.dot(c.normal) < PARALLEL && a.normal.dot(b.normal) > PARALLEL && b.normal.dot(c.normal) > PARALLEL);
        let e = entry(&[a, c]);
        assert_eq!(e.count, 2, "a and c are two constraints");
        let mut e = entry(&[a, c]);
        insert(&mut e, b, Vec3::ZERO);
        assert_eq!(e.count, 1, "a replaced by the deeper b, which is parallel to c too: one constraint");
        assert_eq!(e.planes[0].level, 0.9);
    }

    /// A particle pressed into its plane by the step's forces is constrained; one they pull
    /// off it, or one whose prediction leaves it, is not; the force of a constraint is read
    /// from the residual.
    #[test]
    fn pressed_particles_are_constrained_and_pulled_ones_left_free() {
        let mut filter = ContactFilter { entries: vec![entry(&[plane(Vec3::Y, 0.0), plane(Vec3::X, 0.0)])], given: Vec::new() };
        let mut b = Soa::default();
        b.load(&[Vec3::new(0.5, -1.0, 0.0)]); // pressed into y = 0, pulled off x = 0
        let mut x = Soa::default();
        x.load(&[Vec3::ZERO]);
        filter.select(&x, &b);
        assert_eq!(filter.entries[0].active, 1);
        x.load(&[Vec3::new(0.0, 0.01, 0.0)]); // on its way up
        filter.select(&x, &b);
        assert_eq!(filter.entries[0].active, 0);
        x.load(&[Vec3::ZERO]);
        filter.select(&x, &b);
        let mut ay = Soa::default();
        ay.load(&[Vec3::ZERO]);
        // λ = n · (A y) − n · (b − A z).
        filter.entries[0].unfiltered = Vec3::new(0.0, -1.0, 0.0);
        filter.update(&ay);
        assert_eq!(filter.entries[0].force, [1.0, 0.0]);
    }
}
