//! Self-contacts held inside a substepping method's substeps.
//!
//! The self-collision stage resolves contacts once per step, after the integrator. A method
//! that takes many small substeps of its own (XPBD, the explicit methods) would otherwise
//! spend them pulling its
//! springs back through the layers the last step's response separated, and the response
//! would push them apart again: a dense heap ends up held stretched by the contacts (54 %
//! stretch and dozens of crossing triangle pairs at the `heap` preset's 40 × 40). So the
//! contacts the last step resolved are carried into the next one as linear inequality
//! constraints n · Σ w_k x_k ≥ h, their normals n and closest-point weights w frozen at the
//! start of the step, and projected after each substep's sweeps like the springs — the
//! contacts of the substep loop in Macklin et al. 2014 ("Unified particle physics for
//! real-time applications", §4–5), with constraint averaging (their §4.2) as in the stage's
//! own response. New contacts, and whatever these leave, are still the stage's after the step.
//! A method that carries velocities apart from positions (the explicit methods) also removes
//! each pushed contact's approach velocity ([`HeldContacts::project_moving`]).

use glam::Vec3;

/// One held contact, ready to project: the particles, each one's share of a correction
/// (w_k / m_k / Σ w² / m), the normal and the least gap.
#[derive(Clone, Copy, Debug)]
struct Held {
    particles: [u32; 4],
    weights: [f32; 4],
    shares: [f32; 4],
    normal: Vec3,
    /// The least n · Σ w x kept: the thickness, or the gap at the start of the step where
    /// that was smaller (below), plus n · p for a contact with a collider's point p.
    least: f32,
    /// The other side's velocity (a collider's; zero for the cloth's own contacts, whose
    /// weights already make Σ w v the relative velocity).
    velocity: Vec3,
    /// The Coulomb friction coefficient between the two sides.
    friction: f32,
    /// Whether the other side is a collider (not the cloth itself).
    collider: bool,
}

/// The contacts a step holds inside its substeps, with the scratch of their projection.
#[derive(Debug, Default)]
pub struct HeldContacts {
    list: Vec<Held>,
    /// The cloth's thickness h.
    thickness: f32,
    /// Each particle's summed correction and contact count in a sweep.
    shift: Vec<(Vec3, u32)>,
    /// Which contacts the last sweep pushed (scratch of [`Self::project_moving`]).
    pushed: Vec<bool>,
}

impl HeldContacts {
    /// No contacts to hold.
    pub fn is_empty(&self) -> bool {
        self.list.is_empty()
    }

    /// Starts a new list for contacts at least `thickness` apart among `particles` particles.
    pub(crate) fn start(&mut self, thickness: f32, particles: usize) {
        self.list.clear();
        self.thickness = thickness;
        self.shift.resize(particles, (Vec3::ZERO, 0));
    }

    /// Holds the contact of `particles` blended by `weights` along `normal` at gap `gap`, with
    /// inverse masses `inv_mass`; a contact no free particle takes part in is left out.
    ///
    /// A contact that starts the step closer than the thickness is kept from closing further,
    /// not pushed out to it: a substep's projection becomes velocity, (x − x_prev) / h, and
    /// pushing out a millimetre's deficit in one of XPBD's 65 µs substeps would throw the
    /// particle off at 15 m/s (the `twist` preset tore). The stage's response after the
    /// step restores the thickness, as it does for every contact.
    /// `friction` is the Coulomb coefficient between the layers (used by
    /// [`Self::project_moving`]).
    pub(super) fn push(&mut self, particles: [usize; 4], weights: [f32; 4], normal: Vec3, gap: f32, friction: f32, inv_mass: &[f32]) {
        let other = Other { point: Vec3::ZERO, velocity: Vec3::ZERO, friction };
        if let Some(held) = self.held(particles, weights, normal, other, gap, inv_mass) {
            self.list.push(Held { collider: false, ..held });
        }
    }

    /// Holds a contact of the cloth's point Σ w_k x_k with a collider's `other.point`: the
    /// constraint n · (Σ w_k x_k − p) ≥ the thickness, or `gap` where that is smaller, as
    /// [`Self::push`] holds the cloth's own contacts.
    pub(crate) fn push_against(
        &mut self,
        particles: [usize; 4],
        weights: [f32; 4],
        normal: Vec3,
        other: Other,
        gap: f32,
        inv_mass: &[f32],
    ) {
        if let Some(held) = self.held(particles, weights, normal, other, gap, inv_mass) {
            self.list.push(held);
        }
    }

