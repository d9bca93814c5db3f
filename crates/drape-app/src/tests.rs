//! The panel and keyboard logic driven through egui_kittest, as a user would.

use drape_scene::SceneFile;
use drape_sim::IntegratorKind;
use egui::Key;
use egui::accesskit::Role;
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;

use super::panels::simulation::FrameStats;
use super::session::{ControlTarget, Session, TextureChoice};
use super::{control_panel, input, overlays};

fn harness() -> Harness<'static, Session> {
    let session = Session::new(SceneFile::built_in()).unwrap();
    Harness::builder().with_size(egui::vec2(420.0, 1600.0)).build_ui_state(
        |ui, session: &mut Session| {
            input::keyboard(ui.ctx(), session);
            control_panel(ui, session, FrameStats::default(), &[]);
        },
        session,
    )
}

fn click(h: &mut Harness<'static, Session>, label: &str) {
    h.get_by_label(label).click();
    h.run();
}

#[test]
fn pause_step_and_reset_buttons() {
    let mut h = harness();
    click(&mut h, "Pause");
    assert!(h.state().paused);
    let dt = h.state().dt as f64;
    click(&mut h, "Step");
    assert!((h.state().sim.time() - dt).abs() < 1e-9);
    click(&mut h, "Resume");
    assert!(!h.state().paused);
    click(&mut h, "Reset");
    assert_eq!(h.state().sim.time(), 0.0);
}

#[test]
fn pin_mode_buttons_change_the_fixed_particles_while_running() {
    let mut h = harness();
    click(&mut h, "Upper corners");
    assert_eq!(h.state().sim.model.fixed_indices(), vec![0, 31]);
    click(&mut h, "Upper edge");
    assert_eq!(h.state().sim.model.fixed_indices().len(), 32);
    click(&mut h, "Drop");
    assert!(h.state().sim.model.fixed_indices().is_empty());
}

#[test]
fn wind_toggle_and_grab_checkbox() {
    let mut h = harness();
    click(&mut h, "Howling");
    assert!(h.state().sim.control.wind.enabled);
    click(&mut h, "Calm");
    assert!(!h.state().sim.control.wind.enabled);
    click(&mut h, "Grab mode");
    assert!(h.state().grab_mode);
    click(&mut h, "Grab mode");
    assert!(!h.state().grab_mode);
}

#[test]
fn integrator_menu_switches_integrator() {
    let mut h = harness();
    click(&mut h, "Integrator");
    click(&mut h, "xpbd");
    assert_eq!(h.state().sim.integrator(), IntegratorKind::Xpbd);
}

#[test]
fn held_keys_move_the_control_target_and_space_pauses() {
    let mut h = harness();
    let before = h.state().sim.control.pins[0].target;
    h.key_down(Key::D);
    for _ in 0..10 {
        h.step();
    }
    h.key_up(Key::D);
    h.run();
    let moved = h.state().sim.control.pins[0].target - before;
    assert!(moved.x > 0.0 && moved.y.abs() < 1e-6, "D moves the pins right: {moved}");
    h.get_by_role_and_label(Role::RadioButton, "Light").click();
    h.run();
    assert_eq!(h.state().target, ControlTarget::Light);
    let light = h.state().view.light.position;
    h.key_down(Key::W);
    for _ in 0..5 {
        h.step();
    }
    h.key_up(Key::W);
    h.run();
    assert!(h.state().view.light.position.y > light.y, "W moves the light up");
    h.key_press(Key::Space);
    h.run();
    assert!(h.state().paused);
}

