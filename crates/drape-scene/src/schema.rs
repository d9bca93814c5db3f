//! The scene file schema (TOML), with the built-in scene's values as defaults.
//!
//! Every key is optional; units are SI and y is up. The meaning of each key is the contract
//! in the README ("Scene files").

use drape_sim::IntegratorKind;
pub use drape_sim::{Air, Material, Materials, Wind};
use glam::{Vec2, Vec3};
use serde::{Deserialize, Serialize};

/// A whole scene.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Scene {
    /// Display name.
    pub name: String,
    /// Uniform gravity, m/s².
    pub gravity: Vec3,
    /// What is simulated.
    pub cloth: Cloth,
    /// Materials per spring kind, as the file gives them.
    pub springs: Springs,
    /// Integrator and step.
    pub solver: Solver,
    /// Drag and damping.
    pub air: Air,
    /// Ambient wind.
    pub wind: Wind,
    /// The ground plane.
    pub ground: Ground,
    /// The sphere obstacle.
    pub sphere: Sphere,
    /// `[collision]`: thickness and self-collision.
    pub collision: Collision,
    /// `[[collider]]`: more solids (any number).
    #[serde(rename = "collider", skip_serializing_if = "Vec::is_empty")]
    pub colliders: Vec<ColliderKeys>,
    /// How the scene is shown (app and offscreen renders).
    pub view: View,
}

impl Default for Scene {
    fn default() -> Self {
        Scene {
            name: "Curtain".into(),
            gravity: Vec3::new(0.0, -9.81, 0.0),
            cloth: Cloth::default(),
            springs: Springs::default(),
            solver: Solver::default(),
            air: Air::default(),
            wind: Wind::default(),
            ground: Ground::default(),
            sphere: Sphere::default(),
            collision: Collision::default(),
            colliders: Vec::new(),
            view: View::default(),
        }
    }
}

/// How the cloth is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DrawMode {
    /// Textured, lit cloth.
    Cloth,
    /// Springs only.
    Springs,
    /// Particles only.
    Particles,
}

/// How springs are coloured.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SpringColors {
    /// By kind: structural, shear, bending.
    Kind,
    /// By strain l / L0 − 1.
    Strain,
}

/// `[view]`: camera, light, texture and draw mode.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct View {
    /// "cloth", "springs" or "particles".
    pub draw_mode: DrawMode,
    /// "kind" or "strain".
    pub spring_colors: SpringColors,
    /// A built-in texture ("gingham", "checker", "denim", "stripes", "linen") or a PNG/JPEG
    /// path relative to the scene file.
    pub texture: String,
    /// Point the camera orbits, m.
    pub camera_target: Vec3,
    /// Camera distance from the target, m.
    pub camera_distance: f32,
    /// Camera azimuth about +y, degrees (0 looks along −z).
    pub camera_yaw: f32,
    /// Camera elevation, degrees.
    pub camera_pitch: f32,
    /// Point light position, m.
    pub light_position: Vec3,
    /// Light colour, linear RGB in [0, 1].
    pub light_color: Vec3,
    /// Light brightness.
    pub light_intensity: f32,
}

impl Default for View {
    fn default() -> Self {
        View {
            draw_mode: DrawMode::Cloth,
            spring_colors: SpringColors::Kind,
            texture: "gingham".into(),
            camera_target: Vec3::new(0.0, 1.1, 0.0),
            camera_distance: 3.4,
            camera_yaw: 30.0,
            camera_pitch: 14.0,
            light_position: Vec3::new(-0.9, 2.2, 0.6),
            light_color: Vec3::new(1.0, 0.96, 0.9),
            light_intensity: 1.0,
        }
    }
}

/// Kind of cloth.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Shape {
    /// A rectangular grid.
    Grid,
    /// A 1-D chain.
    Rope,
    /// A triangle mesh from an OBJ file.
    Mesh,
}

impl Shape {
    /// Scene-file name.
    pub fn name(self) -> &'static str {
        match self {
            Shape::Grid => "grid",
            Shape::Rope => "rope",
            Shape::Mesh => "mesh",
        }
    }
}

/// `pin`: a named choice or a list of particle indices.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Pin {
    /// "upper-corners", "upper-edge", "none", "first" or "ends".
    Named(String),
    /// Explicit particle indices.
    Indices(Vec<u64>),
}

