//! # drape-scene: scene files for Drape
//!
//! A scene is a TOML file (schema in [`schema`], contract in the README) describing a cloth,
//! its materials, the solver and the surroundings. [`Scene::parse`] reads one and validates
//! every value, reporting each problem with the file, line, column, key and allowed range;
//! [`Scene::simulation`] builds a ready [`drape_sim::Simulation`].

pub mod built_in;
mod colliders;
pub mod error;
pub mod keys;
mod locate;
pub mod mesh_file;
pub mod schema;
mod validate;

use std::path::{Path, PathBuf};

pub use error::SceneError;
pub use schema::{ColliderKeys, ColliderKind, Collision, MaterialKeys, Pin, Scene, Shape, Springs, Substeps};
pub use validate::limits;

use drape_sim::{ContactMaterial, Fabric, GridSpec, IntegrationParameters, Materials, RopeSpec, SafetyLimits, Simulation};
use locate::Locator;
use validate::{Checker, at_key};

/// The built-in default scene (also shipped as `scenes/default.toml`).
pub const DEFAULT_SCENE: &str = include_str!("../../../scenes/default.toml");

/// The standard benchmark scene (also shipped as `scenes/bench-hang.toml`).
pub const BENCH_SCENE: &str = include_str!("../../../scenes/bench-hang.toml");

/// One or more problems with a scene; displayed one per line.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub struct SceneErrors(pub Vec<SceneError>);

impl std::fmt::Display for SceneErrors {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for (i, e) in self.0.iter().enumerate() {
            if i > 0 {
                writeln!(f)?;
            }
            write!(f, "{e}")?;
        }
        Ok(())
    }
}

impl From<SceneError> for SceneErrors {
    fn from(e: SceneError) -> Self {
        SceneErrors(vec![e])
    }
}

/// A scene together with where it came from (mesh paths resolve against its folder).
#[derive(Clone, Debug, PartialEq)]
pub struct SceneFile {
    /// The validated scene.
    pub scene: Scene,
    /// Shown in messages: the path, or "<built-in>".
    pub origin: String,
    /// Folder that relative paths in the scene start from.
    pub base_dir: PathBuf,
}

impl SceneFile {
    /// The built-in default scene.
    pub fn built_in() -> Self {
        let scene = Scene::parse(DEFAULT_SCENE, "<built-in>").expect("the built-in scene is valid");
        SceneFile { scene, origin: "<built-in>".into(), base_dir: PathBuf::from(".") }
    }

    /// The standard benchmark scene.
    pub fn bench() -> Self {
        let scene = Scene::parse(BENCH_SCENE, "<bench-hang>").expect("the benchmark scene is valid");
        SceneFile { scene, origin: "<bench-hang>".into(), base_dir: PathBuf::from(".") }
    }

    /// Reads and validates the scene at `path` (refusing files over [`limits::SCENE_BYTES`]).
    pub fn load(path: &Path) -> Result<Self, SceneErrors> {
        let origin = path.display().to_string();
        let size = std::fs::metadata(path).map_err(|e| SceneError::file(&origin, format!("cannot read scene file: {e}")))?.len();
        if size > limits::SCENE_BYTES {
            return Err(
                SceneError::file(&origin, format!("scene file is {size} bytes, over the limit of {} bytes", limits::SCENE_BYTES)).into()
            );
        }
        let source = std::fs::read_to_string(path).map_err(|e| SceneError::file(&origin, format!("cannot read scene file: {e}")))?;
        let scene = Scene::parse(&source, &origin)?;
        let base_dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        Ok(SceneFile { scene, origin, base_dir })
    }

    /// Builds the simulation (loading the mesh file for mesh cloths).
    pub fn simulation(&self) -> Result<Simulation, SceneErrors> {
        self.scene.simulation(&self.base_dir, &self.origin)
    }
}

impl Scene {
    /// Parses and validates TOML `source`; `origin` names it in messages.
    pub fn parse(source: &str, origin: &str) -> Result<Scene, SceneErrors> {
        let locator = Locator::new(source);
        let scene: Scene = toml::from_str(source).map_err(|e| syntax_error(&e, &locator, origin))?;
        let mut checker = Checker::new(origin, &locator);
        validate::validate(&scene, &mut checker);
        if checker.errors.is_empty() { Ok(scene) } else { Err(SceneErrors(checker.errors)) }
    }

    /// Serialises the scene back to TOML: every key that applies to the cloth's shape.
    pub fn to_toml(&self) -> String {
        let mut table = toml::Table::try_from(self).expect("scenes always serialise");
        if let Some(toml::Value::Table(cloth)) = table.get_mut("cloth") {
            cloth.retain(|key, _| validate::applies_to(self.cloth.shape, key));
        }
        toml::to_string_pretty(&table).expect("scenes always serialise")
    }

    /// Replaces a grid's resolution by `n × n` (other shapes are unchanged).
    pub fn set_resolution(&mut self, n: u64) {
        if self.cloth.shape == Shape::Grid {
            self.cloth.resolution = [n, n];
        }
    }

