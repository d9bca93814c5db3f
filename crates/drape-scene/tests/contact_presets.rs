//! The contact presets, run as `drape run` runs them: no two triangles of the cloth that share
//! no vertex intersect in any frame (counted by a helper independent of the solver), no
//! particle is deeper than 1 mm inside any collider, and a particle lying on the ground lies
//! still.

#[path = "../../drape-sim/tests/common/crossings.rs"]
mod crossings;

use std::path::Path;

use drape_scene::SceneFile;
use drape_sim::Simulation;

/// The worst of a run's frames.
struct Worst {
    /// Triangle pairs sharing no vertex that intersect.
    crossings: usize,
    /// The deepest penetration of any collider, m.
    depth: f32,
    /// Over the last half second, the largest vertical speed (m/s) of a particle lying on
    /// the ground (within 0.01 mm of where contacts keep it) at two frames in a row.
    resting_speed: f32,
    /// The largest structural stretch of any frame.
    stretch: f32,
    /// (Collider edge, cloth triangle) pairs where an edge of a mesh collider's triangles
    /// passes through the cloth: the collider showing through it.
    pierced: usize,
}

/// Runs `name` for `seconds` at 60 frames per second, at its own settings.
fn run(name: &str, seconds: f32) -> Worst {
    run_at(name, seconds, None, None, None).0
}

/// [`run`] with `kind` in place of the scene's integrator, `resolution` particles along each
/// side and the cloth made of `fabric` (`cloth.fabric`), where given; also returns the final
/// largest structural stretch.
fn run_at(
    name: &str,
    seconds: f32,
    kind: Option<drape_sim::IntegratorKind>,
    resolution: Option<u64>,
    fabric: Option<&str>,
) -> (Worst, f32) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes").join(name);
    let mut file = SceneFile::load(&path).unwrap_or_else(|e| panic!("{e}"));
    if let Some(n) = resolution {
        file.scene.cloth.resolution = [n, n];
    }
    if let Some(fabric) = fabric {
        file.scene.cloth.fabric = Some(fabric.to_string());
    }
    let mut sim = file.simulation().unwrap_or_else(|e| panic!("{e}"));
    if let Some(kind) = kind {
        sim.set_integrator(kind);
    }
    let dt = file.scene.solver.dt;
    let steps_per_frame = ((1.0 / 60.0) / dt).round().max(1.0) as usize;
    let mut worst = Worst { crossings: 0, depth: 0.0, resting_speed: 0.0, stretch: 0.0, pierced: 0 };
    let segments = collider_segments(&sim);
    let frames = (seconds * 60.0) as usize;
    let level = sim.model.environment.ground_level();
    let on_ground = |y: f32| y <= level + 1e-5;
    for frame in 0..frames {
        let before: Vec<bool> = sim.state.positions.iter().map(|x| on_ground(x.y)).collect();
        for _ in 0..steps_per_frame {
            sim.step(dt).unwrap_or_else(|e| panic!("{name}: {e}"));
        }
        let crossings = crossings::crossing_pairs(&sim.state.positions, &sim.model.triangles);
        assert!(crossings == 0 || frame > 0, "{name}: crossings at the start");
        worst.crossings = worst.crossings.max(crossings);
        worst.depth = worst.depth.max(penetration(&sim));
        worst.pierced = worst.pierced.max(crossings::segments_through(&sim.state.positions, &sim.model.triangles, &segments));
        worst.stretch = worst.stretch.max(sim.diagnostics().max_stretch);
        if frame + 30 >= frames {
            for (i, x) in sim.state.positions.iter().enumerate() {
                if before[i] && on_ground(x.y) {
                    worst.resting_speed = worst.resting_speed.max(sim.state.velocities[i].y.abs());
                }
            }
        }
    }
    (worst, sim.diagnostics().max_stretch)
}

/// The edges of the mesh colliders' triangles (each triangle's three; the colliders do not
/// move in these presets).
fn collider_segments(sim: &Simulation) -> Vec<[drape_sim::glam::Vec3; 2]> {
    let meshes = sim.model.environment.colliders.iter().filter_map(|c| match &c.shape {
        drape_sim::ColliderShape::Mesh(mesh) => Some(mesh),
        _ => None,
    });
    meshes.flat_map(|mesh| mesh.triangles().flat_map(|[a, b, c]| [[a, b], [b, c], [c, a]])).collect()
}

/// The deepest any particle is inside any collider (the ground, the sphere, the list), m.
fn penetration(sim: &Simulation) -> f32 {
    let env = &sim.model.environment;
    let mut deepest = 0.0f32;
    for &x in &sim.state.positions {
        if env.ground.enabled {
            deepest = deepest.max(env.ground.height - x.y);
        }
        if env.sphere.enabled {
            deepest = deepest.max(env.sphere.radius - x.distance(env.sphere.center));
        }
        for c in &env.colliders {
            if let Some(surface) = c.surface(x, 0.0) {
                deepest = deepest.max(-surface.distance);
            }
        }
    }
    deepest
}