/// `[cloth]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Cloth {
    /// "grid", "rope" or "mesh".
    pub shape: Shape,
    /// Grid width and height, m.
    pub size: Vec2,
    /// Grid particles per row, number of rows.
    pub resolution: [u64; 2],
    /// Total mass, kg; without it, the fabric's areal density times the area, else 0.2.
    pub mass: Option<f32>,
    /// A built-in fabric (`drape_sim::FABRICS`): spring materials in sheet units mapped to this
    /// cloth's resolution, and its areal density; the `[springs.*]` keys and `mass` given
    /// override it.
    pub fabric: Option<String>,
    /// Centre of the grid (or of the mesh's bounding box), m.
    pub center: Vec3,
    /// Grid plane: "xy" hangs vertically, "xz" lies flat.
    pub plane: drape_sim::Plane,
    /// Which particles are fixed.
    pub pin: Pin,
    /// Initial velocity of every free particle, m/s.
    pub velocity: Vec3,
    /// Rate the pins turn at about the vertical through their centre, degrees per second
    /// (counter-clockwise seen from above; what holding Z does, hands-free).
    pub pin_turn_rate: f32,
    /// Grid in the "xy" plane: the part of it below the ground's surface (its height plus the
    /// thickness) starts lying on it, folded towards +z along that line, each particle as far
    /// from the line as it was below it — a curtain longer than its drop with its hem on the
    /// floor — instead of being squeezed onto the ground by the first contact, rows on rows
    /// with their springs pressed to nothing. Only the springs crossing the line are shortened,
    /// by the corner they cut.
    pub fold_on_ground: bool,
    /// Rope: first end, m.
    pub start: Vec3,
    /// Rope: last end, m.
    pub end: Vec3,
    /// Rope: number of segments.
    pub segments: u64,
    /// Rope: rest length, m (≥ the distance between the ends; default exactly that).
    pub length: Option<f32>,
    /// Mesh: OBJ file, relative to the scene file.
    pub path: Option<String>,
    /// Mesh: uniform scale applied to the file's coordinates.
    pub scale: f32,
}

impl Default for Cloth {
    fn default() -> Self {
        Cloth {
            shape: Shape::Grid,
            size: Vec2::ONE,
            resolution: [32, 32],
            mass: None,
            fabric: None,
            center: Vec3::new(0.0, 1.5, 0.0),
            plane: drape_sim::Plane::Xy,
            pin: Pin::Named("upper-edge".into()),
            velocity: Vec3::ZERO,
            pin_turn_rate: 0.0,
            fold_on_ground: false,
            start: Vec3::new(-0.5, 1.5, 0.0),
            end: Vec3::new(0.5, 1.5, 0.0),
            segments: 32,
            length: None,
            path: None,
            scale: 1.0,
        }
    }
}

/// `solver.substeps`: "auto" or a count.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Substeps {
    /// Chosen by the integrator.
    Auto,
    /// This many (a least or an exact count, see [`Solver::substeps`]).
    Count(u64),
}

impl Substeps {
    /// The count, 1 for "auto" (the least any integrator takes).
    pub fn count(self) -> u64 {
        match self {
            Substeps::Auto => 1,
            Substeps::Count(n) => n,
        }
    }
}

impl std::fmt::Display for Substeps {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Substeps::Auto => f.write_str("auto"),
            Substeps::Count(n) => write!(f, "{n}"),
        }
    }
}

impl Serialize for Substeps {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        match self {
            Substeps::Auto => serializer.serialize_str("auto"),
            Substeps::Count(n) => serializer.serialize_u64(*n),
        }
    }
}

impl<'de> Deserialize<'de> for Substeps {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct Visitor;
        impl serde::de::Visitor<'_> for Visitor {
            type Value = Substeps;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a whole number of substeps or \"auto\"")
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<Substeps, E> {
                if v == "auto" { Ok(Substeps::Auto) } else { Err(E::invalid_value(serde::de::Unexpected::Str(v), &self)) }
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<Substeps, E> {
                Ok(Substeps::Count(v))
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<Substeps, E> {
                u64::try_from(v).map(Substeps::Count).map_err(|_| E::invalid_value(serde::de::Unexpected::Signed(v), &self))
            }
        }
        deserializer.deserialize_any(Visitor)
    }
}

