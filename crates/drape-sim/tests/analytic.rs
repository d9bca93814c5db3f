//! Drape against closed-form solutions of simple mechanics.

mod common;

use common::*;
use drape_sim::glam::Vec3;
use drape_sim::{ContactMaterial, IntegratorKind, Material, Materials, PinSpec, Plane, RopeSpec};

/// x(t) = x0 − ½ g t². Each Euler variant is off by at most ½ g h t (the one-step lag of
/// position behind velocity); we allow that plus 0.1 mm.
#[test]
fn free_fall_follows_half_g_t_squared() {
    let dt = 1.0 / 240.0;
    for kind in ALL {
        let mut sim = sim_of(grid(4, Plane::Xz, Vec3::new(0.0, 10.0, 0.0)), PinSpec::None, kind);
        no_air_no_colliders(&mut sim);
        sim.params.substeps = 4;
        run(&mut sim, dt, 240);
        let t = sim.time() as f32;
        let expected = 10.0 - 0.5 * 9.81 * t * t;
        let got = sim.diagnostics().center_of_mass.y;
        let tolerance = 0.5 * 9.81 * dt * t + 1e-4;
        assert!((got - expected).abs() <= tolerance, "{kind}: y = {got}, expected {expected} ± {tolerance}");
    }
}

/// Displacement of the free end of a pinned spring-mass, sampled every step.
fn oscillate(kind: IntegratorKind, material: Material, dt: f32, duration: f32) -> Vec<(f32, f32)> {
    let rest = 0.1;
    let mut sim = spring_mass(rest, 0.01, material, kind);
    sim.state.positions[1].x += 0.01;
    let mut trace = Vec::new();
    while sim.time() < duration as f64 {
        sim.step(dt).unwrap();
        trace.push((sim.time() as f32, sim.state.positions[1].x - rest));
    }
    trace
}

/// Times where the displacement crosses zero upwards, linearly interpolated.
fn upward_crossings(trace: &[(f32, f32)]) -> Vec<f32> {
    trace.windows(2).filter(|w| w[0].1 < 0.0 && w[1].1 >= 0.0).map(|w| w[0].0 + (w[1].0 - w[0].0) * (-w[0].1) / (w[1].1 - w[0].1)).collect()
}

