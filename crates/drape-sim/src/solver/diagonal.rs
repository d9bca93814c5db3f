//! The diagonal blocks of an implicit system, for block-Jacobi smoothing and preconditioning.

use rayon::prelude::*;

use crate::soa::{SharedSoa, Soa, raw_slice};

/// Below this many particles the per-particle passes of a system run on the calling thread.
/// A pass over a system's blocks (a dozen springs per particle) is heavier than the plain
/// loops of [`crate::parallel::PARALLEL_MIN_ITEMS`]: on two threads, 4096 made BDF2 on the
/// benchmark 13–16 % faster at N = 64 and 128 than 16384 did, while 1024 made N = 32 twice
/// as slow (the threads' wake-ups outweigh its passes). Which blocks a pass splits into does
/// not depend on the threads, so the results are the same bits either way.
pub const PARALLEL_PARTICLES: usize = 4096;

/// Symmetric 3 × 3 diagonal blocks d_i (xx, yy, zz, xy, xz, yz), their inverses, and which
/// particles are free (constrained rows have d_i = I and a zero inverse).
#[derive(Clone, Debug, Default)]
pub struct Diagonal {
    /// 1 for free particles, 0 for constrained ones.
    pub free: Vec<f32>,
    blocks: [Vec<f32>; 6],
    inverse: [Vec<f32>; 6],
}

/// Raw views of the six arrays of the blocks, for passes whose parts write disjoint particles.
#[derive(Clone, Copy)]
pub struct SharedDiagonal([*mut f32; 6]);
// SAFETY: the views are only used through `unsafe` methods whose callers guarantee that
// concurrent parts touch disjoint particles.
unsafe impl Send for SharedDiagonal {}
// SAFETY: as for `Send`.
unsafe impl Sync for SharedDiagonal {}

impl SharedDiagonal {
    /// The six component slices of particles `start..start + len`.
    ///
    /// # Safety
    /// The range must be in bounds and touched by no one else while the slices live.
    #[inline(always)]
    pub unsafe fn range<'a>(self, start: usize, len: usize) -> [&'a mut [f32]; 6] {
        // SAFETY: the caller's contract.
        self.0.map(|p| unsafe { raw_slice(p, start, len) })
    }
}

/// Runs `f(start, end)` over pieces of `0..n` (in parallel when large).
pub fn pieces(n: usize, f: impl Fn(usize, usize) + Sync + Send) {
    if n < PARALLEL_PARTICLES {
        f(0, n);
    } else {
        let chunk = crate::parallel::CHUNK;
        (0..n.div_ceil(chunk)).into_par_iter().for_each(|c| f(c * chunk, ((c + 1) * chunk).min(n)));
    }
}

impl Diagonal {
    /// Blocks for particles of which `fixed` are constrained.
    pub fn new(fixed: &[bool]) -> Self {
        let n = fixed.len();
        Diagonal {
            free: fixed.iter().map(|&f| if f { 0.0 } else { 1.0 }).collect(),
            blocks: std::array::from_fn(|_| vec![0.0; n]),
            inverse: std::array::from_fn(|_| vec![0.0; n]),
        }
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.free.len()
    }

    /// True when there are none.
    pub fn is_empty(&self) -> bool {
        self.free.is_empty()
    }

    /// Zeroes every block (before the springs are summed into them).
    pub fn clear(&mut self) {
        for b in &mut self.blocks {
            b.fill(0.0);
        }
    }

    /// The blocks, to sum into.
    pub fn shared(&mut self) -> SharedDiagonal {
        SharedDiagonal(std::array::from_fn(|k| self.blocks[k].as_mut_ptr()))
    }

    /// Block i.
    pub fn block(&self, i: usize) -> [f32; 6] {
        std::array::from_fn(|k| self.blocks[k][i])
    }

