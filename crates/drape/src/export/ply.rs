//! Binary PLY frames (via `ply-rs`): vertices with normals and texture coordinates, and faces
//! (or, for ropes, edges).

use std::io::{self, Write};

use drape_sim::{Model, SpringKind, State};
use ply_rs_bw::ply::{Addable, DefaultElement, ElementDef, Encoding, Ply, Property, PropertyDef, PropertyType, ScalarType};
use ply_rs_bw::writer::Writer;

/// Writes one frame as binary little-endian PLY.
pub fn write_frame(out: &mut dyn Write, model: &Model, state: &State, frame: u64, time: f64) -> io::Result<()> {
    let mut ply = Ply::<DefaultElement>::new();
    ply.header.encoding = Encoding::BinaryLittleEndian;
    ply.header.comments.push(format!("Drape frame {frame}, t = {time:.6} s"));
    let float = || PropertyType::Scalar(ScalarType::Float);
    let mut vertex = ElementDef::new("vertex".into());
    for name in ["x", "y", "z", "nx", "ny", "nz", "s", "t"] {
        vertex.properties.add(PropertyDef::new(name.into(), float()));
    }
    ply.header.elements.add(vertex);
    let vertices = state
        .positions
        .iter()
        .zip(&state.normals)
        .zip(&model.uv)
        .map(|((p, n), uv)| {
            let mut e = DefaultElement::new();
            for (name, value) in [("x", p.x), ("y", p.y), ("z", p.z), ("nx", n.x), ("ny", n.y), ("nz", n.z), ("s", uv.x), ("t", 1.0 - uv.y)]
            {
                e.insert(name.into(), Property::Float(value));
            }
            e
        })
        .collect();
    ply.payload.insert("vertex".into(), vertices);
    if model.triangles.is_empty() {
        let mut edge = ElementDef::new("edge".into());
        edge.properties.add(PropertyDef::new("vertex1".into(), PropertyType::Scalar(ScalarType::Int)));
        edge.properties.add(PropertyDef::new("vertex2".into(), PropertyType::Scalar(ScalarType::Int)));
        ply.header.elements.add(edge);
        let edges = model
            .springs
            .iter()
            .filter(|s| s.kind == SpringKind::Structural)
            .map(|s| {
                let mut e = DefaultElement::new();
                e.insert("vertex1".into(), Property::Int(s.a as i32));
                e.insert("vertex2".into(), Property::Int(s.b as i32));
                e
            })
            .collect();
        ply.payload.insert("edge".into(), edges);
    } else {
        let mut face = ElementDef::new("face".into());
        face.properties.add(PropertyDef::new("vertex_indices".into(), PropertyType::List(ScalarType::UChar, ScalarType::UInt)));
        ply.header.elements.add(face);
        let faces = model
            .triangles
            .iter()
            .map(|t| {
                let mut e = DefaultElement::new();
                e.insert("vertex_indices".into(), Property::ListUInt(t.to_vec()));
                e
            })
            .collect();
        ply.payload.insert("face".into(), faces);
    }
    let mut buffer = Vec::new();
    Writer::new().write_ply(&mut buffer, &mut ply)?;
    out.write_all(&buffer)
}
