//! Self-collision: non-neighbouring parts of the cloth are kept at least the thickness h
//! apart, and a particle never passes through a triangle of the cloth.
//!
//! Run once per step, after the integrator, on the step's motion from x_n to x_{n+1} — the
//! order of Bridson, Fedkiw & Anderson, "Robust treatment of collisions, contact and friction
//! for cloth animation" (SIGGRAPH 2002): internal dynamics first, then contact on the
//! trajectories.
//!
//! - **Broad phase**: the triangles, each by the box swept by its corners over the step, go
//!   into a hashed uniform grid (Teschner et al. 2003, "Optimized spatial hashing for
//!   collision detection of deformable objects"; Müller's "Ten Minute Physics" 11) with cells
//!   the size of the longest rest edge, rebuilt every step by a counting sort: O(particles).
//!   Each particle looks up the cells its own swept box (grown by h) touches. On grid
//!   cloths, flat regions stay out of the broad phase altogether (`patches.rs`).
//! - **Narrow phase** (vertex–triangle; Bridson et al. §6): the particle's side of the
//!   triangle is the sign of its distance to the triangle's plane at the start of the step.
//!   At the end of the step it is in contact when it is on the wrong side of the plane over
//!   the triangle (it passed through) or within h of the triangle on its own side. Pairs
//!   closer than 1.5 h in the rest shape (the particle's own ring of neighbours in a fine
//!   cloth) are neighbours along the cloth, not contacts. Tunnelling is prevented by the side
//!   test, not by limiting the step: a particle that went through a triangle is caught while
//!   its end lies over the triangle, which holds when a step moves it less than a triangle's
//!   size along the cloth (the default steps move the presets' cloths a few mm).
//! - **Response**: each contact is the inequality constraint C = n · (x_p − Σ w_i x_i) − h ≥ 0
//!   (n the triangle's normal on the particle's side, w the barycentric weights of the
//!   closest point), projected with the inverse masses (Müller et al. 2007, "Position based
//!   dynamics"), the projections of a sweep averaged per particle (Jacobi with constraint
//!   averaging: sequential projection pushed particles squeezed between layers back and forth
//!   until the cloth tore), [`RESPONSE_ITERATIONS`] sweeps, up to [`MOST_DETECTION_ROUNDS`]
//!   rounds of detection and response ([`DETECTION_ROUNDS`] under XPBD); then inelastic
//!   contact on the velocities, each contact's approach removed and its relative tangential
//!   velocity reduced by up to μ times that change (Coulomb friction between layers),
//!   [`VELOCITY_ITERATIONS`] sweeps.
//!
//! - **Held contacts**: the contacts a step resolved are carried into the next step for a
//!   method of many substeps (XPBD, the explicit methods) to hold inside them
//!   ([`HeldContacts`], `held.rs`), so that its springs do not pull the layers back through
//!   each other between responses.
//!
//! Detection runs in parallel, one particle per task with its contacts in triangle order;
//! the response is serial over that list, so results are bit-identical for any thread count.

use glam::Vec3;
use rayon::prelude::*;

mod geometry;
mod grid;
mod held;
mod patches;

pub(crate) use geometry::closest_on_segments;
pub use geometry::closest_on_triangle;
use geometry::{OVERLAP, plane_weights};
use grid::{Grid, swept_box};
pub use held::HeldContacts;
pub(crate) use held::Other;
use patches::Patches;

use crate::ccd;
use crate::contact;
use crate::model::Model;

/// A box that meets nothing and lies in no cell of a grid.
const EMPTY_BOX: (Vec3, Vec3) = (Vec3::NAN, Vec3::NAN);

/// Gauss–Seidel sweeps over the contacts per step.
pub const RESPONSE_ITERATIONS: usize = 8;

/// Edges meeting at a smaller angle than this sine are left to the vertex–face contacts (the
/// normal of an edge–edge contact, e₁ × e₂, is ill-defined for nearly parallel edges).
const MIN_SINE: f32 = 0.1;

/// Sweeps of the velocity response over the step's contacts.
pub const VELOCITY_ITERATIONS: usize = 2;

/// Contacts are pushed to this many thicknesses apart, a little beyond the h at which they
/// are detected, so that a round of detection after the response finds only the contacts
/// still violated (or new), not every resolved one again.
const SEPARATION: f32 = 1.02;

/// Most rounds of detection and response per step for XPBD, which holds the last step's
/// contacts inside its substeps ([`HeldContacts`]); more moved the layers resting on the floor
/// in the `twist` preset (a particle lying on it at 0.024 m/s).
pub const DETECTION_ROUNDS: usize = 3;

/// Most rounds per step for the other methods, whose steps the response alone keeps apart: a
/// crumpling cloth (the heap made of silk) found new contacts after three rounds in its
/// hardest steps and crossed there.
pub const MOST_DETECTION_ROUNDS: usize = 8;

/// A round whose contacts are all at most this fraction of the thickness h deep (and none
/// passed through) is the step's last: at rest in a heap, the rounds after the second found
/// only contacts 0.91–0.99 h apart, the response's averaging closing the last few per cent of
/// h a round at a time, and a step took all [`MOST_DETECTION_ROUNDS`].
const SETTLED_DEPTH: f32 = 0.1;

/// Pairs closer than this many thicknesses in the rest shape are neighbours, not contacts.
const NEIGHBOUR_FACTOR: f32 = 1.5;

