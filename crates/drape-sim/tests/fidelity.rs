//! The faithful method against the material: BDF2 at its default settings gives the cloth that
//! the converged explicit solution gives — the same equilibrium, the same swing — and a fabric
//! hangs the same at any resolution.
//!
//! The reference is symplectic Euler with the substeps of its stability bound
//! ([`drape_sim::integrators::symplectic_step_bound`]), which resolves every spring's
//! oscillation: at N = 12 that is about 150 substeps per 1/60 s.

mod common;

use common::*;
use drape_sim::glam::{Vec2, Vec3};
use drape_sim::{Fabric, GridSpec, IntegratorKind, Material, Materials, MeshSpec, PinSpec, Plane, RopeSpec, Simulation};

/// The benchmark's material (5000 N/m structural and shear, 500 N/m bending, little damping).
fn stiff() -> Materials {
    let m = Material { stiffness: 5000.0, damping: 0.2 };
    Materials { structural: m, shear: m, bending: Material { stiffness: 500.0, damping: 0.02 } }
}

/// `kind` with its default settings (the reference: automatic substeps).
fn with(mut sim: Simulation, kind: IntegratorKind) -> Simulation {
    sim.set_integrator(kind);
    sim.params.auto_substeps = true;
    sim
}

/// Steps for `seconds` at 1/60 s.
fn settle(sim: &mut Simulation, seconds: f32) {
    run(sim, 1.0 / 60.0, (seconds * 60.0).round() as usize);
}

/// The settled state's largest structural stretch, centre of mass and lowest point.
fn equilibrium(sim: &Simulation) -> (f32, Vec3, f32) {
    let d = sim.diagnostics();
    (d.max_stretch, d.center_of_mass, d.min_height)
}

/// The equilibrium criteria: stretch within 1.5 times the reference's plus 0.2
/// points, centre of mass and lowest point within 5 mm.
fn assert_same_equilibrium(what: &str, got: (f32, Vec3, f32), reference: (f32, Vec3, f32)) {
    let ((s, c, low), (rs, rc, rlow)) = (got, reference);
    assert!(s <= 1.5 * rs + 0.002 && s >= rs / 1.5 - 0.002, "{what}: stretch {s}, reference {rs}");
    assert!(c.distance(rc) < 0.005, "{what}: centre of mass {c}, reference {rc}");
    assert!((low - rlow).abs() < 0.005, "{what}: lowest point {low}, reference {rlow}");
}

/// Builds a test cloth.
type Maker = Box<dyn Fn() -> Simulation>;

/// Settled under air damping (3 /s: 5 s leave e⁻¹⁵ of the motion), a stiff cloth hung from
/// its upper edge, a stiff cloth hung from two corners and a rope hung from its ends reach the
/// equilibrium of the converged explicit solution with BDF2 at its default tolerance and
/// step (1/60 s). The equilibrium is a fixed point of BDF2's iterations, so this holds
/// however few iterations a step takes.
#[test]
fn bdf2_settles_at_the_equilibrium_of_the_converged_explicit_solution() {
    let cloths: [(&str, Maker); 3] = [
        (
            "upper edge",
            Box::new(|| {
                let mut sim = sim_of(grid(12, Plane::Xy, Vec3::new(0.0, 1.5, 0.0)), PinSpec::UpperEdge, IntegratorKind::Bdf2);
                sim.model.materials = stiff();
                sim
            }),
        ),
        (
            "two corners",
            Box::new(|| {
                let mut sim = sim_of(grid(12, Plane::Xy, Vec3::new(0.0, 1.5, 0.0)), PinSpec::UpperCorners, IntegratorKind::Bdf2);
                sim.model.materials = stiff();
                sim
            }),
        ),
        (
            "rope",
            Box::new(|| {
                let rope = RopeSpec {
                    start: Vec3::new(-0.5, 1.5, 0.0),
                    end: Vec3::new(0.5, 1.5, 0.0),
                    segments: 24,
                    length: Some(1.3),
                    mass: 0.1,
                };
                let mut sim = sim_of(rope.build().unwrap(), PinSpec::Ends, IntegratorKind::Bdf2);
                sim.model.materials = Materials::uniform(Material { stiffness: 2000.0, damping: 0.1 });
                sim
            }),
        ),
    ];
    for (what, make) in cloths {
        let mut results = Vec::new();
        for kind in [IntegratorKind::SymplecticEuler, IntegratorKind::Bdf2] {
            let mut sim = with(make(), kind);
            no_air_no_colliders(&mut sim);
            sim.model.environment.air.damping = 3.0;
            settle(&mut sim, 5.0);
            results.push(equilibrium(&sim));
        }
        eprintln!("{what}: reference {:?}, bdf2 {:?}", results[0], results[1]);
        assert_same_equilibrium(what, results[1], results[0]);
    }
}

