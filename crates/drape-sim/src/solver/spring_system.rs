//! The implicit system of any cloth's springs (meshes, ropes, grids with springs added or
//! removed) in struct-of-arrays form: the generic counterpart of [`super::GridSystem`].
//!
//! Blocks are computed per spring and summed per particle through the spring incidence
//! table, in a fixed order, so results do not depend on the thread count.

use rayon::prelude::*;

use super::diagonal::{Diagonal, PARALLEL_PARTICLES, pieces};
use super::grid_system::SpringBlock;
use super::multigrid::SystemScale;
use crate::model::Model;
use crate::soa::{SharedSoa, Soa};

/// Per spring: its block and force factor; per particle: the diagonal.
#[derive(Clone, Debug, Default)]
pub struct SpringSystem {
    blocks: Vec<SpringBlock>,
    /// Force on the first particle along e.
    push: Vec<f32>,
    /// The diagonal blocks and which particles are free.
    pub diagonal: Diagonal,
}

impl SpringSystem {
    /// The system of `model`'s springs and fixed particles.
    pub fn new(model: &Model) -> Self {
        let blank = SpringBlock { e: [0.0; 3], alpha: 0.0, beta: 0.0 };
        SpringSystem {
            blocks: vec![blank; model.springs.len()],
            push: vec![0.0; model.springs.len()],
            diagonal: Diagonal::new(&model.fixed),
        }
    }

    /// As [`super::GridSystem::assemble`].
    pub fn assemble(&mut self, model: &Model, x: &Soa, v: Option<&Soa>, s: SystemScale, forces: Option<&mut Soa>) {
        let springs = &model.springs;
        let per_spring = |k: usize, (block, push): (&mut SpringBlock, &mut f32)| {
            let sp = springs[k];
            let (a, b) = (sp.a as usize, sp.b as usize);
            let m = model.materials.get(sp.kind);
            let d = (x.get(b) - x.get(a)).to_array();
            let dv = v.map_or([0.0; 3], |v| (v.get(b) - v.get(a)).to_array());
            let (new, along) = SpringBlock::new(d, dv, sp.rest, m.stiffness, m.damping, s);
            *block = new;
            *push = along;
        };
        if springs.len() < PARALLEL_PARTICLES {
            self.blocks.iter_mut().zip(self.push.iter_mut()).enumerate().for_each(|(k, p)| per_spring(k, p));
        } else {
            self.blocks.par_iter_mut().zip(self.push.par_iter_mut()).enumerate().for_each(|(k, p)| per_spring(k, p));
        }
        let incidence = model.spring_incidence();
        let (blocks, push) = (&self.blocks, &self.push);
        let diagonal = self.diagonal.shared();
        let out = forces.map(|f| {
            f.zero(model.particle_count());
            SharedSoa::new(f)
        });
        pieces(model.particle_count(), |start, end| {
            // SAFETY: each piece writes its own particles.
            let d = unsafe { diagonal.range(start, end - start) };
            for (k, i) in (start..end).enumerate() {
                let mut sum = [0.0f32; 6];
                let mut force = glam::Vec3::ZERO;
                for e in incidence.of(i) {
                    let s = e.element as usize;
                    let b = blocks[s].entries();
                    for c in 0..6 {
                        sum[c] += b[c];
                    }
                    let f = glam::Vec3::from_array(blocks[s].e) * push[s];
                    force += if e.slot == 0 { f } else { -f };
                }
                for c in 0..6 {
                    d[c][k] = sum[c];
                }
                if let Some(out) = out {
                    // SAFETY: as above.
                    unsafe { out.set(i, force) };
                }
            }
        });
    }

    /// y = A x (zero on constrained rows; constrained entries of x must be zero).
    pub fn apply(&self, model: &Model, x: &Soa, y: &mut Soa) {
        self.diagonal.times(x, y);
        let ys = SharedSoa::new(y);
        let (blocks, free, incidence, springs) = (&self.blocks, &self.diagonal.free, model.spring_incidence(), &model.springs);
        pieces(model.particle_count(), |start, end| {
            for (i, &free) in free.iter().enumerate().take(end).skip(start) {
                let mut sum = glam::Vec3::ZERO;
                for e in incidence.of(i) {
                    let s = springs[e.element as usize];
                    let other = if e.slot == 0 { s.b } else { s.a } as usize;
                    sum += glam::Vec3::from_array(blocks[e.element as usize].times(x.get(other).to_array()));
                }
                // SAFETY: each piece writes its own particles.
                unsafe { ys.set(i, ys.get(i) - sum * free) };
            }
        });
    }
}