/// A particle against a triangle, or an edge against an edge, on the side `side` of it.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Contact {
    /// Particle `particle` over triangle `triangle`: `side` = ±1, the sign its height over
    /// the triangle's plane (normal (b − a) × (c − a), at the end of the step) must have.
    VertexFace { particle: u32, triangle: u32, side: f32 },
    /// Edge `first` across edge `second` (indices into the edge list): `side` = ±1, the sign
    /// (e₁ × e₂) · (p₁ − p₂) must have (p₁, p₂ the edges' closest points, at the end of the
    /// step).
    EdgeEdge { first: u32, second: u32, side: f32 },
}

impl Contact {
    /// The pair in contact, the order of a detection's list: vertex–face contacts by particle
    /// then triangle, then edge–edge contacts by their edges.
    fn pair(&self) -> (u8, u32, u32) {
        match *self {
            Contact::VertexFace { particle, triangle, .. } => (0, particle, triangle),
            Contact::EdgeEdge { first, second, .. } => (1, first, second),
        }
    }
}

/// A contact's constraint at the current positions: n · Σ w_k x_{i_k} ≥ h.
struct Stencil {
    particles: [usize; 4],
    weights: [f32; 4],
    normal: Vec3,
}

impl Stencil {
    /// Σ w_k x_{i_k}.
    fn blend(&self, x: &[Vec3]) -> Vec3 {
        (0..4).map(|k| x[self.particles[k]] * self.weights[k]).sum()
    }

    /// Σ w_k² / m_k.
    fn inverse_mass(&self, model: &Model) -> f32 {
        (0..4).map(|k| self.weights[k] * self.weights[k] * model.inv_mass[self.particles[k]]).sum()
    }

    /// x_{i_k} += w_k / m_k · step / Σ w² / m.
    fn apply(&self, model: &Model, x: &mut [Vec3], step: Vec3) {
        let denominator = self.inverse_mass(model);
        if denominator <= 0.0 {
            return;
        }
        for k in 0..4 {
            let i = self.particles[k];
            x[i] += step * (self.weights[k] * model.inv_mass[i] / denominator);
        }
    }
}

/// Scratch space of the self-collision stage (kept between steps to avoid allocation).
#[derive(Debug, Default)]
pub struct SelfCollision {
    triangles: Grid,
    edges: Grid,
    /// Flat regions that skip the broad phase (grid cloths).
    patches: Patches,
    /// The cloth's edges (from its triangles), each once.
    edge_list: Vec<[u32; 2]>,
    contacts: Vec<Contact>,
    /// Positions as the integrator left them.
    before: Vec<Vec3>,
    /// Every contact the step's rounds resolved.
    resolved: Vec<Contact>,
    /// Each particle's summed correction and contact count in a sweep.
    shift: Vec<(Vec3, u32)>,
    /// Where the last sweep that moved a particle left it inside a solid (NaN: outside).
    pressed: Vec<Vec3>,
    /// The particles' swept boxes (for detection after a response).
    particles: Grid,
    /// Positions at the last detection, and which flat regions skipped the broad phase then.
    detected_at: Vec<Vec3>,
    isolated_at: Vec<bool>,
    /// Detect every pair in every round (for comparing the two detections).
    full_detection: bool,
    /// Cell size of the grids, from the rest shape (0 = not yet known).
    cell: f32,
    /// Triangles the edge list was made for.
    built_for: usize,
    /// Contacts found by the last step, summed over its detection rounds.
    pub last_contacts: usize,
    /// Contacts of the last step's last round still passed through after its response.
    passed_through: usize,
}

impl SelfCollision {
    /// Keeps the cloth from passing through itself over the step from `start` to `x`
    /// (see the module documentation) in at most `rounds` rounds of detection and response,
    /// changing `x` and `v`.
    pub fn resolve(&mut self, model: &Model, start: &[Vec3], x: &mut [Vec3], v: &mut [Vec3], dt: f32, rounds: usize) {
        let collision = model.environment.collision;
        let h = collision.thickness;
        self.last_contacts = 0;
        self.passed_through = 0;
        self.resolved.clear();
        if !collision.self_collision || model.triangles.is_empty() || h <= 0.0 || dt.is_nan() || dt <= 0.0 {
            return;
        }
        self.prepare(model, h);
        self.before.clear();
        self.before.extend_from_slice(x);
        self.pressed.clear();
        self.pressed.resize(x.len(), Vec3::NAN);
        let resting = crate::integrators::impacts(model, dt, dt);
        // Detection again after each response, which may have made new contacts.
        for round in 0..rounds {
            self.detect(model, start, x, h, round > 0);
            if self.contacts.is_empty() {
                break;
            }
            // Contacts all nearly apart and none through: this round's response is the last.
            let settled = self.contacts.iter().all(|c| self.nearly_apart(model, x, *c, h));
            for _ in 0..RESPONSE_ITERATIONS {
                self.shift.clear();
                self.shift.resize(x.len(), (Vec3::ZERO, 0));
                for c in &self.contacts {
                    if let Some(stencil) = stencil(model, &self.edge_list, x, *c) {
                        separate(model, x, &stencil, SEPARATION * h, &mut self.shift);
                    }
                }
                // Each sweep leaves its particles outside the solids: a particle pushed into
                // the ground here and out again after the rounds would pass, unseen, through
                // the layer lying on it. Where it was pushed in is kept for its velocity.
                let env = &model.environment;
                for (i, (shift, count)) in self.shift.iter().enumerate() {
                    if *count > 0 {
                        x[i] += *shift / *count as f32;
                        self.pressed[i] = Vec3::NAN;
                        if contact::may_touch(env, x[i]) {
                            let (inside, mut unused) = (x[i], Vec3::ZERO); // positions only
                            contact::resolve_particle(env, &mut x[i], &mut unused, resting);
                            if x[i] != inside {
                                self.pressed[i] = inside;
                            }
                        }
                    }
                }
            }
            self.resolved.extend_from_slice(&self.contacts);
            if round + 1 == rounds {
                self.passed_through = self.contacts.iter().filter(|c| self.still_through(model, x, **c)).count();
            }
            if settled {
                break;
            }
        }
        self.last_contacts = self.resolved.len();
        // Velocities: inelastic contact with Coulomb friction, relative to the other layer.
        for _ in 0..VELOCITY_ITERATIONS {
            for c in &self.resolved {
                if let Some(stencil) = stencil(model, &self.edge_list, x, *c) {
                    stop(model, v, &stencil, collision.self_friction);
                }
            }
        }
        // A particle pushed off a layer may be pushed into a collider: contacts with the
        // solids again, for the particles moved. Those the last sweep that moved them pushed
        // into a solid are outside already; their contact is answered from where they were
        // pushed in (the same position again, and the velocity of a contact of that depth:
        // pressed in by the layers above, not arriving, they do not bounce).
        for i in 0..x.len() {
            let pressed = self.pressed[i].is_finite();
            if pressed {
                x[i] = self.pressed[i];
            }
            if (pressed || x[i] != self.before[i]) && !model.fixed[i] && contact::may_touch(&model.environment, x[i]) {
                contact::resolve_particle(&model.environment, &mut x[i], &mut v[i], resting);
            }
        }
    }