    /// Adds `inertia(i)` I to each free particle's block and inverts it; constrained rows get
    /// the identity and a zero inverse.
    pub fn finish(&mut self, inertia: impl Fn(usize) -> f32 + Sync + Send) {
        let (d, inv) = (self.shared(), SharedDiagonal(std::array::from_fn(|k| self.inverse[k].as_mut_ptr())));
        let free = &self.free;
        pieces(free.len(), |start, end| {
            // SAFETY: each piece holds its own particles.
            let (mut d, inv) = unsafe { (d.range(start, end - start), inv.range(start, end - start)) };
            for (k, i) in (start..end).enumerate() {
                if free[i] == 0.0 {
                    for (c, value) in [1.0, 1.0, 1.0, 0.0, 0.0, 0.0].into_iter().enumerate() {
                        d[c][k] = value;
                        inv[c][k] = 0.0;
                    }
                    continue;
                }
                let m = inertia(i);
                for row in d.iter_mut().take(3) {
                    row[k] += m;
                }
                let inverse = symmetric_inverse(std::array::from_fn(|c| d[c][k]));
                for c in 0..6 {
                    inv[c][k] = inverse[c];
                }
            }
        });
    }

    /// Adds the symmetric block `m` (xx, yy, zz, xy, xz, yz) to particle `i`'s, before
    /// [`Diagonal::finish`] inverts them.
    pub fn accumulate(&mut self, i: usize, m: [f32; 6]) {
        for (k, value) in m.into_iter().enumerate() {
            self.blocks[k][i] += value;
        }
    }

    /// Makes particle `i`'s inverse the pseudo-inverse of its block restricted to the plane
    /// (or line) orthogonal to the orthonormal `basis` (its constrained directions):
    /// F (F d F + Σ e eᵀ)⁻¹ F with F = I − Σ e eᵀ — for a filtered system S A S, the block
    /// Jacobi step that F d⁻¹ F only approximates (and overshoots where d couples the
    /// constrained direction to the others). An empty basis restores d⁻¹.
    pub fn constrain(&mut self, i: usize, basis: &[glam::Vec3]) {
        if self.free[i] == 0.0 {
            return;
        }
        let inverse = if basis.is_empty() {
            symmetric_inverse(self.block(i))
        } else {
            let [xx, yy, zz, xy, xz, yz] = self.block(i);
            let d = glam::Mat3::from_cols_array(&[xx, xy, xz, xy, yy, yz, xz, yz, zz]);
            let projector: glam::Mat3 = basis.iter().map(|e| glam::Mat3::from_cols(*e * e.x, *e * e.y, *e * e.z)).sum();
            let f = glam::Mat3::IDENTITY - projector;
            let m = f * d * f + projector;
            let inv = f * m.inverse() * f;
            [inv.x_axis.x, inv.y_axis.y, inv.z_axis.z, inv.y_axis.x, inv.z_axis.x, inv.z_axis.y]
        };
        for (k, value) in inverse.into_iter().enumerate() {
            self.inverse[k][i] = value;
        }
    }

    /// Adds `extra` I to the block of particle `i` (if free) and inverts it again.
    pub fn add(&mut self, i: usize, extra: f32) {
        if self.free[i] == 0.0 {
            return;
        }
        for k in 0..3 {
            self.blocks[k][i] += extra;
        }
        let inverse = symmetric_inverse(self.block(i));
        for (k, value) in inverse.into_iter().enumerate() {
            self.inverse[k][i] = value;
        }
    }

    /// y = D x on free rows, 0 on constrained ones.
    pub fn times(&self, x: &Soa, y: &mut Soa) {
        y.resize(self.len());
        let (blocks, free) = (&self.blocks, &self.free);
        update(self.len(), y, |i, _| {
            let q = symmetric_times(std::array::from_fn(|c| blocks[c][i]), [x.x[i], x.y[i], x.z[i]]);
            q.map(|q| q * free[i])
        });
    }

    /// z = ω D⁻¹ r (zero on constrained rows).
    pub fn jacobi(&self, omega: f32, r: &Soa, z: &mut Soa) {
        z.resize(self.len());
        let inverse = &self.inverse;
        update(self.len(), z, |i, _| symmetric_times(std::array::from_fn(|c| inverse[c][i]), [r.x[i], r.y[i], r.z[i]]).map(|q| omega * q));
    }

    /// z += ω D⁻¹ (r − t), with t = A z computed by the caller: one damped block-Jacobi sweep.
    pub fn relax_with(&self, omega: f32, r: &Soa, t: &Soa, z: &mut Soa) {
        let inverse = &self.inverse;
        update(self.len(), z, |i, zi| {
            let residual = [r.x[i] - t.x[i], r.y[i] - t.y[i], r.z[i] - t.z[i]];
            let q = symmetric_times(std::array::from_fn(|c| inverse[c][i]), residual);
            std::array::from_fn(|c| zi[c] + omega * q[c])
        });
    }
}

