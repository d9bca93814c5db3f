//! Normal-cone culling of self-collision on grid cloths (Volino & Magnenat-Thalmann 1994,
//! "Efficient self-collision detection on smoothly discretized surface animations using
//! geometrical shape regularity"; Provot 1997): the cloth is cut into square patches of
//! quads (small ones: a wrinkled cloth is flat only over a few quads), and a patch whose
//! normals over the whole step lie within [`FLAT_ANGLE`] of one direction — together with
//! every patch its box meets, each of them a neighbour along the cloth — has no contact among
//! those parts, so its particles and edges skip the broad phase.
//!
//! Why that region has no contacts: where every normal is within 60° of an axis, the surface
//! is a height field over the plane across the axis with slopes at most tan 60°, so two of
//! its points within h of each other in space are within h of each other across the axis and
//! within 2 h along the surface: neighbours, which the narrow phase leaves out at 1.5 h of
//! rest distance, unless the cloth is compressed by a quarter there. (Volino's full criterion
//! adds a test that the patch's outline, seen along the axis, does not cross itself; a patch
//! of a few quads cannot wind round within 60° of one direction without shearing far beyond
//! what its springs allow, so the test is left out, as in Provot's method.)
//!
//! The normal of a triangle whose corners move linearly over the step is quadratic in time,
//! n(t) = (1 − t)² n₀ + 2 t (1 − t) m + t² n₁ with m = ((b₀ − a₀) × (c₁ − a₁) + (b₁ − a₁) ×
//! (c₀ − a₀)) / 2 (edges from corner a at the start and the end), a positive blend of n₀, m and
//! n₁: a cone that holds those three holds the normal at every time of the step.

use glam::Vec3;

use rayon::prelude::*;

use super::grid::{Grid, Seen};

/// Least triangles one parallel task takes.
const PARALLEL_CHUNK: usize = 1024;

/// Largest angle between a flat region's normals and its axis.
const FLAT_ANGLE: f32 = std::f32::consts::FRAC_PI_3;

/// Most patches along one side of the cloth (larger cloths get larger patches).
const MOST_PATCHES_ACROSS: usize = 64;

/// Fewest quads along a patch's side.
const LEAST_QUADS_ACROSS: usize = 2;

/// The patches of a grid cloth and, for the step, which are isolated flat regions.
#[derive(Debug, Default)]
pub(super) struct Patches {
    rows: usize,
    /// Quads along a patch's side.
    side: usize,
    /// Patches along a row of patches.
    across: usize,
    /// Each particle's row and column of patches.
    places: Vec<[u32; 2]>,
    /// Each patch's box over the step (its triangles' corners at the start and the end).
    boxes: Vec<(Vec3, Vec3)>,
    /// Each patch's normal cone: axis and largest angle from it (≥ π: not flat).
    cones: Vec<(Vec3, f32)>,
    /// Whether the patch and every patch its box meets form flat regions two by two.
    pub(super) isolated: Vec<bool>,
    /// The patches' boxes in a grid, to find those that meet a patch.
    grid: Grid,
    /// Each triangle's patch and normals over the step (kept between the updates of a step);
    /// scratch: each patch's sum of normals.
    sums: Vec<Vec3>,
    normals: Vec<(usize, [Vec3; 3])>,
}

impl Patches {
    /// Patches for a grid of `columns` × `rows` particles (none for a smaller one).
    pub(super) fn for_grid(columns: usize, rows: usize) -> Self {
        if columns < 2 || rows < 2 {
            return Patches::default();
        }
        let side = LEAST_QUADS_ACROSS.max((columns - 1).max(rows - 1).div_ceil(MOST_PATCHES_ACROSS));
        // Row and column of patches of each particle's quad (the last row's and column's
        // particles belong to the quads before them).
        let places = (0..columns * rows)
            .map(|i| [(i / columns).min(rows - 2) / side, (i % columns).min(columns - 2) / side].map(|p| p as u32))
            .collect();
        Patches { rows, side, across: (columns - 1).div_ceil(side), places, ..Patches::default() }
    }

    /// The patch of the quad whose first corner is the lowest row and column among
    /// `particles` (a triangle's corners, an edge's ends, one particle): the lowest row and
    /// column of patches among theirs, as division by the side keeps the order.
    #[inline]
    pub(super) fn of(&self, particles: &[u32]) -> usize {
        let [row, column] = particles.iter().fold([u32::MAX; 2], |[r, c], &i| {
            let [pr, pc] = self.places[i as usize];
            [r.min(pr), c.min(pc)]
        });
        if row == u32::MAX { 0 } else { row as usize * self.across + column as usize }
    }

    /// Whether the primitive made of `particles` may skip the broad phase this step: it
    /// neither looks for partners nor needs to be found (whoever could find it is in a
    /// patch that forms a flat region with its own).
    #[inline]
    pub(super) fn skips(&self, particles: &[u32]) -> bool {
        !self.isolated.is_empty() && self.isolated[self.of(particles)]
    }

