//! The renderer: owns pipelines, buffers and the cloth texture; uploads a frame's data, then
//! records its draw commands into a [`RenderTarget`].

use bytemuck::{Pod, Zeroable};
use drape_sim::Simulation;
use image::RgbaImage;

use crate::buffer::GrowBuffer;
use crate::geometry::{Geometry, LineVertex, MeshVertex, Overlay, PointInstance};
use crate::target::{COLOR_FORMAT, DEPTH_FORMAT, RenderTarget, SAMPLES};
use crate::texture::BuiltinTexture;
use crate::view::ViewSettings;

/// Uniforms shared by every pipeline (layout matches `Globals` in scene.wgsl).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
struct Globals {
    view_proj: [[f32; 4]; 4],
    camera_pos: [f32; 4],
    light_pos: [f32; 4],
    light_color: [f32; 4],
    viewport: [f32; 4],
    ground: [f32; 4],
    solid_color: [f32; 4],
    back_tint: [f32; 4],
}

struct Pipelines {
    cloth: wgpu::RenderPipeline,
    solid: wgpu::RenderPipeline,
    lines: wgpu::RenderPipeline,
    points: wgpu::RenderPipeline,
    ground: wgpu::RenderPipeline,
}

/// Draws Drape scenes.
pub struct Renderer {
    pipelines: Pipelines,
    globals: wgpu::Buffer,
    globals_group: wgpu::BindGroup,
    texture_layout: wgpu::BindGroupLayout,
    texture_group: wgpu::BindGroup,
    sampler: wgpu::Sampler,
    cloth: GrowBuffer,
    indices: GrowBuffer,
    lines: GrowBuffer,
    points: GrowBuffer,
    solids: GrowBuffer,
    solid_indices: GrowBuffer,
    geometry: Geometry,
    uploaded_indices: usize,
    ground_visible: bool,
    background: wgpu::Color,
}