/// The heap, twist and table presets at their own settings: no crossing triangle pairs in any
/// frame of their first 2 s, no particle deeper than 1 mm in a collider, no edge of the table
/// passing through the cloth (its rim showed through the cloth's chords along its whole
/// length, and its corners poked through, before the sharp edges' contacts), and the particles
/// lying on the ground still: pressed onto it by the layers above, they must not bounce off
/// it at the ground's restitution (0.2) times the speed they are pressed at, every step (the
/// heap's settled layers did, at up to 0.07 m/s with BDF2 and 0.4 with backward Euler; the
/// bound is a quarter of the resting speed, 2 |g| dt, below which nothing bounces).
#[test]
fn contact_presets_never_cross_themselves_nor_enter_a_collider() {
    for name in ["heap.toml", "twist.toml", "table.toml"] {
        let worst = run(name, 2.0);
        assert_eq!(worst.crossings, 0, "{name}: triangle pairs crossing");
        assert!(worst.depth <= 0.001, "{name}: {} mm inside a collider", worst.depth * 1000.0);
        assert_eq!(worst.pierced, 0, "{name}: a collider's edges pass through the cloth");
        assert!(worst.resting_speed <= 0.02, "{name}: a particle lying on the ground moves at {} m/s", worst.resting_speed);
    }
}

/// The heap under XPBD, the fast method, which the preset does not use: no crossing in any
/// frame of 2 s, and not held stretched by its contacts. Resolved only after XPBD's substeps,
/// the contacts of a dense heap crossed in up to 96 triangle pairs and held it 54 % stretched
/// at the end (73 % at the worst); held inside the substeps (`HeldContacts`) it ends near the
/// material's stretch (2.5 %, since the damping no longer softens XPBD's springs — 4.3 %
/// before; BDF2 gives the material's 1.9 %), so the bound is twice that.
#[test]
fn the_heap_under_xpbd_never_crosses_itself_nor_stays_stretched() {
    let (worst, stretch) = run_at("heap.toml", 2.0, Some(drape_sim::IntegratorKind::Xpbd), None, None);
    assert_eq!(worst.crossings, 0, "triangle pairs crossing");
    assert!(worst.depth <= 0.001, "{} mm inside a collider", worst.depth * 1000.0);
    assert!(stretch <= 0.05, "the heap ends {:.1} % stretched", stretch * 100.0);
}

/// The heap at 64 × 64 under its own BDF2 and under backward Euler, through the first fold
/// onto the floor (0.75 s): no crossing in any frame, no tear. The response's sweeps used to
/// push bottom-layer particles into the floor and the contacts with it pushed them out again
/// after the rounds, unseen, through the layer lying on them: 184 pairs crossed at 0.42 s,
/// and the cloth tore at 0.55 s (BDF2).
#[test]
fn a_fine_heap_pressed_onto_the_floor_never_crosses_itself() {
    for kind in [drape_sim::IntegratorKind::Bdf2, drape_sim::IntegratorKind::BackwardEuler] {
        let (worst, _) = run_at("heap.toml", 0.75, Some(kind), Some(64), None);
        assert_eq!(worst.crossings, 0, "{kind}: triangle pairs crossing");
    }
}

/// The heap at 80 × 80 under its own BDF2 through its first folds (0.5 s), where the
/// thickness is a third of a spring (h / L₀ = 0.32): no crossing, and never more than 35 %
/// stretched. The response, which moves particles by up to about h whatever their springs,
/// stretched it to 56 % at 0.47 s (at 128 × 128 to 91 %, or it tore) before a step whose
/// response adds more than 10 points of strain was taken again in halves; 27 % since (18 %
/// with steps of exactly 1/240 s instead of the preset's 0.0041667 s: the crumpling is
/// chaotic, hence the margin). The same fall without self-collision peaks at 8 %.
#[test]
fn a_heap_finer_than_its_thickness_is_not_torn_by_its_contacts() {
    let (worst, _) = run_at("heap.toml", 0.5, Some(drape_sim::IntegratorKind::Bdf2), Some(80), None);
    assert_eq!(worst.crossings, 0, "triangle pairs crossing");
    assert!(worst.stretch <= 0.35, "the heap stretched {:.1} %", worst.stretch * 100.0);
}

/// The heap made of silk and of polyester (light, nearly free to bend at the grid's scale:
/// they crumple into grid-sized folds) under its own BDF2, through the fold onto the floor and
/// the crumpling after it (0.75 s): no crossing in any frame. With three rounds of detection
/// and no step taken again in halves, silk crossed in up to 65 pairs from 0.28 s on and
/// stayed tangled.
#[test]
fn crumpling_fabrics_heaped_never_cross_themselves() {
    for fabric in ["silk", "polyester"] {
        let (worst, _) = run_at("heap.toml", 0.75, None, None, Some(fabric));
        assert_eq!(worst.crossings, 0, "{fabric}: triangle pairs crossing");
    }
}

