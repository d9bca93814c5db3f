//! Long-range attachments ("tethers") from free particles to fixed ones.
//!
//! Kim, Chentanez & Müller 2012, "Long Range Attachments — A Method to Simulate Inextensible
//! Clothing in Computer Games": a hanging cloth cannot be further from a pin than its rest
//! geodesic distance to that pin (the material would have to stretch), so each free particle
//! gets the unilateral constraint |x_i − x_a| ≤ L_ia for its anchors a. Gauss-Seidel sweeps
//! carry a correction only one spring per sweep, so without tethers a large cloth sags far
//! past its real stretch before the sweeps catch up; with them the load path to the pins is
//! resolved in one projection per particle. The constraint is inactive whenever the cloth is
//! not stretched along it, so it changes no motion the material would allow.
//!
//! Rest geodesic distances: exact Euclidean rest distances on a grid (a flat convex sheet),
//! shortest paths along structural and shear springs otherwise (Dijkstra; never shorter than
//! the true geodesic, so the bound never over-constrains).

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use glam::Vec3;

use crate::model::{Model, Topology};
use crate::soa::select;
use crate::spring::SpringKind;

/// Anchors every particle is tethered to when a cloth has at most this many fixed particles;
/// with more, each particle is tethered to its nearest one only.
pub const MAX_ANCHORS_EACH: usize = 4;

/// Tethers in *slots*: a slot holds at most one tether per particle, stored densely per
/// particle (an infinite length where a particle has none), so that projecting a slot over a
/// run of particles is a straight loop over struct-of-arrays positions.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Tethers {
    /// The fixed particles that tethers hang from, ascending.
    pub anchors: Vec<u32>,
    /// With at most [`MAX_ANCHORS_EACH`] anchors one slot per anchor, otherwise one slot whose
    /// particles each hang from their nearest anchor.
    pub slots: Vec<TetherSlot>,
}

/// One tether per particle (or none).
#[derive(Clone, Debug, PartialEq)]
pub struct TetherSlot {
    /// Which of [`Tethers::anchors`] the slot's particles hang from.
    pub anchor: SlotAnchor,
    /// Longest allowed distance from the anchor per particle, m (infinite where none).
    pub length: Vec<f32>,
}

/// The anchor of a slot's particles, as an index into [`Tethers::anchors`].
#[derive(Clone, Debug, PartialEq)]
pub enum SlotAnchor {
    /// The same anchor for every particle.
    All(u32),
    /// An anchor per particle.
    Each(Vec<u32>),
}

impl Tethers {
    /// Builds the tethers of `model` (with its fixed flags set) whose rest shape is `rest`.
    /// A particle already further from an anchor than its rest distance (pins set on a
    /// deformed cloth) gets its present distance `now` as the bound, so pinning never snaps.
    pub fn build(model: &Model, rest: &[Vec3], now: &[Vec3]) -> Self {
        let anchors = model.fixed_indices();
        if anchors.is_empty() {
            return Tethers::default();
        }
        let graph = Graph::new(model);
        let n = model.particle_count();
        let bound = |i: usize, a: u32, geodesic: f32| {
            let rest_distance = match model.topology {
                Topology::Grid { .. } => rest[i].distance(rest[a as usize]),
                _ => geodesic,
            };
            let length = rest_distance.max(now[i].distance(now[a as usize]));
            if model.fixed[i] || !geodesic.is_finite() { f32::INFINITY } else { length }
        };
        let slots = if anchors.len() <= MAX_ANCHORS_EACH {
            let slot = |(k, &a): (usize, &u32)| {
                let distance = graph.shortest_paths(&[a]).0;
                TetherSlot { anchor: SlotAnchor::All(k as u32), length: (0..n).map(|i| bound(i, a, distance[i])).collect() }
            };
            anchors.iter().enumerate().map(slot).collect()
        } else {
            let (distance, nearest) = graph.shortest_paths(&anchors);
            let length = (0..n).map(|i| if nearest[i] == u32::MAX { f32::INFINITY } else { bound(i, nearest[i], distance[i]) }).collect();
            let slot_of = |i: usize| anchors.binary_search(&nearest[i]).map_or(0, |k| k as u32);
            vec![TetherSlot { anchor: SlotAnchor::Each((0..n).map(slot_of).collect()), length }]
        };
        Tethers { anchors, slots }
    }

