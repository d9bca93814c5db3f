//! Scene files: presets, defaults, round trips and every kind of bad input.

use std::path::{Path, PathBuf};

use drape_scene::{Scene, SceneErrors, SceneFile};
use drape_sim::IntegratorKind;

fn scenes_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes")
}

fn presets() -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(scenes_dir())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    files
}

#[test]
fn every_preset_parses_builds_and_steps() {
    let files = presets();
    assert!(files.len() >= 7, "{files:?}");
    for path in files {
        let file = SceneFile::load(&path).unwrap_or_else(|e| panic!("{e}"));
        let mut sim = file.simulation().unwrap_or_else(|e| panic!("{e}"));
        for _ in 0..5 {
            sim.step(file.scene.solver.dt).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        }
    }
}

/// Switching any preset to an explicit method (as the panel's menu or `--integrator` does)
/// does not blow it up: the scene's substeps, chosen for its own method, are only the least
/// the explicit methods take.
#[test]
fn every_preset_steps_under_the_explicit_methods() {
    for path in presets() {
        for kind in [IntegratorKind::ForwardEuler, IntegratorKind::SymplecticEuler] {
            let mut file = SceneFile::load(&path).unwrap_or_else(|e| panic!("{e}"));
            file.scene.solver.integrator = kind;
            let mut sim = file.simulation().unwrap_or_else(|e| panic!("{e}"));
            for step in 0..3 {
                let stats = sim.step(file.scene.solver.dt).unwrap_or_else(|e| panic!("{}, {kind}, step {step}: {e}", path.display()));
                assert!(stats.substeps >= file.scene.solver.substeps.count() as u32);
            }
        }
    }
}

/// XPBD given a single substep a step (fast, and stretchy) keeps the default scene whole
/// through its fall onto the sphere: its damping term over its own denominator, left free,
/// over-corrected springs that stretch fast at such long substeps — 96 % stretch at the worst
/// here, and a tear at 1.06 s in `drape run --substeps 1`; bounded by the spring's full
/// projection it peaks at 19 % (the paper's form, before the damping had its own
/// denominator: 42 %). The bound is half the tear limit.
#[test]
fn xpbd_at_one_substep_keeps_the_default_scene_whole() {
    let mut file = SceneFile::load(&scenes_dir().join("default.toml")).unwrap();
    file.scene.solver.integrator = IntegratorKind::Xpbd;
    file.scene.solver.substeps = drape_scene::Substeps::Count(1);
    let mut sim = file.simulation().unwrap();
    let dt = file.scene.solver.dt;
    let mut peak = 0.0f32;
    for step in 0..(2.0 / dt).round() as usize {
        sim.step(dt).unwrap_or_else(|e| panic!("step {step}: {e}"));
        peak = peak.max(sim.diagnostics().max_stretch);
    }
    assert!(peak < 0.5, "peak stretch {:.1} %", peak * 100.0);
}

#[test]
fn built_in_scene_has_the_documented_defaults() {
    // The file states the mass and springs a scene that leaves them out gets.
    let mut stated = SceneFile::built_in().scene;
    assert_eq!(stated.cloth.mass, Some(drape_scene::DEFAULT_MASS));
    let model = SceneFile::built_in().simulation().unwrap().model;
    assert_eq!(stated.materials(&model), Scene::default().materials(&model));
    stated.cloth.mass = None;
    stated.springs = Scene::default().springs;
    assert_eq!(stated, Scene::default());
    let sim = SceneFile::built_in().simulation().unwrap();
    assert_eq!(sim.model.particle_count(), 1024);
    // structural 2·32·31 + shear 2·31² + bending 2·32·30
    assert_eq!(sim.model.springs.len(), 1984 + 1922 + 1920);
    assert_eq!(sim.model.triangles.len(), 1922);
}

#[test]
fn an_empty_file_is_the_default_scene() {
    assert_eq!(Scene::parse("", "empty.toml").unwrap(), Scene::default());
}

#[test]
fn scenes_round_trip_through_toml() {
    for path in presets() {
        let scene = SceneFile::load(&path).unwrap().scene;
        let again = Scene::parse(&scene.to_toml(), "round-trip").unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert_eq!(scene, again, "{}", path.display());
    }
}

#[test]
fn mesh_preset_loads_its_obj_with_upward_faces() {
    let file = SceneFile::load(&scenes_dir().join("round-tablecloth.toml")).unwrap();
    let sim = file.simulation().unwrap();
    assert_eq!(sim.model.particle_count(), 1261);
    assert_eq!(sim.model.triangles.len(), 2400);
    for t in &sim.model.triangles {
        let [a, b, c] = t.map(|i| sim.state.positions[i as usize]);
        assert!((b - a).cross(c - a).y > 0.0);
    }
    let com = sim.diagnostics().center_of_mass;
    assert!((com.y - 1.2).abs() < 1e-4, "mesh placed at its centre: {com}");
}

