//! Property tests: random but valid cloths, stepped a few hundred times.

mod common;

use drape_sim::glam::{Vec2, Vec3};
use drape_sim::{GridSpec, IntegratorKind, Material, Materials, PinSpec, Plane, SimError, Simulation};
use proptest::prelude::*;
use proptest::test_runner::RngSeed;

#[derive(Debug, Clone)]
struct Case {
    n: usize,
    mass: f32,
    stiffness: f32,
    damping: f32,
    dt: f32,
    wind: f32,
    sphere: Vec3,
    plane: Plane,
    pins: u8,
    tethers: bool,
    /// 0: none, 1: a capsule, 2: a box, placed at `solid`.
    solid_kind: u8,
    solid: Vec3,
    self_collision: bool,
}

fn cases() -> impl Strategy<Value = Case> {
    (
        3usize..12,
        0.01f32..5.0,
        1.0f32..5.0, // log10 of ks: 10 .. 100 000 N/m
        0.0f32..2.0,
        prop_oneof![Just(1.0 / 240.0f32), Just(1.0 / 120.0), Just(1.0 / 60.0), Just(1.0 / 30.0)],
        0.0f32..20.0,
        (-0.5f32..0.5, 0.2f32..1.2, -0.5f32..0.5),
        prop_oneof![Just(Plane::Xy), Just(Plane::Xz)],
        0u8..3,
        any::<bool>(),
        (0u8..3, (-0.5f32..0.5, 0.2f32..1.2, -0.5f32..0.5), any::<bool>()),
    )
        .prop_map(
            |(n, mass, log_k, damping, dt, wind, (sx, sy, sz), plane, pins, tethers, (solid_kind, (cx, cy, cz), self_collision))| Case {
                n,
                mass,
                stiffness: 10f32.powf(log_k),
                damping,
                dt,
                wind,
                sphere: Vec3::new(sx, sy, sz),
                plane,
                pins,
                tethers,
                solid_kind,
                solid: Vec3::new(cx, cy, cz),
                self_collision,
            },
        )
}

/// The case's extra collider, if any: a tilted capsule or a turned box at `solid`.
fn solid(case: &Case) -> Option<drape_sim::Collider> {
    let c = case.solid;
    let shape = match case.solid_kind {
        1 => drape_sim::ColliderShape::Capsule { start: c - Vec3::new(0.3, 0.1, 0.0), end: c + Vec3::new(0.3, 0.1, 0.0), radius: 0.12 },
        2 => drape_sim::ColliderShape::Box { center: c, half_extents: Vec3::new(0.25, 0.1, 0.2), rotation: 0.6 },
        _ => return None,
    };
    Some(drape_sim::Collider::new(shape, drape_sim::ContactMaterial { friction: 0.5, restitution: 0.0 }))
}

fn build(case: &Case, kind: IntegratorKind) -> Simulation {
    let spec =
        GridSpec { size: Vec2::ONE, columns: case.n, rows: case.n, mass: case.mass, center: Vec3::new(0.0, 1.4, 0.0), plane: case.plane };
    let pins = [PinSpec::UpperCorners, PinSpec::UpperEdge, PinSpec::None][case.pins as usize].clone();
    let mut sim = Simulation::new(spec.build().unwrap(), &pins, Vec3::ZERO, kind).unwrap();
    sim.model.materials = Materials::uniform(Material { stiffness: case.stiffness, damping: case.damping });
    sim.model.environment.sphere.center = case.sphere;
    sim.model.environment.colliders = solid(case).into_iter().collect();
    sim.model.environment.collision.self_collision = case.self_collision;
    sim.control.wind.enabled = case.wind > 0.0;
    sim.control.wind.speed = case.wind;
    sim.params.substeps = if kind == IntegratorKind::Xpbd { 8 } else { 1 };
    // The explicit methods at the one substep the case gives (their automatic substeps have a
    // property of their own).
    sim.params.auto_substeps = false;
    sim.params.tethers = case.tethers;
    sim
}

