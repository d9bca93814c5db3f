//! Long runs of the default scene: no failure, bounded energy, no memory growth.
//!
//! `cargo test -p drape --test soak` runs 20 simulated seconds (part of the normal suite);
//! `SOAK_SECONDS=3600 cargo test --release -p drape --test soak -- --nocapture` runs the hour.

use drape_scene::SceneFile;

/// Resident set size of this process, bytes, from `/proc/self/statm` (4 KiB pages); `None`
/// where there is none (off Linux). On Linux a missing or unreadable file fails the test
/// rather than letting the memory check pass on zeros.
fn rss() -> Option<u64> {
    let pages = std::fs::read_to_string("/proc/self/statm").ok().and_then(|s| s.split_whitespace().nth(1)?.parse::<u64>().ok());
    if cfg!(target_os = "linux") {
        assert!(pages.is_some_and(|p| p > 0), "/proc/self/statm gives no resident set size");
    }
    pages.map(|p| p * 4096)
}

#[test]
fn default_scene_runs_long_with_bounded_energy_and_memory() {
    let seconds: f64 = std::env::var("SOAK_SECONDS").ok().and_then(|s| s.parse().ok()).unwrap_or(20.0);
    let file = SceneFile::built_in();
    let mut sim = file.simulation().unwrap();
    // Wind with gusts keeps the curtain moving for the whole run.
    sim.control.wind.enabled = true;
    sim.control.wind.gusts = 0.5;
    let dt = file.scene.solver.dt;
    let steps = (seconds / dt as f64).round() as u64;
    let mut warm = 0;
    while warm < 240 {
        sim.step(dt).unwrap();
        warm += 1;
    }
    let rss_start = rss();
    let energy_scale = sim.model.total_mass() as f64 * 9.81 * 2.0 + 1.0;
    let mut worst_energy = 0.0f64;
    for step in 0..steps {
        if let Err(e) = sim.step(dt) {
            panic!("failed after {:.1} s: {e}", step as f64 * dt as f64);
        }
        if step % 240 == 0 {
            let d = sim.diagnostics();
            worst_energy = worst_energy.max(d.kinetic_energy + d.elastic_energy);
            assert!(d.kinetic_energy + d.elastic_energy < energy_scale, "energy ran away at t = {:.1} s", sim.time());
        }
    }
    let rss_end = rss();
    eprintln!("soak: {seconds} s simulated in {steps} steps; peak kinetic+elastic {worst_energy:.3e} J");
    match (rss_start, rss_end) {
        (Some(start), Some(end)) => {
            eprintln!("soak: RSS {:.1} MB at start, {:.1} MB at end", start as f64 / 1e6, end as f64 / 1e6);
            assert!(end <= start + (1 << 20), "memory grew from {start} to {end} bytes");
        }
        _ => eprintln!("soak: memory check SKIPPED: this system has no /proc/self/statm"),
    }
}
