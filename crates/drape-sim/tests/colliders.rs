//! Each collider shape against mechanics with a closed form: a particle comes to rest the
//! thickness above a capsule, a box and a mesh face; a cloth slides on a mesh plane at μ g; a
//! body bounces off a box to e² of its drop; a moving box carries what rests on it.

mod common;

use common::*;
use drape_sim::glam::Vec3;
use drape_sim::{Collider, ColliderShape, ContactMaterial, Environment, IntegratorKind, MeshCollider, PinSpec, RopeSpec, Simulation};

/// A closed unit-size box mesh (the cube [−½, ½]³ scaled by `size`, centred at `centre`).
fn cube_mesh(centre: Vec3, size: Vec3) -> MeshCollider {
    let v: Vec<Vec3> =
        (0..8).map(|i| centre + size * (Vec3::new((i & 1) as f32, ((i >> 1) & 1) as f32, ((i >> 2) & 1) as f32) - 0.5)).collect();
    let quads = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
    MeshCollider::new(v, quads.iter().flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]]).collect()).unwrap()
}

/// A square open sheet mesh at height `y`, 8 m across, solid below.
fn sheet_mesh(y: f32) -> MeshCollider {
    let v = vec![Vec3::new(-4.0, y, -4.0), Vec3::new(4.0, y, -4.0), Vec3::new(4.0, y, 4.0), Vec3::new(-4.0, y, 4.0)];
    let mut mesh = MeshCollider::new(v, vec![[0, 2, 1], [0, 3, 2]]).unwrap();
    mesh.orient_towards(Vec3::new(0.0, y + 1.0, 0.0));
    mesh
}

/// Only `shape` (no ground, no sphere), with `contact`.
fn only(shape: ColliderShape, contact: ContactMaterial) -> impl Fn(&mut Environment) {
    move |env: &mut Environment| {
        env.ground.enabled = false;
        env.sphere.enabled = false;
        env.colliders = vec![Collider::new(shape.clone(), contact)];
    }
}

/// Each shape with its top at y = 0.5 under the particle at x = 0, z = 0.
fn shapes() -> Vec<(&'static str, ColliderShape)> {
    vec![
        ("sphere", ColliderShape::Sphere { center: Vec3::new(0.0, 0.2, 0.0), radius: 0.3 }),
        ("capsule", ColliderShape::Capsule { start: Vec3::new(-0.5, 0.3, 0.0), end: Vec3::new(0.5, 0.3, 0.0), radius: 0.2 }),
        ("box", ColliderShape::Box { center: Vec3::new(0.0, 0.25, 0.0), half_extents: Vec3::new(0.4, 0.25, 0.3), rotation: 0.7 }),
        ("mesh", ColliderShape::Mesh(cube_mesh(Vec3::new(0.0, 0.25, 0.0), Vec3::new(0.8, 0.5, 0.6)))),
    ]
}

/// A particle dropped onto the top of each shape comes to rest at the thickness h above it
/// (within 0.1 mm) with every integrator: the contact keeps φ(x) = h exactly at rest, so the
/// only error is how far gravity moves it within one step (g h_step² ≈ 0.03 mm at 1/600 s);
/// its speed is below 2 g h_step (forward Euler moves with the velocity of the step before,
/// so gravity's g h_step of one step is always left over).
#[test]
fn a_particle_comes_to_rest_the_thickness_above_each_shape() {
    for (name, shape) in shapes() {
        for kind in IntegratorKind::ALL {
            let rope = RopeSpec { start: Vec3::new(0.0, 0.7, 0.0), end: Vec3::new(0.0, 0.7, 0.01), segments: 1, length: None, mass: 0.01 };
            let mut sim = sim_of(rope.build().unwrap(), PinSpec::None, kind);
            sim.model.materials = drape_sim::Materials::uniform(drape_sim::Material { stiffness: 0.0, damping: 0.0 });
            sim.model.environment.air.density = 0.0;
            only(shape.clone(), ContactMaterial { friction: 1.0, restitution: 0.0 })(&mut sim.model.environment);
            run(&mut sim, 1.0 / 600.0, 600);
            let h = sim.model.environment.collision.thickness;
            let (y, speed) = (sim.state.positions[0].y, sim.state.velocities[0].length());
            assert!((y - 0.5 - h).abs() < 1e-4, "{name}, {kind}: rests at y = {y}, expected {}", 0.5 + h);
            assert!(speed < 2.0 * 9.81 / 600.0, "{name}, {kind}: still moving at {speed} m/s");
        }
    }
}

