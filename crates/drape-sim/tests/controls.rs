//! Pins, pin modes, reset, grab and pick.

mod common;

use common::*;
use drape_sim::glam::Vec3;
use drape_sim::{IntegratorKind, PinSpec, Plane, Ray};

/// The cloth hangs from its pins under gravity and wind, for every integrator: each free
/// particle joined to a pin by a structural spring stays within 5 % of the spring's rest
/// length from it (the cloth's own stretch here is under 1 %). `Simulation::step` writes the
/// pins onto their targets whatever the integrator did, so the pins themselves prove
/// nothing; their neighbours show whether the integrator held the pins in its solve (with
/// the implicit solver's constraint on the pins removed, BDF2 tears the cloth at its second
/// step).
#[test]
fn particles_next_to_the_pins_hang_from_them() {
    for kind in ALL {
        let mut sim = sim_of(grid(8, Plane::Xy, Vec3::new(0.0, 1.5, 0.0)), PinSpec::UpperEdge, kind);
        sim.params.substeps = safe_substeps(&sim, 1.0 / 240.0);
        sim.control.wind.enabled = true;
        run(&mut sim, 1.0 / 240.0, 100);
        let mut checked = 0;
        for s in sim.model.springs.iter().filter(|s| s.kind == drape_sim::SpringKind::Structural) {
            let (a, b) = (s.a as usize, s.b as usize);
            if sim.model.fixed[a] != sim.model.fixed[b] {
                let stretch = sim.state.positions[a].distance(sim.state.positions[b]) / s.rest - 1.0;
                assert!(stretch.abs() < 0.05, "{kind}: the spring from pin to particle is stretched by {stretch}");
                checked += 1;
            }
        }
        assert_eq!(checked, 8, "{kind}: one spring down from each of the 8 pins");
    }
}

/// Translating and rotating the pins moves them exactly as commanded (to 1e-6 m) and the
/// cloth follows.
#[test]
fn pins_move_exactly_as_commanded() {
    for kind in ALL {
        let mut sim = sim_of(grid(8, Plane::Xy, Vec3::new(0.0, 1.5, 0.0)), PinSpec::UpperCorners, kind);
        sim.params.substeps = safe_substeps(&sim, 1.0 / 240.0);
        let start: Vec<Vec3> = sim.control.pins.iter().map(|p| p.target).collect();
        let delta = Vec3::new(0.1, 0.05, -0.2);
        sim.translate_pins(delta);
        run(&mut sim, 1.0 / 240.0, 1);
        for (pin, s) in sim.control.pins.iter().zip(&start) {
            assert!((sim.state.positions[pin.particle as usize] - (*s + delta)).length() < 1e-6, "{kind}");
        }
        // A quarter turn counter-clockwise seen from above, commanded in 3° steps as the
        // keys do: the left corner (−x) goes to +z.
        for _ in 0..30 {
            sim.rotate_pins(std::f32::consts::FRAC_PI_2 / 30.0);
            run(&mut sim, 1.0 / 240.0, 1);
        }
        let centre = (start[0] + start[1]) / 2.0 + delta;
        let left = sim.state.positions[sim.control.pins[0].particle as usize];
        let expected = centre + Vec3::new(0.0, 0.0, 0.5);
        assert!((left - expected).length() < 1e-5, "{kind}: {left} vs {expected}");
        // The cloth follows the turn: it spanned x (1 m wide at z = centre.z) and now hangs
        // across z, within 0.3 m of the plane x = centre.x (it still swings from the turn; had it not
        // followed, it would reach 0.5 m in x).
        run(&mut sim, 1.0 / 240.0, 240);
        let spread = |f: fn(Vec3) -> f32, c: f32| sim.state.positions.iter().map(|p| (f(*p) - c).abs()).fold(0.0f32, f32::max);
        let (across_x, across_z) = (spread(|p| p.x, centre.x), spread(|p| p.z, centre.z));
        assert!(
            across_x < 0.3 && across_z > 0.45,
            "{kind}: the cloth reaches {across_x} m in x and {across_z} m in z from the pins' centre"
        );
    }
}

