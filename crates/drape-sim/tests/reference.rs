//! The fast paths against the plain reference steps ([`drape_sim::reference`]): bit for bit on
//! a cloth given as a mesh (the generic paths do the reference's arithmetic in its order),
//! within a derived rounding bound on a grid (whose vectorised passes sum the spring forces in
//! another order). Small cloths, so that these also run under Miri (see the README).

mod common;

use common::*;
use drape_sim::glam::Vec3;
use drape_sim::{Grab, Integrator, IntegratorKind, MeshSpec, PinSpec, Plane, Simulation, State, reference};

/// Side of the test cloths: small for Miri, large enough for every spring family.
const N: usize = if cfg!(miri) { 5 } else { 12 };
/// Steps compared.
const STEPS: usize = if cfg!(miri) { 2 } else { 20 };
/// The step: 1/60 s, or under Miri one short enough for the explicit methods' stability
/// bound to ask only a few substeps (at 1/60 s they take a thousand).
const DT: f32 = if cfg!(miri) { 1.0 / 6000.0 } else { 1.0 / 60.0 };

/// A cloth hanging from two corners, with everything a step can meet on: air damping and drag
/// in a wind, the ground and the sphere just below it, a grab pulling a free corner. As a grid
/// (`mesh = false`) or the same cloth given as a triangle mesh.
fn scene(mesh: bool, kind: IntegratorKind) -> Simulation {
    let blueprint = grid(N, Plane::Xz, Vec3::new(0.0, 0.3, 0.0));
    let blueprint = if mesh {
        MeshSpec { positions: blueprint.positions.clone(), triangles: blueprint.model.triangles.clone(), uv: Vec::new(), mass: 0.2 }
            .build()
            .unwrap()
    } else {
        blueprint
    };
    let mut sim = sim_of(blueprint, PinSpec::Indices(vec![0, N as u32 - 1]), kind);
    let env = &mut sim.model.environment;
    env.air.damping = 0.5;
    env.ground.enabled = true;
    env.sphere.enabled = true;
    env.sphere.center = Vec3::new(0.0, 0.0, 0.2);
    env.sphere.radius = 0.25;
    sim.control.wind_velocity = Vec3::new(1.0, 0.0, 2.0);
    sim.control.grab = Some(Grab { particle: (N * N - 1) as u32, target: Vec3::new(0.6, 0.1, 0.6), stiffness: 5.0, damping: 0.01 });
    sim
}

/// The fast integrator's states after each of [`STEPS`] steps of the scene, and the substeps it took.
fn fast(sim: &Simulation, integrator: &mut dyn Integrator) -> Vec<(State, u32)> {
    let mut state = sim.state.clone();
    (0..STEPS)
        .map(|_| {
            let stats = integrator.step(&sim.model, &mut state, &sim.control, &sim.params, DT);
            (state.clone(), stats.substeps)
        })
        .collect()
}

fn bits(state: &State) -> Vec<u32> {
    state.positions.iter().chain(&state.velocities).flat_map(|p| p.to_array().map(f32::to_bits)).collect()
}

/// The particles moved, some by at least a tenth of a free fall over the run (a step that did
/// nothing would agree with anything).
fn assert_moved(sim: &Simulation, state: &State) {
    let fall = sim.state.positions.iter().zip(&state.positions).map(|(a, b)| a.distance(*b)).fold(0.0, f32::max);
    let t = STEPS as f32 * DT;
    assert!(fall > 0.1 * 0.5 * 9.81 * t * t, "the cloth moved {fall} m in {t} s");
}

/// Runs `reference_step` from the fast path's state before each step, with its substeps.
fn compare(
    sim: &Simulation,
    integrator: &mut dyn Integrator,
    reference_step: impl Fn(&mut State, u32),
    check: impl Fn(&State, &State, u32),
) {
    let states = fast(sim, integrator);
    let mut before = sim.state.clone();
    for (after, substeps) in &states {
        let mut expected = before.clone();
        reference_step(&mut expected, *substeps);
        check(after, &expected, *substeps);
        before = after.clone();
    }
    assert_moved(sim, &states.last().unwrap().0);
}

