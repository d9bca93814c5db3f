//! XPBD's accuracy check ([`drape_sim::accuracy`]) against the material's own equilibrium.
//!
//! The material's equilibrium is BDF2's, converged to 10⁻⁵ (the fidelity tests check it
//! against the converged explicit solution). A stiff cloth (the benchmark's material) hung
//! from two corners and settled under air damping is left by XPBD at strains that depend on
//! its substeps and tethers: 1 substep leaves it 70 times as stretched as the material, 32
//! with tethers hold it almost unstretched. The check must say how far each is.

mod common;

use common::*;
use drape_sim::accuracy::{AccuracyCheck, CHECK_PERIOD};
use drape_sim::glam::Vec3;
use drape_sim::{IntegratorKind, Material, Materials, PinSpec, Plane, Simulation, SpringKind, StepStats};

const DT: f32 = 1.0 / 60.0;

/// The benchmark's material.
fn stiff() -> Materials {
    let m = Material { stiffness: 5000.0, damping: 0.2 };
    Materials { structural: m, shear: m, bending: Material { stiffness: 500.0, damping: 0.02 } }
}

/// The `corners` preset's material: softer than the benchmark's, with more damping.
fn damped() -> Materials {
    Materials {
        structural: Material { stiffness: 1000.0, damping: 2.0 },
        shear: Material { stiffness: 500.0, damping: 1.0 },
        bending: Material { stiffness: 40.0, damping: 0.2 },
    }
}

/// An N × N stiff cloth hung from its upper corners, air damping 3 /s (5 s leave e⁻¹⁵ of the
/// motion), no drag.
fn hung(n: usize, kind: IntegratorKind) -> Simulation {
    hung_in(n, kind, stiff())
}

/// [`hung`] in `materials`.
fn hung_in(n: usize, kind: IntegratorKind, materials: Materials) -> Simulation {
    let mut sim = sim_of(grid(n, Plane::Xy, Vec3::new(0.0, 1.5, 0.0)), PinSpec::UpperCorners, kind);
    sim.model.materials = materials;
    no_air_no_colliders(&mut sim);
    sim.model.environment.air.damping = 3.0;
    sim
}

/// Each structural spring's strain l / L0 − 1.
fn strains(sim: &Simulation) -> Vec<f32> {
    let x = &sim.state.positions;
    let structural = sim.model.springs.iter().filter(|s| s.kind == SpringKind::Structural);
    structural.map(|s| x[s.a as usize].distance(x[s.b as usize]) / s.rest - 1.0).collect()
}

/// The material's equilibrium: BDF2 converged to 10⁻⁵, 5 s.
fn material(n: usize) -> Simulation {
    material_of(hung(n, IntegratorKind::Bdf2))
}

/// `sim`'s equilibrium: BDF2 converged to 10⁻⁵, 5 s.
fn material_of(mut sim: Simulation) -> Simulation {
    sim.set_integrator(IntegratorKind::Bdf2);
    sim.params.tolerance = 1e-5;
    sim.params.max_iterations = 60;
    run(&mut sim, DT, 300);
    sim
}

/// What the check measures of a state at rest (the step from it to itself).
fn checked_at_rest(sim: &Simulation) -> f32 {
    let mut stats = StepStats::default();
    let mut check = AccuracyCheck::default();
    check.before_step(0.0, DT, &sim.state, None);
    check.apply(0.0, DT, &sim.model, &sim.control, &sim.state, &mut stats, None, &[]);
    assert!(stats.measured);
    stats.residual
}

/// The material's own equilibrium passes the check with nothing to spare: its measured error
/// is below a hundredth of the default tolerance (the equilibrium is a root of the equations the check
/// corrects, so one correction moves no strain beyond the rounding of f32 positions).
#[test]
fn the_materials_equilibrium_measures_no_error() {
    let sim = material(12);
    let error = checked_at_rest(&sim);
    assert!(error <= 0.01 * sim.params.tolerance, "error {error}");
}