    /// Boxes, cones and isolation of the patches over the step from `start` to `x`, the
    /// triangles being `triangles`; `h` the thickness, `cell` the longest rest edge. `before`,
    /// where given, holds the positions of the last update over the same step (from the same
    /// `start`): the normals of triangles none of whose corners moved since are kept.
    pub(super) fn update(&mut self, triangles: &[[u32; 3]], start: &[Vec3], x: &[Vec3], before: Option<&[Vec3]>, h: f32, cell: f32) {
        if self.side == 0 {
            return;
        }
        let count = self.across * (self.rows - 1).div_ceil(self.side);
        self.normals_over_step(triangles, start, x, before);
        self.boxes.clear();
        self.boxes.resize(count, (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)));
        self.sums.clear();
        self.sums.resize(count, Vec3::ZERO);
        for (t, &(patch, normals)) in triangles.iter().zip(&self.normals) {
            let (lo, hi) = &mut self.boxes[patch];
            for &i in t {
                let (s, e) = (start[i as usize], x[i as usize]);
                (*lo, *hi) = (lo.min(s).min(e), hi.max(s).max(e));
            }
            self.sums[patch] += normals[0] + normals[2];
        }
        // The cones' widths as the least cosine first (one arc cosine per patch).
        self.cones.clear();
        self.cones.extend(self.sums.iter().map(|s| (s.normalize_or_zero(), 1.0f32)));
        for &(patch, normals) in &self.normals {
            let cone = &mut self.cones[patch];
            for n in normals {
                // A degenerate normal (a triangle collapsed) makes the patch not flat.
                let cosine = if n == Vec3::ZERO || cone.0 == Vec3::ZERO { -1.0 } else { n.dot(cone.0) };
                cone.1 = cone.1.min(cosine);
            }
        }
        for cone in &mut self.cones {
            cone.1 = cone.1.clamp(-1.0, 1.0).acos();
        }
        let flat = |cone: (Vec3, f32)| cone.1 < FLAT_ANGLE;
        self.grid.build(cell * self.side as f32, self.boxes.iter().copied());
        let mut isolated = std::mem::take(&mut self.isolated);
        isolated.clear();
        let this = &*self;
        let alone = |seen: &mut Seen, p: usize| {
            flat(this.cones[p]) && {
                let (lo, hi) = this.boxes[p];
                let apart = |q: u32| {
                    let q = q as usize;
                    q != p && !(this.neighbours(p, q) && flat(this.union(p, q)))
                };
                !this.grid.any(lo - h, hi + h, seen, apart)
            }
        };
        isolated.par_extend((0..count).into_par_iter().with_min_len(PARALLEL_CHUNK / 8).map_init(Default::default, alone));
        self.isolated = isolated;
    }

    /// Each triangle's patch and its normals at the start, the middle and the end of the step
    /// (see the module documentation), in parallel; with `before`, only for the triangles with
    /// a corner moved since then.
    fn normals_over_step(&mut self, triangles: &[[u32; 3]], start: &[Vec3], x: &[Vec3], before: Option<&[Vec3]>) {
        let kept = before.filter(|b| b.len() == x.len() && self.normals.len() == triangles.len());
        let mut list = std::mem::take(&mut self.normals);
        let normals = |t: &[u32; 3]| {
            let (s, e) = (t.map(|i| start[i as usize]), t.map(|i| x[i as usize]));
            let (ds, de) = ((s[1] - s[0], s[2] - s[0]), (e[1] - e[0], e[2] - e[0]));
            let middle = 0.5 * (ds.0.cross(de.1) + de.0.cross(ds.1));
            (self.of(t), [ds.0.cross(ds.1), middle, de.0.cross(de.1)].map(|n| n.normalize_or_zero()))
        };
        match kept {
            Some(before) => list.par_iter_mut().zip(triangles).with_min_len(PARALLEL_CHUNK).for_each(|(n, t)| {
                if t.iter().any(|&i| x[i as usize] != before[i as usize]) {
                    *n = normals(t);
                }
            }),
            None => {
                list.clear();
                list.par_extend(triangles.par_iter().with_min_len(PARALLEL_CHUNK).map(normals));
            }
        }
        self.normals = list;
    }

    /// Whether patches `p` and `q` touch along the cloth (side by side or corner to corner).
    fn neighbours(&self, p: usize, q: usize) -> bool {
        let (rp, cp, rq, cq) = (p / self.across, p % self.across, q / self.across, q % self.across);
        rp.abs_diff(rq) <= 1 && cp.abs_diff(cq) <= 1
    }

    /// A cone holding both patches' cones: about the mean axis, wide enough for each cone's
    /// angle from it plus that cone's own.
    fn union(&self, p: usize, q: usize) -> (Vec3, f32) {
        let ((ap, sp), (aq, sq)) = (self.cones[p], self.cones[q]);
        let axis = (ap + aq).normalize_or_zero();
        if axis == Vec3::ZERO {
            return (axis, std::f32::consts::PI);
        }
        let from = |a: Vec3| a.dot(axis).clamp(-1.0, 1.0).acos();
        (axis, (from(ap) + sp).max(from(aq) + sq))
    }
}
