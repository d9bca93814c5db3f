//! Renders a scene's first frames to PNG files: `cargo run -p drape-render --example snapshot -- OUT.png [steps]`.

use drape_render::{Gpu, Renderer, ViewSettings, render_image};
use drape_sim::glam::{Vec2, Vec3};
use drape_sim::{GridSpec, IntegratorKind, PinSpec, Plane, Simulation};

fn main() {
    let out = std::env::args().nth(1).unwrap_or_else(|| "snapshot.png".into());
    let steps: usize = std::env::args().nth(2).and_then(|s| s.parse().ok()).unwrap_or(0);
    let cloth = GridSpec { size: Vec2::ONE, columns: 32, rows: 32, mass: 0.2, center: Vec3::new(0.0, 1.5, 0.0), plane: Plane::Xy };
    let mut sim = Simulation::new(cloth.build().unwrap(), &PinSpec::UpperCorners, Vec3::ZERO, IntegratorKind::BackwardEuler).unwrap();
    sim.control.wind.enabled = true;
    for _ in 0..steps {
        sim.step(1.0 / 240.0).unwrap();
    }
    let gpu = Gpu::headless().unwrap();
    eprintln!("adapter: {}", gpu.adapter);
    let mut renderer = Renderer::new(&gpu.device, &gpu.queue);
    render_image(&gpu, &mut renderer, &sim, &ViewSettings::default(), 960, 600).unwrap().save(&out).unwrap();
}