/// XPBD settled at five settings, softer and stiffer than the material, and at two of them
/// stepped at 1/240 s (the check then spans the last four steps, [`drape_sim::accuracy::CHECK_SPAN`]):
/// the error each reports is within [0.5, 1.25] of the strain that really separates it from the material's
/// equilibrium (the largest difference of any structural spring's strain). One Newton
/// correction from a point near the root moves it to the root up to what the linear solve
/// leaves (at most the forcing term, a quarter) and what the linearisation misses, which grows
/// with the distance: at 90 % strain against the material's 0.1 % it undershoots by a third.
/// A check that missed the springs, the pins or the inertia would be off by far more.
#[test]
fn xpbd_reports_how_far_its_cloth_hangs_from_the_materials() {
    let truth = strains(&material(12));
    let settings = [(1, false, 1), (4, false, 1), (16, false, 1), (3, true, 1), (32, true, 1), (1, false, 4), (4, false, 4)];
    for (substeps, tethers, steps_per_frame) in settings {
        let mut sim = hung(12, IntegratorKind::Xpbd);
        sim.params.substeps = substeps;
        sim.params.tethers = tethers;
        let dt = DT / steps_per_frame as f32;
        run(&mut sim, dt, 300 * steps_per_frame - 1);
        let stats = sim.step(dt).unwrap();
        assert!(stats.measured, "the step to 5 s is checked (every {CHECK_PERIOD} s)");
        let actual = strains(&sim).iter().zip(&truth).map(|(a, b)| (a - b).abs()).fold(0.0, f32::max);
        let reported = stats.residual;
        let setting = format!("{substeps} substeps of 1/{} s, tethers {tethers}", 60 * steps_per_frame);
        eprintln!("{setting}: strain {actual:.5} from the material's, reported {reported:.5}");
        assert!((0.5 * actual..=1.25 * actual).contains(&reported), "{setting}: {actual} from the material, reported {reported}");
    }
}

/// XPBD's damping does not soften the springs that hold a cloth up. One sweep per substep
/// answers a spring's stretch with a fraction 1 / D of the correction; the paper's common
/// denominator D = (ks h² + kd h) w + 1 counts the damping in it, and at the `corners`
/// material's 12 × 12, 80 substeps of 1/60 s (h = 208 µs), kd h w ≈ 0.6 on an interior spring
/// (w = 2 / m) against ks h² w ≈ 0.06: it hung at 1.47× the material's largest strain. With
/// the stiffness term over its own ks h² w + 1 (a lone spring's implicit Euler step, exact at
/// rest) it hangs within 1 + max ks h² w of it: the allowance is that share of the stiffness
/// term's own denominator, which a sweep in Gauss–Seidel order leaves where neighbouring
/// springs undo part of each other's corrections (measured: 6 % at a largest share of 0.16).
#[test]
fn xpbd_damping_does_not_soften_the_springs_that_hold_a_cloth() {
    let n = 12;
    let material = material_of(hung_in(n, IntegratorKind::Bdf2, damped()));
    let truth = strains(&material).into_iter().fold(0.0, f32::max);
    let substeps = 80;
    let mut sim = hung_in(n, IntegratorKind::Xpbd, damped());
    sim.params.substeps = substeps;
    run(&mut sim, DT, 300);
    let xpbd = strains(&sim).into_iter().fold(0.0, f32::max);
    let h = DT / substeps as f32;
    let model = &sim.model;
    let ks = model.materials.structural.stiffness;
    let structural = model.springs.iter().filter(|s| s.kind == SpringKind::Structural);
    let softening = structural.map(|s| ks * h * h * (model.inv_mass[s.a as usize] + model.inv_mass[s.b as usize])).fold(0.0, f32::max);
    eprintln!("largest strain: material {truth:.5}, XPBD {xpbd:.5} (ks h² w at most {softening:.3})");
    assert!(xpbd <= truth * (1.0 + softening) + 1e-4, "XPBD {xpbd} against the material's {truth}, ks h² w ≤ {softening}");
    assert!(xpbd >= truth * (1.0 - 0.01), "XPBD {xpbd} stiffer than the material's {truth}");
}

