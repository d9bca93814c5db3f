//! Loading a triangle mesh from a Wavefront OBJ file (via `tobj`).

use std::path::Path;

use drape_sim::MeshSpec;
use glam::{Vec2, Vec3};

use crate::validate::limits;

/// Reads every object of the OBJ at `path` into one mesh (see [`parse_obj`]). Refuses files
/// over [`limits::MESH_BYTES`] before reading them.
pub fn load_obj(path: &Path) -> Result<MeshSpec, String> {
    let size = std::fs::metadata(path).map_err(|e| format!("cannot read mesh file {}: {e}", path.display()))?.len();
    if size > limits::MESH_BYTES {
        return Err(format!("mesh file {} is {size} bytes, over the limit of {} bytes", path.display(), limits::MESH_BYTES));
    }
    let bytes = std::fs::read(path).map_err(|e| format!("cannot read mesh file {}: {e}", path.display()))?;
    parse_obj(&bytes, &path.display().to_string())
}

/// Parses OBJ text into one mesh: faces triangulated, positions and texture coordinates
/// unified per vertex, every face index checked. Material libraries are not read (Drape
/// textures the cloth itself). `name` appears in messages.
pub fn parse_obj(bytes: &[u8], name: &str) -> Result<MeshSpec, String> {
    let options = tobj::LoadOptions { triangulate: true, single_index: true, ..Default::default() };
    let no_materials = |_: &Path| Err(tobj::LoadError::OpenFileFailed);
    let (models, _materials) = tobj::load_obj_buf(&mut std::io::Cursor::new(bytes), &options, no_materials)
        .map_err(|e| format!("cannot load mesh file {name}: {e}"))?;
    let mut mesh = MeshSpec::default();
    let mut has_uv = true;
    for model in &models {
        let m = &model.mesh;
        let base = mesh.positions.len() as u32;
        let count = m.positions.len() / 3;
        if let Some(bad) = m.indices.iter().find(|&&i| i as usize >= count) {
            return Err(format!("mesh file {name}: a face refers to vertex {} of {count}", bad + 1));
        }
        mesh.positions.extend(m.positions.chunks_exact(3).map(|p| Vec3::new(p[0], p[1], p[2])));
        if m.texcoords.len() / 2 == count {
            // OBJ's v runs up the image; Drape's runs down (row 0 on top).
            mesh.uv.extend(m.texcoords.chunks_exact(2).map(|t| Vec2::new(t[0], 1.0 - t[1])));
        } else {
            has_uv = false;
        }
        mesh.triangles.extend(m.indices.chunks_exact(3).map(|t| [base + t[0], base + t[1], base + t[2]]));
    }
    if !has_uv {
        mesh.uv.clear();
    }
    if mesh.triangles.is_empty() {
        return Err(format!("mesh file {name} has no faces"));
    }
    Ok(mesh)
}