    /// The contact [`Self::push_against`] holds, ready to project; `None` where no free
    /// particle takes part in it.
    fn held(&self, particles: [usize; 4], weights: [f32; 4], normal: Vec3, other: Other, gap: f32, inv_mass: &[f32]) -> Option<Held> {
        let denominator: f32 = (0..4).map(|k| weights[k] * weights[k] * inv_mass[particles[k]]).sum();
        if denominator <= 0.0 || !denominator.is_finite() {
            return None;
        }
        let shares = std::array::from_fn(|k| weights[k] * inv_mass[particles[k]] / denominator);
        let least = gap.min(self.thickness) + normal.dot(other.point);
        let (velocity, friction) = (other.velocity, other.friction);
        Some(Held { particles: particles.map(|i| i as u32), weights, shares, normal, least, velocity, friction, collider: true })
    }

    /// One sweep over the held contacts at the positions `get` reads: each one closer than
    /// its least gap is pushed apart to it, shared by inverse mass, and each particle moves by
    /// the mean of its contacts' pushes (written with `set`). The order is the list's, so the
    /// result does not depend on threads. For a method whose velocities follow from its
    /// positions (XPBD: v = (x − x_prev) / h).
    pub fn project(&mut self, get: impl Fn(usize) -> Vec3, set: impl FnMut(usize, Vec3)) {
        self.sweep(&get, |_, held, get| push_of(held, get));
        self.apply(get, set);
    }

    /// [`Self::project`] with friction against the colliders, for a method whose velocities
    /// follow from its positions (XPBD): each pushed contact with a collider has its
    /// tangential displacement over the substep relative to the collider — Σ w_k (x_k − x_k
    /// at `previous`) − v_o h, v_o the collider's velocity — taken away up to μ times the
    /// push (positional Coulomb friction, Macklin et al. 2014, §6.1), shared by inverse mass
    /// with the push. Without it the contacts held inside the substeps were frictionless
    /// between the stage's responses: a sheet over a box slid 11–12 cm off its longer side in
    /// a second under XPBD, where every other method held it. The cloth's own contacts keep
    /// their friction in the self-collision stage's response after the step: in the substeps
    /// as well, the `heap` under XPBD reached 44.5 % stretch in one step of a fold's impact
    /// (15 % without).
    pub fn project_with_friction(
        &mut self,
        get: impl Fn(usize) -> Vec3,
        previous: impl Fn(usize) -> Vec3,
        h: f32,
        set: impl FnMut(usize, Vec3),
    ) {
        self.sweep(&get, |_, held, get| {
            let push = push_of(held, get)?;
            if !held.collider {
                return Some(push);
            }
            let moved = blend(held, get) - blend(held, &previous) - held.velocity * h;
            let tangential = moved - held.normal * held.normal.dot(moved);
            let length = tangential.length();
            let slip = if length > 0.0 { tangential * ((held.friction * push.length()).min(length) / length) } else { Vec3::ZERO };
            Some(push - slip)
        });
        self.apply(get, set);
    }

    /// [`Self::project`] for a method that carries its velocities apart from its positions
    /// (the explicit methods): the positions are projected as there, then each contact the
    /// sweep pushed loses its approach velocity relative to the other side, Σ w_k v_k − v_o,
    /// along the normal, and up to μ times that change of its tangential velocity (Coulomb),
    /// shared by inverse mass and averaged per particle as the pushes are. A pushed contact
    /// whose velocity still pointed into it would be pushed again every substep, and leave
    /// the contact with a velocity it never had.
    pub fn project_moving(
        &mut self,
        x: (impl Fn(usize) -> Vec3, impl FnMut(usize, Vec3)),
        v: (impl Fn(usize) -> Vec3, impl FnMut(usize, Vec3)),
    ) {
        let mut pushed = std::mem::take(&mut self.pushed);
        pushed.clear();
        self.sweep(&x.0, |_, held, get| {
            let push = push_of(held, get);
            pushed.push(push.is_some());
            push
        });
        self.apply(x.0, x.1);
        self.sweep(&v.0, |k, held, get| {
            let relative = blend(held, get) - held.velocity;
            pushed[k].then(|| super::inelastic_change(relative, held.normal, held.friction)).flatten()
        });
        self.apply(v.0, v.1);
        self.pushed = pushed;
    }

    /// Sums each contact's change `change(index, contact, get)` (of the blend of what `get`
    /// reads; `None`: none) into its particles' shifts, shared by the contact's shares,
    /// counting the contacts.
    fn sweep<G: Fn(usize) -> Vec3>(&mut self, get: &G, mut change: impl FnMut(usize, &Held, &G) -> Option<Vec3>) {
        let HeldContacts { list, shift, .. } = self;
        for (index, held) in list.iter().enumerate() {
            let Some(push) = change(index, held, get) else { continue };
            for k in 0..4 {
                if held.shares[k] != 0.0 {
                    let entry = &mut shift[held.particles[k] as usize];
                    entry.0 += push * held.shares[k];
                    entry.1 += 1;
                }
            }
        }
    }