/// Switching pin modes while running: the newly fixed particles stay where they were; drop
/// frees everything; reset restores the initial pins and positions.
#[test]
fn pin_modes_switch_while_running_and_reset_restores() {
    let mut sim = sim_of(grid(8, Plane::Xy, Vec3::new(0.0, 1.5, 0.0)), PinSpec::UpperCorners, IntegratorKind::BackwardEuler);
    let initial = sim.state.positions.clone();
    run(&mut sim, 1.0 / 240.0, 50);
    sim.set_pins(&PinSpec::UpperEdge).unwrap();
    assert_eq!(sim.model.fixed_indices(), (0..8).collect::<Vec<u32>>());
    let held: Vec<Vec3> = sim.state.positions[..8].to_vec();
    run(&mut sim, 1.0 / 240.0, 50);
    assert_eq!(&sim.state.positions[..8], &held[..]);
    sim.drop_cloth();
    assert!(sim.model.fixed_indices().is_empty());
    run(&mut sim, 1.0 / 240.0, 50);
    assert!(sim.state.positions[0].y < held[0].y - 0.01, "dropped cloth falls");
    sim.reset();
    assert_eq!(sim.state.positions, initial);
    assert_eq!(sim.model.fixed_indices(), vec![0, 7]);
    assert_eq!(sim.time(), 0.0);
}

/// A ray through the cloth picks the particle nearest the hit point; a miss picks nothing.
#[test]
fn pick_returns_the_particle_nearest_the_hit() {
    let sim = sim_of(grid(11, Plane::Xy, Vec3::new(0.0, 1.0, 0.0)), PinSpec::None, IntegratorKind::Xpbd);
    let mut rng = Lcg(11);
    for _ in 0..50 {
        let target = Vec3::new(rng.next() * 0.49, 1.0 + rng.next() * 0.49, 0.0);
        let ray = Ray { origin: target + Vec3::new(0.1, -0.2, 3.0), direction: Vec3::new(-0.1, 0.2, -3.0) };
        let hit = drape_sim::pick::pick(&sim.model, &sim.state.positions, ray, 0.1).expect("ray crosses the cloth");
        let nearest = (0..sim.state.positions.len())
            .min_by(|&a, &b| sim.state.positions[a].distance(target).total_cmp(&sim.state.positions[b].distance(target)))
            .unwrap();
        assert_eq!(hit.particle as usize, nearest, "target {target}");
        assert!(hit.point.distance(target) < 1e-4);
    }
    let miss = Ray { origin: Vec3::new(2.0, 1.0, 3.0), direction: Vec3::NEG_Z };
    assert!(drape_sim::pick::pick(&sim.model, &sim.state.positions, miss, 0.1).is_none());
}

/// Grabbing a particle and moving the target drags the cloth towards it; releasing lets go.
#[test]
fn grab_drags_the_cloth_and_release_lets_go() {
    for kind in [IntegratorKind::BackwardEuler, IntegratorKind::Xpbd, IntegratorKind::AdaptiveEuler] {
        let mut sim = sim_of(grid(8, Plane::Xy, Vec3::new(0.0, 1.5, 0.0)), PinSpec::UpperEdge, kind);
        let bottom = sim.state.positions[60];
        let hit = sim.grab(Ray { origin: bottom + Vec3::new(0.0, 0.0, 2.0), direction: Vec3::NEG_Z }).expect("grab");
        let grabbed = hit.particle as usize;
        let goal = sim.state.positions[grabbed] + Vec3::new(0.0, 0.0, 0.4);
        sim.move_grab(goal);
        run(&mut sim, 1.0 / 240.0, 480);
        assert!(sim.state.positions[grabbed].distance(goal) < 0.1, "{kind}: {} vs {goal}", sim.state.positions[grabbed]);
        sim.release();
        assert!(sim.control.grab.is_none());
    }
}