/// A move of the pins (held keys move their targets by speed × frame time) is spread over the
/// frame's steps: after a frame of four steps the pins move at the move over the frame's time.
/// (Moved all at once, the pins jumped in the frame's first step and stood still in the
/// others, so their velocity after the frame was 0.)
#[test]
fn pins_moved_by_the_keys_move_through_the_frames_steps() {
    let mut session = Session::new(SceneFile::built_in()).unwrap();
    let dt = session.dt as f64;
    session.advance(0.5 * dt); // no step: half a step left over
    let delta = drape_sim::glam::Vec3::new(0.01, 0.0, 0.0);
    session.move_target(delta, 0.0);
    session.advance(4.0 * dt); // four steps
    let pin = session.sim.control.pins[0];
    let velocity = session.sim.state.velocities[pin.particle as usize];
    let expected = delta / (4.0 * dt) as f32;
    assert!((velocity - expected).length() <= 1e-3 * expected.length(), "pin velocity {velocity}, expected {expected}");
    assert_eq!(session.sim.state.positions[pin.particle as usize], pin.target);
}

#[test]
fn keys_do_nothing_while_a_text_field_has_focus() {
    let mut h = harness();
    h.get_by_role(Role::TextInput).click();
    h.run();
    let before = h.state().sim.control.pins[0].target;
    h.key_down(Key::D);
    for _ in 0..5 {
        h.step();
    }
    h.key_up(Key::D);
    h.run();
    assert_eq!(h.state().sim.control.pins[0].target, before);
}

#[test]
fn unreadable_texture_gives_a_message_and_keeps_the_texture() {
    let mut h = harness();
    h.state_mut().texture_path = "/no/such/cloth.png".into();
    click(&mut h, "Load image");
    assert!(matches!(h.state().texture, TextureChoice::Builtin(_)));
    let messages: Vec<&str> = h.state().messages.list.iter().map(|m| m.text.as_str()).collect();
    assert!(messages.iter().any(|m| m.contains("/no/such/cloth.png")), "{messages:?}");
}

#[test]
fn rebuild_applies_a_new_resolution() {
    let mut h = harness();
    h.state_mut().cloth_edit.resolution = [8, 6];
    h.run();
    click(&mut h, "Rebuild cloth");
    assert_eq!(h.state().sim.model.particle_count(), 48);
}

#[test]
fn unstable_simulation_shows_a_banner_whose_reset_recovers() {
    let mut session = Session::new(SceneFile::built_in()).unwrap();
    session.sim.set_integrator(IntegratorKind::ForwardEuler);
    session.sim.params.auto_substeps = false; // the user fixed one substep: forward Euler blows up
    session.dt = 0.02;
    for _ in 0..20 {
        session.advance(0.05);
    }
    assert!(session.sim.failure().is_some());
    assert!(session.sim.state.positions.iter().all(|p| p.is_finite()), "last good frame kept");
    let mut h = Harness::builder().with_size(egui::vec2(800.0, 600.0)).build_ui_state(
        |ui, s: &mut Session| {
            let rect = ui.max_rect();
            overlays(ui, rect, s);
        },
        session,
    );
    h.run();
    h.get_by_label("Reset").click();
    h.run();
    assert!(h.state().sim.failure().is_none());
}

#[test]
fn saved_scene_reopens_with_the_same_settings() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("mine.toml");
    let mut session = Session::new(SceneFile::built_in()).unwrap();
    session.sim.model.materials.shear.stiffness = 1234.0;
    session.sim.control.wind.enabled = true;
    session.view.light.color = [0.2, 0.4, 1.0];
    session.set_texture(TextureChoice::Builtin(drape_render::BuiltinTexture::Denim));
    session.save_scene(&path);
    let mut reopened = Session::new(SceneFile::built_in()).unwrap();
    reopened.open_scene(Some(&path));
    assert_eq!(reopened.sim.model.materials.shear.stiffness, 1234.0);
    assert!(reopened.sim.control.wind.enabled);
    assert_eq!(reopened.view.light.color, [0.2, 0.4, 1.0]);
    assert_eq!(reopened.texture, TextureChoice::Builtin(drape_render::BuiltinTexture::Denim));
}

/// Counts allocations made by the current thread (the other tests run on other threads).
#[global_allocator]
static GLOBAL: drape_sim::alloc_count::Counting = drape_sim::alloc_count::Counting;