    /// The contacts the last step resolved, as constraints at the positions `x` (the start of
    /// the next step) for a method to hold inside its substeps ([`HeldContacts`]): each pair
    /// once, those whose two sides are within 2 h of each other (a pair farther apart, or a
    /// list left from another state, holds nothing).
    pub fn hold(&self, model: &Model, x: &[Vec3], held: &mut HeldContacts) {
        let collision = model.environment.collision;
        let h = collision.thickness;
        held.start(h, x.len());
        if !collision.self_collision || h <= 0.0 || self.built_for != model.triangles.len() {
            return;
        }
        let mut pairs: Vec<Contact> = self.resolved.clone();
        pairs.sort_by_key(Contact::pair);
        pairs.dedup_by_key(|c| c.pair());
        for c in pairs {
            let in_range = match c {
                Contact::VertexFace { particle, triangle, .. } => {
                    (particle as usize) < x.len() && (triangle as usize) < model.triangles.len()
                }
                Contact::EdgeEdge { first, second, .. } => (first.max(second) as usize) < self.edge_list.len(),
            };
            let Some(stencil) = in_range.then(|| stencil(model, &self.edge_list, x, c)).flatten() else { continue };
            let apart = stencil.blend(x);
            if apart.length() <= 2.0 * h {
                held.push(
                    stencil.particles,
                    stencil.weights,
                    stencil.normal,
                    stencil.normal.dot(apart),
                    collision.self_friction,
                    &model.inv_mass,
                );
            }
        }
    }

    /// Contacts the last step left passed through: found in its last round of detection
    /// and still on the wrong side of their constraint's plane,
    /// n · Σ w x < 0, after that round's response. A pair left so stays tangled (each later
    /// step takes the sides it starts on), so the step is worth taking again in shorter
    /// pieces ([`crate::contact_step`]).
    pub fn passed_through(&self) -> usize {
        self.passed_through
    }

    /// The most the last step's stage stretched any structural spring beyond where the
    /// integrator left it, max (|x_a − x_b| − |x̃_a − x̃_b|) / L₀ over the structural springs
    /// (x̃ the integrator's positions; 0 when the step made no contact). The response moves
    /// particles by up to about h without a thought for the springs, which at a fine
    /// resolution (h / L₀ = 0.5 at N = 128 with the default thickness) can stretch a spring
    /// by half its length in one step.
    pub fn strain_added(&self, model: &Model, x: &[Vec3]) -> f32 {
        if self.last_contacts == 0 || self.before.len() != x.len() {
            return 0.0;
        }
        let length = |p: &[Vec3], s: &crate::spring::Spring| p[s.a as usize].distance(p[s.b as usize]);
        model
            .springs
            .iter()
            .filter(|s| s.kind == crate::spring::SpringKind::Structural && s.rest > 0.0)
            .map(|s| (length(x, s) - length(&self.before, s)) / s.rest)
            .fold(0.0, f32::max)
    }

    /// Whether `contact` is on the wrong side of its plane at `x`.
    fn still_through(&self, model: &Model, x: &[Vec3], contact: Contact) -> bool {
        stencil(model, &self.edge_list, x, contact).is_some_and(|s| s.normal.dot(s.blend(x)) < 0.0)
    }

    /// Whether `contact` is on its own side of its plane at `x` and at least
    /// (1 − [`SETTLED_DEPTH`]) h apart: its response (to [`SEPARATION`] h) moves its particles
    /// by at most 0.12 h, which cannot carry one through a layer at least 0.9 h away (every
    /// pair nearer than h was found by this round's detection), so no detection need follow.
    fn nearly_apart(&self, model: &Model, x: &[Vec3], contact: Contact, h: f32) -> bool {
        stencil(model, &self.edge_list, x, contact).is_none_or(|s| s.normal.dot(s.blend(x)) >= (1.0 - SETTLED_DEPTH) * h)
    }

    /// Forgets the contacts of the last step (the state was replaced).
    pub fn forget(&mut self) {
        self.resolved.clear();
    }