    /// Every tether as (particle, anchor particle, longest distance), slot by slot.
    pub fn iter(&self) -> impl Iterator<Item = (u32, u32, f32)> + '_ {
        self.slots.iter().flat_map(move |slot| {
            slot.length.iter().enumerate().filter(|(_, l)| l.is_finite()).map(move |(i, &l)| {
                let k = match &slot.anchor {
                    SlotAnchor::All(k) => *k,
                    SlotAnchor::Each(each) => each[i],
                };
                (i as u32, self.anchors[k as usize], l)
            })
        })
    }

    /// Number of tethers.
    pub fn len(&self) -> usize {
        self.slots.iter().map(|slot| slot.length.iter().filter(|l| l.is_finite()).count()).sum()
    }

    /// True when there are none.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The anchors' positions, in the order of [`Tethers::anchors`], into `out`.
    #[cfg(test)]
    pub fn anchor_positions(&self, x: &crate::soa::Soa, out: &mut Vec<Vec3>) {
        out.clear();
        out.extend(self.anchors.iter().map(|&a| x.get(a as usize)));
    }

    /// Projects every tether of particles `start..start + len` once, slot after slot: a
    /// particle further than L from its anchor is moved onto the sphere of radius L around it
    /// (anchors are fixed, so only the particle moves). `x` holds those particles' positions;
    /// `anchors` the anchors' positions (in the order of [`Tethers::anchors`]), read, never written,
    /// so runs of particles may be projected in parallel with the same result.
    ///
    /// Up to [`MAX_ANCHORS_EACH`] slots of one anchor each are projected in one pass (every
    /// particle slot after slot, the same arithmetic in the same order).
    #[inline(always)]
    pub fn project_run(&self, x: [&mut [f32]; 3], start: usize, anchors: &[Vec3]) {
        let [xs, ys, zs] = x;
        let len = xs.len();
        let one_anchor = |k: usize| match &self.slots[k].anchor {
            SlotAnchor::All(a) => Some((&self.slots[k].length[start..start + len], anchors[*a as usize])),
            SlotAnchor::Each(_) => None,
        };
        let fused = match self.slots.len() {
            2 => one_anchor(0).zip(one_anchor(1)).map(|(a, b)| project_fused([xs, ys, zs], [a, b])),
            3 => one_anchor(0).zip(one_anchor(1)).zip(one_anchor(2)).map(|((a, b), c)| project_fused([xs, ys, zs], [a, b, c])),
            4 => one_anchor(0)
                .zip(one_anchor(1))
                .zip(one_anchor(2))
                .zip(one_anchor(3))
                .map(|(((a, b), c), d)| project_fused([xs, ys, zs], [a, b, c, d])),
            _ => None,
        };
        if fused.is_some() {
            return;
        }
        for slot in &self.slots {
            let length = &slot.length[start..start + len];
            match &slot.anchor {
                SlotAnchor::All(k) => {
                    let a = anchors[*k as usize];
                    project_slot([&mut *xs, &mut *ys, &mut *zs], length, |_| a);
                }
                SlotAnchor::Each(each) => {
                    let each = &each[start..start + len];
                    project_slot([&mut *xs, &mut *ys, &mut *zs], length, |i| anchors[each[i] as usize]);
                }
            }
        }
    }
}

/// |x_i − a_i| ≤ L_i for every i, by moving x_i radially; untouched where already within
/// (a blend, not a multiply by one, so that those positions keep every bit). Branch-free,
/// so that with one anchor for all the loop vectorises.
#[inline(always)]
fn project_slot(x: [&mut [f32]; 3], length: &[f32], anchor: impl Fn(usize) -> Vec3) {
    let [xs, ys, zs] = x;
    let m = length.len();
    let (xs, ys, zs) = (&mut xs[..m], &mut ys[..m], &mut zs[..m]);
    for i in 0..m {
        [xs[i], ys[i], zs[i]] = project_one([xs[i], ys[i], zs[i]], anchor(i), length[i]);
    }
}

/// [`project_slot`] for K slots of one anchor each in one pass: each particle through the
/// slots in order (the loop over slots is unrolled, the loop over particles vectorises).
#[inline(always)]
fn project_fused<const K: usize>(x: [&mut [f32]; 3], slots: [(&[f32], Vec3); K]) {
    let [xs, ys, zs] = x;
    let m = xs.len();
    let (xs, ys, zs) = (&mut xs[..m], &mut ys[..m], &mut zs[..m]);
    let lengths = slots.map(|(length, _)| &length[..m]);
    for i in 0..m {
        let mut p = [xs[i], ys[i], zs[i]];
        for k in 0..K {
            p = project_one(p, slots[k].1, lengths[k][i]);
        }
        [xs[i], ys[i], zs[i]] = p;
    }
}