impl Renderer {
    /// Creates pipelines and buffers on `device`, with the gingham texture.
    pub fn new(device: &wgpu::Device, queue: &wgpu::Queue) -> Self {
        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("drape scene shader"),
            source: wgpu::ShaderSource::Wgsl(include_str!("shaders/scene.wgsl").into()),
        });
        let globals_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("drape globals"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                ty: wgpu::BindingType::Buffer { ty: wgpu::BufferBindingType::Uniform, has_dynamic_offset: false, min_binding_size: None },
                count: None,
            }],
        });
        let texture_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("drape cloth texture"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: true },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                    count: None,
                },
            ],
        });
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("drape pipelines"),
            bind_group_layouts: &[Some(&globals_layout), Some(&texture_layout)],
            immediate_size: 0,
        });
        let pipelines = Pipelines::new(device, &shader, &layout);
        let globals = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("drape globals"),
            size: std::mem::size_of::<Globals>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let globals_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("drape globals"),
            layout: &globals_layout,
            entries: &[wgpu::BindGroupEntry { binding: 0, resource: globals.as_entire_binding() }],
        });
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("drape cloth sampler"),
            address_mode_u: wgpu::AddressMode::Repeat,
            address_mode_v: wgpu::AddressMode::Repeat,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            ..Default::default()
        });
        let texture_group = make_texture_group(device, queue, &texture_layout, &sampler, &BuiltinTexture::Gingham.image());
        let vertex = wgpu::BufferUsages::VERTEX;
        let index = wgpu::BufferUsages::INDEX;
        Renderer {
            pipelines,
            globals,
            globals_group,
            texture_group,
            texture_layout,
            sampler,
            cloth: GrowBuffer::new(device, "drape cloth vertices", vertex),
            indices: GrowBuffer::new(device, "drape cloth indices", index),
            lines: GrowBuffer::new(device, "drape lines", vertex),
            points: GrowBuffer::new(device, "drape points", vertex),
            solids: GrowBuffer::new(device, "drape solid vertices", vertex),
            solid_indices: GrowBuffer::new(device, "drape solid indices", index),
            geometry: Geometry::default(),
            uploaded_indices: usize::MAX,
            ground_visible: true,
            background: wgpu::Color::BLACK,
        }
    }

    /// Replaces the cloth texture.
    pub fn set_texture(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, image: &RgbaImage) {
        self.texture_group = make_texture_group(device, queue, &self.texture_layout, &self.sampler, image);
    }

    /// Uploads this frame's geometry and uniforms for a target of `size` pixels.
    pub fn prepare(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        sim: &Simulation,
        view: &ViewSettings,
        overlay: &Overlay,
        size: (u32, u32),
    ) {
        self.geometry.build(sim, view, overlay);
        let g = &self.geometry;
        self.cloth.upload(device, queue, &g.cloth);
        if g.indices.len() != self.uploaded_indices || g.cloth.is_empty() {
            self.indices.upload(device, queue, &g.indices);
            self.uploaded_indices = g.indices.len();
        }
        self.lines.upload(device, queue, &g.lines);
        self.points.upload(device, queue, &g.points);
        self.solids.upload(device, queue, &g.solids);
        self.solid_indices.upload(device, queue, &g.solid_indices);
        let ground = &sim.model.environment.ground;
        self.ground_visible = ground.enabled;
        let [r, gr, b] = view.background.map(|c| srgb_encode(c) as f64);
        self.background = wgpu::Color { r, g: gr, b, a: 1.0 };
        let camera = &view.camera;
        let light = view.light;
        let globals = Globals {
            view_proj: camera.view_proj(size.0 as f32 / size.1.max(1) as f32).to_cols_array_2d(),
            camera_pos: camera.eye().extend(1.0).to_array(),
            light_pos: light.position.extend(1.0).to_array(),
            light_color: [light.color[0] * light.intensity, light.color[1] * light.intensity, light.color[2] * light.intensity, 1.0],
            viewport: [size.0 as f32, size.1 as f32, view.point_size, 0.0],
            ground: [ground.height, 0.25, 0.0, 0.0],
            solid_color: [0.55, 0.57, 0.62, 1.0],
            back_tint: [0.45, 0.52, 0.72, 1.0],
        };
        queue.write_buffer(&self.globals, 0, bytemuck::bytes_of(&globals));
    }

    /// Records the frame prepared last into `target`.
    pub fn render(&self, encoder: &mut wgpu::CommandEncoder, target: &RenderTarget) {
        let (msaa, resolved, depth) = target.attachments();
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("drape scene"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: msaa,
                depth_slice: None,
                resolve_target: Some(resolved),
                ops: wgpu::Operations { load: wgpu::LoadOp::Clear(self.background), store: wgpu::StoreOp::Discard },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: depth,
                depth_ops: Some(wgpu::Operations { load: wgpu::LoadOp::Clear(1.0), store: wgpu::StoreOp::Discard }),
                stencil_ops: None,
            }),
            ..Default::default()
        });
        pass.set_bind_group(0, &self.globals_group, &[]);
        pass.set_bind_group(1, &self.texture_group, &[]);
        if self.solids.count > 0 {
            pass.set_pipeline(&self.pipelines.solid);
            pass.set_vertex_buffer(0, self.solids.slice());
            pass.set_index_buffer(self.solid_indices.slice(), wgpu::IndexFormat::Uint32);
            pass.draw_indexed(0..self.solid_indices.count, 0, 0..1);
        }
        if self.cloth.count > 0 && self.indices.count > 0 {
            pass.set_pipeline(&self.pipelines.cloth);
            pass.set_vertex_buffer(0, self.cloth.slice());
            pass.set_index_buffer(self.indices.slice(), wgpu::IndexFormat::Uint32);
            pass.draw_indexed(0..self.indices.count, 0, 0..1);
        }
        if self.lines.count > 0 {
            pass.set_pipeline(&self.pipelines.lines);
            pass.set_vertex_buffer(0, self.lines.slice());
            pass.draw(0..self.lines.count, 0..1);
        }
        if self.points.count > 0 {
            pass.set_pipeline(&self.pipelines.points);
            pass.set_vertex_buffer(0, self.points.slice());
            pass.draw(0..6, 0..self.points.count);
        }
        if self.ground_visible {
            pass.set_pipeline(&self.pipelines.ground);
            pass.draw(0..6, 0..1);
        }
    }

    /// Prepares, records and submits one frame.
    pub fn draw(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        target: &RenderTarget,
        sim: &Simulation,
        view: &ViewSettings,
        overlay: &Overlay,
    ) {
        self.prepare(device, queue, sim, view, overlay, target.size);
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("drape frame") });
        self.render(&mut encoder, target);
        queue.submit([encoder.finish()]);
    }
}

