//! Per-frame CPU geometry built from the simulation: cloth mesh, lines, billboards, solids.
//! Vectors are reused frame to frame, so steady-state frames allocate nothing.

use bytemuck::{Pod, Zeroable};
use drape_sim::{ColliderShape, Simulation, SpringKind};
use glam::{Quat, Vec3};

use crate::view::{DrawMode, SpringColoring, ViewSettings};

/// A lit mesh vertex.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub(crate) struct MeshVertex {
    pub position: [f32; 3],
    pub normal: [f32; 3],
    pub uv: [f32; 2],
}

/// A coloured line vertex.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub(crate) struct LineVertex {
    pub position: [f32; 3],
    pub color: [f32; 4],
}

/// One round billboard.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub(crate) struct PointInstance {
    pub position: [f32; 3],
    pub color: [f32; 4],
    pub size: f32,
}

/// Extra things to draw on top of the simulation.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Overlay {
    /// The grabbed particle's position and the grab target.
    pub grab: Option<(Vec3, Vec3)>,
}

const PIN_COLOR: [f32; 4] = [0.95, 0.2, 0.15, 1.0];
const PARTICLE_COLOR: [f32; 4] = [0.85, 0.88, 0.95, 1.0];
const WIND_COLOR: [f32; 4] = [0.3, 0.85, 1.0, 1.0];
const CALM_COLOR: [f32; 4] = [0.45, 0.5, 0.55, 1.0];
const GRAB_COLOR: [f32; 4] = [1.0, 0.85, 0.2, 1.0];

/// Colour of a spring kind.
pub fn kind_color(kind: SpringKind) -> [f32; 4] {
    match kind {
        SpringKind::Structural => [0.25, 0.55, 1.0, 1.0],
        SpringKind::Shear => [0.3, 0.85, 0.4, 0.8],
        SpringKind::Bending => [1.0, 0.6, 0.2, 0.6],
    }
}

/// Blue (−5 %) → white (0) → red (+5 %) for strain l / L0 − 1.
pub fn strain_color(strain: f32) -> [f32; 4] {
    let t = (strain / 0.05).clamp(-1.0, 1.0);
    if t >= 0.0 { [1.0, 1.0 - t, 1.0 - t, 1.0] } else { [1.0 + t, 1.0 + t, 1.0, 1.0] }
}

#[derive(Default)]
pub(crate) struct Geometry {
    pub cloth: Vec<MeshVertex>,
    pub indices: Vec<u32>,
    pub lines: Vec<LineVertex>,
    pub points: Vec<PointInstance>,
    /// The sphere and every collider, one lit mesh.
    pub solids: Vec<MeshVertex>,
    pub solid_indices: Vec<u32>,
    unit_sphere: Vec<Vec3>,
    unit_sphere_indices: Vec<u32>,
}

impl Geometry {
    pub(crate) fn build(&mut self, sim: &Simulation, view: &ViewSettings, overlay: &Overlay) {
        let model = &sim.model;
        let state = &sim.state;
        self.cloth.clear();
        self.lines.clear();
        self.points.clear();
        let has_triangles = !model.triangles.is_empty();
        if view.draw_mode == DrawMode::Cloth && has_triangles {
            self.cloth.extend(state.positions.iter().zip(&state.normals).zip(&model.uv).map(|((p, n), uv)| MeshVertex {
                position: p.to_array(),
                normal: n.to_array(),
                uv: uv.to_array(),
            }));
            if self.indices.len() != 3 * model.triangles.len() {
                self.indices.clear();
                self.indices.extend(model.triangles.iter().flatten());
            }
        }
        let draw_springs = view.draw_mode == DrawMode::Springs || (view.draw_mode == DrawMode::Cloth && !has_triangles);
        if draw_springs {
            self.spring_lines(sim, view.spring_coloring, view.draw_mode == DrawMode::Cloth);
        }
        let all_particles = view.draw_mode == DrawMode::Particles || !has_triangles;
        for (i, p) in state.positions.iter().enumerate() {
            let fixed = model.fixed[i];
            if fixed || all_particles {
                let (color, size) = if fixed { (PIN_COLOR, 1.6) } else { (PARTICLE_COLOR, 1.0) };
                self.points.push(PointInstance { position: p.to_array(), color, size });
            }
        }
        if view.gizmos {
            self.gizmos(sim, view);
        }
        if let Some((particle, target)) = overlay.grab {
            self.line(particle, target, GRAB_COLOR);
            self.points.push(PointInstance { position: target.to_array(), color: GRAB_COLOR, size: 1.8 });
        }
        self.solids_mesh(sim);
    }

    fn spring_lines(&mut self, sim: &Simulation, coloring: SpringColoring, structural_only: bool) {
        let x = &sim.state.positions;
        for s in &sim.model.springs {
            if structural_only && s.kind != SpringKind::Structural {
                continue;
            }
            let (a, b) = (x[s.a as usize], x[s.b as usize]);
            let color = match coloring {
                SpringColoring::Kind => kind_color(s.kind),
                SpringColoring::Strain => strain_color(if s.rest > 0.0 { a.distance(b) / s.rest - 1.0 } else { 0.0 }),
            };
            self.line(a, b, color);
        }
    }

