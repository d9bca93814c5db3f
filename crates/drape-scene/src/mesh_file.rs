//! Loading a triangle mesh from a Wavefront OBJ file (via `tobj`).

use std::path::Path;

use drape_sim::MeshSpec;
use glam::{Vec2, Vec3};

use crate::validate::limits;

/// Reads every object of the OBJ at `path` into one mesh (faces triangulated, positions and
/// texture coordinates unified per vertex). Refuses files over [`limits::MESH_BYTES`] before
/// reading them.
pub fn load_obj(path: &Path) -> Result<MeshSpec, String> {
    let size = std::fs::metadata(path).map_err(|e| format!("cannot read mesh file {}: {e}", path.display()))?.len();
    if size > limits::MESH_BYTES {
        return Err(format!("mesh file {} is {size} bytes, over the limit of {} bytes", path.display(), limits::MESH_BYTES));
    }
    let options = tobj::LoadOptions { triangulate: true, single_index: true, ..Default::default() };
    let (models, _materials) = tobj::load_obj(path, &options).map_err(|e| format!("cannot load mesh file {}: {e}", path.display()))?;
    let mut mesh = MeshSpec::default();
    let mut has_uv = true;
    for model in &models {
        let m = &model.mesh;
        let base = mesh.positions.len() as u32;
        mesh.positions.extend(m.positions.chunks_exact(3).map(|p| Vec3::new(p[0], p[1], p[2])));
        if m.texcoords.len() / 2 == m.positions.len() / 3 {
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
        return Err(format!("mesh file {} has no faces", path.display()));
    }
    Ok(mesh)
}