impl Pipelines {
    fn new(device: &wgpu::Device, shader: &wgpu::ShaderModule, layout: &wgpu::PipelineLayout) -> Self {
        let mesh_attributes = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x2];
        let mesh = wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<MeshVertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &mesh_attributes,
        };
        let line_attributes = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x4];
        let line = wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<LineVertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &line_attributes,
        };
        let point_attributes = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x4, 2 => Float32];
        let point = wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<PointInstance>() as u64,
            step_mode: wgpu::VertexStepMode::Instance,
            attributes: &point_attributes,
        };
        let make = |label: &str, vs: &str, fs: &str, buffers: &[Option<wgpu::VertexBufferLayout>], topology, blend, depth_write| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
                layout: Some(layout),
                vertex: wgpu::VertexState { module: shader, entry_point: Some(vs), compilation_options: Default::default(), buffers },
                primitive: wgpu::PrimitiveState { topology, cull_mode: None, ..Default::default() },
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: DEPTH_FORMAT,
                    depth_write_enabled: Some(depth_write),
                    depth_compare: Some(wgpu::CompareFunction::LessEqual),
                    stencil: Default::default(),
                    bias: Default::default(),
                }),
                multisample: wgpu::MultisampleState { count: SAMPLES, ..Default::default() },
                fragment: Some(wgpu::FragmentState {
                    module: shader,
                    entry_point: Some(fs),
                    compilation_options: Default::default(),
                    targets: &[Some(wgpu::ColorTargetState { format: COLOR_FORMAT, blend, write_mask: wgpu::ColorWrites::ALL })],
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let opaque = Some(wgpu::BlendState::REPLACE);
        let alpha = Some(wgpu::BlendState::ALPHA_BLENDING);
        use wgpu::PrimitiveTopology::{LineList, TriangleList};
        Pipelines {
            cloth: make("drape cloth", "vs_mesh", "fs_cloth", &[Some(mesh.clone())], TriangleList, opaque, true),
            solid: make("drape solid", "vs_mesh", "fs_solid", &[Some(mesh)], TriangleList, opaque, true),
            lines: make("drape lines", "vs_line", "fs_line", &[Some(line)], LineList, alpha, true),
            points: make("drape points", "vs_point", "fs_point", &[Some(point)], TriangleList, alpha, true),
            ground: make("drape ground", "vs_ground", "fs_ground", &[], TriangleList, alpha, false),
        }
    }
}

fn make_texture_group(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    layout: &wgpu::BindGroupLayout,
    sampler: &wgpu::Sampler,
    image: &RgbaImage,
) -> wgpu::BindGroup {
    let (width, height) = image.dimensions();
    let size = wgpu::Extent3d { width, height, depth_or_array_layers: 1 };
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("drape cloth texture"),
        size,
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::Rgba8UnormSrgb,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    queue.write_texture(
        wgpu::TexelCopyTextureInfo { texture: &texture, mip_level: 0, origin: wgpu::Origin3d::ZERO, aspect: wgpu::TextureAspect::All },
        image.as_raw(),
        wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(4 * width), rows_per_image: Some(height) },
        size,
    );
    let view = texture.create_view(&Default::default());
    device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("drape cloth texture"),
        layout,
        entries: &[
            wgpu::BindGroupEntry { binding: 0, resource: wgpu::BindingResource::TextureView(&view) },
            wgpu::BindGroupEntry { binding: 1, resource: wgpu::BindingResource::Sampler(sampler) },
        ],
    })
}

/// The sRGB transfer function (the clear colour is written without a shader).
fn srgb_encode(linear: f32) -> f32 {
    let x = linear.clamp(0.0, 1.0);
    if x <= 0.003_130_8 { 12.92 * x } else { 1.055 * x.powf(1.0 / 2.4) - 0.055 }
}