/// T = 2π sqrt(m / ks) for a mass on an undamped spring, within 0.5 %.
#[test]
fn spring_mass_period_is_two_pi_sqrt_m_over_k() {
    let material = Material { stiffness: 10.0, damping: 0.0 };
    let expected = 2.0 * std::f32::consts::PI * (0.01f32 / 10.0).sqrt();
    for kind in [IntegratorKind::ForwardEuler, IntegratorKind::SymplecticEuler, IntegratorKind::BackwardEuler, IntegratorKind::Xpbd] {
        let crossings = upward_crossings(&oscillate(kind, material, 1.0 / 4000.0, 6.0 * expected));
        assert!(crossings.len() >= 5, "{kind}: {} crossings", crossings.len());
        let period = (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f32;
        assert!((period / expected - 1.0).abs() < 0.005, "{kind}: period {period}, expected {expected}");
    }
}

/// Amplitude decays as exp(−σ t) for a mass on a damped spring (damping ratio 0.05), with
/// σ = kd / 2m plus each method's leading-order numerical damping s · h ω² / 2: s = 0 for
/// symplectic Euler, −1 for forward Euler (it gains energy), +1 for backward Euler and for
/// XPBD (whose constraint update is implicit in the spring force). Fitted σ within 3 %.
#[test]
fn damped_oscillator_decays_at_kd_over_two_m() {
    let (ks, m) = (10.0f32, 0.01f32);
    let kd = 2.0 * 0.05 * (ks * m).sqrt();
    let material = Material { stiffness: ks, damping: kd };
    let dt = 1.0 / 4000.0;
    let numerical = dt * ks / m / 2.0;
    for (kind, sign) in [
        (IntegratorKind::SymplecticEuler, 0.0),
        (IntegratorKind::AdaptiveEuler, -1.0),
        (IntegratorKind::BackwardEuler, 1.0),
        (IntegratorKind::Xpbd, 1.0),
    ] {
        let expected_rate = kd / (2.0 * m) + sign * numerical;
        let trace = oscillate(kind, material, dt, 1.0);
        let peaks: Vec<(f32, f32)> =
            trace.windows(3).filter(|w| w[1].1 > w[0].1 && w[1].1 >= w[2].1 && w[1].1 > 0.0).map(|w| w[1]).collect();
        assert!(peaks.len() >= 4, "{kind}: {} peaks", peaks.len());
        let (first, last) = (peaks[0], peaks[peaks.len() - 1]);
        let rate = (first.1 / last.1).ln() / (last.0 - first.0);
        assert!((rate / expected_rate - 1.0).abs() < 0.03, "{kind}: decay rate {rate}, expected {expected_rate}");
    }
}

/// A flat cloth falling face-down under quadratic drag follows v(t) = v_t tanh(g t / v_t),
/// v_t = sqrt(2 m g / (rho c_d A)) (1.79 m/s for 0.2 kg, 1 m², rho = 1.225, c_d = 1); checked
/// at t = 0.5 and 1 s (where it is within 0.1 % of v_t), within 2 %, while it is still flat
/// (every particle within 1 cm of the mean height). Masses lumped by area give every
/// particle the same drag per unit mass, so the sheet does not cup (with equal masses the
/// edges, carrying half and a quarter of the interior's area, sagged and it fell 2–3 % fast).
/// (Later, a falling plate starts to tumble — a real instability — so the check stops at 1 s.)
#[test]
fn falling_flat_cloth_reaches_terminal_velocity() {
    let terminal = (2.0f32 * 0.2 * 9.81 / 1.225).sqrt();
    for (kind, substeps) in
        [(IntegratorKind::BackwardEuler, 4), (IntegratorKind::Bdf2, 1), (IntegratorKind::Xpbd, 16), (IntegratorKind::SymplecticEuler, 100)]
    {
        let mut sim = sim_of(grid(16, Plane::Xz, Vec3::new(0.0, 20.0, 0.0)), PinSpec::None, kind);
        sim.model.environment.ground.enabled = false;
        sim.model.environment.sphere.enabled = false;
        sim.model.materials = Materials::uniform(Material { stiffness: 2000.0, damping: 0.5 });
        sim.params.substeps = substeps;
        for _ in 0..2 {
            run(&mut sim, 1.0 / 240.0, 120);
            let t = sim.time() as f32;
            let expected = terminal * (9.81 * t / terminal).tanh();
            let speed = -sim.diagnostics().momentum.y / sim.model.total_mass();
            assert!((speed / expected - 1.0).abs() < 0.02, "{kind}: {speed} m/s at {t} s, expected {expected}");
            let mean = sim.state.positions.iter().map(|p| p.y).sum::<f32>() / sim.state.positions.len() as f32;
            let spread = sim.state.positions.iter().map(|p| (p.y - mean).abs()).fold(0.0f32, f32::max);
            assert!(spread < 0.01, "{kind}: the sheet cupped by {spread} m at {t} s");
        }
    }
}

/// A body dropped onto the ground with restitution e rises to e² of its drop height (±2 %),
/// heights measured from where it touches: the cloth's thickness above the ground.
#[test]
fn bounce_rises_to_e_squared_of_drop_height() {
    let e = 0.5f32;
    for kind in ALL {
        let apex = bounce_apex(kind, |env| env.ground.contact = ContactMaterial { friction: 0.0, restitution: e }, 0.0);
        assert!((apex / (e * e) - 1.0).abs() < 0.02, "{kind}: apex ratio {apex}, expected {}", e * e);
    }
}

/// A cloth sliding on the ground decelerates at mu g (±1 %).
#[test]
fn sliding_cloth_decelerates_at_mu_g() {
    let mu = 0.3f32;
    for kind in ALL {
        let (v, expected) = slide(kind, mu, |env| env.ground.contact = ContactMaterial { friction: mu, restitution: 0.0 }, 0.0);
        assert!((v / expected - 1.0).abs() < 0.01, "{kind}: v = {v}, expected {expected}");
    }
}

/// A chain hanging between two pins at equal height settles on the catenary
/// y = a cosh(x / a) + c with 2 a sinh(s / 2a) = L; every particle within 5 mm of it
/// (span 1 m, length 1.2 m, 40 links).
#[test]
fn hanging_rope_settles_on_the_catenary() {
    let (span, length) = (1.0f32, 1.2f32);
    let rope = RopeSpec { start: Vec3::new(-0.5, 2.0, 0.0), end: Vec3::new(0.5, 2.0, 0.0), segments: 40, length: Some(length), mass: 0.1 };
    let mut sim = sim_of(rope.build().unwrap(), PinSpec::Ends, IntegratorKind::BackwardEuler);
    no_air_no_colliders(&mut sim);
    sim.model.environment.air.damping = 2.0;
    sim.model.materials.structural = Material { stiffness: 1.0e5, damping: 1.0 };
    sim.model.materials.bending = Material { stiffness: 0.0, damping: 0.0 };
    run(&mut sim, 1.0 / 240.0, 240 * 8);
    let a = catenary_parameter(span, length);
    let lowest = a * (span / (2.0 * a)).cosh();
    for p in &sim.state.positions {
        let expected = 2.0 - (lowest - a * (p.x / a).cosh());
        assert!((p.y - expected).abs() < 0.005, "particle at x = {}: y = {}, catenary {}", p.x, p.y, expected);
    }
}

/// Solves 2 a sinh(s / 2a) = L for a by bisection.
fn catenary_parameter(span: f32, length: f32) -> f32 {
    let f = |a: f64| 2.0 * a * (span as f64 / (2.0 * a)).sinh() - length as f64;
    let (mut lo, mut hi) = (0.01f64, 100.0f64);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if f(mid) > 0.0 { lo = mid } else { hi = mid }
    }
    (0.5 * (lo + hi)) as f32
}
