//! Offscreen renders of fixed scenes, checked for content (run on a software adapter in CI).

use std::sync::{Mutex, OnceLock};

use drape_render::{BuiltinTexture, DrawMode, Gpu, OrbitCamera, Renderer, ViewSettings, render_image};
use drape_sim::glam::{Vec2, Vec3};
use drape_sim::{GridSpec, IntegratorKind, PinSpec, Plane, Simulation};
use image::RgbaImage;

const W: u32 = 320;
const H: u32 = 240;

/// One GPU and renderer for all tests (device creation on a software adapter is slow).
fn gpu() -> &'static Mutex<(Gpu, Renderer)> {
    static GPU: OnceLock<Mutex<(Gpu, Renderer)>> = OnceLock::new();
    GPU.get_or_init(|| {
        let gpu = Gpu::headless().unwrap_or_else(|e| panic!("{e}"));
        let renderer = Renderer::new(&gpu.device, &gpu.queue);
        Mutex::new((gpu, renderer))
    })
}

/// A vertical 1 m cloth at (0, 1.5, 0) facing +z, nothing else in view.
fn curtain() -> Simulation {
    let cloth = GridSpec { size: Vec2::ONE, columns: 16, rows: 16, mass: 0.2, center: Vec3::new(0.0, 1.5, 0.0), plane: Plane::Xy };
    let mut sim = Simulation::new(cloth.build().unwrap(), &PinSpec::UpperEdge, Vec3::ZERO, IntegratorKind::BackwardEuler).unwrap();
    sim.model.environment.sphere.enabled = false;
    sim.model.environment.ground.enabled = false;
    sim
}

/// Looking at the cloth's centre from +z (front) or −z (back), light behind the camera.
fn view(front: bool) -> ViewSettings {
    let mut view = ViewSettings { gizmos: false, ..ViewSettings::default() };
    view.camera = OrbitCamera {
        target: Vec3::new(0.0, 1.5, 0.0),
        distance: 2.5,
        yaw: if front { 0.0 } else { std::f32::consts::PI },
        pitch: 0.0,
        ..OrbitCamera::default()
    };
    view.light.position = Vec3::new(0.0, 1.6, if front { 2.0 } else { -2.0 });
    view
}

fn render(sim: &Simulation, view: &ViewSettings) -> RgbaImage {
    let mut guard = gpu().lock().unwrap();
    let (gpu, renderer) = &mut *guard;
    render_image(gpu, renderer, sim, view, W, H).expect("readback")
}

fn set_texture(texture: BuiltinTexture) {
    let mut guard = gpu().lock().unwrap();
    let (gpu, renderer) = &mut *guard;
    renderer.set_texture(&gpu.device, &gpu.queue, &texture.image());
}

fn pixel(image: &RgbaImage, x: u32, y: u32) -> [f32; 3] {
    let p = image.get_pixel(x, y).0;
    [p[0] as f32, p[1] as f32, p[2] as f32]
}

fn differs(a: [f32; 3], b: [f32; 3]) -> f32 {
    (0..3).map(|i| (a[i] - b[i]).abs()).sum()
}

#[test]
fn cloth_covers_the_centre_and_background_the_corners() {
    set_texture(BuiltinTexture::Linen);
    let image = render(&curtain(), &view(true));
    let background = pixel(&image, 2, 2);
    let centre = pixel(&image, W / 2, H / 2);
    assert!(differs(centre, background) > 100.0, "cloth at the centre: {centre:?} vs background {background:?}");
    // The 1 m cloth at 2.5 m with a 45° field of view spans about 0.48 of the height.
    let above = pixel(&image, W / 2, (H as f32 * 0.15) as u32);
    assert!(differs(above, background) < 6.0, "above the cloth is background: {above:?}");
    let inside = (0..H).filter(|&y| differs(pixel(&image, W / 2, y), background) > 30.0).count() as f32 / H as f32;
    assert!((0.38..0.6).contains(&inside), "cloth covers {inside} of the centre column");
}

#[test]
fn light_colour_tints_the_cloth() {
    set_texture(BuiltinTexture::Linen);
    let sim = curtain();
    let mut red = view(true);
    red.light.color = [1.0, 0.1, 0.1];
    let mut blue = view(true);
    blue.light.color = [0.1, 0.1, 1.0];
    let (r, b) = (pixel(&render(&sim, &red), W / 2, H / 2), pixel(&render(&sim, &blue), W / 2, H / 2));
    assert!(r[0] > 1.5 * r[2], "red light: {r:?}");
    assert!(b[2] > 1.5 * b[0], "blue light: {b:?}");
}

