//! Writing results to disk: per-frame OBJ and PLY, one animated glTF.

pub mod atomic;
pub mod gltf;
pub mod obj;
pub mod ply;

use std::path::{Path, PathBuf};

use anyhow::{Result, bail};
use drape_sim::Simulation;

/// A mesh format `drape run --format` can write.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Format {
    /// Wavefront OBJ, one file per frame.
    Obj,
    /// Binary PLY, one file per frame.
    Ply,
    /// One glTF 2.0 binary (`animation.glb`) with every frame as a morph target.
    Gltf,
}

impl Format {
    /// Every format, in the order `--format` lists them.
    pub const ALL: [Format; 3] = [Format::Obj, Format::Ply, Format::Gltf];

    /// The name `--format` takes.
    pub fn name(self) -> &'static str {
        match self {
            Format::Obj => "obj",
            Format::Ply => "ply",
            Format::Gltf => "gltf",
        }
    }
}

impl std::str::FromStr for Format {
    type Err = String;

    /// Parses a name `--format` takes ("obj", "ply" or "gltf", any case).
    fn from_str(name: &str) -> Result<Self, String> {
        Format::ALL.into_iter().find(|f| f.name().eq_ignore_ascii_case(name)).ok_or_else(|| {
            let names: Vec<&str> = Format::ALL.iter().map(|f| f.name()).collect();
            format!("unknown export format {name:?}: expected one of {}", names.join(", "))
        })
    }
}

/// Writes the frames of a run in the chosen formats, each file whole or not at all.
pub struct Exporter {
    dir: PathBuf,
    formats: Vec<Format>,
    gltf: Option<gltf::GltfRecorder>,
    name: String,
}

impl Exporter {
    /// Exports `frames` frames of a cloth of `particles` particles into `dir` (created if
    /// missing); refuses, before simulating anything, glTF runs of more than
    /// [`gltf::MAX_FRAMES`] frames or whose frames would need more than
    /// [`gltf::MAX_RECORDED_BYTES`] of memory (the recorder holds them all until the end).
    pub fn new(dir: &Path, formats: &[Format], frames: u64, particles: usize, name: &str) -> Result<Self> {
        let gltf = formats.contains(&Format::Gltf);
        if gltf && frames > gltf::MAX_FRAMES {
            bail!(
                "glTF export holds every frame as a morph target and is limited to {} frames; this run has {frames} (lower --duration or --fps, or use --format obj,ply)",
                gltf::MAX_FRAMES
            );
        }
        let needed = gltf::recorded_bytes(frames, particles);
        if gltf && needed > gltf::MAX_RECORDED_BYTES {
            bail!(
                "glTF export holds every frame in memory until the end: {frames} frames of {particles} particles need {:.1} GB, more than the {:.1} GB it may use (lower --duration, --fps or --resolution, or use --format obj,ply)",
                needed as f64 / 1e9,
                gltf::MAX_RECORDED_BYTES as f64 / 1e9
            );
        }
        std::fs::create_dir_all(dir).map_err(|e| anyhow::anyhow!("cannot create output folder {}: {e}", dir.display()))?;
        Ok(Exporter {
            dir: dir.to_path_buf(),
            formats: formats.to_vec(),
            gltf: gltf.then(gltf::GltfRecorder::default),
            name: name.to_string(),
        })
    }

    /// Writes (or records) frame `frame` of `sim`.
    pub fn frame(&mut self, sim: &Simulation, frame: u64) -> Result<()> {
        for format in &self.formats {
            match format {
                Format::Obj => {
                    let path = self.dir.join(format!("frame_{frame:05}.obj"));
                    atomic::write(&path, |w| obj::write_frame(w, &sim.model, &sim.state, frame, sim.time()))?;
                }
                Format::Ply => {
                    let path = self.dir.join(format!("frame_{frame:05}.ply"));
                    atomic::write(&path, |w| ply::write_frame(w, &sim.model, &sim.state, frame, sim.time()))?;
                }
                Format::Gltf => {}
            }
        }
        if let Some(recorder) = &mut self.gltf {
            recorder.record(&sim.state, sim.time());
        }
        Ok(())
    }

    /// Writes what is collected over the whole run (the glTF file).
    pub fn finish(&self, sim: &Simulation) -> Result<()> {
        if let Some(recorder) = self.gltf.as_ref().filter(|r| !r.is_empty()) {
            let bytes = recorder.to_glb(&sim.model, &self.name);
            atomic::write(&self.dir.join("animation.glb"), |w| w.write_all(&bytes))?;
        }
        Ok(())
    }
}
