#[path = "../../drape-sim/tests/common/crossings.rs"]
mod crossings;
use drape_scene::SceneFile;
use std::path::Path;

#[test]
#[ignore]
fn probe() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/heap.toml");
    let file = SceneFile::load(&path).unwrap();
    let mut sim = file.simulation().unwrap();
    sim.set_integrator(drape_sim::IntegratorKind::Xpbd);
    let dt = file.scene.solver.dt;
    for step in 0..200 {
        let stats = sim.step(dt).unwrap();
        let c = crossings::crossing_pairs(&sim.state.positions, &sim.model.triangles);
        let d = drape_sim::diagnostics::diagnose(&sim.model, &sim.state.positions, &sim.state.velocities);
        if c > 0 || step % 20 == 0 {
            println!(
                "step {step}: t {:.3} crossings {c}, contacts {}, stretch {:.3}, substeps {}, min y {:.4}",
                sim.time(),
                sim.self_contacts(),
                d.max_stretch,
                stats.substeps,
                d.min_height
            );
        }
        if c > 0 {
            break;
        }
    }
}
