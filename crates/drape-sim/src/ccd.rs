//! Continuous collision detection's time of coplanarity (Provot 1997; Bridson, Fedkiw &
//! Anderson 2002, §4): four points moving linearly over a step are coplanar where the cubic
//! f(t) = ((x₁ − x₀) × (x₂ − x₀)) · (x₃ − x₀) vanishes. A vertex meets a triangle, or an edge
//! an edge, only at such a time.

use glam::Vec3;

/// The times t in [0, 1], in increasing order, at which the points `start[k] + t (end[k] −
/// start[k])` are coplanar (at most three; `f` changes sign at each, or touches zero at an
/// end). Computed in f64: the cubic's coefficients are products of three differences.
pub fn coplanar_times(start: [Vec3; 4], end: [Vec3; 4]) -> ([f32; 3], usize) {
    let s = start.map(|p| p.as_dvec3());
    let e = end.map(|p| p.as_dvec3());
    let relative = |k: usize| (s[k] - s[0], (e[k] - e[0]) - (s[k] - s[0]));
    let ((a0, a1), (b0, b1), (c0, c1)) = (relative(1), relative(2), relative(3));
    let cubic = [
        a0.cross(b0).dot(c0),
        a1.cross(b0).dot(c0) + a0.cross(b1).dot(c0) + a0.cross(b0).dot(c1),
        a1.cross(b1).dot(c0) + a1.cross(b0).dot(c1) + a0.cross(b1).dot(c1),
        a1.cross(b1).dot(c1),
    ];
    let f = |t: f64| ((cubic[3] * t + cubic[2]) * t + cubic[1]) * t + cubic[0];
    let df = |t: f64| (3.0 * cubic[3] * t + 2.0 * cubic[2]) * t + cubic[1];
    // Split [0, 1] where f' = 3 c₃ t² + 2 c₂ t + c₁ vanishes: f is monotonic in between.
    let mut cuts = [0.0, 1.0, 1.0, 1.0];
    let mut count = 1;
    for root in quadratic_roots(3.0 * cubic[3], 2.0 * cubic[2], cubic[1]) {
        if root > 0.0 && root < 1.0 {
            cuts[count] = root;
            count += 1;
        }
    }
    cuts[count] = 1.0;
    cuts[1..count].sort_by(f64::total_cmp);
    let mut times = [0.0f32; 3];
    let mut found = 0;
    for k in 0..count {
        let (lo, hi) = (cuts[k], cuts[k + 1]);
        let (flo, fhi) = (f(lo), f(hi));
        if found == 3 || flo * fhi > 0.0 || (flo == 0.0 && k > 0) {
            continue;
        }
        if flo == 0.0 {
            times[found] = lo as f32;
            found += 1;
            continue;
        }
        times[found] = monotonic_root(f, df, lo, hi, flo) as f32;
        found += 1;
    }
    (times, found)
}

/// Widest bracket [`monotonic_root`] leaves: below an f32 ulp of times near 1 (2⁻²⁴), which is
/// all its callers keep of a time.
const TIME_RESOLUTION: f64 = 1.0 / (1u64 << 26) as f64;

/// The root of `f` in [lo, hi], where `f` is monotonic and changes sign (`flo` = f(lo) ≠ 0):
/// Newton's method from the bracket's middle, kept inside the bracket that every evaluation
/// narrows, falling back to bisection where a Newton step would leave it or gain too little
/// (a safeguarded Newton, as `rtsafe` of Numerical Recipes §9.4); to [`TIME_RESOLUTION`].
/// About four evaluations where bisection took forty.
fn monotonic_root(f: impl Fn(f64) -> f64, df: impl Fn(f64) -> f64, mut lo: f64, mut hi: f64, flo: f64) -> f64 {
    let mut t = 0.5 * (lo + hi);
    for _ in 0..64 {
        let ft = f(t);
        if ft == 0.0 {
            return t;
        }
        if (ft > 0.0) == (flo > 0.0) {
            lo = t
        } else {
            hi = t
        }
        if hi - lo <= TIME_RESOLUTION {
            break;
        }
        let newton = t - ft / df(t);
        let step = (newton - t).abs();
        t = if newton > lo && newton < hi { newton } else { 0.5 * (lo + hi) };
        if step <= 0.25 * TIME_RESOLUTION {
            return t;
        }
    }
    0.5 * (lo + hi)
}