/// A particle dropped just outside a box's top edge is never nearer than the thickness: the
/// edge is rounded by the distance h, and the particle slides off it.
#[test]
fn a_particle_on_a_box_edge_stays_the_thickness_from_it() {
    let shape = ColliderShape::Box { center: Vec3::new(0.0, 0.25, 0.0), half_extents: Vec3::new(0.4, 0.25, 0.3), rotation: 0.0 };
    let collider = Collider::new(shape.clone(), ContactMaterial { friction: 0.0, restitution: 0.0 });
    for kind in IntegratorKind::ALL {
        let rope = RopeSpec { start: Vec3::new(0.401, 0.7, 0.0), end: Vec3::new(0.401, 0.7, 0.01), segments: 1, length: None, mass: 0.01 };
        let mut sim = sim_of(rope.build().unwrap(), PinSpec::None, kind);
        sim.model.materials = drape_sim::Materials::uniform(drape_sim::Material { stiffness: 0.0, damping: 0.0 });
        only(shape.clone(), ContactMaterial { friction: 0.0, restitution: 0.0 })(&mut sim.model.environment);
        let h = sim.model.environment.collision.thickness;
        for _ in 0..600 {
            sim.step(1.0 / 600.0).unwrap();
            let distance = collider.surface(sim.state.positions[0], 1.0).map_or(1.0, |s| s.distance);
            assert!(distance >= h - 1e-4, "{kind}: {distance} m from the box at {}", sim.state.positions[0]);
        }
        assert!(sim.state.positions[0].y < 0.4, "{kind}: slid off the edge ({})", sim.state.positions[0]);
    }
}

/// A cloth sliding on an open mesh plane decelerates at μ g (±1 %), as on the ground.
#[test]
fn friction_on_a_mesh_plane_decelerates_at_mu_g() {
    let mu = 0.3;
    for kind in IntegratorKind::ALL {
        let plane = ColliderShape::Mesh(sheet_mesh(0.0));
        let (v, expected) = slide(kind, mu, only(plane, ContactMaterial { friction: mu, restitution: 0.0 }), 0.0);
        assert!((v / expected - 1.0).abs() < 0.01, "{kind}: v = {v}, expected {expected}");
    }
}

/// A body dropped onto a box with restitution e rises to e² of its drop height (±2 %).
#[test]
fn restitution_on_a_box_rises_to_e_squared() {
    let e = 0.5;
    let shape = ColliderShape::Box { center: Vec3::new(0.0, -0.5, 0.0), half_extents: Vec3::new(2.0, 0.5, 2.0), rotation: 0.3 };
    for kind in IntegratorKind::ALL {
        let apex = bounce_apex(kind, only(shape.clone(), ContactMaterial { friction: 0.0, restitution: e }), 0.0);
        assert!((apex / (e * e) - 1.0).abs() < 0.02, "{kind}: apex ratio {apex}, expected {}", e * e);
    }
}

/// A cloth resting on a box that moves sideways at 0.5 m/s is carried along by friction
/// (μ = 1 holds it: the box accelerates it only at the start), and stays on top.
#[test]
fn a_moving_box_carries_the_cloth_resting_on_it() {
    for kind in [IntegratorKind::Xpbd, IntegratorKind::BackwardEuler, IntegratorKind::Bdf2, IntegratorKind::SymplecticEuler] {
        let shape = ColliderShape::Box { center: Vec3::new(0.0, -0.5, 0.0), half_extents: Vec3::new(2.0, 0.5, 2.0), rotation: 0.0 };
        let mut sim = sim_of(grid(4, drape_sim::Plane::Xz, Vec3::new(0.0, 0.004, 0.0)), PinSpec::None, kind);
        sim.params.auto_substeps = true;
        sim.model.environment.air.density = 0.0;
        only(shape, ContactMaterial { friction: 1.0, restitution: 0.0 })(&mut sim.model.environment);
        let dt = 1.0 / 240.0;
        for _ in 0..240 {
            sim.move_collider(0, Vec3::new(0.5 * dt, 0.0, 0.0));
            sim.step(dt).unwrap();
        }
        let d = sim.diagnostics();
        let v = d.momentum.x / sim.model.total_mass();
        assert!((v - 0.5).abs() < 0.02, "{kind}: cloth moves at {v} m/s, the box at 0.5");
        assert!((d.center_of_mass.x - 0.5).abs() < 0.05, "{kind}: cloth at x = {}", d.center_of_mass.x);
    }
}