/// A resting cloth is a fixed point of a BDF2 step, whatever its iteration budget: after
/// settling, one more step with a single Newton iteration moves no particle by more than
/// 10⁻⁵ m (the f32 rounding of positions near 1 m is 10⁻⁷ m; the rest is the motion still left).
#[test]
fn a_resting_cloth_is_a_fixed_point_of_a_bdf2_step() {
    let mut sim = sim_of(grid(12, Plane::Xy, Vec3::new(0.0, 1.5, 0.0)), PinSpec::UpperCorners, IntegratorKind::Bdf2);
    sim.model.materials = stiff();
    no_air_no_colliders(&mut sim);
    sim.model.environment.air.damping = 3.0;
    sim.params.tolerance = 1e-6;
    sim.params.max_iterations = 50;
    settle(&mut sim, 6.0);
    let before = sim.state.positions.clone();
    sim.params.max_iterations = 1;
    sim.step(1.0 / 60.0).unwrap();
    let moved = before.iter().zip(&sim.state.positions).map(|(a, b)| a.distance(*b)).fold(0.0f32, f32::max);
    assert!(moved < 1e-5, "a particle moved by {moved} m");
}

/// The benchmark's swing at N = 12 (flat, pinned at two corners of one edge, no air): with
/// BDF2 at its default settings, the swing reach (lowest z of the centre of mass) is within
/// 0.01 of the converged explicit solution's.
///
/// (The time to get there is not compared: the reference keeps the ringing of the stiff
/// springs that the fall excites — nothing but their 0.2 N s/m damps it — and with that
/// energy the swing's first half takes 0.93 s; BDF2 even with 8 substeps, backward Euler with
/// 64 and XPBD with 64 all damp the ringing and take 0.88–0.90 s. A swing that starts from
/// rest is compared below.)
#[test]
fn bdf2_swings_as_far_as_the_converged_explicit_solution() {
    let reach = |kind: IntegratorKind| {
        let spec = GridSpec { size: Vec2::ONE, columns: 12, rows: 12, mass: 0.2, center: Vec3::new(0.0, 1.0, 0.0), plane: Plane::Xz };
        let mut sim = with(sim_of(spec.build().unwrap(), PinSpec::UpperCorners, kind), kind);
        sim.model.materials = stiff();
        no_air_no_colliders(&mut sim);
        (0..120)
            .map(|_| {
                run(&mut sim, 1.0 / 60.0, 1);
                sim.diagnostics().center_of_mass.z
            })
            .fold(f32::INFINITY, f32::min)
    };
    let (reference, bdf2) = (reach(IntegratorKind::SymplecticEuler), reach(IntegratorKind::Bdf2));
    assert!((bdf2 - reference).abs() < 0.01, "reach {bdf2} against {reference}");
}