/// Parses `source` expecting failure; returns the rendered errors.
fn errors(source: &str) -> (SceneErrors, String) {
    let e = Scene::parse(source, "bad.toml").expect_err("must be refused");
    let text = e.to_string();
    (e, text)
}

#[test]
fn unknown_key_is_named_with_its_line() {
    let (e, text) = errors("name = \"x\"\n\n[cloth]\nmass = 0.2\nmas = 0.3\n");
    assert_eq!(e.0[0].line, Some(5), "{text}");
    assert!(text.contains("mas"), "{text}");
    assert!(text.contains("unknown field"), "{text}");
}

#[test]
fn wrong_type_is_named_with_key_and_line() {
    let (e, text) = errors("[cloth]\nmass = \"heavy\"\n");
    assert_eq!(e.0[0].line, Some(2), "{text}");
    assert_eq!(e.0[0].key.as_deref(), Some("cloth.mass"), "{text}");
}

#[test]
fn zero_and_negative_mass_are_refused_with_the_range() {
    for value in ["0.0", "-1.0"] {
        let (e, text) = errors(&format!("[cloth]\nmass = {value}\n"));
        assert_eq!(e.0[0].key.as_deref(), Some("cloth.mass"));
        assert_eq!(e.0[0].line, Some(2));
        assert!(text.contains("greater than 0"), "{text}");
    }
}

#[test]
fn zero_and_absurd_resolutions_are_refused() {
    for value in ["[0, 32]", "[100000, 100000]", "[1, 1]"] {
        let (e, text) = errors(&format!("[cloth]\nresolution = {value}\n"));
        assert_eq!(e.0[0].key.as_deref(), Some("cloth.resolution"), "{text}");
        assert!(text.contains("between 2 and 2048"), "{text}");
    }
    let (_, text) = errors("[cloth]\nresolution = [-3, 4]\n");
    assert!(text.contains("cloth.resolution") && text.contains(":2:"), "{text}");
}

#[test]
fn nan_and_infinite_values_are_refused() {
    let (e, text) = errors("[springs.shear]\nstiffness = nan\n");
    assert_eq!(e.0[0].key.as_deref(), Some("springs.shear.stiffness"), "{text}");
    assert!(text.contains("finite"), "{text}");
    let (e, _) = errors("gravity = [0.0, -inf, 0.0]\n");
    assert_eq!(e.0[0].key.as_deref(), Some("gravity"));
}

#[test]
fn zero_time_step_is_refused() {
    let (e, text) = errors("[solver]\ndt = 0.0\n");
    assert_eq!(e.0[0].key.as_deref(), Some("solver.dt"));
    assert_eq!(e.0[0].line, Some(2));
    assert!(text.contains("greater than 0"), "{text}");
}

#[test]
fn pin_index_out_of_range_is_refused() {
    let (e, text) = errors("[cloth]\nresolution = [4, 4]\npin = [0, 3, 16]\n");
    assert_eq!(e.0[0].key.as_deref(), Some("cloth.pin"));
    assert_eq!(e.0[0].line, Some(3));
    assert!(text.contains("16") && text.contains("0..=15"), "{text}");
}

#[test]
fn unknown_names_list_the_choices() {
    let (_, text) = errors("[solver]\nintegrator = \"rk4\"\n");
    assert!(text.contains("backward-euler") && text.contains("xpbd") && text.contains(":2:"), "{text}");
    let (_, text) = errors("[cloth]\npin = \"top\"\n");
    assert!(text.contains("upper-corners") && text.contains("cloth.pin"), "{text}");
}

#[test]
fn keys_for_another_shape_are_not_silently_ignored() {
    let (e, text) = errors("[cloth]\nshape = \"grid\"\nsegments = 10\n");
    assert_eq!(e.0[0].key.as_deref(), Some("cloth.segments"), "{text}");
    assert!(text.contains("rope"), "{text}");
}

#[test]
fn every_error_is_reported_not_just_the_first() {
    let (e, _) = errors("[cloth]\nmass = -1.0\n[solver]\ndt = 0.0\n[ground]\nrestitution = 2.0\n");
    let keys: Vec<_> = e.0.iter().filter_map(|e| e.key.clone()).collect();
    assert_eq!(keys, ["cloth.mass", "solver.dt", "ground.restitution"]);
}

