//! Preconditioned conjugate gradients on struct-of-arrays vectors (Shewchuk 1994, "An
//! Introduction to the Conjugate Gradient Method Without the Agonizing Pain", algorithm B3).

use crate::parallel;
use crate::soa::Soa;

/// Scratch vectors, kept between solves so that a solve allocates nothing.
#[derive(Clone, Debug, Default)]
pub struct PcgWorkspace {
    r: Soa,
    z: Soa,
    p: Soa,
    q: Soa,
    partials: Vec<f64>,
}

/// Outcome of a solve.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PcgResult {
    /// Iterations taken.
    pub iterations: u32,
    /// Final ‖b − A x‖ / max(‖b‖, floor) (0 when b = 0).
    pub relative_residual: f32,
}

/// Σ a_i · b_i in f64, in a fixed order.
pub fn dot(a: &Soa, b: &Soa, partials: &mut Vec<f64>) -> f64 {
    parallel::sum(a.x.len(), partials, |i| a.x[i] as f64 * b.x[i] as f64 + a.y[i] as f64 * b.y[i] as f64 + a.z[i] as f64 * b.z[i] as f64)
}

/// y += alpha x.
fn axpy(alpha: f32, x: &Soa, y: &mut Soa) {
    for (y, x) in [(&mut y.x, &x.x), (&mut y.y, &x.y), (&mut y.z, &x.z)] {
        parallel::for_each_mut(y, |i, y| *y += alpha * x[i]);
    }
}

/// Solves A x = b from the initial `x` until ‖r‖ ≤ `tolerance` · max(‖b‖, `floor`) or
/// `max_iterations`, with A applied by `apply` and the preconditioner (symmetric positive
/// definite; both zero on constrained rows) by `precondition`. `floor` sets the scale below
/// which a residual no longer matters (for an implicit step, the cloth's weight), so that a
/// nearly balanced system — tiny b — is not solved to a tolerance relative to noise.
#[allow(clippy::too_many_arguments)]
pub fn solve(
    apply: &mut dyn FnMut(&Soa, &mut Soa),
    precondition: &mut dyn FnMut(&Soa, &mut Soa),
    b: &Soa,
    x: &mut Soa,
    tolerance: f32,
    floor: f64,
    max_iterations: u32,
    ws: &mut PcgWorkspace,
) -> PcgResult {
    let n = b.x.len();
    let PcgWorkspace { r, z, p, q, partials } = ws;
    for v in [&mut *r, &mut *z, &mut *p, &mut *q] {
        v.resize(n);
    }
    let b2 = dot(b, b, partials);
    if b2 == 0.0 {
        x.zero(n);
        return PcgResult::default();
    }
    apply(x, q);
    for (r, (b, q)) in [(&mut r.x, (&b.x, &q.x)), (&mut r.y, (&b.y, &q.y)), (&mut r.z, (&b.z, &q.z))] {
        parallel::for_each_mut(r, |i, r| *r = b[i] - q[i]);
    }
    precondition(r, z);
    p.clone_from(z);
    let mut rz = dot(r, z, partials);
    let scale2 = b2.max(floor * floor);
    let threshold = (tolerance as f64).powi(2) * scale2;
    let mut r2 = dot(r, r, partials);
    let mut iterations = 0;
    while r2 > threshold && iterations < max_iterations {
        apply(p, q);
        let pq = dot(p, q, partials);
        if pq <= 0.0 || rz <= 0.0 {
            break; // not positive definite along p: keep the iterate so far
        }
        let alpha = (rz / pq) as f32;
        axpy(alpha, p, x);
        axpy(-alpha, q, r);
        iterations += 1;
        r2 = dot(r, r, partials);
        if r2 <= threshold || iterations >= max_iterations {
            break;
        }
        precondition(r, z);
        let rz_next = dot(r, z, partials);
        let beta = (rz_next / rz) as f32;
        rz = rz_next;
        for (p, z) in [(&mut p.x, &z.x), (&mut p.y, &z.y), (&mut p.z, &z.z)] {
            parallel::for_each_mut(p, |i, p| *p = z[i] + beta * *p);
        }
    }
    PcgResult { iterations, relative_residual: (r2 / scale2).sqrt() as f32 }
}