#[test]
fn every_draw_mode_gives_a_different_picture() {
    set_texture(BuiltinTexture::Checker);
    let sim = curtain();
    let images: Vec<RgbaImage> = DrawMode::ALL
        .iter()
        .map(|&mode| {
            let mut v = view(true);
            v.draw_mode = mode;
            render(&sim, &v)
        })
        .collect();
    for i in 0..images.len() {
        for j in i + 1..images.len() {
            let changed = images[i].pixels().zip(images[j].pixels()).filter(|(a, b)| a != b).count();
            assert!(changed > 500, "{:?} vs {:?}: only {changed} pixels differ", DrawMode::ALL[i], DrawMode::ALL[j]);
        }
    }
}

#[test]
fn back_face_is_tinted_differently_from_the_front() {
    set_texture(BuiltinTexture::Linen);
    let sim = curtain();
    let front = pixel(&render(&sim, &view(true)), W / 2, H / 2);
    let back = pixel(&render(&sim, &view(false)), W / 2, H / 2);
    let ratio = |p: [f32; 3]| p[0] / p[2].max(1.0);
    assert!(ratio(back) < 0.9 * ratio(front), "front {front:?}, back {back:?}");
    assert!(back.iter().sum::<f32>() > 60.0, "the back is lit, not black: {back:?}");
}

#[test]
fn ground_and_sphere_are_drawn() {
    let mut sim = curtain();
    sim.model.environment.ground.enabled = true;
    sim.model.environment.sphere.enabled = true;
    sim.model.environment.sphere.center = Vec3::new(0.0, 0.4, 0.6);
    let mut v = view(true);
    v.camera.pitch = 0.35;
    v.camera.target = Vec3::new(0.0, 0.8, 0.0);
    let with = render(&sim, &v);
    sim.model.environment.ground.enabled = false;
    sim.model.environment.sphere.enabled = false;
    let without = render(&sim, &v);
    let bottom_changed = (0..W).filter(|&x| differs(pixel(&with, x, H - 5), pixel(&without, x, H - 5)) > 10.0).count();
    assert!(bottom_changed > W as usize / 2, "ground fills the bottom row: {bottom_changed} px");
}

#[test]
fn a_lost_device_is_noticed_with_its_reason() {
    // A device of its own: destroying it must not disturb the other tests' shared one.
    let gpu = Gpu::headless().expect("a software adapter (Mesa) is available");
    let watch = drape_render::gpu::DeviceWatch::default();
    watch.arm(&gpu.device);
    assert_eq!(watch.lost(), None);
    gpu.device.destroy();
    let _ = gpu.device.poll(wgpu::PollType::wait_indefinitely());
    let reason = watch.lost().expect("the lost-device callback ran");
    assert!(reason.contains("destroyed"), "{reason}");
}

/// The tablecloth preset's cloth (1.4 m, 40 × 40, dropped flat onto the sphere) at rest,
/// seen from above: no pixel of the sphere shows through the cloth. The pixels that change
/// when the sphere is left out of the picture (the same state) are the sphere's visible ones;
/// with the cloth's thickness there are none inside the cloth's silhouette, where without it
/// the sphere pokes through between the particles.
#[test]
fn no_collider_shows_through_a_resting_cloth() {
    let poke_through = |thickness: f32| {
        let cloth =
            GridSpec { size: Vec2::splat(1.4), columns: 40, rows: 40, mass: 0.3, center: Vec3::new(0.0, 1.3, 0.6), plane: Plane::Xz };
        let mut sim = Simulation::new(cloth.build().unwrap(), &PinSpec::None, Vec3::ZERO, IntegratorKind::BackwardEuler).unwrap();
        let env = &mut sim.model.environment;
        (env.sphere.center, env.sphere.radius, env.collision.thickness) = (Vec3::new(0.0, 0.6, 0.6), 0.35, thickness);
        for _ in 0..600 {
            sim.step(1.0 / 240.0).unwrap();
        }
        set_texture(BuiltinTexture::Linen);
        let mut v = view(true);
        v.camera = OrbitCamera { target: Vec3::new(0.0, 0.9, 0.6), distance: 1.6, yaw: 0.0, pitch: 1.45, ..OrbitCamera::default() };
        v.light.position = Vec3::new(0.0, 3.0, 0.6);
        let with = render(&sim, &v);
        sim.model.environment.sphere.enabled = false;
        let without = render(&sim, &v);
        with.pixels().zip(without.pixels()).filter(|(a, b)| differs(pixel_of(a), pixel_of(b)) > 24.0).count()
    };
    let shown = poke_through(drape_sim::DEFAULT_THICKNESS);
    assert!(shown == 0, "{shown} sphere pixels show through the cloth");
    let without_thickness = poke_through(0.0);
    assert!(without_thickness > 0, "with no thickness the sphere shows through ({without_thickness} px): the test sees it");
}

fn pixel_of(p: &image::Rgba<u8>) -> [f32; 3] {
    [p.0[0] as f32, p.0[1] as f32, p.0[2] as f32]
}
