//! One glTF 2.0 binary (`.glb`) holding the cloth and its whole animation.
//!
//! The first frame is the mesh; every frame is also a morph target (its displacement from the
//! first), and one animation drives the target weights so that exactly one target is fully on
//! at each frame time and neighbours blend linearly in between. Blender's importer turns this
//! into shape keys with keyframed values (checked by `scripts/check-gltf-blender.sh`).

use std::collections::BTreeMap;

use drape_sim::glam::Vec3;
use drape_sim::{Model, SpringKind, State};
use gltf_json as json;
use json::validation::{Checked::Valid, USize64};

/// Most frames a glTF export holds (its animation stores frames² weights).
pub const MAX_FRAMES: u64 = 2000;

/// Most memory the recorded frames may take, bytes (the `.glb` built from them takes as much
/// again at the end).
pub const MAX_RECORDED_BYTES: u64 = 2 << 30;

/// Memory `frames` recorded frames of `particles` particles take: positions and normals.
pub fn recorded_bytes(frames: u64, particles: usize) -> u64 {
    frames.saturating_mul(particles as u64).saturating_mul(2 * std::mem::size_of::<Vec3>() as u64)
}

/// Collects frames, then writes them as one `.glb`.
#[derive(Default)]
pub struct GltfRecorder {
    times: Vec<f32>,
    positions: Vec<Vec<Vec3>>,
    normals: Vec<Vec<Vec3>>,
}

impl GltfRecorder {
    /// Records the state at `time`.
    pub fn record(&mut self, state: &State, time: f64) {
        self.times.push(time as f32);
        self.positions.push(state.positions.clone());
        self.normals.push(state.normals.clone());
    }

    /// Frames recorded so far.
    pub fn len(&self) -> usize {
        self.times.len()
    }

    /// Whether no frame has been recorded.
    pub fn is_empty(&self) -> bool {
        self.times.is_empty()
    }

    /// The `.glb` bytes.
    pub fn to_glb(&self, model: &Model, name: &str) -> Vec<u8> {
        let mut b = Builder::default();
        let base_p = &self.positions[0];
        let base_n = &self.normals[0];
        let lines = model.triangles.is_empty();
        let mut attributes = BTreeMap::new();
        attributes.insert(Valid(json::mesh::Semantic::Positions), b.vec3(base_p, true));
        if !lines {
            attributes.insert(Valid(json::mesh::Semantic::Normals), b.vec3(base_n, false));
        }
        let uv: Vec<f32> = model.uv.iter().flat_map(|t| [t.x, t.y]).collect();
        attributes.insert(Valid(json::mesh::Semantic::TexCoords(0)), b.floats(&uv, json::accessor::Type::Vec2, None));
        let indices: Vec<u32> = if lines {
            model.springs.iter().filter(|s| s.kind == SpringKind::Structural).flat_map(|s| [s.a, s.b]).collect()
        } else {
            model.triangles.iter().flatten().copied().collect()
        };
        let indices = b.indices(&indices);
        let targets = (0..self.len())
            .map(|k| {
                let dp: Vec<Vec3> = self.positions[k].iter().zip(base_p).map(|(p, q)| *p - *q).collect();
                let normals = (!lines).then(|| {
                    let dn: Vec<Vec3> = self.normals[k].iter().zip(base_n).map(|(n, m)| *n - *m).collect();
                    b.vec3(&dn, false)
                });
                json::mesh::MorphTarget { positions: Some(b.vec3(&dp, true)), normals, tangents: None }
            })
            .collect();
        let mode = if lines { json::mesh::Mode::Lines } else { json::mesh::Mode::Triangles };
        let primitive = json::mesh::Primitive {
            attributes,
            extensions: None,
            extras: Default::default(),
            indices: Some(indices),
            material: None,
            mode: Valid(mode),
            targets: Some(targets),
        };
        let frames = self.len();
        let mut first_weights = vec![0.0; frames];
        first_weights[0] = 1.0;
        let mesh = b.root.push(json::Mesh {
            extensions: None,
            extras: Default::default(),
            name: Some(name.to_string()),
            primitives: vec![primitive],
            weights: Some(first_weights),
        });
        let node = b.root.push(json::Node { mesh: Some(mesh), name: Some(name.to_string()), ..Default::default() });
        let times = b.floats(&self.times, json::accessor::Type::Scalar, Some((self.times[0], self.times[frames - 1])));
        let weights: Vec<f32> = (0..frames).flat_map(|j| (0..frames).map(move |k| if j == k { 1.0 } else { 0.0 })).collect();
        let weights = b.floats(&weights, json::accessor::Type::Scalar, None);
        let sampler = json::animation::Sampler {
            extensions: None,
            extras: Default::default(),
            input: times,
            interpolation: Valid(json::animation::Interpolation::Linear),
            output: weights,
        };
        let channel = json::animation::Channel {
            sampler: json::Index::new(0),
            target: json::animation::Target {
                extensions: None,
                extras: Default::default(),
                node,
                path: Valid(json::animation::Property::MorphTargetWeights),
            },
            extensions: None,
            extras: Default::default(),
        };
        b.root.push(json::Animation {
            extensions: None,
            extras: Default::default(),
            channels: vec![channel],
            name: Some("simulation".into()),
            samplers: vec![sampler],
        });
        let scene =
            b.root.push(json::Scene { extensions: None, extras: Default::default(), name: Some(name.to_string()), nodes: vec![node] });
        b.root.scene = Some(scene);
        b.finish()
    }
}

