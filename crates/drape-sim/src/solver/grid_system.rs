//! The implicit system of a grid's springs in struct-of-arrays form, for the vectorised
//! Newton–multigrid solver.
//!
//! A = diag(d_i) − Σ_s B_s at (a, b) and (b, a), with d_i = inertia_i I + Σ_{s ∋ i} B_s and
//! B_s the spring's symmetric 3 × 3 block. Blocks are stored per family ([`SystemFamily`]:
//! the springs (r, c) → (r + dr, c + dc)) as six arrays indexed by the spring's first
//! particle, so that every pass over springs is a straight loop over contiguous rows that the
//! compiler vectorises. Passes that add into both ends of springs take the rows in blocks of
//! [`BLOCK_ROWS`], the even blocks and then the odd ones (a block's springs reach at most two
//! rows past it), so that no two blocks running at once touch the same particle and every
//! sum is made in a fixed order: results do not depend on the thread count. The coarse levels
//! of a [`crate::solver::multigrid::Hierarchy`] are grids of the same kind whose blocks are
//! averaged from the finer level's ([`GridSystem::coarsen`]).

use rayon::prelude::*;

use super::diagonal::{Diagonal, PARALLEL_PARTICLES, SharedDiagonal, symmetric_times};
use super::multigrid::SystemScale;
use crate::forces::grid::BLOCK_ROWS;
use crate::grid_families::MAX_FAMILIES;
use crate::soa::{SharedSoa, Soa, raw_slice, select};
use crate::spring::{Materials, SpringKind};

/// A spring's block B = α e eᵀ + β I as the implicit system sees it: e the unit direction,
/// α = c_d kd + c_k ks (1 − τ), β = c_k ks τ, τ = max(0, 1 − L0 / l) the transverse stiffness
/// factor (clamped under compression so that A stays positive definite; Choi & Ko 2002), c_d
/// and c_k the system's damping and stiffness factors.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpringBlock {
    /// Unit direction.
    pub e: [f32; 3],
    /// Coefficient of e eᵀ.
    pub alpha: f32,
    /// Coefficient of I.
    pub beta: f32,
}

impl SpringBlock {
    /// The block of a spring d = x_b − x_a of rest length `rest`, stiffness `ks` and damping
    /// `kd`, and the force it exerts on its first particle at the relative velocity
    /// `dv` = v_b − v_a, as its component along e: ks (l − L0) + kd e·dv.
    #[inline(always)]
    pub fn new(d: [f32; 3], dv: [f32; 3], rest: f32, ks: f32, kd: f32, s: SystemScale) -> (SpringBlock, f32) {
        let l2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        let l = l2.sqrt();
        let inv = if l2 > 0.0 { 1.0 / l } else { 0.0 };
        let e = [d[0] * inv, d[1] * inv, d[2] * inv];
        let transverse = select(l2 > 0.0, (1.0 - rest * inv).max(0.0), 0.0);
        let alpha = s.damping * kd + s.stiffness * ks * (1.0 - transverse);
        let beta = s.stiffness * ks * transverse;
        let opening = e[0] * dv[0] + e[1] * dv[1] + e[2] * dv[2];
        (SpringBlock { e, alpha, beta }, ks * (l - rest) + kd * opening)
    }

    /// B u.
    #[inline(always)]
    pub fn times(&self, u: [f32; 3]) -> [f32; 3] {
        symmetric_times(self.entries(), u)
    }

    /// The six distinct entries of B (xx, yy, zz, xy, xz, yz).
    #[inline(always)]
    pub fn entries(&self) -> [f32; 6] {
        let [x, y, z] = self.e;
        let a = self.alpha;
        [a * x * x + self.beta, a * y * y + self.beta, a * z * z + self.beta, a * x * y, a * x * z, a * y * z]
    }
}

/// One family of springs (r, c) → (r + dr, c + dc) on a level, with its blocks.
#[derive(Clone, Debug)]
pub struct SystemFamily {
    /// Material of the family.
    pub kind: SpringKind,
    /// Row offset.
    pub dr: usize,
    /// Column offset.
    pub dc: isize,
    /// Rest length per first particle (NaN where the spring does not exist).
    pub rest: Vec<f32>,
    /// Factor of the material's stiffness and damping on this level.
    pub scale: f32,
    /// The blocks' entries (xx, yy, zz, xy, xz, yz) per first particle.
    block: [Vec<f32>; 6],
    /// Unit direction per first particle (assembled levels).
    e: [Vec<f32>; 3],
    /// Force on the first particle along e, per first particle (assembled levels).
    push: Vec<f32>,
}