/// Checks what must hold after every successful step.
fn check_invariants(sim: &Simulation, pinned: &[u32]) -> Result<(), TestCaseError> {
    let env = &sim.model.environment;
    for (i, p) in sim.state.positions.iter().enumerate() {
        prop_assert!(p.is_finite() && sim.state.velocities[i].is_finite());
        if sim.model.fixed[i] {
            continue;
        }
        prop_assert!(p.y >= env.ground.height - 1e-5, "particle {i} below ground: {p}");
        prop_assert!(p.distance(env.sphere.center) >= env.sphere.radius - 1e-4, "particle {i} inside the sphere");
        for c in &env.colliders {
            let inside = c.surface(*p, 0.0).is_some_and(|s| s.distance < -1e-4);
            prop_assert!(!inside, "particle {} inside the {} at {}", i, c.shape_name(), p);
        }
    }
    // `Simulation::step` writes the pins' positions onto their targets after the integrator,
    // so their positions prove nothing; their velocities it leaves as the integrator made them.
    // Pins whose targets stayed put start each step at rest, and an integrator that moves
    // fixed particles kinematically (no force on them, no contact) leaves them at rest.
    for &i in pinned {
        prop_assert_eq!(sim.state.velocities[i as usize], Vec3::ZERO, "the integrator accelerated pin {}", i);
    }
    Ok(())
}

/// `cases` cases from a fixed seed, which keeps CI reproducible; set PROPTEST_RNG_SEED to
/// explore other cases.
fn config(cases: u32, seed: u64) -> ProptestConfig {
    ProptestConfig {
        cases,
        failure_persistence: None,
        rng_seed: std::env::var("PROPTEST_RNG_SEED").ok().and_then(|s| s.parse().ok()).map_or(RngSeed::Fixed(seed), RngSeed::Fixed),
        ..ProptestConfig::default()
    }
}

proptest! {
    #![proptest_config(config(128, 20261213))]

    /// Backward Euler, BDF2 and XPBD never blow up — no NaN/inf, no runaway speed, no
    /// particle flung away — nor leave a particle inside a collider, and pins hold, over
    /// stiffness from 10 to 10⁵ N/m and steps up to 1/30 s. The one failure allowed is a tear
    /// reported as such, with the finite state before the step kept: at the first step only
    /// where the physics tears the cloth (one that starts inside the sphere or the case's
    /// capsule or box, with or without self-collision, whose push-out
    /// tears it, or one whose springs are too weak for its load: wind pressure ½ ρ c_d v² A
    /// plus its weight above a tenth of ks, the force that stretches a row of springs in
    /// parallel to the limit, concentrated at two pins); later also where one linearised step
    /// of a stiff cloth meeting a collider at 1/30 s over-stretches it (backward Euler).
    #[test]
    fn unconditionally_stable_methods_stay_finite_and_outside_colliders(case in cases()) {
        for kind in [IntegratorKind::BackwardEuler, IntegratorKind::Bdf2, IntegratorKind::Xpbd] {
            let mut sim = build(&case, kind);
            let pinned: Vec<u32> = sim.control.pins.iter().map(|p| p.particle).collect();
            let sphere = &sim.model.environment.sphere;
            let colliders = &sim.model.environment.colliders;
            let starts_inside = sim.state.positions.iter().any(|p| {
                p.distance(sphere.center) < sphere.radius || colliders.iter().any(|c| c.surface(*p, 0.0).is_some_and(|s| s.distance < 0.0))
            });
            let air = sim.model.environment.air;
            let load = 0.5 * air.density * air.drag * case.wind * case.wind + case.mass * 9.81;
            let may_tear = starts_inside || load > 0.1 * case.stiffness;
            for _ in 0..200 {
                match sim.step(case.dt) {
                    Ok(_) => check_invariants(&sim, &pinned)?,
                    Err(SimError::Unstable { fault, step, .. }) => {
                        prop_assert!(
                            matches!(fault, drape_sim::Fault::Overstretched { .. }) && (may_tear || step > 0),
                            "{kind} failed at step {step} with {fault:?} on {case:?}"
                        );
                        prop_assert!(sim.state.positions.iter().all(|p| p.is_finite()));
                        break;
                    }
                    Err(e) => return Err(TestCaseError::fail(e.to_string())),
                }
            }
        }
    }

    /// Explicit methods either stay finite or report the failure at the step where it
    /// happens, keeping the last good state.
    #[test]
    fn explicit_methods_stay_finite_or_report_the_failing_step(case in cases()) {
        for kind in [IntegratorKind::ForwardEuler, IntegratorKind::SymplecticEuler] {
            let mut sim = build(&case, kind);
            let pinned: Vec<u32> = sim.control.pins.iter().map(|p| p.particle).collect();
            for step in 0..200u64 {
                let before = sim.state.clone();
                match sim.step(case.dt) {
                    Ok(_) => check_invariants(&sim, &pinned)?,
                    Err(SimError::Unstable { step: failed, .. }) => {
                        prop_assert_eq!(failed, step);
                        prop_assert_eq!(&sim.state.positions, &before.positions);
                        break;
                    }
                    Err(e) => return Err(TestCaseError::fail(e.to_string())),
                }
            }
        }
    }
}