#[derive(Default)]
struct Builder {
    root: json::Root,
    bin: Vec<u8>,
}

impl Builder {
    fn view(&mut self, bytes: &[u8], target: Option<json::buffer::Target>) -> json::Index<json::buffer::View> {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        let offset = self.bin.len();
        self.bin.extend_from_slice(bytes);
        self.root.push(json::buffer::View {
            buffer: json::Index::new(0),
            byte_length: USize64::from(bytes.len()),
            byte_offset: Some(USize64::from(offset)),
            byte_stride: None,
            extensions: None,
            extras: Default::default(),
            name: None,
            target: target.map(Valid),
        })
    }

    fn accessor(
        &mut self,
        view: json::Index<json::buffer::View>,
        count: usize,
        component: json::accessor::ComponentType,
        type_: json::accessor::Type,
        bounds: Option<(json::Value, json::Value)>,
    ) -> json::Index<json::Accessor> {
        let (min, max) = bounds.map_or((None, None), |(a, b)| (Some(a), Some(b)));
        self.root.push(json::Accessor {
            buffer_view: Some(view),
            byte_offset: None,
            count: USize64::from(count),
            component_type: Valid(json::accessor::GenericComponentType(component)),
            extensions: None,
            extras: Default::default(),
            type_: Valid(type_),
            min,
            max,
            name: None,
            normalized: false,
            sparse: None,
        })
    }

    fn vec3(&mut self, values: &[Vec3], bounds: bool) -> json::Index<json::Accessor> {
        let flat: Vec<f32> = values.iter().flat_map(|v| v.to_array()).collect();
        let view = self.view(bytemuck::cast_slice(&flat), Some(json::buffer::Target::ArrayBuffer));
        let bounds = bounds.then(|| {
            let (lo, hi) = values.iter().fold((Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)), |(lo, hi), v| (lo.min(*v), hi.max(*v)));
            (json::Value::from(lo.to_array().to_vec()), json::Value::from(hi.to_array().to_vec()))
        });
        self.accessor(view, values.len(), json::accessor::ComponentType::F32, json::accessor::Type::Vec3, bounds)
    }

    fn floats(&mut self, values: &[f32], type_: json::accessor::Type, scalar_bounds: Option<(f32, f32)>) -> json::Index<json::Accessor> {
        let per = match type_ {
            json::accessor::Type::Vec2 => 2,
            _ => 1,
        };
        let target = (per > 1).then_some(json::buffer::Target::ArrayBuffer);
        let view = self.view(bytemuck::cast_slice(values), target);
        let bounds = scalar_bounds.map(|(lo, hi)| (json::Value::from(vec![lo]), json::Value::from(vec![hi])));
        self.accessor(view, values.len() / per, json::accessor::ComponentType::F32, type_, bounds)
    }

    fn indices(&mut self, values: &[u32]) -> json::Index<json::Accessor> {
        let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        let view = self.view(&bytes, Some(json::buffer::Target::ElementArrayBuffer));
        self.accessor(view, values.len(), json::accessor::ComponentType::U32, json::accessor::Type::Scalar, None)
    }

    fn finish(mut self) -> Vec<u8> {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        self.root.push(json::Buffer {
            byte_length: USize64::from(self.bin.len()),
            extensions: None,
            extras: Default::default(),
            name: None,
            uri: None,
        });
        self.root.asset.generator = Some(format!("Drape {}", env!("CARGO_PKG_VERSION")));
        let json = self.root.to_vec().expect("glTF JSON serialises");
        let glb = gltf::binary::Glb {
            header: gltf::binary::Header { magic: *b"glTF", version: 2, length: 0 },
            json: std::borrow::Cow::Owned(json),
            bin: Some(std::borrow::Cow::Owned(self.bin)),
        };
        glb.to_vec().expect("GLB assembles")
    }
}