/// Real roots of a t² + b t + c (none, one or two; any order).
fn quadratic_roots(a: f64, b: f64, c: f64) -> impl Iterator<Item = f64> {
    let mut roots = [f64::NAN; 2];
    if a.abs() < 1e-300 {
        if b.abs() > 1e-300 {
            roots[0] = -c / b;
        }
    } else {
        let discriminant = b * b - 4.0 * a * c;
        if discriminant >= 0.0 {
            let q = -0.5 * (b + b.signum() * discriminant.sqrt());
            roots = [q / a, if q != 0.0 { c / q } else { f64::NAN }];
        }
    }
    roots.into_iter().filter(|r| r.is_finite())
}

/// `start` moved towards `end` by the fraction `t`.
pub fn at_time(start: [Vec3; 4], end: [Vec3; 4], t: f32) -> [Vec3; 4] {
    [0, 1, 2, 3].map(|k| start[k].lerp(end[k], t))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_point_falling_through_a_triangle_is_coplanar_when_it_crosses() {
        let triangle = [Vec3::ZERO, Vec3::X, Vec3::Z];
        let start = [triangle[0], triangle[1], triangle[2], Vec3::new(0.2, 0.3, 0.2)];
        let end = [triangle[0], triangle[1], triangle[2], Vec3::new(0.2, -0.1, 0.2)];
        let (times, count) = coplanar_times(start, end);
        assert_eq!(count, 1);
        assert!((times[0] - 0.75).abs() < 1e-6, "{times:?}");
        let (_, none) = coplanar_times(start, [end[0], end[1], end[2], Vec3::new(0.2, 0.1, 0.2)]);
        assert_eq!(none, 0);
    }

    /// Cubics with chosen roots — simple, close together, triple, at the ends — give every
    /// root in [0, 1] to within f32 rounding, and none other.
    #[test]
    fn monotonic_roots_are_found_to_f32_precision() {
        let cases: &[&[f64]] =
            &[&[0.3], &[0.1, 0.5, 0.9], &[0.25, 0.2500001, 0.7], &[0.4, 0.4, 0.4], &[0.999999, 2.0, -1.0], &[1e-7, 0.6, 3.0]];
        for &roots in cases {
            for scale in [1e-12, 1.0, 1e9] {
                let f = |t: f64| scale * roots.iter().map(|r| t - r).product::<f64>();
                let df = |t: f64| (f(t + 1e-9) - f(t - 1e-9)) / 2e-9;
                for &root in roots.iter().filter(|r| (0.0..=1.0).contains(*r)) {
                    // A bracket around this root alone, as the cuts at f' = 0 give.
                    let others = roots.iter().filter(|r| (**r - root).abs() > 1e-12);
                    let lo = others.clone().filter(|r| **r < root).fold(0.0f64, |a, r| a.max(0.5 * (r + root)));
                    let hi = others.filter(|r| **r > root).fold(1.0f64, |a, r| a.min(0.5 * (r + root)));
                    if f(lo) == 0.0 || f(lo) * f(hi) > 0.0 {
                        continue;
                    }
                    let t = monotonic_root(f, df, lo, hi, f(lo));
                    assert!((t - root).abs() < 1e-6, "roots {roots:?} × {scale}: {t} for {root}");
                }
            }
        }
    }

    #[test]
    fn a_turning_triangle_meets_a_still_point_at_each_coplanar_time() {
        // The triangle's far corner moves from above the point's height to below and back
        // is not linear; a corner going down through the point's plane is: one crossing.
        let start = [Vec3::ZERO, Vec3::X, Vec3::new(0.0, 1.0, 1.0), Vec3::new(0.1, 0.0, 0.5)];
        let end = [Vec3::ZERO, Vec3::X, Vec3::new(0.0, -1.0, 1.0), Vec3::new(0.1, 0.0, 0.5)];
        let (times, count) = coplanar_times(start, end);
        assert_eq!(count, 1);
        assert!((times[0] - 0.5).abs() < 1e-6, "{times:?}");
    }
}