#[test]
fn short_rope_and_missing_mesh_are_refused() {
    let (e, text) = errors("[cloth]\nshape = \"rope\"\nstart = [0.0, 1.0, 0.0]\nend = [1.0, 1.0, 0.0]\nlength = 0.5\n");
    assert_eq!(e.0[0].key.as_deref(), Some("cloth.length"), "{text}");
    let scene = Scene::parse("[cloth]\nshape = \"mesh\"\npath = \"no-such.obj\"\n", "m.toml").unwrap();
    let text = scene.simulation(Path::new("/nonexistent"), "m.toml").err().unwrap().to_string();
    assert!(text.contains("no-such.obj") && text.contains("cloth.path"), "{text}");
}

#[test]
fn syntax_errors_name_the_line() {
    let (e, text) = errors("[cloth]\nmass = = 2\n");
    assert_eq!(e.0[0].line, Some(2), "{text}");
}

#[test]
fn oversized_scene_file_is_refused_before_reading() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("huge.toml");
    let file = std::fs::File::create(&path).unwrap();
    file.set_len(drape_scene::limits::SCENE_BYTES + 1).unwrap();
    let text = SceneFile::load(&path).unwrap_err().to_string();
    assert!(text.contains("over the limit"), "{text}");
}

#[test]
fn captured_settings_round_trip_through_a_simulation() {
    let file = SceneFile::load(&scenes_dir().join("flag.toml")).unwrap();
    let sim = file.simulation().unwrap();
    let mut captured =
        Scene { cloth: file.scene.cloth.clone(), name: file.scene.name.clone(), view: file.scene.view.clone(), ..Scene::default() };
    captured.solver.dt = file.scene.solver.dt;
    captured.capture_settings(&sim);
    assert_eq!(captured, file.scene);
}

#[test]
fn bad_colliders_are_refused_with_their_key_line_and_range() {
    let (e, text) = errors("[[collider]]\nshape = \"cone\"\nradius = 1.0\n");
    assert!(e.0[0].key.as_deref().is_some_and(|k| k.starts_with("collider[0]")) && e.0[0].line == Some(2), "{text}");
    assert!(text.contains("cone") && text.contains("capsule"), "names the allowed shapes: {text}");
    let (e, text) = errors(
        "[[collider]]\nshape = \"sphere\"\ncenter = [0.0, 1.0, 0.0]\nradius = 1.0\n\n[[collider]]\nshape = \"capsule\"\nstart = [0.0, 0.0, 0.0]\nend = [0.0, 1.0, 0.0]\nradius = 0.0\n",
    );
    assert_eq!((e.0[0].key.as_deref(), e.0[0].line), (Some("collider[1].radius"), Some(10)), "{text}");
    assert!(text.contains("greater than 0"), "{text}");
    let (e, text) = errors("[[collider]]\nshape = \"sphere\"\ncenter = [0.0, 1.0, 0.0]\nradius = 0.5\nhalf_extents = [1.0, 1.0, 1.0]\n");
    assert_eq!((e.0[0].key.as_deref(), e.0[0].line), (Some("collider[0].half_extents"), Some(5)), "{text}");
    assert!(text.contains("does not apply to shape = \"sphere\""), "{text}");
    let (e, text) = errors("[[collider]]\nshape = \"box\"\ncenter = [0.0, 1.0, 0.0]\n");
    assert!(e.0[0].message.contains("needs `half_extents`"), "{text}");
    let (e, text) = errors("[[collider]]\nshape = \"box\"\ncenter = [0.0, 1.0, 0.0]\nhalf_extents = [1.0, -1.0, 1.0]\n");
    assert_eq!(e.0[0].key.as_deref(), Some("collider[0].half_extents"), "{text}");
    let (e, text) = errors("[collision]\nthickness = -0.001\n");
    assert_eq!((e.0[0].key.as_deref(), e.0[0].line), (Some("collision.thickness"), Some(2)), "{text}");
}

#[test]
fn bad_collider_meshes_are_refused_naming_the_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let cases: [(&str, &str, &[&str]); 4] = [
        ("empty.obj", "# nothing\n", &["empty.obj", "no faces"]),
        ("nan.obj", "v 0 0 0\nv 1 0 0\nv 0 nan 1\nf 1 2 3\n", &["nan.obj:3", "not a finite number"]),
        ("fan.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nv 0 -1 0\nf 1 2 3\nf 1 2 4\nf 2 1 5\n", &["fan.obj:8", "not manifold"]),
        ("missing-face.obj", "v 0 0 0\nv 1 0 0\nf 1 2 7\n", &["missing-face.obj"]),
    ];
    for (file, contents, expected) in cases {
        std::fs::write(dir.path().join(file), contents).unwrap();
        let source = format!("[[collider]]\nshape = \"mesh\"\npath = \"{file}\"\n");
        let scene = Scene::parse(&source, "c.toml").unwrap();
        let text = scene.simulation(dir.path(), "c.toml").err().unwrap().to_string();
        for part in expected {
            assert!(text.contains(part) && text.contains("collider[0].path"), "{file}: expected {part:?} in {text}");
        }
    }
    let scene = Scene::parse("[[collider]]\nshape = \"mesh\"\npath = \"absent.obj\"\n", "c.toml").unwrap();
    let text = scene.simulation(dir.path(), "c.toml").err().unwrap().to_string();
    assert!(text.contains("absent.obj") && text.contains("collider[0].path") && text.contains("No such file"), "{text}");
}

