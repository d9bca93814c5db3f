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
use rayon::prelude::*;

use crate::model::{Model, Topology};
use crate::spring::SpringKind;

/// Anchors every particle is tethered to when a cloth has at most this many fixed particles;
/// with more, each particle is tethered to its nearest one only.
pub const MAX_ANCHORS_EACH: usize = 4;

/// Tethers sorted by particle, so that particles can be projected in parallel.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Tethers {
    /// Free particle of each tether.
    pub particle: Vec<u32>,
    /// Fixed particle it hangs from.
    pub anchor: Vec<u32>,
    /// Longest allowed distance, m.
    pub length: Vec<f32>,
    /// Where parallel tasks start: about every [`TASK`] tethers, never inside one particle's.
    starts: Vec<usize>,
}

/// Tethers per parallel task.
const TASK: usize = 4096;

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
        let mut tethers: Vec<(u32, u32, f32)> = Vec::new();
        if anchors.len() <= MAX_ANCHORS_EACH {
            for &a in &anchors {
                let distance = graph.shortest_paths(&[a]).0;
                tethers.extend(free_particles(model).filter(|&i| distance[i].is_finite()).map(|i| (i as u32, a, distance[i])));
            }
        } else {
            let (distance, nearest) = graph.shortest_paths(&anchors);
            tethers.extend(free_particles(model).filter(|&i| distance[i].is_finite()).map(|i| (i as u32, nearest[i], distance[i])));
        }
        if let Topology::Grid { .. } = model.topology {
            for t in &mut tethers {
                t.2 = rest[t.0 as usize].distance(rest[t.1 as usize]);
            }
        }
        for t in &mut tethers {
            t.2 = t.2.max(now[t.0 as usize].distance(now[t.1 as usize]));
        }
        tethers.sort_by_key(|t| (t.0, t.1));
        let mut starts = vec![0];
        for t in 1..tethers.len() {
            if t - starts[starts.len() - 1] >= TASK && tethers[t].0 != tethers[t - 1].0 {
                starts.push(t);
            }
        }
        Tethers {
            particle: tethers.iter().map(|t| t.0).collect(),
            anchor: tethers.iter().map(|t| t.1).collect(),
            length: tethers.iter().map(|t| t.2).collect(),
            starts,
        }
    }

    /// Number of tethers.
    pub fn len(&self) -> usize {
        self.particle.len()
    }

    /// True when there are none.
    pub fn is_empty(&self) -> bool {
        self.particle.is_empty()
    }

    /// Projects every tether once: a particle further than L from its anchor is moved onto the
    /// sphere of radius L around it (the anchor is fixed, so only the particle moves).
    /// Tasks own whole particles and anchors are fixed (never moved here), so the tasks run
    /// in parallel for large cloths with the same result.
    pub fn project(&self, x: &mut [Vec3]) {
        let shared = SharedPositions(x.as_mut_ptr());
        let n = x.len();
        let task = |k: usize| {
            let end = self.starts.get(k + 1).copied().unwrap_or(self.len());
            for t in self.starts[k]..end {
                let (i, a) = (self.particle[t] as usize, self.anchor[t] as usize);
                assert!(i < n && a < n);
                // SAFETY: in bounds (checked); particle i is this task's alone and anchor a is
                // fixed, so no task writes it.
                let (xi, xa) = unsafe { (&mut *shared.at(i), *shared.at(a)) };
                let d = *xi - xa;
                let length_squared = d.length_squared();
                let limit = self.length[t];
                if length_squared > limit * limit {
                    *xi = xa + d * (limit / length_squared.sqrt());
                }
            }
        };
        if self.starts.len() < 2 {
            (0..self.starts.len()).for_each(task);
        } else {
            (0..self.starts.len()).into_par_iter().for_each(task);
        }
    }
}

/// The positions, shared by the tasks of one projection.
#[derive(Clone, Copy)]
struct SharedPositions(*mut Vec3);
// SAFETY: tasks write disjoint particles (see `Tethers::project`).
unsafe impl Send for SharedPositions {}
unsafe impl Sync for SharedPositions {}

impl SharedPositions {
    /// # Safety
    /// `i` must be in bounds.
    unsafe fn at(self, i: usize) -> *mut Vec3 {
        // SAFETY: the caller's contract.
        unsafe { self.0.add(i) }
    }
}

fn free_particles(model: &Model) -> impl Iterator<Item = usize> + '_ {
    (0..model.particle_count()).filter(|&i| !model.fixed[i])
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
    use crate::{IntegratorKind, Simulation};

    #[test]
    fn grid_tethers_reach_every_free_particle_from_both_corners_at_rest_distance() {
        let cloth = GridSpec { columns: 5, rows: 4, size: glam::Vec2::new(1.0, 0.75), ..GridSpec::default() }.build().unwrap();
        let sim = Simulation::new(cloth, &PinSpec::UpperCorners, Vec3::ZERO, IntegratorKind::Xpbd).unwrap();
        let tethers = sim.model.tethers();
        assert_eq!(tethers.len(), 2 * (20 - 2));
        let x = &sim.state.positions;
        for t in 0..tethers.len() {
            let (i, a) = (tethers.particle[t] as usize, tethers.anchor[t] as usize);
            assert!(sim.model.fixed[a] && !sim.model.fixed[i]);
            assert!((tethers.length[t] - x[i].distance(x[a])).abs() < 1e-6);
        }
    }

    #[test]
    fn rope_tethers_follow_the_chain_not_the_chord() {
        // A slack rope starts as a V: the chord to the anchor is shorter than the rope.
        let rope = RopeSpec { segments: 10, length: Some(2.0), ..RopeSpec::default() }.build().unwrap();
        let sim = Simulation::new(rope, &PinSpec::First, Vec3::ZERO, IntegratorKind::Xpbd).unwrap();
        let tethers = sim.model.tethers();
        assert_eq!(tethers.len(), 10);
        let last = tethers.len() - 1;
        assert!((tethers.length[last] - 2.0).abs() < 1e-5, "{}", tethers.length[last]);
    }

    #[test]
    fn many_pins_tether_each_particle_to_its_nearest() {
        let cloth = GridSpec { columns: 6, rows: 6, ..GridSpec::default() }.build().unwrap();
        let sim = Simulation::new(cloth, &PinSpec::UpperEdge, Vec3::ZERO, IntegratorKind::Xpbd).unwrap();
        let tethers = sim.model.tethers();
        assert_eq!(tethers.len(), 30);
        for t in 0..tethers.len() {
            // Row-major grid: the nearest upper-edge pin is straight up the column.
            assert_eq!(tethers.anchor[t] as usize, tethers.particle[t] as usize % 6);
        }
    }

    #[test]
    fn projection_pulls_only_overstretched_particles_back() {
        let tethers = Tethers { particle: vec![1, 2], anchor: vec![0, 0], length: vec![1.0, 1.0], starts: vec![0] };
        let mut x = vec![Vec3::ZERO, Vec3::new(3.0, 0.0, 0.0), Vec3::new(0.0, 0.5, 0.0)];
        tethers.project(&mut x);
        assert!((x[1] - Vec3::X).length() < 1e-6);
        assert_eq!(x[2], Vec3::new(0.0, 0.5, 0.0));
    }
}