impl SystemFamily {
    /// A family with rest lengths `rest` (indexed by first particle) and scale `scale`.
    pub fn new(kind: SpringKind, dr: usize, dc: isize, rest: Vec<f32>, scale: f32) -> Self {
        let n = rest.len();
        SystemFamily {
            kind,
            dr,
            dc,
            rest,
            scale,
            block: std::array::from_fn(|_| vec![0.0; n]),
            e: std::array::from_fn(|_| vec![0.0; n]),
            push: vec![0.0; n],
        }
    }

    /// Index offset from a spring's first particle to its second.
    pub fn offset(&self, columns: usize) -> usize {
        ((self.dr * columns) as isize + self.dc) as usize
    }

    /// First particles of the family's springs in row r: `start..start + len`.
    pub fn row_span(&self, r: usize, columns: usize) -> (usize, usize) {
        let (c0, c1) = if self.dc < 0 { (self.dc.unsigned_abs(), columns) } else { (0, columns - self.dc as usize) };
        (r * columns + c0, c1 - c0)
    }

    /// The block of the spring starting at particle `a`.
    pub fn entries(&self, a: usize) -> [f32; 6] {
        std::array::from_fn(|k| self.block[k][a])
    }

    fn shared(&mut self) -> SharedFamily {
        SharedFamily {
            block: std::array::from_fn(|k| self.block[k].as_mut_ptr()),
            e: std::array::from_fn(|k| self.e[k].as_mut_ptr()),
            push: self.push.as_mut_ptr(),
        }
    }
}

/// A grid level's implicit system.
#[derive(Clone, Debug, Default)]
pub struct GridSystem {
    /// Particles per row.
    pub columns: usize,
    /// Rows.
    pub rows: usize,
    /// The spring families.
    pub families: Vec<SystemFamily>,
    /// The diagonal blocks and which particles are free.
    pub diagonal: Diagonal,
}

/// Raw views of one family's per-spring arrays, for the blocks of a pass.
#[derive(Clone, Copy)]
struct SharedFamily {
    block: [*mut f32; 6],
    e: [*mut f32; 3],
    push: *mut f32,
}
// SAFETY: each spring's entries are written by the block of rows that holds its first particle.
unsafe impl Send for SharedFamily {}
// SAFETY: as for `Send`.
unsafe impl Sync for SharedFamily {}

/// Number of blocks of rows in one pass (`pass` 0: the even blocks, 1: the odd ones).
fn blocks_in_pass(rows: usize, pass: usize) -> usize {
    rows.div_ceil(BLOCK_ROWS).saturating_sub(pass).div_ceil(2)
}

/// The rows of block `j` of `pass`.
fn block_rows(rows: usize, pass: usize, j: usize) -> std::ops::Range<usize> {
    let start = (2 * j + pass) * BLOCK_ROWS;
    start..(start + BLOCK_ROWS).min(rows)
}

/// Runs `f` over the blocks of rows of each pass in turn (in parallel on large levels).
fn passes(n: usize, rows: usize, f: impl Fn(std::ops::Range<usize>) + Sync + Send) {
    for pass in 0..2 {
        let blocks = blocks_in_pass(rows, pass);
        if n < PARALLEL_PARTICLES {
            (0..blocks).for_each(|j| f(block_rows(rows, pass, j)));
        } else {
            (0..blocks).into_par_iter().for_each(|j| f(block_rows(rows, pass, j)));
        }
    }
}

impl GridSystem {
    /// A columns × rows level with `families`; `fixed` marks the constrained particles.
    pub fn new(columns: usize, rows: usize, families: Vec<SystemFamily>, fixed: &[bool]) -> Self {
        GridSystem { columns, rows, families, diagonal: Diagonal::new(fixed) }
    }

    /// Particle count.
    pub fn len(&self) -> usize {
        self.columns * self.rows
    }

    /// True for an empty level.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Raw views of every family's arrays (no allocation: at most [`MAX_FAMILIES`]).
    fn shared(&mut self) -> [Option<SharedFamily>; MAX_FAMILIES] {
        let mut out = [None; MAX_FAMILIES];
        for (slot, family) in out.iter_mut().zip(self.families.iter_mut()) {
            *slot = Some(family.shared());
        }
        out
    }

