//! Binary PLY frames (via `ply-rs`): vertices with normals and texture coordinates, and faces
//! (or, for ropes, edges).
//!
//! Rows are written through typed elements ([`PropertyAccess`] on small structs) rather than
//! `ply-rs`'s `DefaultElement`, a string-keyed map per vertex: at N = 256 that allocated eight
//! keys per vertex, half a million allocations a frame (timing in the README).

use std::io::{self, Write};

use drape_sim::{Model, SpringKind, State};
use ply_rs_bw::ply::{Addable, ElementDef, Encoding, Header, PropertyAccess, PropertyDef, PropertyType, ScalarType};
use ply_rs_bw::writer::Writer;

/// The vertex properties, in the order written.
const VERTEX: [&str; 8] = ["x", "y", "z", "nx", "ny", "nz", "s", "t"];

/// One vertex row: position, normal, texture coordinate (t up).
struct Vertex([f32; 8]);

impl PropertyAccess for Vertex {
    fn new() -> Self {
        Vertex([0.0; 8])
    }
    fn get_float(&self, name: &str) -> Option<f32> {
        VERTEX.iter().position(|&p| p == name).map(|k| self.0[k])
    }
}

/// One face row: a triangle's vertex indices.
struct Face([u32; 3]);

impl PropertyAccess for Face {
    fn new() -> Self {
        Face([0; 3])
    }
    fn get_list_uint(&self, name: &str) -> Option<&[u32]> {
        (name == "vertex_indices").then_some(&self.0[..])
    }
}

/// One edge row (ropes): a structural spring's ends.
struct Edge([i32; 2]);

impl PropertyAccess for Edge {
    fn new() -> Self {
        Edge([0; 2])
    }
    fn get_int(&self, name: &str) -> Option<i32> {
        match name {
            "vertex1" => Some(self.0[0]),
            "vertex2" => Some(self.0[1]),
            _ => None,
        }
    }
}

/// Writes one frame as binary little-endian PLY.
pub fn write_frame(out: &mut dyn Write, model: &Model, state: &State, frame: u64, time: f64) -> io::Result<()> {
    let mut header = Header::new();
    header.encoding = Encoding::BinaryLittleEndian;
    header.comments.push(format!("Drape frame {frame}, t = {time:.6} s"));
    let mut vertex = ElementDef::new("vertex".into());
    for name in VERTEX {
        vertex.properties.add(PropertyDef::new(name.into(), PropertyType::Scalar(ScalarType::Float)));
    }
    vertex.count = state.positions.len();
    header.elements.add(vertex);
    let edges: Vec<Edge> = if model.triangles.is_empty() {
        let edges: Vec<Edge> =
            model.springs.iter().filter(|s| s.kind == SpringKind::Structural).map(|s| Edge([s.a as i32, s.b as i32])).collect();
        let mut edge = ElementDef::new("edge".into());
        for name in ["vertex1", "vertex2"] {
            edge.properties.add(PropertyDef::new(name.into(), PropertyType::Scalar(ScalarType::Int)));
        }
        edge.count = edges.len();
        header.elements.add(edge);
        edges
    } else {
        let mut face = ElementDef::new("face".into());
        face.properties.add(PropertyDef::new("vertex_indices".into(), PropertyType::List(ScalarType::UChar, ScalarType::UInt)));
        face.count = model.triangles.len();
        header.elements.add(face);
        Vec::new()
    };
    let vertices: Vec<Vertex> = state
        .positions
        .iter()
        .zip(&state.normals)
        .zip(&model.uv)
        .map(|((p, n), uv)| Vertex([p.x, p.y, p.z, n.x, n.y, n.z, uv.x, 1.0 - uv.y]))
        .collect();
    let mut buffer = Vec::new();
    Writer::<Vertex>::new().write_header(&mut buffer, &header)?;
    Writer::new().write_payload_of_element(&mut buffer, &vertices, &header.elements["vertex"], &header)?;
    if model.triangles.is_empty() {
        Writer::new().write_payload_of_element(&mut buffer, &edges, &header.elements["edge"], &header)?;
    } else {
        let faces: Vec<Face> = model.triangles.iter().map(|t| Face(*t)).collect();
        Writer::new().write_payload_of_element(&mut buffer, &faces, &header.elements["face"], &header)?;
    }
    out.write_all(&buffer)
}