/// The first step and then one step every half second measure; the steps between repeat the
/// last measurement and say they did not measure; the first XPBD step after a change of method
/// measures (the last measurement was of another method).
#[test]
fn xpbd_measures_twice_a_second_and_after_a_change_of_method() {
    let mut sim = hung(8, IntegratorKind::Xpbd);
    let measured: Vec<usize> = (0..180).filter(|_| sim.step(DT).unwrap().measured).collect();
    let per_period = (CHECK_PERIOD / DT as f64).round() as usize;
    let expected: Vec<usize> = std::iter::once(0).chain((1..=6).map(|k| k * per_period - 1)).collect();
    assert_eq!(measured, expected, "the steps that reach 0.5, 1, 1.5 ... s");
    let measurement = sim.last_stats().residual;
    let next = sim.step(DT).unwrap();
    assert!(next.residual == measurement && measurement > 0.0 && !next.measured, "repeated: {next:?}");
    sim.set_integrator(IntegratorKind::Bdf2);
    sim.step(DT).unwrap();
    sim.set_integrator(IntegratorKind::Xpbd);
    assert!(sim.step(DT).unwrap().measured, "measured again after the change");
}

/// A cloth hung from its upper corners with its lower edge on the ground, at the material's
/// equilibrium for that edge held where it lies (BDF2 converged to 10⁻⁶ with the edge pinned,
/// 5 s under air damping), then checked with the edge free: the edge touches the ground, whose
/// force is not in the equations the check corrects, so the check holds it where it is and
/// finds the rest at the root (below a hundredth of the tolerance). Counted as free, the edge
/// would fall under its weight and the springs' pull.
#[test]
fn particles_on_the_ground_are_held_by_the_check() {
    let n = 12;
    let bottom: Vec<u32> = ((n * (n - 1)) as u32..(n * n) as u32).collect();
    let pinned = PinSpec::Indices([vec![0, n as u32 - 1], bottom].concat());
    let mut settled = sim_of(grid(n, Plane::Xy, Vec3::new(0.0, 1.5, 0.0)), pinned, IntegratorKind::Bdf2);
    settled.model.materials = stiff();
    no_air_no_colliders(&mut settled);
    settled.model.environment.air.damping = 3.0;
    (settled.params.tolerance, settled.params.max_iterations) = (1e-6, 100);
    run(&mut settled, DT, 300);
    let mut sim = hung(n, IntegratorKind::Xpbd);
    sim.state.positions.clone_from(&settled.state.positions);
    sim.state.velocities.iter_mut().for_each(|v| *v = Vec3::ZERO);
    let env = &mut sim.model.environment;
    (env.ground.enabled, env.ground.height) = (true, 1.0 - env.collision.thickness);
    let error = checked_at_rest(&sim);
    assert!(error <= 0.01 * sim.params.tolerance, "error {error}");
}