    /// The cell size, edge list and patches of `model` (made again when its triangles change).
    fn prepare(&mut self, model: &Model, h: f32) {
        if self.cell <= 0.0 || self.built_for != model.triangles.len() {
            self.cell = longest_rest_edge(model).max(2.0 * h);
            self.edge_list = edges_of(&model.triangles);
            self.built_for = model.triangles.len();
            self.patches = match model.topology {
                crate::model::Topology::Grid { columns, rows } => Patches::for_grid(columns, rows),
                _ => Patches::default(),
            };
        }
    }

    /// Every contact: vertex–face in particle order, then edge–edge in edge order, each
    /// primitive's in index order. `again`: after a response in the same step, when only the
    /// pairs that changed need testing ([`Self::detect_changed`]).
    fn detect(&mut self, model: &Model, start: &[Vec3], x: &[Vec3], h: f32, again: bool) {
        let cell = self.cell;
        // After a response, the last detection's positions say which triangles moved.
        let before = (again && self.detected_at.len() == x.len()).then_some(&self.detected_at[..]);
        self.patches.update(&model.triangles, start, x, before, h, cell);
        // Primitives of isolated flat regions are left out of the grids (an empty box is
        // in no cell).
        let patches = &self.patches;
        let boxed = |corners: &[u32]| if patches.skips(corners) { EMPTY_BOX } else { swept_box(corners, start, x) };
        self.triangles.build(cell, model.triangles.iter().map(|t| boxed(t)));
        self.edges.build(cell, self.edge_list.iter().map(|e| boxed(e)));
        if again && self.detected_at.len() == x.len() && !self.full_detection {
            self.particles.build(cell, (0..x.len() as u32).map(|p| boxed(&[p])));
            self.detect_changed(model, start, x, h);
        } else {
            self.detect_all(model, start, x, h);
        }
        self.detected_at.clear();
        self.detected_at.extend_from_slice(x);
        self.isolated_at.clone_from(&self.patches.isolated);
    }

    /// [`Self::detect`] of every pair, in parallel. Primitives query the grids in groups of
    /// [`QUERY_GROUP`] consecutive indices (neighbours on a grid cloth, and on most meshes)
    /// with [`Grid::query_group`]: the same candidates, in the same order, as a query of each
    /// member's box, for a fraction of the cells and buckets visited.
    fn detect_all(&mut self, model: &Model, start: &[Vec3], x: &[Vec3], h: f32) {
        let (triangles, edges, edge_list, patches) = (&self.triangles, &self.edges, &self.edge_list, &self.patches);
        let vertex_face = particles_against_triangles(triangles, model, start, x, h, |p| !patches.skips(&[p as u32]));
        let edge_edge = in_groups_in_parallel(edge_list.len(), |g, scratch, contacts| {
            let unskipped = |e: usize| !patches.skips(&edge_list[e]);
            let (members, indices, len) = group_members(g, edge_list.len(), unskipped, start, x, h, |e| edge_list[e], |e| e as u32);
            edges.query_group(&members[..len], scratch, |k, candidates| {
                let e = indices[k];
                for &f in candidates {
                    if let Some(side) = edge_edge(model, start, x, edge_list[e], edge_list[f as usize], h) {
                        contacts.push(Contact::EdgeEdge { first: e as u32, second: f, side });
                    }
                }
            });
        });
        // The groups' contacts come back in index order: the list is the same for any thread count.
        self.contacts.clear();
        self.contacts.extend(vertex_face.into_iter().chain(edge_edge));
    }
}