#[test]
fn colliders_and_collision_keys_survive_a_round_trip_and_a_capture() {
    let file = SceneFile::load(&scenes_dir().join("cape.toml")).unwrap();
    let mut sim = file.simulation().unwrap();
    assert_eq!(sim.model.environment.colliders.len(), 7);
    assert!(sim.model.environment.collision.self_collision);
    sim.move_collider(1, drape_sim::glam::Vec3::new(0.0, 0.1, 0.0));
    sim.step(file.scene.solver.dt).unwrap();
    let mut captured = file.scene.clone();
    captured.capture_settings(&sim);
    let again = Scene::parse(&captured.to_toml(), "again").unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(again.colliders.len(), 7);
    assert!((again.colliders[1].start.unwrap().y - (file.scene.colliders[1].start.unwrap().y + 0.1)).abs() < 1e-5);
    assert_eq!(again.collision, file.scene.collision);
    let table = SceneFile::load(&scenes_dir().join("table.toml")).unwrap();
    let rebuilt = Scene::parse(&table.scene.to_toml(), "t").unwrap();
    assert_eq!(rebuilt.colliders, table.scene.colliders);
}

/// `cloth.fold_on_ground`: the part of a vertical grid below the ground's surface (its height
/// plus the thickness) starts lying on it, folded towards +z, with every structural spring at
/// its rest length but the row crossing the fold, shortened by the corner it cuts (at most to
/// 1/√2 of it; squeezed onto the ground instead, rows fell on rows and their springs to
/// nothing); the key is refused on a flat grid, a rope, or with no ground.
#[test]
fn a_curtain_folded_onto_the_ground_keeps_its_lengths() {
    let source = "[cloth]\nsize = [0.5, 1.0]\nresolution = [6, 21]\ncenter = [0.0, 0.3, 0.0]\nfold_on_ground = true\n\
                  [ground]\nheight = 0.1\n[collision]\nthickness = 0.004\n[sphere]\nenabled = false\n";
    let sim = Scene::parse(source, "fold.toml").unwrap().simulation(Path::new("."), "fold.toml").unwrap();
    let (level, x) = (0.104, &sim.state.positions);
    let lying = x.iter().filter(|p| p.y == level).count();
    assert_eq!(lying, 7 * 6, "rows 14..=20, at 0.1 m down to −0.2 m, lie on the surface at 0.104 m");
    assert!(x.iter().all(|p| p.y >= level), "nothing starts below the surface");
    assert!(x.iter().filter(|p| p.y == level).all(|p| p.z > 0.0 && p.z < 0.305), "folded towards +z, by the depth it had");
    for s in sim.model.springs.iter().filter(|s| s.kind == drape_sim::SpringKind::Structural) {
        let (a, b) = (x[s.a as usize], x[s.b as usize]);
        let strain = a.distance(b) / s.rest - 1.0;
        if (a.y == level) == (b.y == level) {
            assert!(strain.abs() < 1e-5, "a structural spring starts at strain {strain}");
        } else {
            assert!((std::f32::consts::FRAC_1_SQRT_2 - 1.0..=1e-5).contains(&strain), "across the fold: strain {strain}");
        }
    }
    for (extra, expected) in [("plane = \"xz\"\n", "\"xy\""), ("shape = \"rope\"\n", "grid")] {
        let (e, text) = errors(&format!("[cloth]\nfold_on_ground = true\n{extra}"));
        assert_eq!(e.0[0].key.as_deref(), Some("cloth.fold_on_ground"), "{text}");
        assert!(text.contains(expected) && text.contains(":2:"), "{text}");
    }
    let (e, text) = errors("[cloth]\nfold_on_ground = true\n[ground]\nenabled = false\n");
    assert_eq!(e.0[0].key.as_deref(), Some("cloth.fold_on_ground"), "{text}");
    assert!(text.contains("ground"), "{text}");
}
