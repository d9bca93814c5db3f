//! Vectors per particle as struct-of-arrays: three `f32` arrays, so that loops over
//! particles or over a grid's rows are straight loops over contiguous slices that the
//! compiler vectorises.

use glam::Vec3;
use rayon::prelude::*;

use crate::parallel;

/// Three `f32` arrays: x, y and z of one vector per particle.
#[derive(Debug, Default)]
pub struct Soa {
    /// x components.
    pub x: Vec<f32>,
    /// y components.
    pub y: Vec<f32>,
    /// z components.
    pub z: Vec<f32>,
}

impl Clone for Soa {
    fn clone(&self) -> Self {
        Soa { x: self.x.clone(), y: self.y.clone(), z: self.z.clone() }
    }

    /// Reuses the allocations (the derived version would allocate anew).
    fn clone_from(&mut self, source: &Self) {
        self.x.clone_from(&source.x);
        self.y.clone_from(&source.y);
        self.z.clone_from(&source.z);
    }
}

impl Soa {
    /// Copies `v` in (reusing the allocation; in parallel for large inputs).
    pub fn load(&mut self, v: &[Vec3]) {
        for c in [&mut self.x, &mut self.y, &mut self.z] {
            c.resize(v.len(), 0.0);
        }
        let (x, y, z) = (&mut self.x[..], &mut self.y[..], &mut self.z[..]);
        let copy = |start: usize, (x, y, z): (&mut [f32], &mut [f32], &mut [f32])| {
            for (k, p) in v[start..start + x.len()].iter().enumerate() {
                (x[k], y[k], z[k]) = (p.x, p.y, p.z);
            }
        };
        if v.len() < parallel::PARALLEL_MIN_ITEMS {
            copy(0, (x, y, z));
        } else {
            let chunks = x.par_chunks_mut(parallel::CHUNK).zip(y.par_chunks_mut(parallel::CHUNK)).zip(z.par_chunks_mut(parallel::CHUNK));
            chunks.enumerate().for_each(|(c, ((x, y), z))| copy(c * parallel::CHUNK, (x, y, z)));
        }
    }

    /// Copies out into `v` (in parallel for large inputs).
    pub fn store(&self, v: &mut [Vec3]) {
        parallel::for_each_mut(v, |i, p| *p = Vec3::new(self.x[i], self.y[i], self.z[i]));
    }

    /// `n` vectors, keeping the values of the first ones (reusing the allocation): for arrays
    /// that are written before they are read.
    pub fn resize(&mut self, n: usize) {
        for c in [&mut self.x, &mut self.y, &mut self.z] {
            c.resize(n, 0.0);
        }
    }

    /// `n` zero vectors (reusing the allocation).
    pub fn zero(&mut self, n: usize) {
        for c in [&mut self.x, &mut self.y, &mut self.z] {
            c.clear();
            c.resize(n, 0.0);
        }
    }

    /// Vector i.
    #[inline]
    pub fn get(&self, i: usize) -> Vec3 {
        Vec3::new(self.x[i], self.y[i], self.z[i])
    }

    /// Sets vector i.
    #[inline]
    pub fn set(&mut self, i: usize, v: Vec3) {
        (self.x[i], self.y[i], self.z[i]) = (v.x, v.y, v.z);
    }
}

/// Raw pointers to the three arrays of a [`Soa`], for tasks that write disjoint parts of it.
#[derive(Clone, Copy)]
pub(crate) struct SharedSoa {
    x: *mut f32,
    y: *mut f32,
    z: *mut f32,
}

// SAFETY: a `SharedSoa` is only read or written through its `unsafe` methods, whose callers
// guarantee that concurrent tasks touch disjoint index ranges (or only read).
unsafe impl Send for SharedSoa {}
// SAFETY: as for `Send`.
unsafe impl Sync for SharedSoa {}

impl SharedSoa {
    pub(crate) fn new(soa: &mut Soa) -> Self {
        SharedSoa { x: soa.x.as_mut_ptr(), y: soa.y.as_mut_ptr(), z: soa.z.as_mut_ptr() }
    }

    /// Vector i.
    ///
    /// # Safety
    /// `i` must be in bounds and written by no one else meanwhile.
    #[inline(always)]
    pub(crate) unsafe fn get(self, i: usize) -> Vec3 {
        // SAFETY: the caller's contract.
        unsafe { Vec3::new(*self.x.add(i), *self.y.add(i), *self.z.add(i)) }
    }

    /// Sets vector i.
    ///
    /// # Safety
    /// `i` must be in bounds and touched by no one else meanwhile.
    #[inline(always)]
    pub(crate) unsafe fn set(self, i: usize, v: Vec3) {
        // SAFETY: the caller's contract.
        unsafe { (*self.x.add(i), *self.y.add(i), *self.z.add(i)) = (v.x, v.y, v.z) }
    }

    /// The three component slices of `start..start + len`, to read.
    ///
    /// # Safety
    /// The range must be in bounds and written by no one while the slices live.
    pub(crate) unsafe fn read<'a>(self, start: usize, len: usize) -> [&'a [f32]; 3] {
        // SAFETY: the caller's contract.
        unsafe { [self.x, self.y, self.z].map(|p| std::slice::from_raw_parts(p.add(start) as *const f32, len)) }
    }

    /// The three component slices of `start..start + len`.
    ///
    /// # Safety
    /// The range must be in bounds and touched by no one else while the slices live.
    pub(crate) unsafe fn range<'a>(self, start: usize, len: usize) -> [&'a mut [f32]; 3] {
        // SAFETY: the caller's contract.
        unsafe { [raw_slice(self.x, start, len), raw_slice(self.y, start, len), raw_slice(self.z, start, len)] }
    }
}

/// # Safety
/// `ptr[start..start + len]` must be in bounds and not aliased for the slice's lifetime.
pub(crate) unsafe fn raw_slice<'a>(ptr: *mut f32, start: usize, len: usize) -> &'a mut [f32] {
    // SAFETY: the caller's contract.
    unsafe { std::slice::from_raw_parts_mut(ptr.add(start), len) }
}

/// `if c { a } else { b }` as a bit blend, with no branch: loops over slices that use it
/// vectorise. (LLVM turns a plain `if` whose other arm is costly — a division, a square root —
/// into a branch per element, which no loop vectoriser can handle.) Both arms are evaluated.
#[inline(always)]
pub fn select(c: bool, a: f32, b: f32) -> f32 {
    let mask = (c as u32).wrapping_neg();
    f32::from_bits((a.to_bits() & mask) | (b.to_bits() & !mask))
}