/// One tether: p moved onto the sphere of radius `limit` around `a` if it is further.
#[inline(always)]
fn project_one(p: [f32; 3], a: Vec3, limit: f32) -> [f32; 3] {
    let d = [p[0] - a.x, p[1] - a.y, p[2] - a.z];
    let length_squared = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
    let over = length_squared > limit * limit;
    let scale = limit / length_squared.sqrt();
    [select(over, a.x + d[0] * scale, p[0]), select(over, a.y + d[1] * scale, p[1]), select(over, a.z + d[2] * scale, p[2])]
}

/// The cloth's in-plane springs (structural and shear) as an adjacency list.
struct Graph {
    offsets: Vec<usize>,
    edges: Vec<(u32, f32)>,
}

impl Graph {
    fn new(model: &Model) -> Self {
        let n = model.particle_count();
        let in_plane = || model.springs.iter().filter(|s| matches!(s.kind, SpringKind::Structural | SpringKind::Shear));
        let mut offsets = vec![0usize; n + 1];
        for s in in_plane() {
            offsets[s.a as usize + 1] += 1;
            offsets[s.b as usize + 1] += 1;
        }
        for i in 0..n {
            offsets[i + 1] += offsets[i];
        }
        let mut fill = offsets.clone();
        let mut edges = vec![(0u32, 0.0f32); offsets[n]];
        for s in in_plane() {
            for (from, to) in [(s.a, s.b), (s.b, s.a)] {
                edges[fill[from as usize]] = (to, s.rest);
                fill[from as usize] += 1;
            }
        }
        Graph { offsets, edges }
    }

    /// Dijkstra from `sources` at once: each particle's distance to its nearest source, and
    /// which source that is (infinite and `u32::MAX` where none is connected).
    fn shortest_paths(&self, sources: &[u32]) -> (Vec<f32>, Vec<u32>) {
        let n = self.offsets.len() - 1;
        let mut distance = vec![f32::INFINITY; n];
        let mut nearest = vec![u32::MAX; n];
        let mut heap = BinaryHeap::new();
        for &s in sources {
            distance[s as usize] = 0.0;
            nearest[s as usize] = s;
            heap.push(Visit { distance: 0.0, particle: s });
        }
        while let Some(Visit { distance: d, particle }) = heap.pop() {
            let p = particle as usize;
            if d > distance[p] {
                continue;
            }
            for &(q, length) in &self.edges[self.offsets[p]..self.offsets[p + 1]] {
                let through = d + length;
                if through < distance[q as usize] {
                    distance[q as usize] = through;
                    nearest[q as usize] = nearest[p];
                    heap.push(Visit { distance: through, particle: q });
                }
            }
        }
        (distance, nearest)
    }
}

/// A heap entry, ordered so that the nearest particle pops first.
#[derive(Clone, Copy, PartialEq)]
struct Visit {
    distance: f32,
    particle: u32,
}

impl Eq for Visit {}

impl Ord for Visit {
    fn cmp(&self, other: &Self) -> Ordering {
        other.distance.total_cmp(&self.distance).then(other.particle.cmp(&self.particle))
    }
}

impl PartialOrd for Visit {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::build::{GridSpec, PinSpec, RopeSpec};
    use crate::soa::Soa;
    use crate::{IntegratorKind, Simulation};

    #[test]
    fn grid_tethers_reach_every_free_particle_from_both_corners_at_rest_distance() {
        let cloth = GridSpec { columns: 5, rows: 4, size: glam::Vec2::new(1.0, 0.75), ..GridSpec::default() }.build().unwrap();
        let sim = Simulation::new(cloth, &PinSpec::UpperCorners, Vec3::ZERO, IntegratorKind::Xpbd).unwrap();
        let tethers = sim.model.tethers();
        assert_eq!(tethers.len(), 2 * (20 - 2));
        assert_eq!(tethers.slots.len(), 2, "one slot per pin");
        let x = &sim.state.positions;
        for (i, a, length) in tethers.iter() {
            let (i, a) = (i as usize, a as usize);
            assert!(sim.model.fixed[a] && !sim.model.fixed[i]);
            assert!((length - x[i].distance(x[a])).abs() < 1e-6);
        }
    }

