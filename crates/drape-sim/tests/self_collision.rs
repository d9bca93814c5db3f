//! Self-collision: a cloth dropped in a heap never passes through itself.

mod common;

use common::crossings::crossing_pairs;
use drape_sim::glam::{Vec2, Vec3};
use drape_sim::{GridSpec, IntegratorKind, PinSpec, Plane, Simulation};

/// A vertical N × N sheet, 1 m square, its lower edge `clearance` above the ground, free.
fn heap(n: usize, kind: IntegratorKind, self_collision: bool) -> Simulation {
    let grid = GridSpec { size: Vec2::ONE, columns: n, rows: n, mass: 0.2, center: Vec3::new(0.0, 0.55, 0.0), plane: Plane::Xy };
    let mut sim = Simulation::new(grid.build().unwrap(), &PinSpec::None, Vec3::ZERO, kind).unwrap();
    sim.model.environment.sphere.enabled = false;
    sim.model.environment.collision.self_collision = self_collision;
    // A small tilt so that the sheet folds over instead of standing on its edge.
    let tilt = drape_sim::glam::Quat::from_rotation_x(0.3);
    let centre = Vec3::new(0.0, 0.55, 0.0);
    for p in &mut sim.state.positions {
        *p = centre + tilt * (*p - centre);
    }
    sim
}

#[test]
#[ignore = "measurement: cargo test --release -p drape-sim --test self_collision -- --ignored --nocapture"]
fn measure_silk_heap() {
    let mut sim = heap(40, IntegratorKind::Xpbd, true);
    let silk = drape_sim::Fabric::named("silk").unwrap();
    sim.model.materials = silk.materials(Vec2::splat(1.0 / 39.0), 9.81);
    sim.params.substeps = 2;
    for frame in 0..180 {
        for _ in 0..4 {
            if let Err(e) = sim.step(1.0 / 240.0) {
                println!("{e}");
                return;
            }
        }
        let c = crossing_pairs(&sim.state.positions, &sim.model.triangles);
        let d = sim.diagnostics();
        println!("frame {frame}: crossings {c}, contacts {}, stretch {:.3}", sim.self_contacts(), d.max_stretch);
    }
}

#[test]
#[ignore = "measurement: cargo test --release -p drape-sim --test self_collision -- --ignored --nocapture"]
fn measure_heap_crossings() {
    for kind in [IntegratorKind::Xpbd, IntegratorKind::BackwardEuler] {
        for on in [false, true] {
            let mut sim = heap(32, kind, on);
            let mut worst = 0;
            let t = std::time::Instant::now();
            for frame in 0..180 {
                for _ in 0..4 {
                    sim.step(1.0 / 240.0).unwrap();
                }
                let c = crossing_pairs(&sim.state.positions, &sim.model.triangles);
                worst = worst.max(c);
                if frame % 30 == 29 {
                    let low = sim.state.positions.iter().map(|p| p.y).fold(f32::MAX, f32::min);
                    let high = sim.state.positions.iter().map(|p| p.y).fold(f32::MIN, f32::max);
                    println!("{kind} self={on} frame {frame}: crossings {c}, contacts {}, y {low:.4}..{high:.4}", sim.self_contacts());
                }
            }
            println!("{kind} self={on}: worst {worst}, {:.2} s", t.elapsed().as_secs_f32());
        }
    }
}