impl SelfCollision {
    /// [`Self::detect`] after a response: the tests are functions of the positions alone, so a
    /// pair neither of whose primitives moved since the last detection (nor changed whether
    /// its flat region skips the broad phase) keeps what that detection found, and only the
    /// others are tested — primitives that moved against all, through the grids, and
    /// particles that did not against triangles that did, through a grid of particles. Each
    /// pair is tested in the order and with the box test a full detection uses, and the list
    /// is sorted as it would be, so the contacts are the same, in the same order, whatever
    /// the threads (the three kinds of tests run in parallel). (A round
    /// after a response moves a few hundred of a heap's thousands of particles: a full detection
    /// repeated most of its work.)
    fn detect_changed(&mut self, model: &Model, start: &[Vec3], x: &[Vec3], h: f32) {
        let (patches, detected_at, isolated_at) = (&self.patches, &self.detected_at, &self.isolated_at);
        let regions_comparable = !patches.isolated.is_empty() && patches.isolated.len() == isolated_at.len();
        let changed = |corners: &[u32]| {
            corners.iter().any(|&i| x[i as usize] != detected_at[i as usize])
                || (regions_comparable && {
                    let patch = patches.of(corners);
                    patches.isolated[patch] != isolated_at[patch]
                })
        };
        // A query box grown a little beyond h finds every partner whose own query (the one a
        // full detection makes, repeated exactly below) would find it, whatever the rounding.
        let reach = h * 1.001 + 1e-6;
        let meets = |query: (Vec3, Vec3), other: (Vec3, Vec3)| other.0.cmple(query.1 + h).all() && (query.0 - h).cmple(other.1).all();
        let (tris, edge_list) = (&model.triangles, &self.edge_list);
        let mut contacts: Vec<Contact> = self
            .contacts
            .iter()
            .filter(|c| match **c {
                Contact::VertexFace { particle, triangle, .. } => !changed(&[particle]) && !changed(&tris[triangle as usize]),
                Contact::EdgeEdge { first, second, .. } => !changed(&edge_list[first as usize]) && !changed(&edge_list[second as usize]),
            })
            .copied()
            .collect();
        let (triangles, particles, edges) = (&self.triangles, &self.particles, &self.edges);
        // Particles that moved, against every triangle.
        let moved = |p: usize| !patches.skips(&[p as u32]) && changed(&[p as u32]);
        let moved_particles = particles_against_triangles(triangles, model, start, x, h, moved);
        // Triangles that moved, against the particles that did not.
        let moved_triangles = in_groups_in_parallel(tris.len(), |g, scratch, out| {
            let moved = |t: usize| !patches.skips(&tris[t]) && changed(&tris[t]);
            let (members, indices, len) = group_members(g, tris.len(), moved, start, x, reach, |t| tris[t], |_| u32::MAX);
            particles.query_group(&members[..len], scratch, |k, found| {
                let t = indices[k];
                let swept = swept_box(&tris[t], start, x);
                for &p in found {
                    if !changed(&[p])
                        && meets(swept_box(&[p], start, x), swept)
                        && let Some(side) = vertex_face(model, start, x, p as usize, t, h)
                    {
                        out.push(Contact::VertexFace { particle: p, triangle: t as u32, side });
                    }
                }
            });
        });
        // Edges that moved, against every edge.
        let moved_edges = in_groups_in_parallel(edge_list.len(), |g, scratch, out| {
            let moved = |e: usize| !patches.skips(&edge_list[e]) && changed(&edge_list[e]);
            let (members, indices, len) = group_members(g, edge_list.len(), moved, start, x, reach, |e| edge_list[e], |_| u32::MAX);
            edges.query_group(&members[..len], scratch, |k, found| {
                let e = indices[k];
                for &f in found {
                    let f = f as usize;
                    // A pair of two changed edges is tested from the lower one.
                    if f == e || (f < e && changed(&edge_list[f])) {
                        continue;
                    }
                    let (first, second) = (e.min(f), e.max(f));
                    let boxes = (swept_box(&edge_list[first], start, x), swept_box(&edge_list[second], start, x));
                    if meets(boxes.0, boxes.1)
                        && let Some(side) = edge_edge(model, start, x, edge_list[first], edge_list[second], h)
                    {
                        out.push(Contact::EdgeEdge { first: first as u32, second: second as u32, side });
                    }
                }
            });
        });
        contacts.extend(moved_particles.into_iter().chain(moved_triangles).chain(moved_edges));
        // Each pair is found once (above), so sorting by pair gives one order for any thread count.
        contacts.sort_by_key(Contact::pair);
        self.contacts = contacts;
    }
}

/// The vertex–face contacts of the particles that `take_part`, each against the triangles of
/// the grid `triangles` its swept box grown by h meets, in particle order (queried in groups).
fn particles_against_triangles(
    triangles: &Grid,
    model: &Model,
    start: &[Vec3],
    x: &[Vec3],
    h: f32,
    take_part: impl Fn(usize) -> bool + Sync,
) -> Vec<Contact> {
    in_groups_in_parallel(x.len(), |g, scratch, contacts| {
        let (members, indices, len) = group_members(g, x.len(), &take_part, start, x, h, |p| [p as u32], |_| u32::MAX);
        triangles.query_group(&members[..len], scratch, |k, candidates| {
            let p = indices[k];
            for &t in candidates {
                if let Some(side) = vertex_face(model, start, x, p, t as usize, h) {
                    contacts.push(Contact::VertexFace { particle: p as u32, triangle: t, side });
                }
            }
        });
    })
}

/// The contacts `test(g, scratch, out)` pushes for each group `g` of [`QUERY_GROUP`]
/// consecutive primitives of `count`, tested in parallel (each task with its own query
/// scratch) and joined in the groups' order.
fn in_groups_in_parallel(count: usize, test: impl Fn(usize, &mut grid::GroupScratch, &mut Vec<Contact>) + Sync) -> Vec<Contact> {
    (0..count.div_ceil(QUERY_GROUP))
        .into_par_iter()
        .with_min_len(256 / QUERY_GROUP)
        .fold(Found::default, |mut found, g| {
            test(g, &mut found.scratch, &mut found.contacts);
            found
        })
        .map(|found| found.contacts)
        .reduce(Vec::new, |mut a, b| {
            a.extend(b);
            a
        })
}

/// Consecutive primitives that query the grids together.
const QUERY_GROUP: usize = 4;

/// The members of group `g` of `count` primitives (made of `corners(i)`) that `takes_part`
/// in the broad phase — (the index their partners must exceed, their box swept over the step
/// grown by `grow`) — their indices, and how many there are.
#[allow(clippy::too_many_arguments)]
fn group_members<C: AsRef<[u32]>>(
    g: usize,
    count: usize,
    takes_part: impl Fn(usize) -> bool,
    start: &[Vec3],
    x: &[Vec3],
    grow: f32,
    corners: impl Fn(usize) -> C,
    after: impl Fn(usize) -> u32,
) -> ([(u32, Vec3, Vec3); QUERY_GROUP], [usize; QUERY_GROUP], usize) {
    let mut members = [(0, Vec3::ZERO, Vec3::ZERO); QUERY_GROUP];
    let (mut len, mut indices) = (0, [0; QUERY_GROUP]);
    for i in (g * QUERY_GROUP..((g + 1) * QUERY_GROUP).min(count)).filter(|&i| takes_part(i)) {
        let (lo, hi) = swept_box(corners(i).as_ref(), start, x);
        (members[len], indices[len]) = ((after(i), lo - grow, hi + grow), i);
        len += 1;
    }
    (members, indices, len)
}

/// One parallel task's contacts and its queries' scratch.
#[derive(Debug, Default)]
struct Found {
    contacts: Vec<Contact>,
    scratch: grid::GroupScratch,
}