    fn gizmos(&mut self, sim: &Simulation, view: &ViewSettings) {
        let light = view.light;
        let lit = [light.color[0], light.color[1], light.color[2], 1.0];
        self.points.push(PointInstance { position: light.position.to_array(), color: lit, size: 3.2 });
        let floor = Vec3::new(light.position.x, sim.model.environment.ground.height, light.position.z);
        self.line(light.position, floor, [lit[0] * 0.5, lit[1] * 0.5, lit[2] * 0.5, 0.6]);

        let wind = sim.control.wind;
        let color = if wind.enabled { WIND_COLOR } else { CALM_COLOR };
        self.points.push(PointInstance { position: wind.source.to_array(), color, size: 2.6 });
        let centre = drape_sim::diagnostics::center_of_mass(&sim.model, &sim.state.positions);
        let direction = (centre - wind.source).normalize_or_zero();
        if wind.enabled && direction != Vec3::ZERO {
            let length = (0.12 * wind.speed).clamp(0.15, 2.0);
            let tip = wind.source + direction * length;
            self.line(wind.source, tip, color);
            let side = direction.cross(Vec3::Y).normalize_or(Vec3::X) * 0.25 * length.min(0.6);
            let back = tip - direction * 0.3 * length.min(0.6);
            self.line(tip, back + side, color);
            self.line(tip, back - side, color);
        }
    }

    fn line(&mut self, a: Vec3, b: Vec3, color: [f32; 4]) {
        self.lines.push(LineVertex { position: a.to_array(), color });
        self.lines.push(LineVertex { position: b.to_array(), color });
    }

    /// The sphere and the colliders: balls and capsules from one unit sphere (a capsule's
    /// upper hemisphere at its end, the lower at its start), boxes by their faces, meshes
    /// flat-shaded triangle by triangle.
    fn solids_mesh(&mut self, sim: &Simulation) {
        if self.unit_sphere.is_empty() {
            self.make_unit_sphere();
        }
        self.solids.clear();
        self.solid_indices.clear();
        let env = &sim.model.environment;
        if env.sphere.enabled {
            self.ball(env.sphere.center, env.sphere.center, env.sphere.radius);
        }
        for collider in &env.colliders {
            match &collider.shape {
                ColliderShape::Sphere { center, radius } => self.ball(*center, *center, *radius),
                ColliderShape::Capsule { start, end, radius } => self.ball(*start, *end, *radius),
                ColliderShape::Box { center, half_extents, rotation } => self.cuboid(*center, *half_extents, *rotation),
                ColliderShape::Mesh(mesh) => {
                    for [a, b, c] in mesh.triangles() {
                        let normal = (b - a).cross(c - a).normalize_or_zero();
                        self.face(&[a, b, c], normal, &[0, 1, 2]);
                    }
                }
            }
        }
    }

    fn make_unit_sphere(&mut self) {
        const RINGS: u32 = 24;
        const SEGMENTS: u32 = 48;
        for r in 0..=RINGS {
            let phi = std::f32::consts::PI * r as f32 / RINGS as f32;
            for s in 0..=SEGMENTS {
                let theta = std::f32::consts::TAU * s as f32 / SEGMENTS as f32;
                self.unit_sphere.push(Vec3::new(phi.sin() * theta.cos(), phi.cos(), phi.sin() * theta.sin()));
            }
        }
        for r in 0..RINGS {
            for s in 0..SEGMENTS {
                let a = r * (SEGMENTS + 1) + s;
                let b = a + SEGMENTS + 1;
                self.unit_sphere_indices.extend([a, a + 1, b, a + 1, b + 1, b]);
            }
        }
    }

    /// A ball (start = end) or a capsule from `start` to `end`.
    fn ball(&mut self, start: Vec3, end: Vec3, radius: f32) {
        let axis = end - start;
        let turn = if axis.length_squared() > 0.0 { Quat::from_rotation_arc(Vec3::Y, axis.normalize()) } else { Quat::IDENTITY };
        let base = self.solids.len() as u32;
        self.solids.extend(self.unit_sphere.iter().map(|n| {
            let normal = turn * *n;
            let centre = if n.y > 0.0 { end } else { start };
            MeshVertex { position: (centre + normal * radius).to_array(), normal: normal.to_array(), uv: [0.0, 0.0] }
        }));
        self.solid_indices.extend(self.unit_sphere_indices.iter().map(|i| base + i));
    }

    /// A box turned about +y.
    fn cuboid(&mut self, center: Vec3, half: Vec3, rotation: f32) {
        let turn = Quat::from_rotation_y(rotation);
        for axis in 0..3 {
            for sign in [-1.0f32, 1.0] {
                let mut normal = Vec3::ZERO;
                normal[axis] = sign;
                let (u, v) = (Vec3::new(normal.y, normal.z, normal.x), Vec3::new(normal.z, normal.x, normal.y));
                let corner = |a: f32, b: f32| center + turn * ((normal + u * a + v * b) * half);
                let corners = [corner(-1.0, -1.0), corner(1.0, -1.0), corner(1.0, 1.0), corner(-1.0, 1.0)];
                self.face(&corners, turn * normal, &[0, 1, 2, 0, 2, 3]);
            }
        }
    }

    /// A flat polygon: `corners` with one normal, triangles by `order`, each wound to face
    /// along the normal.
    fn face(&mut self, corners: &[Vec3], normal: Vec3, order: &[u32]) {
        let base = self.solids.len() as u32;
        self.solids.extend(corners.iter().map(|p| MeshVertex { position: p.to_array(), normal: normal.to_array(), uv: [0.0, 0.0] }));
        for t in order.chunks_exact(3) {
            let [a, b, c] = [t[0], t[1], t[2]].map(|i| corners[i as usize]);
            if (b - a).cross(c - a).dot(normal) >= 0.0 {
                self.solid_indices.extend([base + t[0], base + t[1], base + t[2]]);
            } else {
                self.solid_indices.extend([base + t[0], base + t[2], base + t[1]]);
            }
        }
    }
}