    /// Moves each particle with a shift by the mean of its contacts' changes, and clears the
    /// shifts.
    fn apply(&mut self, get: impl Fn(usize) -> Vec3, mut set: impl FnMut(usize, Vec3)) {
        let HeldContacts { list, shift, .. } = self;
        for held in list.iter() {
            for &i in &held.particles {
                let entry = &mut shift[i as usize];
                if entry.1 > 0 {
                    set(i as usize, get(i as usize) + entry.0 / entry.1 as f32);
                    *entry = (Vec3::ZERO, 0);
                }
            }
        }
    }
}

/// What a held contact is against besides the cloth: a collider's point, its velocity and
/// the friction between them.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Other {
    pub point: Vec3,
    pub velocity: Vec3,
    pub friction: f32,
}

/// The push that brings a contact closer than its least gap at the positions `get` reads
/// back to it; `None` where it is not closer.
fn push_of(held: &Held, get: impl Fn(usize) -> Vec3) -> Option<Vec3> {
    let gap = held.normal.dot(blend(held, get));
    (gap < held.least).then(|| held.normal * (held.least - gap))
}

/// The contact's blend Σ_k w_k y_k of what `get` reads.
fn blend(held: &Held, get: impl Fn(usize) -> Vec3) -> Vec3 {
    (0..4).map(|k| get(held.particles[k] as usize) * held.weights[k]).sum()
}

#[cfg(test)]
mod tests {
    use glam::Vec3;

    use super::HeldContacts;

    /// A particle over a triangle in the plane y = 0, at height `gap`, held (all four free, of
    /// equal mass): positions and the list.
    fn held_at(gap: f32, thickness: f32) -> (Vec<Vec3>, HeldContacts) {
        let x = vec![Vec3::new(0.25, gap, 0.25), Vec3::ZERO, Vec3::X, Vec3::Z];
        let mut held = HeldContacts::default();
        held.start(thickness, x.len());
        // The particle minus its closest point, (1/4, 0, 1/4) = ½ a + ¼ b + ¼ c.
        held.push([0, 1, 2, 3], [1.0, -0.5, -0.25, -0.25], Vec3::Y, gap, 0.0, &[1.0; 4]);
        (x, held)
    }

    fn project(x: &mut [Vec3], held: &mut HeldContacts) {
        let copy = x.to_vec();
        let mut out = copy.clone();
        held.project(|i| copy[i], |i, p| out[i] = p);
        x.copy_from_slice(&out);
    }

    fn gap(x: &[Vec3]) -> f32 {
        x[0].y - (0.5 * x[1].y + 0.25 * x[2].y + 0.25 * x[3].y)
    }

    /// A held contact that starts apart is kept from closing below the thickness, the push
    /// shared by inverse mass (the particle moves, the triangle moves the other way, the
    /// momentum along the normal unchanged); one that starts closer than the thickness is
    /// kept from closing further, not pushed out in a substep.
    #[test]
    fn a_held_contact_stops_closing_at_the_thickness_or_where_it_started() {
        let h = 0.004;
        let (mut x, mut held) = held_at(0.01, h);
        x[0].y = 0.001; // the particle moves down through the thickness
        let momentum: f32 = x.iter().map(|p| p.y).sum();
        project(&mut x, &mut held);
        assert!((gap(&x) - h).abs() < 1e-6, "gap {}", gap(&x));
        assert!(x[0].y > 0.001 && x[1].y < 0.0, "the push is shared");
        assert!((x.iter().map(|p| p.y).sum::<f32>() - momentum).abs() < 1e-6, "equal masses: the mean height stays");
        let (mut x, mut held) = held_at(0.001, h);
        x[0].y = 0.0005;
        project(&mut x, &mut held);
        assert!((gap(&x) - 0.001).abs() < 1e-6, "a contact starting at 1 mm is held at 1 mm, not pushed to h: {}", gap(&x));
        let before = x.clone();
        project(&mut x, &mut held);
        assert_eq!(x, before, "a contact at its least gap is left alone");
    }