    /// Calls `f(family, r, a0, len, o)` for every row span of every family in `rows`.
    #[inline(always)]
    fn spans(
        families: &[SystemFamily],
        columns: usize,
        rows: usize,
        block: std::ops::Range<usize>,
        mut f: impl FnMut(usize, usize, usize, usize),
    ) {
        for r in block {
            for (k, family) in families.iter().enumerate() {
                if r + family.dr < rows {
                    let (a0, len) = family.row_span(r, columns);
                    f(k, a0, len, family.offset(columns));
                }
            }
        }
    }

    /// Linearises every spring at positions `x` (velocities `v` for the damping forces): its
    /// block, and, when `forces` is given, the springs' total force on each particle into it.
    /// The diagonal is left as the sum of the blocks at each particle; [`Diagonal::finish`]
    /// adds the inertia and inverts it.
    pub fn assemble(&mut self, x: &Soa, v: Option<&Soa>, materials: &Materials, s: SystemScale, forces: Option<&mut Soa>) {
        let (columns, rows, n) = (self.columns, self.rows, self.len());
        self.diagonal.clear();
        let mut forces = forces;
        if let Some(f) = forces.as_deref_mut() {
            f.zero(n);
        }
        let diagonal = self.diagonal.shared();
        let out = forces.map(SharedSoa::new);
        let shared = self.shared();
        let families = &self.families;
        let (xs, vs) = ([&x.x[..], &x.y[..], &x.z[..]], v.map(|v| [&v.x[..], &v.y[..], &v.z[..]]));
        passes(n, rows, |block| {
            crate::simd::wide(
                #[inline(always)]
                || {
                    Self::spans(families, columns, rows, block, |k, a0, len, o| {
                        let family = &families[k];
                        let m = materials.get(family.kind);
                        let (ks, kd) = (m.stiffness * family.scale, m.damping * family.scale);
                        // SAFETY: the springs starting in this block's rows are this block's
                        // alone, and so are the particles of its rows and of the two rows past
                        // them that those springs reach (blocks of one pass are a block apart).
                        unsafe {
                            let shared = shared[k].expect("one view per family");
                            linearise_run(xs, vs, &family.rest, shared, a0, o, len, ks, kd, s);
                            add_run(shared, a0, o, len, diagonal, out, family.dr > 0);
                        }
                    })
                },
            )
        });
    }

    /// Sets every spring's block to the mean of the blocks of the springs of `finer` it spans
    /// (the spring of the same family at its first particle's place, and the next one along
    /// the family when the coarse spring reaches two fine ones), times the ratio of the
    /// family's scales, and sums them into the diagonal. `fine_index[c]` is the particle of
    /// `finer` coarse particle c sits on.
    pub fn coarsen(&mut self, finer: &GridSystem, fine_index: &[u32]) {
        let (columns, rows, n) = (self.columns, self.rows, self.len());
        self.diagonal.clear();
        let diagonal = self.diagonal.shared();
        let shared = self.shared();
        let families = &self.families;
        passes(n, rows, |block| {
            Self::spans(families, columns, rows, block, |k, a0, len, o| {
                let (family, fine) = (&families[k], &finer.families[k]);
                let ratio = family.scale / fine.scale;
                let fine_o = fine.offset(finer.columns);
                let view = shared[k].expect("one view per family");
                // SAFETY: as in `assemble`.
                let out = unsafe { view.block.map(|p| raw_slice(p, a0, len)) };
                for a in a0..a0 + len {
                    let (fa, fb) = (fine_index[a] as usize, fine_index[a + o] as usize);
                    let mut sum = fine.entries(fa);
                    let mut count = 1.0;
                    if fb == fa + 2 * fine_o {
                        let next = fine.entries(fa + fine_o);
                        for c in 0..6 {
                            sum[c] += next[c];
                        }
                        count = 2.0;
                    }
                    for c in 0..6 {
                        out[c][a - a0] = sum[c] * (ratio / count);
                    }
                }
                // SAFETY: as in `assemble`.
                unsafe { add_run(view, a0, o, len, diagonal, None, family.dr > 0) };
            })
        });
    }