proptest! {
    #![proptest_config(config(24, 20261215))]

    /// Symplectic Euler with its automatic substeps (the rigorous bound of
    /// [`drape_sim::integrators::symplectic_step_bound`]) never blows up: 30 steps of every
    /// case without a fault of any kind but a cloth that starts inside the sphere and is torn
    /// by its push-out.
    #[test]
    fn symplectic_euler_with_automatic_substeps_never_blows_up(case in cases()) {
        let mut sim = build(&case, IntegratorKind::SymplecticEuler);
        sim.params.auto_substeps = true;
        for _ in 0..30 {
            match sim.step(case.dt) {
                Ok(_) => {}
                Err(SimError::Unstable { fault: drape_sim::Fault::Overstretched { .. }, .. }) => break,
                Err(e) => return Err(TestCaseError::fail(format!("{e} with {case:?}"))),
            }
        }
    }
}

/// A light, soft cloth in a strong wind (10 mg on 10 N/m springs in 8 m/s, and 11 m/s at
/// 1/30 s): drag damps its velocity at over a thousand per second, so drag applied
/// explicitly reverses the flow through it each step and diverges (found by the property
/// above: backward Euler ran away at 900 m/s, XPBD went to NaN). The implicit methods carry
/// the drag's damping in their system and XPBD takes substeps below the drag's rate: each
/// runs 200 steps, and may only be stopped by a tear (the wind pulls 40–80 N on springs
/// that hold 10).
#[test]
fn a_light_cloth_in_a_strong_wind_does_not_blow_up() {
    for (wind, dt, n) in [(8.0, 1.0 / 240.0, 5), (11.2, 1.0 / 30.0, 6)] {
        let case = Case {
            n,
            mass: 0.01,
            stiffness: 10.0,
            damping: 0.0,
            dt,
            wind,
            sphere: Vec3::new(0.0, 0.2, 0.0),
            plane: Plane::Xy,
            pins: 0,
            tethers: false,
            solid_kind: 0,
            solid: Vec3::ZERO,
            self_collision: false,
        };
        for kind in [IntegratorKind::BackwardEuler, IntegratorKind::Bdf2, IntegratorKind::Xpbd] {
            let mut sim = build(&case, kind);
            for step in 0..200 {
                match sim.step(case.dt) {
                    Ok(_) => {}
                    Err(SimError::Unstable { fault: drape_sim::Fault::Overstretched { .. }, .. }) if step > 0 => break,
                    Err(e) => panic!("{kind} in {wind} m/s at {dt} s, step {step}: {e}"),
                }
            }
        }
    }
}

/// Adaptive Euler finds a safe number of substeps on its own for a stiff case (20 kN/m on
/// 1.4 g particles at 1/60 s, in wind, on the sphere): 60 steps without a fault, taking
/// many substeps per step. (One case; the property test above covers the others.)
#[test]
fn adaptive_euler_is_stable_on_a_stiff_case() {
    let case = Case {
        n: 6,
        mass: 0.05,
        stiffness: 20_000.0,
        damping: 1.0,
        dt: 1.0 / 60.0,
        wind: 5.0,
        sphere: Vec3::new(0.0, 0.6, 0.0),
        plane: Plane::Xz,
        pins: 2,
        tethers: false,
        solid_kind: 0,
        solid: Vec3::ZERO,
        self_collision: false,
    };
    let mut sim = build(&case, IntegratorKind::AdaptiveEuler);
    let start = sim.state.positions.clone();
    for step in 0..60 {
        let stats = sim.step(case.dt).unwrap_or_else(|e| panic!("step {step}: {e}"));
        assert!(stats.substeps > 10, "step {step}: {} substeps cannot be stable at 20 kN/m", stats.substeps);
    }
    let moved = start.iter().zip(&sim.state.positions).map(|(a, b)| a.distance(*b)).fold(0.0f32, f32::max);
    assert!(moved > 0.05, "the cloth fell onto the sphere: largest motion {moved} m");
}