/// Whether particle `p` is in contact with triangle `t` at the end of the step, and on which
/// side of it (+1 in front, −1 behind) it belongs: the side it started on, when it passed
/// through the triangle during the step (found by continuous detection: at a time the four
/// points are coplanar, the particle over the triangle) or is within h of its interior at the
/// end.
fn vertex_face(model: &Model, start: &[Vec3], x: &[Vec3], p: usize, t: usize, h: f32) -> Option<f32> {
    let tri = model.triangles[t];
    if tri.contains(&(p as u32)) {
        return None;
    }
    let points = |pos: &[Vec3]| [pos[tri[0] as usize], pos[tri[1] as usize], pos[tri[2] as usize], pos[p]];
    let (s, e) = (points(start), points(x));
    // Far from the triangle at the end of the step, the particle was never on it during the
    // step: the offset from a point of the triangle (a fixed blend Σ w_k c_k of its corners)
    // to the particle moves linearly, by Σ w_k (Δp − Δc_k), so their distance changes by at
    // most the largest motion of the particle relative to a corner. So the continuous test is
    // left out, with the same answer, where the distance is above both that motion and h (no
    // pass, and not near) — for a piece of cloth falling or swinging as a whole, nearly every
    // pair its swept boxes bring together.
    let motion = (0..3).map(|k| (e[3] - s[3]).distance(e[k] - s[k])).fold(0.0, f32::max);
    if e[3].distance(closest_on_triangle(e[3], e[0], e[1], e[2]).0) > (motion + rounding_slack(&e)).max(h) {
        return None;
    }
    let normal = (e[1] - e[0]).cross(e[2] - e[0]).normalize_or_zero();
    if normal == Vec3::ZERO {
        return None;
    }
    // Every time the four points are coplanar with the particle over the triangle, it passed
    // through; other coplanar times are the triangle turning over (its normal through zero)
    // or the particle passing its plane beside it. An odd number of passes leaves the particle
    // on the wrong side of where it is now.
    let over = |q: [Vec3; 4]| plane_weights(q[3], q[0], q[1], q[2]).min_element() >= -OVERLAP;
    let (times, count) = ccd::coplanar_times(s, e);
    let passes = times[..count].iter().filter(|&&tau| over(ccd::at_time(s, e, tau))).count();
    let height = normal.dot(e[3] - e[0]);
    let now = if height >= 0.0 { 1.0 } else { -1.0 };
    let side = if passes % 2 == 1 { -now } else { now };
    let near = passes % 2 == 0 && height.abs() < h && over(e);
    if passes % 2 == 0 && !near {
        return None;
    }
    let [ra, rb, rc, rp] = points(&model.rest);
    let (rest_closest, _) = closest_on_triangle(rp, ra, rb, rc);
    (rp.distance(rest_closest) >= NEIGHBOUR_FACTOR * h).then_some(side)
}

/// Whether edges `e` and `f` are in contact at the end of the step, and the side (see
/// [`Contact::EdgeEdge`]): they passed through each other during the step (continuous
/// detection: at a time the four ends are coplanar, the edges' closest points interior and
/// within h), or their closest points are interior and within h at the end.
fn edge_edge(model: &Model, start: &[Vec3], x: &[Vec3], e: [u32; 2], f: [u32; 2], h: f32) -> Option<f32> {
    if e.iter().any(|i| f.contains(i)) {
        return None;
    }
    let points = |pos: &[Vec3]| [e[0], e[1], f[0], f[1]].map(|i| pos[i as usize]);
    let (s0, s1) = (points(start), points(x));
    // As for a vertex and a face: the edges' distance changes over the step by at most the
    // largest motion of an end of one relative to an end of the other; farther apart at the
    // end than that plus h, they met at no time of the step and are not within h now.
    let moved = |k: usize| s1[k] - s0[k];
    let motion = [(0, 2), (0, 3), (1, 2), (1, 3)].map(|(i, j)| moved(i).distance(moved(j))).into_iter().fold(0.0, f32::max);
    let (u, w) = closest_on_segments(s1[0], s1[1], s1[2], s1[3]);
    if s1[0].lerp(s1[1], u).distance(s1[2].lerp(s1[3], w)) >= h + motion + rounding_slack(&s1) {
        return None;
    }
    let cross = (s1[1] - s1[0]).cross(s1[3] - s1[2]);
    if cross.length_squared() <= MIN_SINE * MIN_SINE * (s1[1] - s1[0]).length_squared() * (s1[3] - s1[2]).length_squared() {
        return None; // nearly parallel edges: their vertex–face contacts hold them
    }
    let meet = |q: [Vec3; 4]| {
        let (u, w) = closest_on_segments(q[0], q[1], q[2], q[3]);
        0.0 < u && u < 1.0 && 0.0 < w && w < 1.0 && q[0].lerp(q[1], u).distance(q[2].lerp(q[3], w)) < h
    };
    // As for a vertex and a face: each coplanar time with the edges meeting is a pass
    // through; an odd number leaves them on the wrong sides.
    let (times, count) = ccd::coplanar_times(s0, s1);
    let passes = times[..count].iter().filter(|&&tau| meet(ccd::at_time(s0, s1, tau))).count();
    let now = if cross.dot(s1[0] - s1[2]) >= 0.0 { 1.0 } else { -1.0 };
    let side = if passes % 2 == 1 { -now } else { now };
    if passes % 2 == 0 && !meet(s1) {
        return None;
    }
    let [rp, rq, rr, rs] = points(&model.rest);
    let (ru, rw) = closest_on_segments(rp, rq, rr, rs);
    (rp.lerp(rq, ru).distance(rr.lerp(rs, rw)) >= NEIGHBOUR_FACTOR * h).then_some(side)
}

