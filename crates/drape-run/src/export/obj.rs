//! Wavefront OBJ frames: positions, normals, texture coordinates and faces (lines for ropes).

use std::io::{self, Write};

use drape_sim::{Model, State};

/// Writes one frame. Vertices are in particle-index order; `vt` flips v because OBJ's v runs
/// up the image while Drape's runs down.
pub fn write_frame(out: &mut dyn Write, model: &Model, state: &State, frame: u64, time: f64) -> io::Result<()> {
    writeln!(out, "# Drape frame {frame}, t = {time:.6} s, {} particles", state.len())?;
    writeln!(out, "o cloth")?;
    for p in &state.positions {
        writeln!(out, "v {} {} {}", p.x, p.y, p.z)?;
    }
    for uv in &model.uv {
        writeln!(out, "vt {} {}", uv.x, 1.0 - uv.y)?;
    }
    if model.triangles.is_empty() {
        write!(out, "l")?;
        for i in 1..=state.len() {
            write!(out, " {i}/{i}")?;
        }
        writeln!(out)?;
        return Ok(());
    }
    for n in &state.normals {
        writeln!(out, "vn {} {} {}", n.x, n.y, n.z)?;
    }
    for t in &model.triangles {
        let [a, b, c] = t.map(|i| i + 1);
        writeln!(out, "f {a}/{a}/{a} {b}/{b}/{b} {c}/{c}/{c}")?;
    }
    Ok(())
}
