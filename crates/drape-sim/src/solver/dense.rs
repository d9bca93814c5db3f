//! A dense Cholesky factorisation for the coarsest level of a multigrid hierarchy.
//!
//! The coarsest system has at most a few dozen particles (a hundred unknowns), where a dense
//! factorisation in `f64` costs less than a few iterations of anything else. Written here
//! because it is twenty lines (Golub & Van Loan 2013, algorithm 4.2.1) and a linear-algebra
//! crate would add minutes to every clean build for them.

use super::grid_system::GridSystem;
use crate::soa::Soa;

/// L with A = L Lᵀ, stored densely (row-major lower triangle), for a [`GridSystem`] whose
/// constrained rows and columns are replaced by the identity.
#[derive(Clone, Debug, Default)]
pub struct DenseCholesky {
    n: usize,
    l: Vec<f64>,
    free: Vec<f32>,
    /// Scratch for the substitutions.
    y: Vec<f64>,
}

impl DenseCholesky {
    /// Factors `system` (3 unknowns per particle).
    pub fn factor(&mut self, system: &GridSystem) {
        let particles = system.len();
        let n = 3 * particles;
        self.n = n;
        self.free.clone_from(&system.diagonal.free);
        let a = &mut self.l;
        a.clear();
        a.resize(n * n, 0.0);
        let at = |i: usize, p: usize, j: usize, q: usize| (3 * i + p) * n + 3 * j + q;
        let index = |k: usize| [(0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)][k];
        for i in 0..particles {
            let d = system.diagonal.block(i);
            for (k, &value) in d.iter().enumerate() {
                let (p, q) = index(k);
                a[at(i, p, i, q)] = value as f64;
                a[at(i, q, i, p)] = value as f64;
            }
        }
        let free = &self.free;
        system.for_each_block(|i, j, entries| {
            if free[i] == 0.0 || free[j] == 0.0 {
                return;
            }
            for (k, &value) in entries.iter().enumerate() {
                let (p, q) = index(k);
                for (r, c) in [(i, j), (j, i)] {
                    a[at(r, p, c, q)] -= value as f64;
                    if p != q {
                        a[at(r, q, c, p)] -= value as f64;
                    }
                }
            }
        });
        for j in 0..n {
            let mut d = a[j * n + j];
            for k in 0..j {
                d -= a[j * n + k] * a[j * n + k];
            }
            let d = d.max(f64::MIN_POSITIVE).sqrt();
            a[j * n + j] = d;
            for i in j + 1..n {
                let mut s = a[i * n + j];
                for k in 0..j {
                    s -= a[i * n + k] * a[j * n + k];
                }
                a[i * n + j] = s / d;
            }
        }
    }

    /// x = A⁻¹ b (zero on constrained particles).
    pub fn solve(&mut self, b: &Soa, x: &mut Soa) {
        let (n, l, y) = (self.n, &self.l, &mut self.y);
        let component = |v: &Soa, k: usize| [v.x[k / 3], v.y[k / 3], v.z[k / 3]][k % 3];
        y.clear();
        y.extend((0..n).map(|k| (component(b, k) * self.free[k / 3]) as f64));
        for i in 0..n {
            let mut s = y[i];
            for k in 0..i {
                s -= l[i * n + k] * y[k];
            }
            y[i] = s / l[i * n + i];
        }
        for i in (0..n).rev() {
            let mut s = y[i];
            for k in i + 1..n {
                s -= l[k * n + i] * y[k];
            }
            y[i] = s / l[i * n + i];
        }
        x.resize(n / 3);
        for p in 0..n / 3 {
            let f = self.free[p];
            x.set(p, glam::Vec3::new(y[3 * p] as f32 * f, y[3 * p + 1] as f32 * f, y[3 * p + 2] as f32 * f));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solver::grid_system::SystemFamily;
    use crate::solver::multigrid::SystemScale;
    use crate::spring::{Materials, SpringKind};
    use glam::Vec3;

    #[test]
    fn dense_solve_inverts_a_constrained_grid_system() {
        // A 3 × 2 grid of structural springs, the first particle constrained, linearised at a
        // stretched, tilted shape.
        let (columns, rows) = (3, 2);
        let rest = |dr: usize, dc: isize| {
            vec![1.0f32; columns * rows]
                .into_iter()
                .enumerate()
                .map(|(a, l)| {
                    let (r, c) = (a / columns, (a % columns) as isize);
                    if r + dr < rows && c + dc >= 0 && c + dc < columns as isize { l } else { f32::NAN }
                })
                .collect::<Vec<_>>()
        };
        let families = vec![
            SystemFamily::new(SpringKind::Structural, 0, 1, rest(0, 1), 1.0),
            SystemFamily::new(SpringKind::Structural, 1, 0, rest(1, 0), 1.0),
        ];
        let mut fixed = vec![false; 6];
        fixed[0] = true;
        let mut system = GridSystem::new(columns, rows, families, &fixed);
        let mut x = Soa::default();
        x.load(&(0..6).map(|i| Vec3::new((i % 3) as f32 * 1.2, (i / 3) as f32 * 1.1, 0.1 * i as f32)).collect::<Vec<_>>());
        let s = SystemScale { inertia: 1.0, damping: 0.0, stiffness: 0.5 };
        system.assemble(&x, None, &Materials::default(), s, None);
        system.diagonal.finish(|_| 1.5);
        let mut chol = DenseCholesky::default();
        chol.factor(&system);
        let mut b = Soa::default();
        b.load(&[Vec3::ONE, Vec3::new(1.0, 2.0, 3.0), Vec3::new(-1.0, 0.5, 0.0), Vec3::new(0.0, 0.0, 4.0), Vec3::X, Vec3::Y]);
        let mut solution = Soa::default();
        chol.solve(&b, &mut solution);
        let mut back = Soa::default();
        system.apply(&solution, &mut back);
        assert_eq!(solution.get(0), Vec3::ZERO);
        for i in 1..6 {
            assert!((back.get(i) - b.get(i)).length() < 1e-4, "row {i}: {} vs {}", back.get(i), b.get(i));
        }
    }
}