/// What the rounding of the continuous tests may put a meeting off by, for the four points
/// `q`: the f32 interpolation of positions and the closest-point arithmetic, a few ulp of the
/// coordinates (allowed: 16 ulp of the largest, and 1 µm).
fn rounding_slack(q: &[Vec3; 4]) -> f32 {
    let largest = q.iter().map(|p| p.abs().max_element()).fold(0.0, f32::max);
    16.0 * f32::EPSILON * largest + 1e-6
}

/// A contact's constraint at positions `x`; `None` where its geometry is degenerate.
fn stencil(model: &Model, edges: &[[u32; 2]], x: &[Vec3], contact: Contact) -> Option<Stencil> {
    match contact {
        Contact::VertexFace { particle, triangle, side } => {
            let tri = model.triangles[triangle as usize];
            let [a, b, c] = tri.map(|i| x[i as usize]);
            let normal = (b - a).cross(c - a).normalize_or_zero() * side;
            let (_, w) = closest_on_triangle(x[particle as usize], a, b, c);
            let particles = [particle as usize, tri[0] as usize, tri[1] as usize, tri[2] as usize];
            (normal != Vec3::ZERO).then_some(Stencil { particles, weights: [1.0, -w.x, -w.y, -w.z], normal })
        }
        Contact::EdgeEdge { first, second, side } => {
            let ([i, j], [k, l]) = (edges[first as usize], edges[second as usize]);
            let (p, q, r, s) = (x[i as usize], x[j as usize], x[k as usize], x[l as usize]);
            let (u, w) = closest_on_segments(p, q, r, s);
            let normal = (q - p).cross(s - r).normalize_or_zero() * side;
            let particles = [i as usize, j as usize, k as usize, l as usize];
            (normal != Vec3::ZERO).then_some(Stencil { particles, weights: [1.0 - u, u, w - 1.0, -w], normal })
        }
    }
}

/// One contact's projection of n · Σ w x ≥ h, added to each particle's pending shift and
/// count: the shifts of a sweep are averaged per particle before they are applied (Jacobi
/// with constraint averaging, Macklin et al. 2014 §4.2), which stays bounded where layers
/// press a particle from both sides, where sequential projection would push it back and
/// forth.
fn separate(model: &Model, x: &[Vec3], stencil: &Stencil, h: f32, shift: &mut [(Vec3, u32)]) {
    let gap = stencil.normal.dot(stencil.blend(x));
    if gap >= h {
        return;
    }
    let denominator = stencil.inverse_mass(model);
    if denominator <= 0.0 {
        return;
    }
    let step = stencil.normal * (h - gap);
    for k in 0..4 {
        let i = stencil.particles[k];
        let inv = model.inv_mass[i];
        if inv > 0.0 {
            shift[i].0 += step * (stencil.weights[k] * inv / denominator);
            shift[i].1 += 1;
        }
    }
}

/// Inelastic contact on velocities: the contact's relative normal velocity n · Σ w v, if
/// approaching, is removed, and its relative tangential velocity reduced by up to μ times
/// that change (Coulomb), each as an impulse shared by inverse mass.
fn stop(model: &Model, v: &mut [Vec3], stencil: &Stencil, mu: f32) {
    if let Some(change) = inelastic_change(stencil.blend(v), stencil.normal, mu) {
        stencil.apply(model, v, change);
    }
}

/// The change of a contact point's velocity `relative` (to the other side) that removes its
/// approach along `normal` and reduces its tangential velocity by up to `mu` times that
/// (Coulomb); `None` when it is not approaching.
pub(crate) fn inelastic_change(relative: Vec3, normal: Vec3, mu: f32) -> Option<Vec3> {
    let approach = normal.dot(relative);
    if approach >= 0.0 {
        return None;
    }
    let tangential = relative - normal * approach;
    let speed = tangential.length();
    let slip = if speed > 0.0 { tangential * ((mu * -approach).min(speed) / speed) } else { Vec3::ZERO };
    Some(-normal * approach - slip)
}

/// Each edge of the triangles once, in order of first appearance.
pub(crate) fn edges_of(triangles: &[[u32; 3]]) -> Vec<[u32; 2]> {
    let mut seen = std::collections::HashSet::with_capacity(triangles.len() * 3 / 2);
    let mut edges = Vec::with_capacity(triangles.len() * 3 / 2);
    for t in triangles {
        for k in 0..3 {
            let (a, b) = (t[k].min(t[(k + 1) % 3]), t[k].max(t[(k + 1) % 3]));
            if a != b && seen.insert((a, b)) {
                edges.push([a, b]);
            }
        }
    }
    edges
}

/// The longest edge of any triangle in the rest shape.
fn longest_rest_edge(model: &Model) -> f32 {
    let r = &model.rest;
    model
        .triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| r[i as usize]);
            a.distance(b).max(b.distance(c)).max(c.distance(a))
        })
        .fold(0.0, f32::max)
}

#[cfg(test)]
mod tests {
    use glam::{Vec2, Vec3};

    use super::*;
    use crate::{GridSpec, IntegratorKind, PinSpec, Plane, Simulation};