/// `[springs.structural]`, `[springs.shear]`, `[springs.bending]` as the file gives them: a
/// key left out takes the fabric's value (`cloth.fabric`), or the built-in default.
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Springs {
    /// Structural springs.
    pub structural: MaterialKeys,
    /// Shear springs.
    pub shear: MaterialKeys,
    /// Bending springs.
    pub bending: MaterialKeys,
}

/// One spring kind's keys.
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MaterialKeys {
    /// ks, N/m.
    pub stiffness: Option<f32>,
    /// kd, N s/m.
    pub damping: Option<f32>,
}

impl Springs {
    /// Every key given, from `materials`.
    pub fn all(materials: &Materials) -> Springs {
        let keys = |m: Material| MaterialKeys { stiffness: Some(m.stiffness), damping: Some(m.damping) };
        Springs { structural: keys(materials.structural), shear: keys(materials.shear), bending: keys(materials.bending) }
    }

    /// The materials: each key given, else `fallback`'s.
    pub fn over(&self, fallback: &Materials) -> Materials {
        let pick = |keys: MaterialKeys, m: Material| Material {
            stiffness: keys.stiffness.unwrap_or(m.stiffness),
            damping: keys.damping.unwrap_or(m.damping),
        };
        Materials {
            structural: pick(self.structural, fallback.structural),
            shear: pick(self.shear, fallback.shear),
            bending: pick(self.bending, fallback.bending),
        }
    }

    /// Only the keys where `materials` differs from `fallback`.
    pub fn differing(materials: &Materials, fallback: &Materials) -> Springs {
        let keys = |m: Material, f: Material| MaterialKeys {
            stiffness: (m.stiffness != f.stiffness).then_some(m.stiffness),
            damping: (m.damping != f.damping).then_some(m.damping),
        };
        Springs {
            structural: keys(materials.structural, fallback.structural),
            shear: keys(materials.shear, fallback.shear),
            bending: keys(materials.bending, fallback.bending),
        }
    }
}

/// `[solver]`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Solver {
    /// Integrator name.
    pub integrator: IntegratorKind,
    /// Step, s (adaptive-euler: the largest substep is chosen below it).
    pub dt: f32,
    /// Substeps per step: "auto" (forward and symplectic Euler take what their stability
    /// bound asks for; the others at least one) or a count (forward and symplectic Euler take
    /// exactly that many, the others at least that many).
    pub substeps: Substeps,
    /// XPBD constraint sweeps per substep.
    pub iterations: u64,
    /// Backward Euler: CG relative residual tolerance.
    pub cg_tolerance: f32,
    /// Backward Euler: most CG iterations per substep.
    pub cg_max_iterations: u64,
    /// Speed above which a particle counts as a blow-up, m/s.
    pub max_speed: f32,
    /// Structural stretch l / L0 − 1 above which the cloth counts as torn (1 = doubled).
    pub max_stretch: f32,
    /// XPBD: tether free particles to the pins (long-range attachments).
    pub tethers: bool,
    /// BDF2: relative force residual at which a step's Newton iterations stop.
    pub tolerance: f32,
    /// BDF2: most Newton iterations per substep.
    pub max_iterations: u64,
}

impl Default for Solver {
    fn default() -> Self {
        let p = drape_sim::IntegrationParameters::default();
        Solver {
            integrator: IntegratorKind::BackwardEuler,
            dt: 0.0041667,
            substeps: Substeps::Auto,
            iterations: p.iterations as u64,
            cg_tolerance: p.cg_tolerance,
            cg_max_iterations: p.cg_max_iterations as u64,
            max_speed: drape_sim::SafetyLimits::default().max_speed,
            max_stretch: drape_sim::SafetyLimits::default().max_stretch,
            tethers: p.tethers,
            tolerance: p.tolerance,
            max_iterations: p.max_iterations as u64,
        }
    }
}

/// `[ground]`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Ground {
    /// Collide with it.
    pub enabled: bool,
    /// m.
    pub height: f32,
    /// Coulomb coefficient.
    pub friction: f32,
    /// 0 = no bounce, 1 = elastic.
    pub restitution: f32,
}

impl Default for Ground {
    fn default() -> Self {
        let g = drape_sim::Ground::default();
        Ground { enabled: g.enabled, height: g.height, friction: g.contact.friction, restitution: g.contact.restitution }
    }
}