/// A ray straight down onto each shape from 2 m above its top meets it at its top: the ray
/// parameter is the distance to the top (unit direction), within the sphere tracing's stop
/// distance (0.1 mm); a ray beside it, or pointing away, misses.
#[test]
fn a_ray_meets_each_shape_at_its_surface() {
    let ray = |origin: Vec3, direction: Vec3| drape_sim::Ray { origin, direction };
    for (name, shape) in shapes() {
        let collider = Collider::new(shape, ContactMaterial { friction: 0.5, restitution: 0.0 });
        let (lo, hi) = collider.bounds();
        let above = Vec3::new(collider.center().x, hi.y + 2.0, collider.center().z);
        let top = collider.surface(Vec3::new(above.x, hi.y, above.z), 1.0).map_or(0.0, |s| s.distance);
        let t = collider.ray_hit(ray(above, -Vec3::Y), 100.0).unwrap_or_else(|| panic!("{name}: the ray down misses"));
        assert!((t - (2.0 + top)).abs() < 2e-4, "{name}: met at {t}, the top is {} below", 2.0 + top);
        let beside = Vec3::new(hi.x + 0.5, hi.y + 2.0, above.z);
        assert_eq!(collider.ray_hit(ray(beside, -Vec3::Y), 100.0), None, "{name}: a ray beside it");
        assert_eq!(collider.ray_hit(ray(above, Vec3::Y), 100.0), None, "{name}: a ray away from it");
        assert!(lo.y < hi.y);
    }
}

/// The twelve edges of a box given as in [`ColliderShape::Box`], from its corners (those that
/// differ along one axis joined).
fn box_segments(center: Vec3, half: Vec3, rotation: f32) -> Vec<[Vec3; 2]> {
    let (s, c) = rotation.sin_cos();
    let corner = |k: usize| {
        let sign = |bit: usize| if (k >> bit) & 1 == 1 { 1.0 } else { -1.0 };
        let local = Vec3::new(sign(0) * half.x, sign(1) * half.y, sign(2) * half.z);
        center + Vec3::new(c * local.x + s * local.z, local.y, -s * local.x + c * local.z)
    };
    let mut segments = Vec::new();
    for k in 0..8 {
        for bit in 0..3 {
            if (k >> bit) & 1 == 0 {
                segments.push([corner(k), corner(k | 1 << bit)]);
            }
        }
    }
    segments
}

/// A box (center, half sizes, turn about y) as a `Box` collider and as a closed mesh, with
/// its twelve edges.
fn turned_box() -> ([(&'static str, ColliderShape); 2], Vec<[Vec3; 2]>) {
    let (center, half, rotation) = (Vec3::new(0.05, 0.2, 0.0), Vec3::new(0.2, 0.2, 0.15), 0.3f32);
    let (s, c) = rotation.sin_cos();
    let turned = |v: Vec3| Vec3::new(c * v.x + s * v.z, v.y, -s * v.x + c * v.z);
    let corners: Vec<Vec3> = (0..8)
        .map(|k| {
            let sign = |bit: usize| if (k >> bit) & 1 == 1 { 1.0 } else { -1.0 };
            center + turned(Vec3::new(sign(0) * half.x, sign(1) * half.y, sign(2) * half.z))
        })
        .collect();
    let quads = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
    let mesh = MeshCollider::new(corners, quads.iter().flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]]).collect()).unwrap();
    let shapes = [("box", ColliderShape::Box { center, half_extents: half, rotation }), ("mesh", ColliderShape::Mesh(mesh))];
    (shapes, box_segments(center, half, rotation))
}

