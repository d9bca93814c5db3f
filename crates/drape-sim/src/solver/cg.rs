//! Preconditioned conjugate gradients (Shewchuk 1994, "An Introduction to the Conjugate
//! Gradient Method Without the Agonizing Pain", algorithm B3) on a [`BlockSystem`].

use glam::Vec3;

use super::BlockSystem;
use crate::incidence::Incidence;
use crate::parallel;
use crate::spring::Spring;

/// Scratch vectors, kept between solves so that a solve allocates nothing.
#[derive(Clone, Debug, Default)]
pub struct CgWorkspace {
    r: Vec<Vec3>,
    z: Vec<Vec3>,
    p: Vec<Vec3>,
    q: Vec<Vec3>,
    partials: Vec<f64>,
}

/// Outcome of a solve.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CgResult {
    /// Iterations taken.
    pub iterations: u32,
    /// Final ‖b − A x‖ / max(‖b‖, reference) (0 when b = 0).
    pub relative_residual: f32,
}

/// The system and its connectivity.
pub struct Problem<'a> {
    /// The matrix.
    pub system: &'a BlockSystem,
    /// Spring incidence (the sparsity pattern).
    pub incidence: &'a Incidence,
    /// The springs (their ends give the sparsity).
    pub springs: &'a [Spring],
    /// Rows fixed to their current value of x (pinned particles).
    pub constrained: &'a [bool],
}

#[inline]
fn dot(a: Vec3, b: Vec3) -> f64 {
    a.x as f64 * b.x as f64 + a.y as f64 * b.y as f64 + a.z as f64 * b.z as f64
}

/// Solves A x = b for the unconstrained rows, starting from `x` (warm start), until
/// ‖r‖ ≤ `tolerance` · max(‖b‖, `reference`) or `max_iterations`.
///
/// `reference` sets the scale below which a residual no longer matters (for the implicit
/// step: the impulse gravity gives in one step), so that a nearly balanced system — tiny b —
/// is not solved to a tolerance relative to noise.
pub fn solve(
    problem: &Problem,
    b: &[Vec3],
    x: &mut [Vec3],
    tolerance: f32,
    reference: f64,
    max_iterations: u32,
    ws: &mut CgWorkspace,
) -> CgResult {
    let n = b.len();
    for v in [&mut ws.r, &mut ws.z, &mut ws.p, &mut ws.q] {
        v.resize(n, Vec3::ZERO);
    }
    let CgWorkspace { r, z, p, q, partials } = ws;
    let apply = |x: &[Vec3], y: &mut [Vec3]| problem.system.apply(problem.incidence, problem.springs, problem.constrained, x, y);
    let free = |i: usize| !problem.constrained[i];

    let b_norm2 = parallel::sum(n, partials, |i| if free(i) { dot(b[i], b[i]) } else { 0.0 });
    if b_norm2 == 0.0 {
        parallel::for_each_mut(x, |i, x| {
            if free(i) {
                *x = Vec3::ZERO;
            }
        });
        return CgResult::default();
    }
    apply(x, q);
    parallel::for_each_mut(r, |i, r| *r = if free(i) { b[i] - q[i] } else { Vec3::ZERO });
    problem.system.precondition(r, z);
    p.copy_from_slice(z);
    let mut rz = parallel::sum(n, partials, |i| dot(r[i], z[i]));
    let scale2 = b_norm2.max(reference * reference);
    let threshold = (tolerance as f64).powi(2) * scale2;
    let mut r_norm2 = parallel::sum(n, partials, |i| dot(r[i], r[i]));
    let mut iterations = 0;
    while r_norm2 > threshold && iterations < max_iterations {
        apply(p, q);
        let pq = parallel::sum(n, partials, |i| dot(p[i], q[i]));
        if pq <= 0.0 {
            break; // not positive definite along p: keep the best iterate so far
        }
        let alpha = (rz / pq) as f32;
        parallel::for_each_mut2(x, r, |i, x, r| {
            *x += alpha * p[i];
            *r -= alpha * q[i];
        });
        problem.system.precondition(r, z);
        let rz_next = parallel::sum(n, partials, |i| dot(r[i], z[i]));
        let beta = (rz_next / rz) as f32;
        rz = rz_next;
        parallel::for_each_mut(p, |i, p| *p = z[i] + beta * *p);
        r_norm2 = parallel::sum(n, partials, |i| dot(r[i], r[i]));
        iterations += 1;
    }
    CgResult { iterations, relative_residual: (r_norm2 / scale2).sqrt() as f32 }
}

#[cfg(test)]
mod tests {
    use glam::Mat3;

    use super::*;
    use crate::solver::Row;

    #[test]
    fn cg_solves_a_spring_chain_system_to_tolerance() {
        // Chain 0-1-2-3 with coupling blocks 2I; diagonal 5I; row 0 constrained.
        let ends = [[0u32, 1], [1, 2], [2, 3]];
        let springs = ends.map(|[a, b]| Spring { a, b, rest: 1.0, kind: crate::SpringKind::Structural });
        let incidence = Incidence::build(4, ends.iter().copied());
        let diag = Mat3::from_diagonal(Vec3::splat(5.0));
        let mut system = BlockSystem::default();
        system.fit(4, 3);
        for row in &mut system.rows {
            *row = Row { diagonal: diag, inverse: diag.inverse() };
        }
        system.rows[0].inverse = Mat3::ZERO;
        system.coupling.fill(Mat3::from_diagonal(Vec3::splat(2.0)));
        let constrained = [true, false, false, false];
        let problem = Problem { system: &system, incidence: &incidence, springs: &springs, constrained: &constrained };
        let b = [Vec3::ZERO, Vec3::new(1.0, 2.0, 3.0), Vec3::new(-1.0, 0.5, 0.0), Vec3::new(0.0, 0.0, 4.0)];
        let mut x = [Vec3::ZERO; 4];
        let result = solve(&problem, &b, &mut x, 1e-6, 0.0, 50, &mut CgWorkspace::default());
        let mut ax = [Vec3::ZERO; 4];
        system.apply(&incidence, &springs, &constrained, &x, &mut ax);
        for i in 1..4 {
            assert!((ax[i] - b[i]).length() < 1e-4, "row {i}: {} vs {}", ax[i], b[i]);
        }
        assert!(result.iterations <= 4, "CG converges in at most n iterations per component");
    }
}
