//! The broad phase of self-collision: a hashed uniform grid of boxes (Teschner et al. 2003,
//! "Optimized spatial hashing for collision detection of deformable objects"), rebuilt each
//! step by a counting sort.

use glam::Vec3;

/// A hashed uniform grid of boxes (Teschner et al. 2003), rebuilt by a counting sort.
#[derive(Debug, Default)]
pub(super) struct Grid {
    cell: f32,
    /// Start of each hash bucket's entries in `entries` (one more than buckets).
    starts: Vec<u32>,
    /// Box indices, bucket by bucket.
    entries: Vec<u32>,
    fill: Vec<u32>,
    boxes: Vec<(Vec3, Vec3)>,
}

impl Grid {
    /// Puts each box into the buckets of the cells it covers.
    pub(super) fn build(&mut self, cell: f32, boxes: impl Iterator<Item = (Vec3, Vec3)>) {
        self.cell = cell;
        self.boxes.clear();
        self.boxes.extend(boxes);
        let buckets = (2 * self.boxes.len()).next_power_of_two();
        self.starts.clear();
        self.starts.resize(buckets + 1, 0);
        for &(lo, hi) in &self.boxes {
            for_cells(lo, hi, cell, |key| self.starts[bucket(key, buckets) + 1] += 1);
        }
        for b in 0..buckets {
            self.starts[b + 1] += self.starts[b];
        }
        self.entries.clear();
        self.entries.resize(self.starts[buckets] as usize, 0);
        self.fill.clear();
        self.fill.extend_from_slice(&self.starts[..buckets]);
        for (i, &(lo, hi)) in self.boxes.iter().enumerate() {
            for_cells(lo, hi, cell, |key| {
                let b = bucket(key, buckets);
                self.entries[self.fill[b] as usize] = i as u32;
                self.fill[b] += 1;
            });
        }
    }

    /// The boxes that overlap [lo, hi], sorted, each once (`seen`: the querying task's
    /// scratch), of those with an index above `after` only (`u32::MAX`: all; each pair of
    /// edges is then looked at once; see [`Grid::visit`]).
    pub(super) fn query_after(&self, after: u32, lo: Vec3, hi: Vec3, found: &mut Vec<u32>, seen: &mut Seen) {
        found.clear();
        self.visit(after, lo, hi, seen, |i| {
            found.push(i);
            false
        });
        found.sort_unstable();
    }

    /// Whether any box that overlaps [lo, hi] is one `wanted` accepts: [`Grid::query_after`]'s
    /// boxes tested one by one as they are met, stopping at the first (nothing collected or
    /// sorted).
    pub(super) fn any(&self, lo: Vec3, hi: Vec3, seen: &mut Seen, wanted: impl FnMut(u32) -> bool) -> bool {
        self.visit(u32::MAX, lo, hi, seen, wanted)
    }

    /// Calls `stop(i)` once for each box above `after` that overlaps [lo, hi], in the order
    /// its cells are met, until it returns true; returns whether it did. A bucket lists its
    /// boxes in index order, so those up to `after` are skipped by a binary search; a box met
    /// again in another cell is skipped by its mark in `seen`.
    fn visit(&self, after: u32, lo: Vec3, hi: Vec3, seen: &mut Seen, mut stop: impl FnMut(u32) -> bool) -> bool {
        seen.start(self.boxes.len());
        let buckets = self.starts.len() - 1;
        let mut stopped = false;
        for_cells(lo, hi, self.cell, |key| {
            if stopped {
                return;
            }
            let b = bucket(key, buckets);
            let entries = &self.entries[self.starts[b] as usize..self.starts[b + 1] as usize];
            let from = if after == u32::MAX { 0 } else { entries.partition_point(|&i| i <= after) };
            stopped = entries[from..].iter().any(|&i| seen.mark(i) && self.meets(i, lo, hi) && stop(i));
        });
        stopped
    }

    /// [`Grid::query_after`] for each of a group of boxes, `members` (each with its `after`):
    /// calls `each(k, found)` with what member k's own query finds, in the same order. Where
    /// the group's box covers no more cells than the members' boxes together (neighbours along
    /// the cloth), that is one query of the group's box, then each member's own box test on
    /// what it found; otherwise each member queries alone.
    pub(super) fn query_group(&self, members: &[(u32, Vec3, Vec3)], scratch: &mut GroupScratch, mut each: impl FnMut(usize, &[u32])) {
        let GroupScratch { found, mine, seen } = scratch;
        let Some(&(_, first_lo, first_hi)) = members.first() else { return };
        let (lo, hi) = members.iter().fold((first_lo, first_hi), |(lo, hi), &(_, l, h)| (lo.min(l), hi.max(h)));
        let apart: Option<u64> = members.iter().map(|&(_, l, h)| cells(l, h, self.cell)).sum();
        if let (Some(together), Some(apart)) = (cells(lo, hi, self.cell), apart)
            && together <= apart
        {
            let after = members.iter().map(|m| m.0).min().unwrap_or(u32::MAX);
            self.query_after(after, lo, hi, found, seen);
            for (k, &(after, lo, hi)) in members.iter().enumerate() {
                mine.clear();
                let above = |i: u32| after == u32::MAX || i > after;
                mine.extend(found.iter().copied().filter(|&i| above(i) && self.meets(i, lo, hi)));
                each(k, mine);
            }
        } else {
            for (k, &(after, lo, hi)) in members.iter().enumerate() {
                self.query_after(after, lo, hi, found, seen);
                each(k, found);
            }
        }
    }