/// Every preset, with every integrator for 0.5 s: nothing deeper than 1 mm in a collider.
#[test]
fn no_integrator_pushes_a_preset_into_a_collider() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes");
    for name in ["table.toml", "cape.toml", "tablecloth.toml", "heap.toml"] {
        for kind in drape_sim::IntegratorKind::ALL {
            if matches!(
                kind,
                drape_sim::IntegratorKind::ForwardEuler
                    | drape_sim::IntegratorKind::AdaptiveEuler
                    | drape_sim::IntegratorKind::SymplecticEuler
            ) {
                continue; // their stability bounds take thousands of substeps on these cloths: run below
            }
            let file = SceneFile::load(&dir.join(name)).unwrap();
            let mut sim = file.simulation().unwrap();
            sim.set_integrator(kind);
            for _ in 0..120 {
                sim.step(file.scene.solver.dt).unwrap_or_else(|e| panic!("{name}, {kind}: {e}"));
                let depth = penetration(&sim);
                assert!(depth <= 0.001, "{name}, {kind}: {} mm inside a collider", depth * 1000.0);
            }
        }
    }
}

#[test]
#[ignore = "measurement: cargo test --release -p drape-scene --test contact_presets -- --ignored --nocapture"]
fn measure_contact_presets() {
    for name in ["heap.toml", "twist.toml", "table.toml", "cape.toml", "tablecloth.toml"] {
        let t = std::time::Instant::now();
        let worst = run(name, 4.0);
        println!(
            "{name}: worst crossings {}, deepest {:.2} mm, resting on the ground at up to {:.4} m/s, {:.1} s",
            worst.crossings,
            worst.depth * 1000.0,
            worst.resting_speed,
            t.elapsed().as_secs_f32()
        );
    }
}

/// The heap under each implicit-type integrator: worst crossings, final and peak stretch and
/// cost, over 3 s (the preset itself uses BDF2).
#[test]
#[ignore = "measurement: cargo test --release -p drape-scene --test contact_presets measure_heap -- --ignored --nocapture"]
fn measure_heap_under_each_integrator() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/heap.toml");
    let file = SceneFile::load(&path).unwrap();
    for kind in [drape_sim::IntegratorKind::Xpbd, drape_sim::IntegratorKind::Bdf2, drape_sim::IntegratorKind::BackwardEuler] {
        let mut sim = file.simulation().unwrap();
        sim.set_integrator(kind);
        let dt = file.scene.solver.dt;
        let t = std::time::Instant::now();
        let (mut crossings, mut peak, mut stretch, mut frames_crossing) = (0, 0.0f32, 0.0f32, 0);
        let mut simulated = 0.0;
        for _ in 0..180 {
            for _ in 0..4 {
                if sim.step(dt).is_err() {
                    break;
                }
            }
            if sim.failure().is_some() {
                println!("{kind}: failed: {}", sim.failure().unwrap());
                break;
            }
            simulated += 4.0 * dt;
            let c = crossings::crossing_pairs(&sim.state.positions, &sim.model.triangles);
            crossings = crossings.max(c);
            frames_crossing += (c > 0) as usize;
            stretch = sim.diagnostics().max_stretch;
            peak = peak.max(stretch);
        }
        let wall = t.elapsed().as_secs_f32();
        println!(
            "{kind}: worst crossings {crossings} ({frames_crossing} frames), final stretch {:.1} %, peak {:.1} %, {:.2} wall s per simulated s (crossing count included)",
            stretch * 100.0,
            peak * 100.0,
            wall / simulated
        );
    }
}

/// The table under every integrator over 2 s: worst crossings, collider edges through the
/// cloth, depth in the table, final and peak stretch, and cost (the explicit methods at their
/// stability bound take 130-odd substeps a step: minutes in all).
#[test]
#[ignore = "measurement: cargo test --release -p drape-scene --test contact_presets measure_table -- --ignored --nocapture"]
fn measure_table_under_each_integrator() {
    for kind in drape_sim::IntegratorKind::ALL {
        let t = std::time::Instant::now();
        let (worst, stretch) = run_at("table.toml", 2.0, Some(kind), None, None);
        println!(
            "{kind}: crossings {}, edges through {}, deepest {:.2} mm, final / peak stretch {:.2} % / {:.2} %, {:.1} s",
            worst.crossings,
            worst.pierced,
            worst.depth * 1000.0,
            stretch * 100.0,
            worst.stretch * 100.0,
            t.elapsed().as_secs_f32()
        );
    }
}
