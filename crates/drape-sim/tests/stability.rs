//! Stability claims and the safety net.

mod common;

use common::*;
use drape_sim::glam::Vec3;
use drape_sim::{Fault, IntegratorKind, Material, Materials, PinSpec, Plane, SimError, Simulation};

/// A 16 × 16 cloth, 0.2 kg, flat at 1 m, pinned at two corners, ks = 5000 N/m.
fn stiff_cloth(kind: IntegratorKind) -> Simulation {
    let mut sim = sim_of(grid(16, Plane::Xz, Vec3::new(0.0, 1.0, 0.0)), PinSpec::UpperCorners, kind);
    sim.model.environment.sphere.enabled = false;
    sim.model.materials = Materials {
        structural: Material { stiffness: 5000.0, damping: 0.2 },
        shear: Material { stiffness: 5000.0, damping: 0.2 },
        bending: Material { stiffness: 500.0, damping: 0.02 },
    };
    sim
}

/// At dt = 1/60 s, forward Euler blows up on this cloth within a few steps and the blow-up is
/// reported (not drawn); backward Euler and XPBD (10 substeps of its own) run the full 2 s,
/// finite, with the final largest structural stretch under 10 %.
#[test]
fn implicit_and_fast_methods_stay_stable_where_forward_euler_explodes() {
    let dt = 1.0 / 60.0;
    let mut forward = stiff_cloth(IntegratorKind::ForwardEuler);
    let error = (0..120).find_map(|_| forward.step(dt).err()).expect("forward Euler must blow up at dt = 1/60");
    assert!(matches!(error, SimError::Unstable { .. }), "{error}");
    assert!(forward.state.positions.iter().all(|p| p.is_finite()), "state before the failed step is kept");

    for (kind, substeps) in [(IntegratorKind::BackwardEuler, 1), (IntegratorKind::Xpbd, 10)] {
        let mut sim = stiff_cloth(kind);
        sim.params.substeps = substeps;
        run(&mut sim, dt, 120);
        let d = sim.diagnostics();
        assert!(sim.state.positions.iter().chain(&sim.state.velocities).all(|v| v.is_finite()));
        assert!(d.max_stretch < 0.10, "{kind}: final stretch {}", d.max_stretch);
        assert!(d.center_of_mass.y < 0.9, "{kind}: the cloth swung down ({})", d.center_of_mass);
    }
}

/// A failed step leaves the state as it was before the step, every later step reports the
/// same failure, and reset clears it.
#[test]
fn failure_keeps_last_good_state_until_reset() {
    let mut sim = stiff_cloth(IntegratorKind::SymplecticEuler);
    // Symplectic Euler at 1/30 s on this cloth is far past its stability bound: it fails
    // within a few steps (bounded, so that a method that never fails fails the test instead
    // of hanging it).
    let before = (0..1000)
        .find_map(|_| {
            let snapshot = sim.state.clone();
            sim.step(1.0 / 30.0).is_err().then_some(snapshot)
        })
        .expect("symplectic Euler at 1/30 s on a stiff cloth fails within 1000 steps");
    assert_eq!(sim.state.positions, before.positions);
    let again = sim.step(1.0 / 30.0).unwrap_err();
    assert_eq!(Some(&again), sim.failure());
    sim.reset();
    assert!(sim.failure().is_none());
    sim.step(1.0 / 6000.0).unwrap();
}

/// NaN injected into the state is caught at the step where it appears and names the particle.
#[test]
fn non_finite_state_is_reported_with_the_particle() {
    let mut sim = stiff_cloth(IntegratorKind::BackwardEuler);
    sim.state.velocities[37] = Vec3::new(f32::NAN, 0.0, 0.0);
    match sim.step(1.0 / 60.0) {
        Err(SimError::Unstable { fault: Fault::NonFinite { .. }, step: 0, .. }) => {}
        other => panic!("expected a non-finite fault, got {other:?}"),
    }
}

/// Zero, negative and NaN time steps are refused.
#[test]
fn invalid_time_steps_are_refused() {
    let mut sim = stiff_cloth(IntegratorKind::Xpbd);
    for dt in [0.0, -1.0, f32::NAN, f32::INFINITY] {
        assert!(matches!(sim.step(dt), Err(SimError::InvalidTimeStep(_))), "dt = {dt}");
    }
}

/// The adaptive integrator picks enough substeps to stay stable where fixed forward Euler
/// with one substep explodes.
#[test]
fn adaptive_euler_chooses_stable_substeps() {
    let mut sim = stiff_cloth(IntegratorKind::AdaptiveEuler);
    let stats = sim.step(1.0 / 60.0).unwrap();
    assert!(stats.substeps > 50, "{} substeps", stats.substeps);
    run(&mut sim, 1.0 / 60.0, 29);
    assert!(sim.diagnostics().max_stretch < 0.1);
}