#[test]
fn explicit_euler_on_a_mesh_is_the_reference_step_bit_for_bit() {
    for (kind, symplectic) in [(IntegratorKind::SymplecticEuler, true), (IntegratorKind::ForwardEuler, false)] {
        let mut sim = scene(true, kind);
        sim.params.auto_substeps = true;
        let mut integrator = kind.create();
        compare(
            &sim,
            integrator.as_mut(),
            |state, substeps| reference::explicit_step(&sim.model, state, &sim.control, symplectic, DT, substeps),
            |fast, reference, _| assert_eq!(bits(fast), bits(reference), "{kind}"),
        );
    }
}

#[test]
fn xpbd_on_a_mesh_is_the_reference_step_bit_for_bit() {
    for iterations in [1, 3] {
        let mut sim = scene(true, IntegratorKind::Xpbd);
        sim.params.substeps = 4;
        sim.params.iterations = iterations;
        let mut integrator = IntegratorKind::Xpbd.create();
        compare(
            &sim,
            integrator.as_mut(),
            |state, substeps| reference::xpbd_step(&sim.model, state, &sim.control, DT, substeps, iterations),
            |fast, reference, _| assert_eq!(bits(fast), bits(reference), "{iterations} iterations"),
        );
    }
}

/// Symplectic Euler on a grid (vectorised spring passes) against the reference, one step at a
/// time from the same state. The passes add each particle's spring forces in another order:
/// with k ≤ 12 springs at a particle, the sums differ by at most k ε Σ|f| (ε = 2⁻²⁴ per
/// rounding, Higham's bound for recursive summation), an acceleration error δa = k ε Σ|f| / m.
/// Over the n substeps of one step, an error δa in each moves a particle by at most
/// Σ_{j≤n} j h² δa ≤ n² h² δa (the double integral, ignoring the springs' restoring pull,
/// which only bounds it further), plus the position's own rounding (2 ulp per substep).
#[test]
fn symplectic_euler_on_a_grid_agrees_with_the_reference_within_rounding() {
    let mut sim = scene(false, IntegratorKind::SymplecticEuler);
    sim.params.auto_substeps = true;
    let mut integrator = IntegratorKind::SymplecticEuler.create();
    let model = &sim.model;
    compare(
        &sim,
        integrator.as_mut(),
        |state, substeps| reference::explicit_step(model, state, &sim.control, true, DT, substeps),
        |fast, reference, substeps| {
            let (n, h) = (substeps as f32, DT / substeps as f32);
            // Σ|f| at a particle: each spring's force at most ks |l − L| + kd |l'|, taken at
            // the reference's end state (the largest over the step's substeps is within a few
            // per cent of it on this slow swing; a factor 2 covers it).
            let mut load = vec![0.0f32; model.particle_count()];
            for s in &model.springs {
                let m = model.materials.get(s.kind);
                let (a, b) = (s.a as usize, s.b as usize);
                let d = reference.positions[b] - reference.positions[a];
                let rate = (reference.velocities[b] - reference.velocities[a]).dot(d.normalize_or_zero());
                let f = 2.0 * (m.stiffness * (d.length() - s.rest).abs() + m.damping * rate.abs());
                load[a] += f;
                load[b] += f;
            }
            for (i, load) in load.iter().enumerate() {
                let da = 12.0 * f32::EPSILON / 2.0 * load / model.mass[i];
                let ulp = 2.0 * n * f32::EPSILON * reference.positions[i].abs().max_element();
                let bound = n * n * h * h * da + ulp;
                let gap = fast.positions[i].distance(reference.positions[i]);
                assert!(gap <= bound, "particle {i}: {gap:e} m apart, bound {bound:e} m");
            }
        },
    );
}