    /// Whether box `i` overlaps [lo, hi] (the test a query makes).
    #[inline]
    pub(super) fn meets(&self, i: u32, lo: Vec3, hi: Vec3) -> bool {
        let (l, h) = self.boxes[i as usize];
        l.cmple(hi).all() && lo.cmple(h).all()
    }
}

/// The scratch of one task's [`Grid::query_group`] calls.
#[derive(Debug, Default)]
pub(super) struct GroupScratch {
    found: Vec<u32>,
    mine: Vec<u32>,
    seen: Seen,
}

/// Which boxes one query has met (a mark per box, the query's number), kept by each task
/// that queries so that the marks need no clearing between queries.
#[derive(Debug, Default)]
pub(super) struct Seen {
    marks: Vec<u32>,
    query: u32,
}

impl Seen {
    /// Starts a query of a grid of `boxes` boxes.
    fn start(&mut self, boxes: usize) {
        if self.marks.len() < boxes {
            self.marks.resize(boxes, 0);
        }
        self.query = self.query.wrapping_add(1);
        if self.query == 0 {
            self.marks.fill(0);
            self.query = 1;
        }
    }

    /// Marks box `i`; false when this query had marked it already.
    #[inline]
    fn mark(&mut self, i: u32) -> bool {
        let mark = &mut self.marks[i as usize];
        let fresh = *mark != self.query;
        *mark = self.query;
        fresh
    }
}

/// The box swept by some particles over the step.
pub(super) fn swept_box(particles: &[u32], start: &[Vec3], x: &[Vec3]) -> (Vec3, Vec3) {
    particles.iter().fold((Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)), |(lo, hi), &i| {
        let (s, e) = (start[i as usize], x[i as usize]);
        (lo.min(s).min(e), hi.max(s).max(e))
    })
}

/// Most cells along one axis a box may cover (a box larger than this, a cloth torn apart by
/// a blow-up, is clamped; the safety check stops such a step anyway).
const MAX_CELLS_PER_AXIS: i64 = 16;

/// How many cells [`for_cells`] visits for the box [lo, hi], or `None` when it visits none
/// (a box not finite) or fewer than the box covers (clamped).
fn cells(lo: Vec3, hi: Vec3, cell: f32) -> Option<u64> {
    let (first, last) = (lo / cell, hi / cell);
    if !(first.is_finite() && last.is_finite()) {
        return None;
    }
    let spans = first.to_array().map(floor).into_iter().zip(last.to_array().map(floor)).map(|(a, b)| b - a + 1);
    spans.map(|n| (n <= MAX_CELLS_PER_AXIS + 1).then_some(n.max(0) as u64)).product()
}

/// Calls `f` with each integer cell of the box [lo, hi].
fn for_cells(lo: Vec3, hi: Vec3, cell: f32, mut f: impl FnMut([i64; 3])) {
    let (first, last) = (lo / cell, hi / cell);
    if !(first.is_finite() && last.is_finite()) {
        return;
    }
    let [i0, j0, k0] = first.to_array().map(floor);
    let [i1, j1, k1] = last.to_array().map(floor);
    for i in i0..=i1.min(i0 + MAX_CELLS_PER_AXIS) {
        for j in j0..=j1.min(j0 + MAX_CELLS_PER_AXIS) {
            for k in k0..=k1.min(k0 + MAX_CELLS_PER_AXIS) {
                f([i, j, k]);
            }
        }
    }
}

/// ⌊c⌋ for a finite c, without a call to the C library's `floorf` (the x86-64 baseline has
/// no rounding instruction): truncation, one less for negative non-integers; saturating far
/// out, where a cell index no longer matters.
#[inline]
fn floor(c: f32) -> i64 {
    let t = c as i64;
    if (t as f32) > c { t - 1 } else { t }
}

/// Hash bucket of a cell (Teschner et al.'s three primes), `buckets` a power of two.
fn bucket([i, j, k]: [i64; 3], buckets: usize) -> usize {
    let hash = (i.wrapping_mul(73_856_093)) ^ (j.wrapping_mul(19_349_663)) ^ (k.wrapping_mul(83_492_791));
    (hash as u64 as usize) & (buckets - 1)
}