    /// Which particles `cloth.pin` fixes.
    pub fn pin_spec(&self) -> drape_sim::PinSpec {
        validate::pin_spec(&self.cloth.pin)
    }

    /// The cloth's fabric, if it names a built-in one.
    pub fn fabric(&self) -> Option<Fabric> {
        self.cloth.fabric.as_deref().and_then(Fabric::named)
    }

    /// The cloth's mass for an area of `area` m²: `cloth.mass`, else the fabric's areal
    /// density times the area, else 0.2 kg.
    pub fn mass(&self, area: f32) -> f32 {
        self.cloth.mass.or_else(|| self.fabric().map(|f| f.density * area)).unwrap_or(DEFAULT_MASS)
    }

    /// The materials of `model`: every `[springs.*]` key given, the rest from the fabric at
    /// the model's spacing, else the built-in defaults.
    pub fn materials(&self, model: &drape_sim::Model) -> Materials {
        self.springs.over(&self.fallback_materials(model))
    }

    /// What a `[springs.*]` key left out means for `model`.
    fn fallback_materials(&self, model: &drape_sim::Model) -> Materials {
        match self.fabric() {
            Some(fabric) => fabric.materials(cell_spacing(model), self.gravity.length()),
            None => Materials::default(),
        }
    }

    /// Builds the simulation; relative mesh paths start at `base_dir`.
    pub fn simulation(&self, base_dir: &Path, origin: &str) -> Result<Simulation, SceneErrors> {
        let locator = Locator::new("");
        let fail = |key: &str, message: String| SceneErrors(vec![at_key(origin, &locator, key, message)]);
        let c = &self.cloth;
        let mut blueprint = match c.shape {
            Shape::Grid => GridSpec {
                size: c.size,
                columns: c.resolution[0] as usize,
                rows: c.resolution[1] as usize,
                mass: self.mass(c.size.x * c.size.y),
                center: c.center,
                plane: c.plane,
            }
            .build()
            .map_err(|e| fail("cloth", e.to_string()))?,
            Shape::Rope => RopeSpec { start: c.start, end: c.end, segments: c.segments as usize, length: c.length, mass: self.mass(0.0) }
                .build()
                .map_err(|e| fail("cloth", e.to_string()))?,
            Shape::Mesh => {
                let relative = c.path.as_deref().unwrap_or_default();
                let mut mesh = mesh_file::load_obj(&base_dir.join(relative)).map_err(|e| fail("cloth.path", e))?;
                place_mesh(&mut mesh.positions, c.scale, c.center);
                mesh.mass = self.mass(mesh_area(&mesh.positions, &mesh.triangles));
                mesh.build().map_err(|e| fail("cloth.path", e.to_string()))?
            }
        };
        if c.fold_on_ground {
            fold_on_ground(&mut blueprint.positions, drape_sim::Ground::level(self.ground.height, self.collision.thickness));
        }
        let pins = self.pin_spec();
        let mut sim =
            Simulation::new(blueprint, &pins, c.velocity, self.solver.integrator).map_err(|e| fail("cloth.pin", e.to_string()))?;
        self.apply_settings(&mut sim);
        let centre = drape_sim::diagnostics::center_of_mass(&sim.model, &sim.state.positions);
        let mut colliders = Vec::with_capacity(self.colliders.len());
        for (i, keys) in self.colliders.iter().enumerate() {
            let mut collider = colliders::build(keys, base_dir).map_err(|e| fail(&format!("collider[{i}].path"), e))?;
            if let drape_sim::ColliderShape::Mesh(mesh) = &mut collider.shape {
                mesh.orient_towards(centre);
            }
            colliders.push(collider);
        }
        sim.model.environment.colliders = colliders;
        Ok(sim)
    }

    /// Copies materials, environment, wind and solver settings onto a running simulation
    /// (everything that does not need a rebuild).
    pub fn apply_settings(&self, sim: &mut Simulation) {
        sim.model.materials = self.materials(&sim.model);
        let env = &mut sim.model.environment;
        env.gravity = self.gravity;
        env.air = self.air;
        env.ground.enabled = self.ground.enabled;
        env.ground.height = self.ground.height;
        env.ground.contact = ContactMaterial { friction: self.ground.friction, restitution: self.ground.restitution };
        env.sphere.enabled = self.sphere.enabled;
        env.sphere.center = self.sphere.center;
        env.sphere.radius = self.sphere.radius;
        env.sphere.contact = ContactMaterial { friction: self.sphere.friction, restitution: self.sphere.restitution };
        env.collision = drape_sim::Collision {
            thickness: self.collision.thickness,
            self_collision: self.collision.self_collision,
            self_friction: self.collision.friction,
        };
        sim.control.wind = self.wind;
        sim.control.turn_rate = self.cloth.pin_turn_rate.to_radians();
        let v = &self.solver;
        sim.params = IntegrationParameters {
            substeps: v.substeps.count() as u32,
            // A scene's count is the least: the explicit methods take more where their
            // stability bound asks for them (a preset's substeps chosen for XPBD would make
            // them blow up), BDF2 where its tolerance does.
            auto_substeps: true,
            // "auto": XPBD chooses its own to meet the tolerance; a count is taken exactly.
            adapt_substeps: matches!(v.substeps, schema::Substeps::Auto),
            iterations: v.iterations as u32,
            cg_tolerance: v.cg_tolerance,
            cg_max_iterations: v.cg_max_iterations as u32,
            tethers: v.tethers,
            tolerance: v.tolerance,
            max_iterations: v.max_iterations as u32,
            ..IntegrationParameters::default()
        };
        sim.limits = SafetyLimits { max_speed: v.max_speed, max_stretch: v.max_stretch, ..SafetyLimits::default() };
        sim.set_integrator(v.integrator);
    }
}