/// Backward Euler (multigrid-preconditioned CG in f32) against the reference (plain CG in
/// f64), one step at a time from the same state. Both solve A Δx = b, A ≥ M symmetric positive
/// definite (so ‖A⁻¹‖₂ ≤ 1 / m_min), to relative residuals τ_f (of max(‖b‖, floor), floor the
/// cloth's weight times h²) and τ_r; their systems differ by rounding: 8ε per entry of A and
/// of b, and the fast path's iterate x_n + h v_n − h v_n is x_n only to 4ε|h v_n|, which
/// changes b by at most ‖A‖ 4ε‖h v_n‖. So
/// ‖Δx_f − Δx_r‖ ≤ (τ_f max(‖b‖, floor) + τ_r ‖b‖ + 8ε (‖b‖ + ‖A‖ ‖Δx‖) + 4ε ‖A‖ ‖h v_n‖) / m_min,
/// plus the positions' own rounding (4 ulp); velocities Δx / h differ by that bound over h
/// plus 8 ulp of the speeds.
#[test]
fn backward_euler_agrees_with_the_reference_within_the_solves_and_rounding() {
    let (tolerance, reference_tolerance) = (1e-6f32, 1e-9);
    for mesh in [true, false] {
        let mut sim = scene(mesh, IntegratorKind::BackwardEuler);
        (sim.params.substeps, sim.params.cg_tolerance, sim.params.cg_max_iterations) = (1, tolerance, 10_000);
        let mut integrator = IntegratorKind::BackwardEuler.create();
        let weight = sim
            .model
            .mass
            .iter()
            .zip(&sim.model.fixed)
            .filter(|(_, f)| !**f)
            .map(|(&m, _)| (m * 9.81) as f64)
            .map(|w| w * w)
            .sum::<f64>()
            .sqrt();
        let mut state = sim.state.clone();
        let speed = |v: &[Vec3]| v.iter().map(|v| v.length_squared() as f64).sum::<f64>().sqrt();
        for step in 0..STEPS {
            let speed_before = speed(&state.velocities);
            let mut expected = state.clone();
            let solve = reference::backward_euler_step(&sim.model, &mut expected, &sim.control, DT, 1, reference_tolerance);
            let stats = integrator.step(&sim.model, &mut state, &sim.control, &sim.params, DT);
            assert!(stats.residual <= tolerance && solve.relative_residual <= reference_tolerance, "both solves converged");
            let eps = f32::EPSILON as f64;
            let h = DT as f64;
            let floor = h * h * weight;
            let dx_bound = (tolerance as f64 * solve.rhs_norm.max(floor)
                + reference_tolerance * solve.rhs_norm
                + 8.0 * eps * (solve.rhs_norm + solve.matrix_norm * solve.solution_norm)
                + 4.0 * eps * solve.matrix_norm * h * speed_before)
                / solve.smallest_mass;
            for i in 0..sim.model.particle_count() {
                let (x, y) = (state.positions[i], expected.positions[i]);
                let x_bound = dx_bound + 4.0 * eps * y.abs().max_element() as f64;
                assert!(
                    (x.distance(y) as f64) <= x_bound,
                    "{mesh} step {step} particle {i}: {:e} m apart, bound {x_bound:e}",
                    x.distance(y)
                );
                let (v, w) = (state.velocities[i], expected.velocities[i]);
                let v_bound = dx_bound / h + 8.0 * eps * v.length().max(w.length()) as f64;
                assert!(
                    (v.distance(w) as f64) <= v_bound,
                    "{mesh} step {step} particle {i}: {:e} m/s apart, bound {v_bound:e}",
                    v.distance(w)
                );
            }
        }
        assert_moved(&sim, &state);
    }
}