/// A cloth hanging from its upper edge, at rest, pushed: it swings about the pins like a
/// hanging chain (period 2π / (1.2024 √(g / L)) = 1.67 s for L = 1 m; stiffer in bending,
/// nearer the rigid sheet's 2π √(2L / 3g) = 1.64 s). With BDF2 at its default settings the
/// period (from the centre of mass's upward crossings of its rest position, interpolated
/// between frames, over three swings) is within 2 % of the converged explicit solution's.
#[test]
fn a_hanging_cloth_swings_with_the_period_of_the_converged_explicit_solution() {
    let period = |kind: IntegratorKind| {
        let mut sim = with(sim_of(grid(12, Plane::Xy, Vec3::new(0.0, 1.5, 0.0)), PinSpec::UpperEdge, kind), kind);
        sim.model.materials = stiff();
        no_air_no_colliders(&mut sim);
        sim.model.environment.air.damping = 3.0;
        settle(&mut sim, 4.0);
        sim.model.environment.air.damping = 0.0;
        let rest = sim.diagnostics().center_of_mass.z;
        for (v, fixed) in sim.state.velocities.iter_mut().zip(&sim.model.fixed) {
            if !fixed {
                v.z = 0.3;
            }
        }
        let mut last = 0.0f32;
        let mut crossings = Vec::new();
        for frame in 1..=360 {
            run(&mut sim, 1.0 / 60.0, 1);
            let z = sim.diagnostics().center_of_mass.z - rest;
            if last < 0.0 && z >= 0.0 {
                crossings.push((frame as f32 - z / (z - last)) / 60.0);
            }
            last = z;
        }
        assert!(crossings.len() >= 3, "{kind}: {} upward crossings", crossings.len());
        (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f32
    };
    let (reference, bdf2) = (period(IntegratorKind::SymplecticEuler), period(IntegratorKind::Bdf2));
    eprintln!("period: reference {reference} s, bdf2 {bdf2} s");
    assert!((bdf2 / reference - 1.0).abs() < 0.02, "period {bdf2} s against {reference} s");
}

/// BDF2 meets its tolerance: on the benchmark's swing no step ends with a strain error above
/// the tolerance but those that spent `max_iterations` (the adaptive rule then takes more
/// substeps), fewer than one step in ten; and the largest stretch it gives differs from that
/// of a solve to a thousandth of the tolerance by no more than the tolerance (strain is what
/// it bounds) — with half of it again for the steps' errors adding up (measured: 0.97 of the
/// tolerance at worst, during the fall).
#[test]
fn bdf2_meets_its_tolerance() {
    let run_with = |tolerance: f32| {
        let spec = GridSpec { size: Vec2::ONE, columns: 16, rows: 16, mass: 0.2, center: Vec3::new(0.0, 1.0, 0.0), plane: Plane::Xz };
        let mut sim = sim_of(spec.build().unwrap(), PinSpec::UpperCorners, IntegratorKind::Bdf2);
        sim.model.materials = stiff();
        no_air_no_colliders(&mut sim);
        sim.params.tolerance = tolerance;
        if tolerance < 1e-4 {
            sim.params.max_iterations = 60;
        }
        let (mut stretch, mut missed) = (Vec::new(), 0);
        for _ in 0..60 {
            let stats = sim.step(1.0 / 60.0).unwrap();
            if stats.residual > tolerance {
                assert!(
                    stats.iterations >= sim.params.max_iterations,
                    "a step stopped before its substeps spent their iterations: {stats:?}"
                );
                missed += 1;
            }
            stretch.push(sim.diagnostics().max_stretch);
        }
        (stretch, missed)
    };
    let default = drape_sim::IntegrationParameters::default().tolerance;
    let ((loose, missed), (tight, _)) = (run_with(default), run_with(default / 1000.0));
    assert!(missed < 6, "{missed} of 60 steps above the tolerance");
    let worst = loose.iter().zip(&tight).map(|(a, b)| (a - b).abs()).fold(0.0f32, f32::max);
    eprintln!("missed {missed}, worst stretch difference {worst}");
    for (frame, (a, b)) in loose.iter().zip(&tight).enumerate() {
        assert!((a - b).abs() <= 1.5 * default, "frame {frame}: stretch {a} at the default tolerance, {b} converged");
    }
}

/// The same fabric hangs alike at any resolution: cotton hung from two corners and settled
/// under air damping at N = 16 and N = 32 has its centre of mass and its lowest point within
/// 1 cm (lumped masses and sheet-unit springs make the cloth, not the grid, set the shape).
#[test]
fn the_same_fabric_hangs_alike_at_two_resolutions() {
    let cotton = Fabric::named("cotton").unwrap();
    let hang = |n: usize| {
        let spec =
            GridSpec { size: Vec2::ONE, columns: n, rows: n, mass: cotton.density, center: Vec3::new(0.0, 1.5, 0.0), plane: Plane::Xy };
        let mut sim = sim_of(spec.build().unwrap(), PinSpec::UpperCorners, IntegratorKind::Bdf2);
        sim.model.materials = cotton.materials(Vec2::splat(1.0 / (n - 1) as f32), 9.81);
        no_air_no_colliders(&mut sim);
        sim.model.environment.air.damping = 3.0;
        settle(&mut sim, 5.0);
        equilibrium(&sim)
    };
    let (coarse, fine) = (hang(16), hang(32));
    eprintln!("N = 16: {coarse:?}; N = 32: {fine:?}");
    assert!(coarse.1.distance(fine.1) < 0.01, "centre of mass {} against {}", coarse.1, fine.1);
    assert!((coarse.2 - fine.2).abs() < 0.01, "lowest point {} against {}", coarse.2, fine.2);
}

/// A mesh of uniform density falls level however uneven its triangles: a square split into
/// one large triangle and a fan of small ones, dropped flat under air drag, stays level
/// within 5 mm over half a second (with the mass spread evenly over the vertices, the many
/// vertices of the fine half made it twice as heavy per square metre and it fell tilted).
#[test]
fn a_mesh_with_uneven_triangles_falls_level() {
    // Corners 0..4 of a unit square in xz at height 5, plus 8 vertices on the diagonal 1-3 and
    // a fan of small triangles on the side of corner 2.
    let mut positions = vec![Vec3::new(-0.5, 5.0, -0.5), Vec3::new(0.5, 5.0, -0.5), Vec3::new(0.5, 5.0, 0.5), Vec3::new(-0.5, 5.0, 0.5)];
    let steps = 9;
    for k in 1..steps {
        let t = k as f32 / steps as f32;
        positions.push(positions[1].lerp(positions[3], t));
    }
    let mut triangles = vec![[0u32, 3, 1]]; // the large half, counter-clockwise from +y
    let diagonal: Vec<u32> = std::iter::once(1).chain(4..4 + steps as u32 - 1).chain(std::iter::once(3)).collect();
    for pair in diagonal.windows(2) {
        triangles.push([pair[0], pair[1], 2]);
    }
    let mesh = MeshSpec { positions, triangles, uv: Vec::new(), mass: 0.2 };
    let mut sim = sim_of(mesh.build().unwrap(), PinSpec::None, IntegratorKind::Bdf2);
    sim.model.environment.ground.enabled = false;
    sim.model.environment.sphere.enabled = false;
    sim.model.materials = Materials::uniform(Material { stiffness: 2000.0, damping: 0.5 });
    run(&mut sim, 1.0 / 240.0, 120);
    let heights: Vec<f32> = sim.state.positions.iter().map(|p| p.y).collect();
    let (low, high) = heights.iter().fold((f32::INFINITY, f32::NEG_INFINITY), |(l, h), &y| (l.min(y), h.max(y)));
    assert!(high - low < 0.005, "tilted by {} m after falling {} m", high - low, 5.0 - low);
}