    /// y = A x (zero on constrained rows; constrained entries of x must be zero).
    pub fn apply(&self, x: &Soa, y: &mut Soa) {
        let (columns, rows, n) = (self.columns, self.rows, self.len());
        self.diagonal.times(x, y);
        let ys = SharedSoa::new(y);
        let xs = [&x.x[..], &x.y[..], &x.z[..]];
        let (families, free) = (&self.families, &self.diagonal.free[..]);
        passes(n, rows, |block| {
            crate::simd::wide(
                #[inline(always)]
                || {
                    Self::spans(families, columns, rows, block, |k, a0, len, o| {
                        // SAFETY: as in `assemble`: the block's rows and the two past them are
                        // its own during the pass.
                        unsafe { apply_run(xs, &families[k], a0, o, len, free, ys) };
                    })
                },
            )
        });
    }

    /// Calls `f(a, b, entries of B)` for every spring (a, b) of the level.
    pub fn for_each_block(&self, mut f: impl FnMut(usize, usize, [f32; 6])) {
        for family in &self.families {
            for r in 0..self.rows.saturating_sub(family.dr) {
                let (a0, len) = family.row_span(r, self.columns);
                let o = family.offset(self.columns);
                for a in a0..a0 + len {
                    f(a, a + o, family.entries(a));
                }
            }
        }
    }

    /// The largest change of strain |l − l_last| / L0 over the structural springs since the
    /// last call (∞ on the first), recording the lengths at `x` in `last`.
    pub fn strain_change(&self, x: &Soa, last: &mut Vec<f32>) -> f32 {
        let (columns, rows) = (self.columns, self.rows);
        let structural = || self.families.iter().filter(|f| f.kind == SpringKind::Structural);
        let n = self.len();
        let fresh = last.len() != structural().count() * n;
        if fresh {
            last.clear();
            last.resize(structural().count() * n, 0.0);
        }
        let mut worst = 0.0f32;
        for (k, family) in structural().enumerate() {
            let lengths = &mut last[k * n..(k + 1) * n];
            for r in 0..rows.saturating_sub(family.dr) {
                let (a0, len) = family.row_span(r, columns);
                let o = family.offset(columns);
                let change = crate::simd::wide(
                    #[inline(always)]
                    || {
                        let mut worst = 0.0f32;
                        for (k, last) in lengths[a0..a0 + len].iter_mut().enumerate() {
                            let i = a0 + k;
                            let d = [x.x[i + o] - x.x[i], x.y[i + o] - x.y[i], x.z[i + o] - x.z[i]];
                            let l = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                            worst = worst.max(((l - *last) / family.rest[i]).abs());
                            *last = l;
                        }
                        worst
                    },
                );
                worst = worst.max(change);
            }
        }
        if fresh { f32::INFINITY } else { worst }
    }
}

/// Linearises the springs a0 + i → a0 + o + i, i < len, of one family's row: their blocks,
/// directions and forces along them.
///
/// # Safety
/// The family's entries at a0..a0 + len must be the caller's alone; all indices in bounds.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
unsafe fn linearise_run(
    x: [&[f32]; 3],
    v: Option<[&[f32]; 3]>,
    rest: &[f32],
    out: SharedFamily,
    a0: usize,
    o: usize,
    len: usize,
    ks: f32,
    kd: f32,
    s: SystemScale,
) {
    // SAFETY: the caller's contract.
    let (b, e, push) =
        unsafe { (out.block.map(|p| raw_slice(p, a0, len)), out.e.map(|p| raw_slice(p, a0, len)), raw_slice(out.push, a0, len)) };
    let rest = &rest[a0..a0 + len];
    let (xa, xb) = (x.map(|c| &c[a0..a0 + len]), x.map(|c| &c[a0 + o..a0 + o + len]));
    let [b0, b1, b2, b3, b4, b5] = b;
    let [e0, e1, e2] = e;
    let mut store = |i: usize, dv: [f32; 3]| {
        let d = [xb[0][i] - xa[0][i], xb[1][i] - xa[1][i], xb[2][i] - xa[2][i]];
        let (block, along) = SpringBlock::new(d, dv, rest[i], ks, kd, s);
        let m = block.entries();
        (b0[i], b1[i], b2[i], b3[i], b4[i], b5[i]) = (m[0], m[1], m[2], m[3], m[4], m[5]);
        (e0[i], e1[i], e2[i], push[i]) = (block.e[0], block.e[1], block.e[2], along);
    };
    match v {
        Some(v) => {
            let (va, vb) = (v.map(|c| &c[a0..a0 + len]), v.map(|c| &c[a0 + o..a0 + o + len]));
            for i in 0..len {
                store(i, [vb[0][i] - va[0][i], vb[1][i] - va[1][i], vb[2][i] - va[2][i]]);
            }
        }
        None => {
            for i in 0..len {
                store(i, [0.0; 3]);
            }
        }
    }
}