/// BDF2 (multigrid-preconditioned inexact Newton, f32) against its reference (Newton with
/// plain CG in f64, [`reference::bdf2_step`]), one step at a time from the same state and
/// history, both iterated to the positions' rounding: the fast path at tolerance 0, which it
/// meets once its last correction is within the 4 ulp of the largest coordinate that it does
/// not count (and every strain change within twice that over the shortest spring). Both find
/// the root of the same G(x) = 0. For an iteration that contracts at a rate of at most 0.9
/// (the rate the fast path's own error estimate assumes at most), a last correction δ leaves
/// at most 9 δ. So positions agree within 9 (δ_fast + δ_reference) plus 8 ulp of their
/// rounding, and velocities, (x − x̂) / h_e, within that over h_e plus 8 ulp of the speeds.
/// Contacts push both out along the same normal (distances grow by at most R / d < 1.01 for
/// the shallow penetrations here) and scale the tangential velocity by at most 1.
#[test]
fn bdf2_agrees_with_the_reference_within_its_tolerance() {
    let tolerance = 0.0;
    for mesh in [true, false] {
        let mut sim = scene(mesh, IntegratorKind::Bdf2);
        // A grab that pulls the corner 10 cm, not across the cloth: the scene's pull of 0.8 m
        // in one step is a problem neither Newton iteration solves in one substep (BDF2's
        // adaptive rule takes more substeps there).
        if let Some(grab) = sim.control.grab.as_mut() {
            grab.target = sim.state.positions[grab.particle as usize] + Vec3::new(0.05, 0.05, 0.07);
        }
        (sim.params.substeps, sim.params.tolerance, sim.params.max_iterations) = (1, tolerance, 1000);
        let mut integrator = drape_sim::integrators::Implicit::bdf2();
        let mut state = sim.state.clone();
        let eps = f32::EPSILON;
        let mut iterations = 0;
        for step in 0..STEPS {
            let mut history = integrator.history();
            assert_eq!(history.is_some(), step > 0, "the history is kept from the first step on");
            let h_e = match &history {
                Some(past) => DT * (1.0 + DT / past.step) / (1.0 + 2.0 * DT / past.step),
                None => DT,
            };
            let mut expected = state.clone();
            let solve = reference::bdf2_step(&sim.model, &mut expected, &mut history, &sim.control, DT, 1, 1e-12);
            let stats = integrator.step(&sim.model, &mut state, &sim.control, &sim.params, DT);
            assert!(solve.converged, "step {step}: the reference converged (last correction {:e} m)", solve.last_correction);
            assert!(stats.substeps == 1 && stats.residual <= tolerance, "step {step}: the fast path met its tolerance in one substep");
            iterations += stats.iterations;
            let free = |i: &usize| !sim.model.fixed[*i];
            let n = sim.model.particle_count();
            let largest = (0..n).map(|i| expected.positions[i].abs().max_element()).fold(0.0, f32::max);
            let rounding = 4.0 * eps * largest;
            let x_bound = (9.0 * (rounding + solve.last_correction) + 2.0 * rounding) * 1.01;
            for i in (0..n).filter(free) {
                let (x, y) = (state.positions[i], expected.positions[i]);
                assert!(x.distance(y) <= x_bound, "{mesh} step {step} particle {i}: {:e} m apart, bound {x_bound:e}", x.distance(y));
                let (v, w) = (state.velocities[i], expected.velocities[i]);
                let v_bound = x_bound / h_e + 8.0 * eps * v.length().max(w.length());
                assert!(v.distance(w) <= v_bound, "{mesh} step {step} particle {i}: {:e} m/s apart, bound {v_bound:e}", v.distance(w));
                // The history the next step extrapolates from: x_n and v_n, or where a contact
                // moved the particle, x − h v and v.
                let (past, kept) = (history.as_ref().unwrap(), integrator.history().unwrap());
                let (x, y) = (kept.positions[i], past.positions[i]);
                assert!(x.distance(y) <= x_bound + DT * v_bound, "{mesh} step {step} particle {i}: history {:e} m apart", x.distance(y));
                let (v, w) = (kept.velocities[i], past.velocities[i]);
                assert!(v.distance(w) <= v_bound, "{mesh} step {step} particle {i}: history {:e} m/s apart", v.distance(w));
            }
        }
        assert!(iterations as usize > STEPS, "Newton iterated ({iterations} iterations in {STEPS} steps)");
        assert_moved(&sim, &state);
    }
}
