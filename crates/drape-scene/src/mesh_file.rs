//! Loading a triangle mesh from a Wavefront OBJ file (via `tobj`).

use std::path::Path;

use drape_sim::MeshSpec;
use glam::{Vec2, Vec3};

use crate::validate::limits;

/// Reads every object of the OBJ at `path` into one mesh (see [`parse_obj`]). Refuses files
/// over [`limits::MESH_BYTES`] before reading them.
pub fn load_obj(path: &Path) -> Result<MeshSpec, String> {
    let bytes = read_limited(path, "mesh file")?;
    parse_obj(&bytes, &path.display().to_string())
}

/// The bytes of the mesh file at `path`, refused over [`limits::MESH_BYTES`] before reading;
/// `what` names the kind of file in messages ("mesh file", "collider mesh").
fn read_limited(path: &Path, what: &str) -> Result<Vec<u8>, String> {
    if let Some(bytes) = crate::built_in::file(path) {
        return Ok(bytes.to_vec());
    }
    let name = path.display();
    let size = std::fs::metadata(path).map_err(|e| format!("cannot read {what} {name}: {e}"))?.len();
    if size > limits::MESH_BYTES {
        return Err(format!("{what} {name} is {size} bytes, over the limit of {} bytes", limits::MESH_BYTES));
    }
    std::fs::read(path).map_err(|e| format!("cannot read {what} {name}: {e}"))
}

/// Every object of an OBJ, triangulated (`single_index`: positions and texture coordinates
/// unified per vertex), each face index checked; `what` and `name` appear in messages.
fn obj_models(bytes: &[u8], what: &str, name: &str, single_index: bool) -> Result<Vec<tobj::Model>, String> {
    let options = tobj::LoadOptions { triangulate: true, single_index, ..Default::default() };
    let no_materials = |_: &Path| Err(tobj::LoadError::OpenFileFailed);
    let (models, _materials) = tobj::load_obj_buf(&mut std::io::Cursor::new(bytes), &options, no_materials)
        .map_err(|e| format!("cannot load {what} {name}: {e}"))?;
    for model in &models {
        let m = &model.mesh;
        let count = m.positions.len() / 3;
        if let Some(bad) = m.indices.iter().find(|&&i| i as usize >= count) {
            return Err(format!("{what} {name}: a face refers to vertex {} of {count}", bad + 1));
        }
    }
    Ok(models)
}

/// Parses OBJ text into one mesh: faces triangulated, positions and texture coordinates
/// unified per vertex, every face index checked. Material libraries are not read (Drape
/// textures the cloth itself). `name` appears in messages.
pub fn parse_obj(bytes: &[u8], name: &str) -> Result<MeshSpec, String> {
    let models = obj_models(bytes, "mesh file", name, true)?;
    let mut mesh = MeshSpec::default();
    let mut has_uv = true;
    for model in &models {
        let m = &model.mesh;
        let base = mesh.positions.len() as u32;
        let count = m.positions.len() / 3;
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

/// Reads an OBJ at `path` as a collider: its coordinates scaled by `scale`, turned by
/// `rotation` (radians about +y) and moved by `position`. Refuses, naming the file and line,
/// a file that is missing, over [`limits::MESH_BYTES`], has no faces, a coordinate that is
/// not a finite number, a face with a vertex that does not exist, or an edge shared by more
/// than two faces (not manifold).
pub fn load_collider(path: &Path, scale: f32, rotation: f32, position: Vec3) -> Result<drape_sim::MeshCollider, String> {
    let bytes = read_limited(path, "collider mesh")?;
    parse_collider(&bytes, &path.display().to_string(), scale, rotation, position)
}

/// [`load_collider`] of OBJ text already read; `name` appears in messages.
pub fn parse_collider(bytes: &[u8], name: &str, scale: f32, rotation: f32, position: Vec3) -> Result<drape_sim::MeshCollider, String> {
    let text = String::from_utf8_lossy(bytes);
    if let Some(line) = first_bad_vertex_line(&text) {
        return Err(format!("collider mesh {name}:{line}: a vertex coordinate is not a finite number"));
    }
    let (positions, triangles) = parse_positions(bytes, name)?;
    let turn = glam::Quat::from_rotation_y(rotation);
    let vertices = positions.iter().map(|&p| position + turn * (p * scale)).collect();
    let collider = drape_sim::MeshCollider::new(vertices, triangles).map_err(|e| match e.triangle().and_then(|t| face_line(&text, t)) {
        Some(line) => format!("collider mesh {name}:{line}: {e}"),
        None => format!("collider mesh {name} {e}"),
    })?;
    Ok(collider.placed_at(position))
}

/// Positions and triangles of every object of an OBJ, indexed by position alone (texture
/// seams do not split a collider's surface).
fn parse_positions(bytes: &[u8], name: &str) -> Result<(Vec<Vec3>, Vec<[u32; 3]>), String> {
    let models = obj_models(bytes, "collider mesh", name, false)?;
    let (mut positions, mut triangles) = (Vec::new(), Vec::new());
    for model in &models {
        let m = &model.mesh;
        let base = positions.len() as u32;
        positions.extend(m.positions.chunks_exact(3).map(|p| Vec3::new(p[0], p[1], p[2])));
        triangles.extend(m.indices.chunks_exact(3).map(|t| [base + t[0], base + t[1], base + t[2]]));
    }
    if triangles.is_empty() {
        return Err(format!("collider mesh {name} has no faces"));
    }
    Ok((positions, triangles))
}

/// Line (1-based) of the first `v` line with a coordinate that is not a finite number.
fn first_bad_vertex_line(text: &str) -> Option<usize> {
    text.lines().enumerate().find_map(|(i, line)| {
        let mut words = line.split_whitespace();
        (words.next() == Some("v") && words.take(3).any(|w| w.parse::<f32>().map_or(true, |x| !x.is_finite()))).then_some(i + 1)
    })
}

/// Line (1-based) of the `f` line that triangle `triangle` (fan-triangulated, in file order)
/// came from.
fn face_line(text: &str, triangle: usize) -> Option<usize> {
    let mut seen = 0;
    for (i, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        if words.next() == Some("f") {
            seen += words.count().saturating_sub(2);
            if seen > triangle {
                return Some(i + 1);
            }
        }
    }
    None
}