/// out_i = f(i, out_i) for every particle, in vectorised pieces.
#[inline(always)]
fn update(n: usize, out: &mut Soa, f: impl Fn(usize, [f32; 3]) -> [f32; 3] + Sync + Send) {
    let shared = SharedSoa::new(out);
    pieces(n, |start, end| {
        // SAFETY: each piece writes its own particles.
        let [ox, oy, oz] = unsafe { shared.range(start, end - start) };
        crate::simd::wide(
            #[inline(always)]
            || {
                for (k, i) in (start..end).enumerate() {
                    [ox[k], oy[k], oz[k]] = f(i, [ox[k], oy[k], oz[k]]);
                }
            },
        )
    });
}

/// A symmetric 3 × 3 matrix (xx, yy, zz, xy, xz, yz) times u.
#[inline(always)]
pub fn symmetric_times(m: [f32; 6], u: [f32; 3]) -> [f32; 3] {
    let [xx, yy, zz, xy, xz, yz] = m;
    [xx * u[0] + xy * u[1] + xz * u[2], xy * u[0] + yy * u[1] + yz * u[2], xz * u[0] + yz * u[1] + zz * u[2]]
}

/// The inverse of a symmetric positive definite 3 × 3 matrix (xx, yy, zz, xy, xz, yz), by
/// cofactors.
#[inline(always)]
pub fn symmetric_inverse(m: [f32; 6]) -> [f32; 6] {
    let [a, d, f, b, c, e] = m; // [[a b c] [b d e] [c e f]]
    let (ca, cb, cc) = (d * f - e * e, c * e - b * f, b * e - c * d);
    let det = a * ca + b * cb + c * cc;
    let inv = if det != 0.0 { 1.0 / det } else { 0.0 };
    [ca * inv, (a * f - c * c) * inv, (a * d - b * b) * inv, cb * inv, cc * inv, (b * c - a * e) * inv]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The constrained inverse is the pseudo-inverse of the block on the free directions:
    /// for a free-direction u, inverse · (F d F) u = u, and it maps nothing into the
    /// constrained directions.
    #[test]
    fn a_constrained_inverse_inverts_the_block_on_the_free_directions() {
        let mut d = Diagonal::new(&[false]);
        d.accumulate(0, [4.0, 3.0, 5.0, 0.5, -0.25, 1.0]);
        d.finish(|_| 0.0);
        let n = glam::Vec3::new(0.3, 1.0, -0.2).normalize();
        d.constrain(0, &[n]);
        let [xx, yy, zz, xy, xz, yz] = d.block(0);
        let block = glam::Mat3::from_cols_array(&[xx, xy, xz, xy, yy, yz, xz, yz, zz]);
        let [a, b, c, e, f, g] = std::array::from_fn::<f32, 6, _>(|k| d.inverse[k][0]);
        let inverse = glam::Mat3::from_cols_array(&[a, e, f, e, b, g, f, g, c]);
        let projector = glam::Mat3::IDENTITY - glam::Mat3::from_cols(n * n.x, n * n.y, n * n.z);
        for u in [glam::Vec3::X, glam::Vec3::Y, glam::Vec3::Z] {
            let u = projector * u;
            let back = inverse * (projector * block * projector * u);
            assert!((back - u).length() < 1e-5, "{back} against {u}");
            assert!(n.dot(inverse * u).abs() < 1e-6);
        }
        d.constrain(0, &[]);
        assert_eq!(std::array::from_fn::<f32, 6, _>(|k| d.inverse[k][0]), symmetric_inverse(d.block(0)));
    }

    #[test]
    fn symmetric_inverse_inverts() {
        let m = [4.0, 3.0, 5.0, 0.5, -0.25, 1.0];
        let inv = symmetric_inverse(m);
        for (axis, u) in [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]].into_iter().enumerate() {
            let back = symmetric_times(m, symmetric_times(inv, u));
            for k in 0..3 {
                assert!((back[k] - u[k]).abs() < 1e-6, "axis {axis}: {back:?}");
            }
        }
    }
}