/// Adds the blocks of the springs a0 + i → a0 + o + i into both ends' diagonals and, with
/// `forces`, their forces (push · e: + on the first end, − on the second). `apart`: the two
/// runs lie in different rows (dr > 0); otherwise they overlap and each is borrowed only for
/// its own loop.
///
/// # Safety
/// The particles of both runs must be the caller's alone; the family's entries at
/// a0..a0 + len must be written by no one meanwhile.
#[inline(always)]
unsafe fn add_run(family: SharedFamily, a0: usize, o: usize, len: usize, diagonal: SharedDiagonal, forces: Option<SharedSoa>, apart: bool) {
    // SAFETY: the caller's contract.
    let b = unsafe { family.block.map(|p| std::slice::from_raw_parts(p.add(a0) as *const f32, len)) };
    if apart {
        // SAFETY: the caller's contract; the two runs lie in different rows.
        let (da, db) = unsafe { (diagonal.range(a0, len), diagonal.range(a0 + o, len)) };
        for (c, (da, db)) in da.into_iter().zip(db).enumerate() {
            for i in 0..len {
                da[i] += b[c][i];
                db[i] += b[c][i];
            }
        }
    } else {
        for start in [a0, a0 + o] {
            // SAFETY: the caller's contract.
            let d = unsafe { diagonal.range(start, len) };
            for (c, d) in d.into_iter().enumerate() {
                for i in 0..len {
                    d[i] += b[c][i];
                }
            }
        }
    }
    if let Some(f) = forces {
        // SAFETY: the caller's contract.
        let (e, push) = unsafe {
            (
                family.e.map(|p| std::slice::from_raw_parts(p.add(a0) as *const f32, len)),
                std::slice::from_raw_parts(family.push.add(a0) as *const f32, len),
            )
        };
        for (start, sign) in [(a0, 1.0f32), (a0 + o, -1.0f32)] {
            // SAFETY: the caller's contract; each run is borrowed only for its own loop.
            let out = unsafe { f.range(start, len) };
            for (c, out) in out.into_iter().enumerate() {
                for i in 0..len {
                    out[i] += sign * push[i] * e[c][i];
                }
            }
        }
    }
}

/// y −= B x_other over the springs a0 + i → a0 + o + i of one family's row, on both ends.
///
/// # Safety
/// The particles of both runs must be the caller's alone in `y`.
#[inline(always)]
unsafe fn apply_run(x: [&[f32]; 3], family: &SystemFamily, a0: usize, o: usize, len: usize, free: &[f32], y: SharedSoa) {
    fn run(v: &[f32], start: usize, len: usize) -> &[f32] {
        &v[start..start + len]
    }
    let [b0, b1, b2, b3, b4, b5] = std::array::from_fn(|k| run(&family.block[k], a0, len));
    let (xa, xb) = (x.map(|c| run(c, a0, len)), x.map(|c| run(c, a0 + o, len)));
    let (fa, fb) = (run(free, a0, len), run(free, a0 + o, len));
    // For dr = 0 the runs of first and second particles overlap: each is borrowed only while
    // its own loop runs.
    for (start, from, mask) in [(a0, xb, fa), (a0 + o, xa, fb)] {
        // SAFETY: the caller's contract; the run is in bounds.
        let [yx, yy, yz] = unsafe { y.range(start, len) };
        for i in 0..len {
            let u = [from[0][i], from[1][i], from[2][i]];
            yx[i] -= (b0[i] * u[0] + b3[i] * u[1] + b4[i] * u[2]) * mask[i];
            yy[i] -= (b3[i] * u[0] + b1[i] * u[1] + b5[i] * u[2]) * mask[i];
            yz[i] -= (b4[i] * u[0] + b5[i] * u[1] + b2[i] * u[2]) * mask[i];
        }
    }
}
