//! Conservation laws.

mod common;

use common::*;
use drape_sim::glam::Vec3;
use drape_sim::{IntegratorKind, Material, Materials, PinSpec, Plane, SimError};

/// With gravity, air and contacts off and nothing pinned, spring forces are internal: they sum
/// to zero and total momentum stays at its initial value (to 1e-4 of Σ m |v|; backward Euler's
/// error is bounded by its CG residual, run here at 1e-6, and BDF2's by its Newton tolerance,
/// run here at a strain error of 1e-6 (the unbalanced force a step leaves is what changes the
/// momentum, and the tolerance bounds it); XPBD's by f32 rounding of positions
/// amplified by 1/h, so the unconditionally stable methods run without substeps while the
/// explicit ones need 16 for stability).
#[test]
fn internal_forces_conserve_momentum() {
    for kind in ALL {
        let mut sim = sim_of(grid(6, Plane::Xy, Vec3::ZERO), PinSpec::None, kind);
        vacuum(&mut sim);
        sim.model.materials = Materials::uniform(Material { stiffness: 50.0, damping: 0.05 });
        sim.params.substeps = if kind.unconditionally_stable() { 1 } else { 16 };
        sim.params.cg_tolerance = 1e-6;
        sim.params.tolerance = 1e-6;
        sim.params.max_iterations = 100;
        let mut rng = Lcg(7);
        for v in &mut sim.state.velocities {
            *v = rng.vec3() * 0.5;
        }
        let p0 = sim.diagnostics().momentum;
        let scale: f32 = sim.model.mass.iter().zip(&sim.state.velocities).map(|(m, v)| m * v.length()).sum();
        run(&mut sim, 1.0 / 240.0, 200);
        let drift = (sim.diagnostics().momentum - p0).length();
        assert!(drift < 1e-4 * scale, "{kind}: momentum drifted by {drift} (scale {scale})");
    }
}

/// Σ f over particles of the spring forces is zero to rounding.
#[test]
fn spring_forces_sum_to_zero() {
    let mut sim = sim_of(grid(8, Plane::Xy, Vec3::ZERO), PinSpec::None, IntegratorKind::SymplecticEuler);
    vacuum(&mut sim);
    let mut rng = Lcg(3);
    for (x, v) in sim.state.positions.iter_mut().zip(&mut sim.state.velocities) {
        *x += rng.vec3() * 0.01;
        *v = rng.vec3();
    }
    let mut buffers = drape_sim::forces::ForceBuffers::default();
    let s = &sim;
    drape_sim::forces::accumulate(
        &s.model,
        &s.state.positions,
        &s.state.velocities,
        &s.control,
        drape_sim::forces::ForceSet::ALL,
        &mut buffers,
    );
    let sum: Vec3 = buffers.total.iter().sum();
    let largest = buffers.total.iter().map(|f| f.length()).fold(0.0, f32::max);
    assert!(sum.length() < 1e-5 * largest * buffers.total.len() as f32, "Σf = {sum}, largest {largest}");
}

/// Undamped cloth swinging under gravity for 10⁴ steps: symplectic Euler's total energy stays
/// within 1 % of m g L of its initial value; forward Euler at the same step gains energy
/// (more than 10 % of m g L, or is stopped as unstable).
#[test]
fn symplectic_energy_stays_bounded_while_forward_euler_grows() {
    let setup = |kind| {
        let mut sim = sim_of(grid(8, Plane::Xz, Vec3::new(0.0, 1.0, 0.0)), PinSpec::UpperEdge, kind);
        no_air_no_colliders(&mut sim);
        sim.model.materials = Materials::uniform(Material { stiffness: 50.0, damping: 0.0 });
        sim
    };
    let scale = 0.2 * 9.81 * 1.0;
    let dt = 1.0 / 1000.0;

    let mut symplectic = setup(IntegratorKind::SymplecticEuler);
    let e0 = symplectic.diagnostics().total_energy();
    let mut worst = 0.0f64;
    for _ in 0..10_000 {
        symplectic.step(dt).unwrap();
        worst = worst.max((symplectic.diagnostics().total_energy() - e0).abs());
    }
    assert!(worst < 0.01 * scale, "symplectic energy error {worst} J (scale {scale} J)");

    let mut forward = setup(IntegratorKind::ForwardEuler);
    let mut outcome = Ok(());
    for _ in 0..10_000 {
        if let Err(e) = forward.step(dt) {
            outcome = Err(e);
            break;
        }
    }
    match outcome {
        Err(SimError::Unstable { .. }) => {}
        Err(e) => panic!("unexpected error {e}"),
        Ok(()) => {
            let gain = forward.diagnostics().total_energy() - e0;
            assert!(gain > 0.1 * scale, "forward Euler energy gain only {gain} J");
        }
    }
}