    #[test]
    fn rope_tethers_follow_the_chain_not_the_chord() {
        // A slack rope starts as a V: the chord to the anchor is shorter than the rope.
        let rope = RopeSpec { segments: 10, length: Some(2.0), ..RopeSpec::default() }.build().unwrap();
        let sim = Simulation::new(rope, &PinSpec::First, Vec3::ZERO, IntegratorKind::Xpbd).unwrap();
        let tethers = sim.model.tethers();
        assert_eq!(tethers.len(), 10);
        let (_, _, last) = tethers.iter().last().unwrap();
        assert!((last - 2.0).abs() < 1e-5, "{last}");
    }

    #[test]
    fn many_pins_tether_each_particle_to_its_nearest() {
        let cloth = GridSpec { columns: 6, rows: 6, ..GridSpec::default() }.build().unwrap();
        let sim = Simulation::new(cloth, &PinSpec::UpperEdge, Vec3::ZERO, IntegratorKind::Xpbd).unwrap();
        let tethers = sim.model.tethers();
        assert_eq!(tethers.len(), 30);
        for (i, a, _) in tethers.iter() {
            // Row-major grid: the nearest upper-edge pin is straight up the column.
            assert_eq!(a as usize, i as usize % 6);
        }
    }

    #[test]
    fn slots_projected_in_one_pass_give_the_bits_of_one_pass_per_slot() {
        let n = 50;
        let wobble = |i: usize, k: f32| ((i as f32 * 12.9898 + k).sin() * 43758.545).fract() * 2.0;
        let points: Vec<Vec3> = (0..n).map(|i| Vec3::new(wobble(i, 1.0), wobble(i, 2.0), wobble(i, 3.0))).collect();
        for slot_count in 1..=MAX_ANCHORS_EACH {
            let slot =
                |k: usize| TetherSlot { anchor: SlotAnchor::All(k as u32), length: (0..n).map(|i| 0.5 + wobble(i, k as f32)).collect() };
            let tethers = Tethers { anchors: (0..slot_count as u32).collect(), slots: (0..slot_count).map(slot).collect() };
            let anchors: Vec<Vec3> = (0..slot_count).map(|k| Vec3::splat(0.3 * k as f32)).collect();
            let mut fused = Soa::default();
            fused.load(&points);
            let Soa { x: xs, y: ys, z: zs } = &mut fused;
            tethers.project_run([&mut xs[..], &mut ys[..], &mut zs[..]], 0, &anchors);
            let mut one_by_one = Soa::default();
            one_by_one.load(&points);
            let Soa { x: xs, y: ys, z: zs } = &mut one_by_one;
            for (k, slot) in tethers.slots.iter().enumerate() {
                project_slot([&mut xs[..], &mut ys[..], &mut zs[..]], &slot.length, |_| anchors[k]);
            }
            let bits = |s: &Soa| [&s.x, &s.y, &s.z].map(|c| c.iter().map(|v| v.to_bits()).collect::<Vec<_>>());
            assert_eq!(bits(&fused), bits(&one_by_one), "{slot_count} slots");
            assert_ne!(fused.x, points.iter().map(|p| p.x).collect::<Vec<_>>(), "some particles were pulled in");
        }
    }

    #[test]
    fn projection_pulls_only_overstretched_particles_back() {
        let all = TetherSlot { anchor: SlotAnchor::All(0), length: vec![f32::INFINITY, 1.0, 1.0] };
        let each = TetherSlot { anchor: SlotAnchor::Each(vec![0, 0, 0]), length: vec![f32::INFINITY, 1.0, 1.0] };
        for slot in [all, each] {
            let tethers = Tethers { anchors: vec![0], slots: vec![slot] };
            let mut x = Soa::default();
            x.load(&[Vec3::ZERO, Vec3::new(3.0, 0.0, 0.0), Vec3::new(0.0, 0.5, 0.0)]);
            let mut anchors = Vec::new();
            tethers.anchor_positions(&x, &mut anchors);
            let Soa { x: xs, y: ys, z: zs } = &mut x;
            tethers.project_run([&mut xs[1..], &mut ys[1..], &mut zs[1..]], 1, &anchors);
            assert!((x.get(1) - Vec3::X).length() < 1e-6);
            assert_eq!(x.get(2), Vec3::new(0.0, 0.5, 0.0));
            assert_eq!(x.get(0), Vec3::ZERO);
        }
    }
}