/// XPBD left to choose its substeps (`"auto"`) meets the tolerance by itself: the same hang,
/// 5 s, ends measured within the tolerance and — since a measurement reads at least half the
/// true distance (the test above) — within twice the tolerance of the material's strains,
/// where one substep left it at 0.89. It got there by raising its substeps. Then its pins are
/// lifted 5 cm at once: the stretch that moves makes it check within the next frames, not at
/// the next half second. Given a count of substeps, it takes exactly that count.
#[test]
fn xpbd_left_to_its_substeps_meets_the_tolerance_by_itself() {
    let truth = strains(&material(12));
    let mut sim = hung(12, IntegratorKind::Xpbd);
    sim.params.auto_substeps = true;
    let mut most = 0;
    for _ in 0..300 {
        most = most.max(sim.step(DT).unwrap().substeps);
    }
    let stats = sim.last_stats();
    let actual = strains(&sim).iter().zip(&truth).map(|(a, b)| (a - b).abs()).fold(0.0, f32::max);
    let tolerance = sim.params.tolerance;
    eprintln!("auto: strain {actual:.5} from the material's, measured {:.5}, {} substeps (most {most})", stats.residual, stats.substeps);
    assert!(stats.residual <= tolerance, "measured {} above the tolerance {tolerance}", stats.residual);
    assert!(actual <= 2.0 * tolerance, "{actual} from the material's strains");
    assert!((2..=drape_sim::accuracy::most_factor(DT)).contains(&most), "most substeps {most}");
    sim.translate_pins(Vec3::new(0.0, 0.05, 0.0));
    let checked = (1..=10).find(|_| sim.step(DT).unwrap().measured);
    assert!(checked.is_some_and(|k| k >= 2), "the first check after the pins were lifted: step {checked:?} of 10");
    let mut fixed = hung(12, IntegratorKind::Xpbd);
    (fixed.params.auto_substeps, fixed.params.substeps) = (true, 4);
    assert!((0..300).all(|_| fixed.step(DT).unwrap().substeps == 4), "a given count is kept");
}

/// Left to its substeps, XPBD gives the material's fall from the first step: it starts at the
/// most substeps (the first check measures a cloth that has not moved yet, which says nothing
/// of the fall to come) and takes fewer only once a check says it may. Started at the fewest,
/// the default scene overshot to 3.7 % stretch, eleven times the material's peak, in the
/// tenth of a second before a check caught it. The stiff cloth, let fall from flat: the
/// largest structural stretch over its first second within 1.5× of the material's peak (BDF2
/// converged to 10⁻⁵) plus 0.2 points, the bound for an equilibrium.
#[test]
fn xpbd_left_to_its_substeps_falls_with_the_material_from_the_first_step() {
    let peak = |sim: &mut Simulation| {
        (0..60)
            .map(|_| {
                sim.step(DT).unwrap();
                strains(sim).into_iter().fold(0.0, f32::max)
            })
            .fold(0.0, f32::max)
    };
    let mut truth = hung(12, IntegratorKind::Bdf2);
    (truth.params.tolerance, truth.params.max_iterations) = (1e-5, 60);
    let material = peak(&mut truth);
    let mut sim = hung(12, IntegratorKind::Xpbd);
    sim.params.auto_substeps = true;
    assert_eq!(sim.step(DT).unwrap().substeps, drape_sim::accuracy::most_factor(DT), "the first step takes the most substeps");
    let xpbd = peak(&mut sim);
    eprintln!("peak stretch over 1 s: material {:.3} %, XPBD left to its substeps {:.3} %", material * 100.0, xpbd * 100.0);
    assert!(xpbd <= 1.5 * material + 0.002, "XPBD peaks at {:.3} % against the material's {:.3} %", xpbd * 100.0, material * 100.0);
}

/// The most substeps adaptive XPBD takes make substeps no shorter than 1/15 360 s whatever the
/// scene's step (64 at 1/240 s, 256 at 1/60 s), a power of two, at least one.
#[test]
fn the_most_substeps_are_set_by_their_length_not_the_step() {
    use drape_sim::accuracy::most_factor;
    let steps = [(1.0 / 240.0, 64), (0.0041667, 64), (1.0 / 60.0, 256), (0.0166667, 256), (1.0 / 120.0, 128), (0.001, 16), (0.0042, 128)];
    for (dt, most) in steps.into_iter().chain([(1.0 / 15_360.0, 1), (1e-6, 1), (0.0, 1)]) {
        assert_eq!(most_factor(dt), most, "dt = {dt}");
    }
    assert_eq!(most_factor(f32::NAN), 1);
}