/// A sheet 1 m across, flat over `shape` (nothing else in the world), under `kind`: 24 × 24,
/// or 12 × 12 for the explicit methods, whose stability bound asks for 1 378 substeps a step
/// at 24 × 24 (20 s a run) and 315 at 12 × 12, where the chords cut the box's edges deeper
/// (9 cm apart).
fn sheet_over(shape: &ColliderShape, kind: IntegratorKind) -> Simulation {
    let n = if kind.unconditionally_stable() { 24 } else { 12 };
    let mut sim = Simulation::new(grid(n, drape_sim::Plane::Xz, Vec3::new(0.0, 0.45, 0.0)), &PinSpec::None, Vec3::ZERO, kind).unwrap();
    only(shape.clone(), ContactMaterial { friction: 0.5, restitution: 0.0 })(&mut sim.model.environment);
    sim
}

/// A sheet dropped flat over a box (and over the same box as a mesh) drapes over its edges
/// and corners without any of them showing through: no edge of the box passes through a
/// triangle of the cloth in any frame of its last half second, with every integrator (the
/// explicit methods hold the contacts inside their substeps), and the sheet is neither held
/// stretched over the box by them nor let slide off it. Particle contacts alone keep the particles h off the box
/// while the triangles between them cut its corners — a grid 4.3 cm apart over a right angle
/// leaves the chord about 4.3 / (2√2) − 0.4 = 1.1 cm inside: without the sharp features'
/// contacts, 6–22 pairs each frame (6 with the edges' alone, the corners poking through).
#[test]
fn a_sheet_draped_over_a_box_hides_its_edges_and_corners() {
    let (shapes, segments) = turned_box();
    for (name, shape) in &shapes {
        for kind in IntegratorKind::ALL {
            let mut sim = sheet_over(shape, kind);
            let mut worst = 0;
            for frame in 0..60 {
                run(&mut sim, 1.0 / 240.0, 4);
                if frame >= 30 {
                    worst = worst.max(common::crossings::segments_through(&sim.state.positions, &sim.model.triangles, &segments));
                }
            }
            assert_eq!(worst, 0, "{name}, {kind}: the box's edges pass through the cloth");
            let lowest = sim.state.positions.iter().map(|x| x.y).fold(f32::MAX, f32::min);
            assert!(lowest < 0.2, "{name}, {kind}: the cloth drapes over the box (lowest point {lowest})");
            // Not held stretched over the box by its contacts: the methods rest at 2–5 %
            // (explicit 2.1–2.4 % at 12 × 12, backward Euler 3.0–3.3 %, XPBD 3.7–4.0 %, BDF2
            // 4.9–5.0 %), where the implicit methods, their contacts answered only after each
            // solve, were held at 30 % (BDF2) and 41 % (backward Euler).
            let stretch = sim.diagnostics().max_stretch;
            assert!(stretch < 0.1, "{name}, {kind}: the sheet over the box is stretched {:.1} %", 100.0 * stretch);
            // Nor let slide off the box: its longer side hangs 10 cm further, but friction
            // over a right-angled rim holds a tension ratio of e^(μ π/2) = 2.2 (capstan), so
            // the sheet only settles where the drop left it, 0.5–1.3 cm off its start under
            // every method; XPBD's contacts held in its substeps without friction let it
            // slide 11–12 cm in the second.
            let slid = sim.diagnostics().center_of_mass.with_y(0.0).length();
            assert!(slid < 0.03, "{name}, {kind}: the sheet slid {:.1} cm off the box", 100.0 * slid);
        }
    }
}

