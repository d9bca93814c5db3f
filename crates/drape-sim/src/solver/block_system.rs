//! A symmetric block-sparse matrix with the sparsity of the spring graph.

use glam::{Mat3, Vec3};

use crate::incidence::Incidence;
use crate::parallel;
use crate::spring::Spring;

/// One row's diagonal block and its inverse (the block-Jacobi preconditioner).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Row {
    /// A_ii.
    pub diagonal: Mat3,
    /// A_ii⁻¹, or zero for a constrained row.
    pub inverse: Mat3,
}

impl Default for Row {
    fn default() -> Self {
        Row { diagonal: Mat3::IDENTITY, inverse: Mat3::ZERO }
    }
}

/// A = diag(rows) − Σ_springs (B_s at (a, b) and (b, a)), with constrained rows and columns
/// removed (their entries of any product are zero).
///
/// Products are gathered row by row through the spring incidence table: no atomics, fixed
/// order, parallel for large systems.
#[derive(Clone, Debug, Default)]
pub struct BlockSystem {
    /// Diagonal blocks.
    pub rows: Vec<Row>,
    /// Symmetric coupling block B_s of each spring; A_ab = A_ba = -B_s.
    pub coupling: Vec<Mat3>,
}

impl BlockSystem {
    /// Sizes the system without reallocating when sizes match.
    pub fn fit(&mut self, particles: usize, springs: usize) {
        self.rows.resize(particles, Row::default());
        self.coupling.resize(springs, Mat3::ZERO);
    }

    /// y = A x, with y_i = 0 on constrained rows and constrained x_j ignored.
    pub fn apply(&self, incidence: &Incidence, springs: &[Spring], constrained: &[bool], x: &[Vec3], y: &mut [Vec3]) {
        parallel::for_each_mut(y, |i, y| {
            if constrained[i] {
                *y = Vec3::ZERO;
                return;
            }
            let mut sum = self.rows[i].diagonal * x[i];
            for e in incidence.of(i) {
                let s = &springs[e.element as usize];
                let other = if e.slot == 0 { s.b } else { s.a } as usize;
                if !constrained[other] {
                    sum -= self.coupling[e.element as usize] * x[other];
                }
            }
            *y = sum;
        });
    }

    /// z = P r with P the block-Jacobi preconditioner.
    pub fn precondition(&self, r: &[Vec3], z: &mut [Vec3]) {
        parallel::for_each_mut(z, |i, z| *z = self.rows[i].inverse * r[i]);
    }
}