impl Scene {
    /// Copies the live settings of `sim` back into the scene (the inverse of
    /// [`Scene::apply_settings`]), e.g. before saving what the user has tuned.
    pub fn capture_settings(&mut self, sim: &Simulation) {
        self.springs = Springs::differing(&sim.model.materials, &self.fallback_materials(&sim.model));
        let env = &sim.model.environment;
        self.gravity = env.gravity;
        self.air = env.air;
        self.ground = schema::Ground {
            enabled: env.ground.enabled,
            height: env.ground.height,
            friction: env.ground.contact.friction,
            restitution: env.ground.contact.restitution,
        };
        self.sphere = schema::Sphere {
            enabled: env.sphere.enabled,
            center: env.sphere.center,
            radius: env.sphere.radius,
            friction: env.sphere.contact.friction,
            restitution: env.sphere.contact.restitution,
        };
        let c = env.collision;
        self.collision = schema::Collision { thickness: c.thickness, self_collision: c.self_collision, friction: c.self_friction };
        colliders::capture(&mut self.colliders, &env.colliders);
        self.wind = sim.control.wind;
        self.cloth.pin_turn_rate = sim.control.turn_rate.to_degrees();
        let p = sim.params;
        self.solver.integrator = sim.integrator();
        self.solver.substeps =
            if p.adapt_substeps && p.substeps == 1 { schema::Substeps::Auto } else { schema::Substeps::Count(p.substeps as u64) };
        self.solver.iterations = p.iterations as u64;
        self.solver.cg_tolerance = p.cg_tolerance;
        self.solver.cg_max_iterations = p.cg_max_iterations as u64;
        self.solver.tethers = p.tethers;
        self.solver.tolerance = p.tolerance;
        self.solver.max_iterations = p.max_iterations as u64;
        self.solver.max_speed = sim.limits.max_speed;
        self.solver.max_stretch = sim.limits.max_stretch;
    }
}

/// `cloth.mass` when neither it nor a fabric is given, kg.
pub const DEFAULT_MASS: f32 = 0.2;

/// The spacing of a model's cells, m: a grid's columns and rows, else the mean structural
/// spring rest length both ways.
pub fn cell_spacing(model: &drape_sim::Model) -> glam::Vec2 {
    if let drape_sim::Topology::Grid { columns, rows } = model.topology
        && columns > 1
        && rows > 1
    {
        return glam::Vec2::new(model.rest[0].distance(model.rest[1]), model.rest[0].distance(model.rest[columns]));
    }
    let structural: Vec<f32> = model.springs.iter().filter(|s| s.kind == drape_sim::SpringKind::Structural).map(|s| s.rest).collect();
    glam::Vec2::splat(structural.iter().sum::<f32>() / structural.len().max(1) as f32)
}

/// Total area of a triangle mesh, m².
fn mesh_area(positions: &[glam::Vec3], triangles: &[[u32; 3]]) -> f32 {
    triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| positions.get(i as usize).copied().unwrap_or_default());
            0.5 * (b - a).cross(c - a).length()
        })
        .sum()
}

/// Folds the part of a vertical cloth below height `level` onto the plane y = `level`,
/// towards +z: a point `d` below the line goes `d` along +z from it, so distances along a column
/// on either side of the line are kept (a spring crossing it cuts the corner).
fn fold_on_ground(positions: &mut [glam::Vec3], level: f32) {
    for p in positions.iter_mut().filter(|p| p.y < level) {
        (p.z, p.y) = (p.z + (level - p.y), level);
    }
}

/// Scales positions and moves their bounding-box centre to `center`.
fn place_mesh(positions: &mut [glam::Vec3], scale: f32, center: glam::Vec3) {
    let (lo, hi) = positions.iter().fold((glam::Vec3::splat(f32::MAX), glam::Vec3::splat(f32::MIN)), |(lo, hi), &p| (lo.min(p), hi.max(p)));
    let mid = 0.5 * (lo + hi);
    for p in positions {
        *p = center + (*p - mid) * scale;
    }
}

/// A TOML syntax or type error, pointed at its line and key.
fn syntax_error(error: &toml::de::Error, locator: &Locator, origin: &str) -> SceneErrors {
    let (line, column, key) = match error.span() {
        Some(span) => {
            let (l, c) = locator.line_column(span.start);
            (Some(l), Some(c), locator.key_at(span.start))
        }
        None => (None, None, None),
    };
    SceneError { file: origin.to_string(), line, column, key, message: error.message().trim().to_string() }.into()
}