/// The draped sheet stays over the box's edges while the box slides under it at 0.24 m/s
/// (1 mm a step, moved before each step as the app's keys move it), XPBD and symplectic Euler
/// holding the contacts inside their substeps at the edges' new places: no edge through the cloth in any frame, and
/// the sheet carried along by friction.
#[test]
fn a_box_sliding_under_a_draped_sheet_never_shows_through_it() {
    let (shapes, segments) = turned_box();
    for kind in [IntegratorKind::Xpbd, IntegratorKind::Bdf2, IntegratorKind::SymplecticEuler] {
        let mut sim = sheet_over(&shapes[0].1, kind);
        run(&mut sim, 1.0 / 240.0, 120);
        let mut worst = 0;
        for step in 1..=120 {
            sim.move_collider(0, Vec3::new(0.001, 0.0, 0.0));
            run(&mut sim, 1.0 / 240.0, 1);
            let moved: Vec<[Vec3; 2]> =
                segments.iter().map(|[a, b]| [*a + Vec3::X * (0.001 * step as f32), *b + Vec3::X * (0.001 * step as f32)]).collect();
            worst = worst.max(common::crossings::segments_through(&sim.state.positions, &sim.model.triangles, &moved));
        }
        assert_eq!(worst, 0, "{kind}: the sliding box's edges pass through the cloth");
        // Against the same sheet over a box left still (which slides off its longer side).
        let mut still = sheet_over(&shapes[0].1, kind);
        run(&mut still, 1.0 / 240.0, 240);
        let mean_x = |x: &[Vec3]| x.iter().map(|p| p.x).sum::<f32>() / x.len() as f32;
        let carried = mean_x(&sim.state.positions) - mean_x(&still.state.positions);
        assert!(carried > 0.02, "{kind}: the sheet is carried along by friction ({carried} m of the box's 0.12 m)");
    }
}

/// A sheet dropped over an open square (a table top without legs: two triangles, solid on
/// neither side beyond the thickness) drapes over its rims and corners and never passes
/// through it: in no frame of its second half second does a rim pass through a triangle of
/// the cloth or an edge of the cloth through the square, under every integrator, and the
/// sheet is not held stretched by its contacts. Before the rims were contacts of their own,
/// 8–12 rim and 38–86 cloth-edge crossings a frame (the cloth folded round the rim more
/// tightly than its spacing cut under it), and XPBD tore it (the space just past a rim and
/// below the sheet's plane counted as inside, by the rim's pseudo-normal, its one face's, and
/// threw the hanging cloth back over the rim).
#[test]
fn a_sheet_draped_over_an_open_square_never_passes_through_it() {
    let (c, hx, hz) = (Vec3::new(0.05, 0.4, 0.0), 0.2, 0.15);
    let corners = vec![c + Vec3::new(-hx, 0.0, -hz), c + Vec3::new(hx, 0.0, -hz), c + Vec3::new(hx, 0.0, hz), c + Vec3::new(-hx, 0.0, hz)];
    let rims: Vec<[Vec3; 2]> = (0..4).map(|k| [corners[k], corners[(k + 1) % 4]]).collect();
    let faces = vec![[0, 2, 1], [0, 3, 2]];
    let mut mesh = MeshCollider::new(corners.clone(), faces.clone()).unwrap();
    mesh.orient_towards(c + Vec3::Y);
    for kind in IntegratorKind::ALL {
        let mut sim = sheet_over(&ColliderShape::Mesh(mesh.clone()), kind);
        sim.model.environment.ground.enabled = true;
        let (mut rims_through, mut through_square) = (0, 0);
        for frame in 0..60 {
            run(&mut sim, 1.0 / 240.0, 4);
            if frame >= 30 {
                let x = &sim.state.positions;
                rims_through = rims_through.max(common::crossings::segments_through(x, &sim.model.triangles, &rims));
                let edges: Vec<[Vec3; 2]> =
                    sim.model.triangles.iter().flat_map(|t| (0..3).map(move |k| [x[t[k] as usize], x[t[(k + 1) % 3] as usize]])).collect();
                through_square = through_square.max(common::crossings::segments_through(&corners, &faces, &edges));
            }
        }
        assert_eq!((rims_through, through_square), (0, 0), "{kind}: rims through the cloth, cloth edges through the square");
        let lowest = sim.state.positions.iter().map(|x| x.y).fold(f32::MAX, f32::min);
        assert!(lowest < 0.3, "{kind}: the cloth drapes over the square (lowest point {lowest})");
        let stretch = sim.diagnostics().max_stretch;
        assert!(stretch < 0.1, "{kind}: the sheet over the square is stretched {:.1} %", 100.0 * stretch);
    }
}