#[test]
fn the_physics_part_of_a_frame_allocates_nothing_in_steady_state() {
    let mut session = Session::new(SceneFile::built_in()).unwrap();
    session.sim.control.wind.enabled = true;
    session.history = super::history::History::new(20);
    for _ in 0..30 {
        session.advance(1.0 / 60.0); // fills the energy history to its capacity
    }
    let before = drape_sim::alloc_count::allocations();
    for _ in 0..60 {
        session.advance(1.0 / 60.0);
    }
    let made = drape_sim::alloc_count::allocations() - before;
    assert_eq!(made, 0, "{made} allocations in 60 frames of physics");
    assert!(session.sim.failure().is_none());
}

#[test]
fn self_collision_checkbox_and_keys_move_a_collider() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/cape.toml");
    let session = Session::new(SceneFile::load(&path).unwrap()).unwrap();
    let mut h = Harness::builder().with_size(egui::vec2(420.0, 2400.0)).build_ui_state(
        |ui, session: &mut Session| {
            input::keyboard(ui.ctx(), session);
            control_panel(ui, session, FrameStats::default(), &[]);
        },
        session,
    );
    assert!(h.state().sim.model.environment.collision.self_collision, "on in the cape preset");
    click(&mut h, "Self-collision");
    assert!(!h.state().sim.model.environment.collision.self_collision);
    click(&mut h, "capsule 2");
    assert_eq!((h.state().target, h.state().collider), (ControlTarget::Collider, Some(1)));
    let before = h.state().sim.model.environment.colliders[1].center();
    h.key_down(Key::W);
    for _ in 0..5 {
        h.step();
    }
    h.key_up(Key::W);
    h.state_mut().step_once();
    let after = h.state().sim.model.environment.colliders[1].center();
    assert!(after.y > before.y + 1e-3, "W moves the torso up: {before} -> {after}");
}

#[test]
fn grab_mode_drags_the_collider_under_the_pointer_and_the_cloth_elsewhere() {
    use drape_sim::Ray;
    use drape_sim::glam::Vec3;
    use input::Held;
    // The sphere, from below (the cloth hangs above it): held and dragged with the pointer.
    let mut session = Session::new(SceneFile::built_in()).unwrap();
    let sphere = session.sim.model.environment.sphere;
    let up = Ray { origin: sphere.center - Vec3::Y * 2.0, direction: Vec3::Y };
    let (held, point) = input::take_hold(&mut session, up).expect("the ray meets the sphere");
    assert_eq!(held, Held::Collider(None));
    assert!((point.distance(sphere.center) - sphere.radius).abs() < 1e-3, "held on its surface: {point}");
    assert!(session.sim.control.grab.is_none(), "holding a collider grabs no particle");
    input::drag_to(&mut session, held, point, point + Vec3::new(0.1, 0.0, 0.0));
    assert!(session.sim.model.environment.sphere.center.distance(sphere.center + Vec3::new(0.1, 0.0, 0.0)) < 1e-6);
    // The cloth, where the ray meets it first: grabbed by its particle.
    let cloth = session.sim.state.positions[session.sim.state.positions.len() / 2];
    let at_cloth = Ray { origin: cloth + Vec3::Z * 3.0, direction: -Vec3::Z };
    assert_eq!(input::take_hold(&mut session, at_cloth).map(|(h, _)| h), Some(Held::Cloth));
    assert!(session.sim.control.grab.is_some());
    // A mesh collider of the list (the table, from below: the cloth lies on top).
    let mut table = Session::new(drape_scene::built_in::scene("table").unwrap().unwrap()).unwrap();
    let before = table.sim.model.environment.colliders[0].center();
    let below = Ray { origin: Vec3::new(0.05, -1.0, 0.03), direction: Vec3::Y };
    let (held, point) = input::take_hold(&mut table, below).expect("the ray meets the table");
    assert_eq!((held, table.collider), (Held::Collider(Some(0)), Some(0)));
    input::drag_to(&mut table, held, point, point + Vec3::new(0.0, 0.0, 0.05));
    table.step_once();
    let after = table.sim.model.environment.colliders[0].center();
    assert!(after.distance(before + Vec3::new(0.0, 0.0, 0.05)) < 1e-5, "the table moved with the pointer: {before} -> {after}");
}