    /// A particle resting on a collider's plane y = 0, held the thickness above it, pressed
    /// 0.1 mm into it over a substep while it slides: its slide is cut by μ times the push
    /// (μ = 0.5: 0.05 mm), or stopped where it was shorter (static), relative to the
    /// collider's own motion v h.
    #[test]
    fn xpbd_held_contacts_cut_the_slide_by_mu_times_the_push() {
        let (h, mu, dt) = (0.004, 0.5, 0.001);
        let slide_after = |slide: Vec3, collider: Vec3| {
            let start = Vec3::new(0.0, h, 0.0);
            let mut held = HeldContacts::default();
            held.start(h, 1);
            let other = super::Other { point: Vec3::ZERO, velocity: collider, friction: mu };
            held.push_against([0; 4], [1.0, 0.0, 0.0, 0.0], Vec3::Y, other, h, &[1.0]);
            let moved = start + slide - Vec3::Y * 1e-4;
            let mut out = moved;
            held.project_with_friction(|_| moved, |_| start, dt, |_, p| out = p);
            assert!((out.y - h).abs() < 1e-7, "pushed back to the thickness: {}", out.y);
            out - start
        };
        let kinetic = slide_after(Vec3::new(1e-3, 0.0, 0.0), Vec3::ZERO);
        assert!((kinetic.x - 0.95e-3).abs() < 1e-8, "kinetic: {}", kinetic.x);
        let stuck = slide_after(Vec3::new(0.0, 0.0, 3e-5), Vec3::ZERO);
        assert!(stuck.z.abs() < 1e-9, "static: {}", stuck.z);
        // On a collider moving at 1 m/s along x (1 mm a substep), sliding 1 mm with it is sticking.
        let carried = slide_after(Vec3::new(1e-3, 0.0, 0.0), Vec3::X);
        assert!((carried.x - 1e-3).abs() < 1e-8, "carried: {}", carried.x);
    }

    /// Two square sheets, one lying on the floor and one falling onto it at 0.5 m/s, particle
    /// right over particle, under XPBD: the first step's response finds their contacts, the
    /// next steps hold them inside their substeps (the integrator's parallel contact phase,
    /// which Miri runs), and the upper sheet comes to rest on the lower one, the thickness
    /// above it.
    #[test]
    fn xpbd_holds_the_contacts_of_a_sheet_fallen_on_another() {
        use crate::{GridSpec, IntegratorKind, MeshSpec, PinSpec, Plane, Simulation};
        let n = if cfg!(miri) { 3 } else { 10 };
        let sheet =
            GridSpec { size: glam::Vec2::ONE, columns: n, rows: n, mass: 0.1, center: Vec3::ZERO, plane: Plane::Xz }.build().unwrap();
        let (h, level) = (0.004, 0.004); // the default thickness over the ground at 0
        let lower: Vec<Vec3> = sheet.positions.iter().map(|p| *p + Vec3::Y * level).collect();
        // Smaller, and not vertex over vertex: every particle of it over the middle of a triangle.
        let upper: Vec<Vec3> = lower.iter().map(|p| *p + Vec3::new(0.0, 3.0 * h, 0.0)).collect();
        let count = lower.len() as u32;
        let mut triangles = sheet.model.triangles.clone();
        triangles.extend(sheet.model.triangles.iter().map(|t| t.map(|i| i + count)));
        let mesh = MeshSpec { positions: [lower, upper].concat(), triangles, uv: Vec::new(), mass: 0.2 }.build().unwrap();
        let mut sim = Simulation::new(mesh, &PinSpec::None, Vec3::ZERO, IntegratorKind::Xpbd).unwrap();
        let env = &mut sim.model.environment;
        (env.sphere.enabled, env.collision.self_collision, env.collision.thickness) = (false, true, h);
        assert_eq!(env.ground_level(), level);
        (sim.params.substeps, sim.params.adapt_substeps) = (2, false);
        for v in &mut sim.state.velocities[count as usize..] {
            *v = Vec3::new(0.0, -0.5, 0.0);
        }
        let mut contacts = 0;
        for _ in 0..if cfg!(miri) { 2 } else { 30 } {
            sim.step(1.0 / 60.0).unwrap();
            contacts += sim.self_contacts();
            let upper_low = sim.state.positions[count as usize..].iter().map(|p| p.y).fold(f32::MAX, f32::min);
            // The response's sweeps converge towards h from below: three quarters of it kept
            // through the impact (a particle right over a particle of the lower sheet sank to
            // a third of it while triangles met edge to edge without overlapping).
            assert!(upper_low >= level + 0.75 * h, "the upper sheet is {} mm over the lower one", (upper_low - level) * 1e3);
        }
        assert!(contacts > 0, "the sheets met");
        if !cfg!(miri) {
            let upper_high = sim.state.positions[count as usize..].iter().map(|p| p.y).fold(f32::MIN, f32::max);
            assert!(
                upper_high <= level + 1.1 * h,
                "the upper sheet rests on the lower one: up to {} mm over it",
                (upper_high - level) * 1e3
            );
        }
    }
}
