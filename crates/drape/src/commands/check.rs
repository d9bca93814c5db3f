//! `drape check`: validate scene files.

use std::path::PathBuf;

use drape_run::Verbosity;

/// Validates each file (and builds it, which loads meshes); returns how many failed.
pub fn check(scenes: &[PathBuf], verbosity: Verbosity) -> usize {
    let mut failed = 0;
    for path in scenes {
        let result = drape_scene::SceneFile::load(path).and_then(|file| file.simulation().map(|sim| (file, sim)));
        match result {
            Ok((file, _)) if let Err(e) = check_texture(&file) => {
                failed += 1;
                eprintln!("{}: `view.texture`: {e}", path.display());
            }
            Ok((file, sim)) => {
                if verbosity != Verbosity::Quiet {
                    let m = &sim.model;
                    let s = &file.scene.solver;
                    println!(
                        "{}: ok — \"{}\": {} particles, {} springs, {} triangles, {} pinned; {} at dt = {} s × {} substeps",
                        path.display(),
                        file.scene.name,
                        m.particle_count(),
                        m.springs.len(),
                        m.triangles.len(),
                        m.fixed_indices().len(),
                        s.integrator,
                        s.dt,
                        s.substeps
                    );
                    let k = &m.materials;
                    let fabric = file.scene.cloth.fabric.as_deref().map_or(String::new(), |f| format!("fabric {f}: "));
                    println!(
                        "  {fabric}{:.4} kg; springs ks structural {:.4e}, shear {:.4e}, bending {:.4e} N/m{}",
                        m.mass.iter().sum::<f32>(),
                        k.structural.stiffness,
                        k.shear.stiffness,
                        k.bending.stiffness,
                        if s.integrator == drape_sim::IntegratorKind::Bdf2 {
                            format!("; tolerance {}, at most {} iterations", s.tolerance, s.max_iterations)
                        } else {
                            String::new()
                        }
                    );
                    println!("  {}", contact_line(&m.environment));
                }
            }
            Err(errors) => {
                failed += 1;
                eprintln!("{errors}");
            }
        }
    }
    failed
}

/// Thickness, self-collision and the solids, e.g. "contact: thickness 4.0 mm, self-collision
/// on; ground, sphere, 2 colliders (capsule, mesh: 20 triangles, closed)".
fn contact_line(env: &drape_sim::Environment) -> String {
    let c = env.collision;
    let mut solids: Vec<String> = Vec::new();
    if env.ground.enabled {
        solids.push("ground".into());
    }
    if env.sphere.enabled {
        solids.push("sphere".into());
    }
    if !env.colliders.is_empty() {
        let kinds: Vec<String> = env
            .colliders
            .iter()
            .map(|k| match &k.shape {
                drape_sim::ColliderShape::Mesh(mesh) => {
                    format!("mesh: {} triangles, {}", mesh.triangle_count(), if mesh.is_open() { "open" } else { "closed" })
                }
                _ => k.shape_name().to_string(),
            })
            .collect();
        let noun = if env.colliders.len() == 1 { "collider" } else { "colliders" };
        solids.push(format!("{} {noun} ({})", env.colliders.len(), kinds.join(", ")));
    }
    let solids = if solids.is_empty() { "nothing to touch".to_string() } else { solids.join(", ") };
    format!("contact: thickness {:.1} mm, self-collision {}; {solids}", c.thickness * 1000.0, if c.self_collision { "on" } else { "off" })
}

/// A texture file named by the scene must be a readable PNG/JPEG within the size limit (only
/// its header is read).
fn check_texture(file: &drape_scene::SceneFile) -> Result<(), drape_render::TextureError> {
    match drape_app::look::texture_choice(&file.scene.view.texture, &file.base_dir) {
        drape_app::look::TextureChoice::File(path) => drape_render::texture::probe_texture(&path).map(|_| ()),
        drape_app::look::TextureChoice::Builtin(_) => Ok(()),
    }
}