/// `[sphere]`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Sphere {
    /// Collide with it.
    pub enabled: bool,
    /// m.
    pub center: Vec3,
    /// m.
    pub radius: f32,
    /// Coulomb coefficient.
    pub friction: f32,
    /// 0 = no bounce, 1 = elastic.
    pub restitution: f32,
}

impl Default for Sphere {
    fn default() -> Self {
        let s = drape_sim::Sphere::default();
        Sphere { enabled: s.enabled, center: s.center, radius: s.radius, friction: s.contact.friction, restitution: s.contact.restitution }
    }
}

/// `[collision]`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Collision {
    /// The cloth's thickness, m: kept from colliders and between non-neighbouring parts of
    /// the cloth.
    pub thickness: f32,
    /// Self-collision on or off.
    #[serde(rename = "self")]
    pub self_collision: bool,
    /// Coulomb friction between layers of the cloth.
    pub friction: f32,
}

impl Default for Collision {
    fn default() -> Self {
        let c = drape_sim::Collision::default();
        Collision { thickness: c.thickness, self_collision: c.self_collision, friction: c.self_friction }
    }
}

/// A `[[collider]]`'s shape.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ColliderKind {
    /// `center`, `radius`.
    Sphere,
    /// `start`, `end`, `radius`.
    Capsule,
    /// `center`, `half_extents`, `rotation`.
    Box,
    /// `path`, `position`, `scale`, `rotation`.
    Mesh,
}

impl ColliderKind {
    /// Scene-file name.
    pub fn name(self) -> &'static str {
        match self {
            ColliderKind::Sphere => "sphere",
            ColliderKind::Capsule => "capsule",
            ColliderKind::Box => "box",
            ColliderKind::Mesh => "mesh",
        }
    }
}

/// One `[[collider]]` as the file gives it: which keys apply depends on `shape`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ColliderKeys {
    /// "sphere", "capsule", "box" or "mesh".
    pub shape: ColliderKind,
    /// Sphere and box: centre, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub center: Option<Vec3>,
    /// Sphere and capsule: radius, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radius: Option<f32>,
    /// Capsule: one end of its axis, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start: Option<Vec3>,
    /// Capsule: the other end, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub end: Option<Vec3>,
    /// Box: half its size along each of its axes, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub half_extents: Option<Vec3>,
    /// Box and mesh: turn about +y, degrees (default 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rotation: Option<f32>,
    /// Mesh: OBJ file, relative to the scene file.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub path: Option<String>,
    /// Mesh: where the file's origin goes, m (default [0, 0, 0]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub position: Option<Vec3>,
    /// Mesh: uniform scale of the file's coordinates (default 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scale: Option<f32>,
    /// Coulomb coefficient (default 0.5).
    #[serde(default = "default_collider_friction")]
    pub friction: f32,
    /// 0 = no bounce (default), 1 = elastic.
    #[serde(default)]
    pub restitution: f32,
}

fn default_collider_friction() -> f32 {
    0.5
}

impl ColliderKeys {
    /// The keys each shape takes (besides `shape`, `friction`, `restitution`), and which of
    /// them are required.
    pub fn keys_of(kind: ColliderKind) -> &'static [(&'static str, bool)] {
        match kind {
            ColliderKind::Sphere => &[("center", true), ("radius", true)],
            ColliderKind::Capsule => &[("start", true), ("end", true), ("radius", true)],
            ColliderKind::Box => &[("center", true), ("half_extents", true), ("rotation", false)],
            ColliderKind::Mesh => &[("path", true), ("position", false), ("scale", false), ("rotation", false)],
        }
    }

    /// The shape-dependent keys this collider gives.
    pub fn given(&self) -> Vec<&'static str> {
        let present = [
            ("center", self.center.is_some()),
            ("radius", self.radius.is_some()),
            ("start", self.start.is_some()),
            ("end", self.end.is_some()),
            ("half_extents", self.half_extents.is_some()),
            ("rotation", self.rotation.is_some()),
            ("path", self.path.is_some()),
            ("position", self.position.is_some()),
            ("scale", self.scale.is_some()),
        ];
        present.into_iter().filter(|(_, given)| *given).map(|(key, _)| key).collect()
    }
}