    /// A sheet dropped on its edge onto the ground, folding into a heap (backward Euler).
    fn heap() -> Simulation {
        let n = if cfg!(miri) { 6 } else { 24 };
        let blueprint = GridSpec { size: Vec2::ONE, columns: n, rows: n, mass: 0.2, center: Vec3::new(0.0, 0.4, 0.0), plane: Plane::Xy }
            .build()
            .unwrap();
        let mut sim = Simulation::new(blueprint, &PinSpec::None, Vec3::new(0.0, 0.0, 0.6), IntegratorKind::BackwardEuler).unwrap();
        sim.model.environment.ground.enabled = true;
        sim.model.environment.sphere.enabled = false;
        sim
    }

    /// A particle that passes right through a still triangle within one step, ending farther
    /// from it than h, is caught by the continuous test (which a bound on how much their
    /// distance can change below their relative motion would skip), and a particle falling with
    /// the triangle in front of it makes no contact, however far both moved.
    #[test]
    fn a_particle_through_a_triangle_in_one_step_is_caught_and_one_moving_with_it_is_not() {
        let blueprint = GridSpec { size: Vec2::ONE, columns: 3, rows: 3, mass: 0.2, center: Vec3::ZERO, plane: Plane::Xy }.build().unwrap();
        let model = blueprint.model;
        let h = 0.004;
        let (p, t) = (8, 0);
        let corners = model.triangles[t].map(|i| blueprint.positions[i as usize]);
        let normal = (corners[1] - corners[0]).cross(corners[2] - corners[0]).normalize();
        let centre = (corners[0] + corners[1] + corners[2]) / 3.0;
        let (mut start, mut end) = (blueprint.positions.clone(), blueprint.positions.clone());
        start[p] = centre + 0.05 * normal;
        end[p] = centre - 0.03 * normal;
        assert_eq!(vertex_face(&model, &start, &end, p, t, h), Some(1.0), "a particle through the triangle");
        // Everything falls 8 cm together; the particle stays 5 cm in front of the triangle.
        let fallen: Vec<Vec3> = start.iter().map(|q| *q - Vec3::new(0.0, 0.08, 0.0)).collect();
        assert_eq!(vertex_face(&model, &start, &fallen, p, t, h), None, "a particle falling with the triangle");
    }

    /// Leaving the flat regions out of the broad phase changes no contact: a cloth dropped in
    /// a heap, every step's detection on the integrator's step with the patches and without
    /// them (every primitive in the broad phase) finds the same contacts, in the same order.
    #[test]
    fn culling_flat_regions_changes_no_contact() {
        let mut sim = heap();
        let h = sim.model.environment.collision.thickness;
        let (mut culled, mut plain, mut stage) = (SelfCollision::default(), SelfCollision::default(), SelfCollision::default());
        let (mut isolated_steps, mut contact_steps) = (0, 0);
        for _ in 0..if cfg!(miri) { 3 } else { 200 } {
            let start = sim.state.positions.clone();
            sim.model.environment.collision.self_collision = false;
            sim.step(1.0 / 240.0).unwrap();
            sim.model.environment.collision.self_collision = true;
            let end = &sim.state.positions;
            culled.prepare(&sim.model, h);
            plain.prepare(&sim.model, h);
            plain.patches = Patches::default();
            culled.detect(&sim.model, &start, end, h, false);
            plain.detect(&sim.model, &start, end, h, false);
            assert_eq!(culled.contacts, plain.contacts);
            isolated_steps += culled.patches.isolated.iter().any(|&i| i) as usize;
            contact_steps += !plain.contacts.is_empty() as usize;
            let (mut x, mut v) = (sim.state.positions.clone(), sim.state.velocities.clone());
            stage.resolve(&sim.model, &start, &mut x, &mut v, 1.0 / 240.0, DETECTION_ROUNDS);
            (sim.state.positions, sim.state.velocities) = (x, v);
        }
        if !cfg!(miri) {
            assert!(isolated_steps > 10 && contact_steps > 10, "culled in {isolated_steps} steps, contacts in {contact_steps}");
        }
    }

    /// Detecting again after a response only the pairs that changed finds what detecting every
    /// pair finds: a cloth dropped in a heap, each step's self-collision stage run both ways
    /// from the same state leaves the same positions, velocities and contacts, to the bit.
    #[test]
    fn detecting_only_what_changed_finds_what_a_full_detection_finds() {
        let mut sim = heap();
        let mut incremental = SelfCollision::default();
        let mut full = SelfCollision { full_detection: true, ..SelfCollision::default() };
        let mut again_steps = 0;
        for _ in 0..if cfg!(miri) { 3 } else { 200 } {
            let start = sim.state.positions.clone();
            sim.model.environment.collision.self_collision = false;
            sim.step(1.0 / 240.0).unwrap();
            sim.model.environment.collision.self_collision = true;
            let (mut x, mut v) = (sim.state.positions.clone(), sim.state.velocities.clone());
            let (mut x_full, mut v_full) = (x.clone(), v.clone());
            incremental.resolve(&sim.model, &start, &mut x, &mut v, 1.0 / 240.0, DETECTION_ROUNDS);
            full.resolve(&sim.model, &start, &mut x_full, &mut v_full, 1.0 / 240.0, DETECTION_ROUNDS);
            let bits = |p: &[Vec3]| p.iter().flat_map(|q| q.to_array().map(f32::to_bits)).collect::<Vec<_>>();
            assert_eq!((bits(&x), bits(&v)), (bits(&x_full), bits(&v_full)));
            assert_eq!(incremental.resolved, full.resolved);
            again_steps += (incremental.resolved.len() > incremental.contacts.len()) as usize;
            (sim.state.positions, sim.state.velocities) = (x, v);
        }
        if !cfg!(miri) {
            assert!(again_steps > 10, "detection ran again in {again_steps} steps");
        }
    }
}
