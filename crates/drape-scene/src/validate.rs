//! Range and consistency checks on a parsed scene, each naming its key.

use glam::Vec3;

use crate::error::SceneError;
use crate::locate::Locator;
use crate::schema::{ColliderKeys, Pin, Scene, Shape};
use drape_sim::PinSpec;
use drape_sim::build::MAX_PARTICLES;

/// Collects errors, pointing each at its key's line.
pub(crate) struct Checker<'a> {
    file: &'a str,
    locator: &'a Locator<'a>,
    pub(crate) errors: Vec<SceneError>,
}

impl<'a> Checker<'a> {
    pub(crate) fn new(file: &'a str, locator: &'a Locator<'a>) -> Self {
        Checker { file, locator, errors: Vec::new() }
    }

    /// Records an error at `key`.
    pub(crate) fn fail(&mut self, key: &str, message: impl Into<String>) {
        self.errors.push(at_key(self.file, self.locator, key, message));
    }

    fn number(&mut self, key: &str, value: f32, min: f32, max: f32) {
        if !value.is_finite() {
            self.fail(key, format!("must be a finite number between {min} and {max}, got {value}"));
        } else if !(min..=max).contains(&value) {
            self.fail(key, format!("must be between {min} and {max}, got {value}"));
        }
    }

    fn positive(&mut self, key: &str, value: f32, max: f32) {
        if !value.is_finite() || value <= 0.0 || value > max {
            self.fail(key, format!("must be greater than 0 and at most {max}, got {value}"));
        }
    }

    fn count(&mut self, key: &str, value: u64, min: u64, max: u64) {
        if !(min..=max).contains(&value) {
            self.fail(key, format!("must be between {min} and {max}, got {value}"));
        }
    }

    fn point(&mut self, key: &str, value: Vec3, max: f32) {
        if !value.is_finite() || value.abs().max_element() > max {
            self.fail(key, format!("must have finite coordinates within ±{max}, got {value}"));
        }
    }

    /// Keys that only mean something for some shapes.
    fn only_for(&mut self, shape: Shape, key: &str, shapes: &[Shape]) {
        if !shapes.contains(&shape) && self.locator.has(key) {
            let names: Vec<&str> = shapes.iter().map(|s| s.name()).collect();
            self.fail(key, format!("applies only to shape = {:?}, but this cloth is shape = {:?}", names.join(" | "), shape.name()));
        }
    }
}

/// An error at `key`, with the key's line and column when it is written in the file.
pub(crate) fn at_key(file: &str, locator: &Locator, key: &str, message: impl Into<String>) -> SceneError {
    let (line, column) = match locator.key_span(key) {
        Some(span) => {
            let (l, c) = locator.line_column(span.start);
            (Some(l), Some(c))
        }
        None => (None, None),
    };
    SceneError { file: file.to_string(), line, column, key: Some(key.to_string()), message: message.into() }
}

/// Largest accepted mass (kg), length (m), stiffness (N/m) and so on — see the README.
pub mod limits {
    /// Particles in one cloth.
    pub const PARTICLES: u64 = drape_sim::build::MAX_PARTICLES as u64;
    /// Grid particles per side.
    pub const GRID_SIDE: u64 = 2048;
    /// Rope segments.
    pub const ROPE_SEGMENTS: u64 = 1_000_000;
    /// Any length or coordinate, m.
    pub const LENGTH: f32 = 1.0e4;
    /// Total mass, kg.
    pub const MASS: f32 = 1.0e4;
    /// Spring stiffness, N/m.
    pub const STIFFNESS: f32 = 1.0e9;
    /// Spring damping, N s/m.
    pub const DAMPING: f32 = 1.0e6;
    /// Largest step, s.
    pub const DT: f32 = 1.0;
    /// Substeps per step.
    pub const SUBSTEPS: u64 = 100_000;
    /// Scene file size, bytes.
    pub const SCENE_BYTES: u64 = 16 << 20;
    /// Mesh file size, bytes.
    pub const MESH_BYTES: u64 = 256 << 20;
}

/// `[cloth]` keys that apply to some shapes only; the others apply to all.
const SHAPE_KEYS: [(&str, &[Shape]); 12] = [
    ("fabric", &[Shape::Grid, Shape::Mesh]),
    ("size", &[Shape::Grid]),
    ("resolution", &[Shape::Grid]),
    ("plane", &[Shape::Grid]),
    ("fold_on_ground", &[Shape::Grid]),
    ("center", &[Shape::Grid, Shape::Mesh]),
    ("start", &[Shape::Rope]),
    ("end", &[Shape::Rope]),
    ("segments", &[Shape::Rope]),
    ("length", &[Shape::Rope]),
    ("path", &[Shape::Mesh]),
    ("scale", &[Shape::Mesh]),
];

/// Whether `[cloth]` key `key` means something for `shape`.
pub(crate) fn applies_to(shape: Shape, key: &str) -> bool {
    SHAPE_KEYS.iter().find(|(k, _)| *k == key).is_none_or(|(_, shapes)| shapes.contains(&shape))
}

/// Checks every range and combination; returns all errors found.
pub(crate) fn validate(scene: &Scene, checker: &mut Checker) {
    let c = &scene.cloth;
    if let Some(mass) = c.mass {
        checker.positive("cloth.mass", mass, limits::MASS);
    }
    if let Some(name) = &c.fabric
        && drape_sim::Fabric::named(name).is_none()
    {
        checker.fail("cloth.fabric", format!("unknown fabric `{name}`; expected one of {}", drape_sim::Fabric::names().join(", ")));
    }
    checker.point("cloth.velocity", c.velocity, limits::LENGTH);
    checker.number("cloth.pin_turn_rate", c.pin_turn_rate, -3600.0, 3600.0);
    checker.point("gravity", scene.gravity, 1.0e3);
    for (key, shapes) in SHAPE_KEYS {
        checker.only_for(c.shape, &format!("cloth.{key}"), shapes);
    }
    match c.shape {
        Shape::Grid => {
            checker.positive("cloth.size", c.size.x.min(c.size.y), limits::LENGTH);
            let [columns, rows] = c.resolution;
            checker.count("cloth.resolution", columns, 2, limits::GRID_SIDE);
            if rows != columns {
                checker.count("cloth.resolution", rows, 2, limits::GRID_SIDE);
            }
            checker.point("cloth.center", c.center, limits::LENGTH);
            if c.fold_on_ground && c.plane != drape_sim::Plane::Xy {
                checker.fail("cloth.fold_on_ground", "applies only to a vertical grid (cloth.plane = \"xy\")");
            } else if c.fold_on_ground && !scene.ground.enabled {
                checker.fail("cloth.fold_on_ground", "needs the ground ([ground] enabled = true)");
            }
        }
        Shape::Rope => {
            checker.point("cloth.start", c.start, limits::LENGTH);
            checker.point("cloth.end", c.end, limits::LENGTH);
            checker.count("cloth.segments", c.segments, 1, limits::ROPE_SEGMENTS);
            if let Some(length) = c.length {
                let span = c.start.distance(c.end);
                if !length.is_finite() || length <= 0.0 || length > limits::LENGTH {
                    checker.fail("cloth.length", format!("must be greater than 0 and at most {}, got {length}", limits::LENGTH));
                } else if length < span * (1.0 - 1e-6) {
                    checker.fail("cloth.length", format!("must be at least the distance between start and end ({span}), got {length}"));
                }
            } else if c.start.distance(c.end) == 0.0 {
                checker.fail("cloth.end", "must differ from cloth.start (or give cloth.length)");
            }
        }
        Shape::Mesh => {
            if c.path.is_none() {
                checker.fail("cloth.path", "is required for shape = \"mesh\" (an OBJ file relative to the scene file)");
            }
            checker.positive("cloth.scale", c.scale, 1.0e4);
            checker.point("cloth.center", c.center, limits::LENGTH);
        }
    }
    validate_pin(scene, checker);
    for (kind, m) in [("structural", scene.springs.structural), ("shear", scene.springs.shear), ("bending", scene.springs.bending)] {
        if let Some(stiffness) = m.stiffness {
            checker.number(&format!("springs.{kind}.stiffness"), stiffness, 0.0, limits::STIFFNESS);
        }
        if let Some(damping) = m.damping {
            checker.number(&format!("springs.{kind}.damping"), damping, 0.0, limits::DAMPING);
        }
    }
    let s = &scene.solver;
    checker.positive("solver.dt", s.dt, limits::DT);
    if let crate::schema::Substeps::Count(n) = s.substeps {
        checker.count("solver.substeps", n, 1, limits::SUBSTEPS);
    }
    checker.count("solver.iterations", s.iterations, 1, 1000);
    checker.positive("solver.cg_tolerance", s.cg_tolerance, 1.0);
    checker.count("solver.cg_max_iterations", s.cg_max_iterations, 1, 100_000);
    checker.positive("solver.tolerance", s.tolerance, 1.0);
    checker.count("solver.max_iterations", s.max_iterations, 1, 1000);
    checker.positive("solver.max_speed", s.max_speed, 1.0e6);
    checker.number("solver.max_stretch", s.max_stretch, 0.01, 100.0);
    checker.number("air.density", scene.air.density, 0.0, 1.0e3);
    checker.number("air.drag", scene.air.drag, 0.0, 100.0);
    checker.number("air.damping", scene.air.damping, 0.0, 1.0e3);
    checker.number("wind.speed", scene.wind.speed, 0.0, 1.0e3);
    checker.number("wind.gusts", scene.wind.gusts, 0.0, 1.0);
    checker.point("wind.source", scene.wind.source, limits::LENGTH);
    checker.number("ground.height", scene.ground.height, -limits::LENGTH, limits::LENGTH);
    checker.number("ground.friction", scene.ground.friction, 0.0, 10.0);
    checker.number("ground.restitution", scene.ground.restitution, 0.0, 1.0);
    checker.point("sphere.center", scene.sphere.center, limits::LENGTH);
    checker.positive("sphere.radius", scene.sphere.radius, limits::LENGTH);
    checker.number("sphere.friction", scene.sphere.friction, 0.0, 10.0);
    checker.number("sphere.restitution", scene.sphere.restitution, 0.0, 1.0);
    validate_contact(scene, checker);
    let v = &scene.view;
    if v.texture.trim().is_empty() {
        checker.fail("view.texture", "must name a built-in texture or an image file");
    }
    checker.point("view.camera_target", v.camera_target, limits::LENGTH);
    checker.number("view.camera_distance", v.camera_distance, 0.2, 60.0);
    checker.number("view.camera_yaw", v.camera_yaw, -360.0, 360.0);
    checker.number("view.camera_pitch", v.camera_pitch, -89.0, 89.0);
    checker.point("view.light_position", v.light_position, limits::LENGTH);
    for (i, c) in v.light_color.to_array().into_iter().enumerate() {
        if !(0.0..=1.0).contains(&c) {
            checker.fail("view.light_color", format!("components must be between 0 and 1, got {c} at position {i}"));
        }
    }
    checker.number("view.light_intensity", v.light_intensity, 0.0, 10.0);
}

/// Particle count implied by the scene, where it is known without loading a mesh.
pub(crate) fn particle_count(scene: &Scene) -> Option<u64> {
    let c = &scene.cloth;
    match c.shape {
        Shape::Grid => Some(c.resolution[0].saturating_mul(c.resolution[1])),
        Shape::Rope => Some(c.segments.saturating_add(1)),
        Shape::Mesh => None,
    }
}

/// Largest accepted thickness, m.
pub const MAX_THICKNESS: f32 = 0.1;

/// `[collision]` and every `[[collider]]`: ranges, and keys that belong to the shape.
fn validate_contact(scene: &Scene, checker: &mut Checker) {
    checker.number("collision.thickness", scene.collision.thickness, 0.0, MAX_THICKNESS);
    checker.number("collision.friction", scene.collision.friction, 0.0, 10.0);
    for (i, c) in scene.colliders.iter().enumerate() {
        let key = |name: &str| format!("collider[{i}].{name}");
        let keys = ColliderKeys::keys_of(c.shape);
        let given = c.given();
        for &given in &given {
            if !keys.iter().any(|(k, _)| *k == given) {
                let takes: Vec<&str> = keys.iter().map(|(k, _)| *k).collect();
                checker.fail(&key(given), format!("does not apply to shape = {:?}, which takes {}", c.shape.name(), takes.join(", ")));
            }
        }
        for (name, required) in keys {
            if *required && !given.contains(name) {
                checker.fail(&format!("collider[{i}]"), format!("shape = {:?} needs `{name}`", c.shape.name()));
            }
        }
        for (name, point) in [("center", c.center), ("start", c.start), ("end", c.end), ("position", c.position)] {
            if let Some(point) = point {
                checker.point(&key(name), point, limits::LENGTH);
            }
        }
        if let Some(radius) = c.radius {
            checker.positive(&key("radius"), radius, limits::LENGTH);
        }
        if let Some(half) = c.half_extents {
            checker.positive(&key("half_extents"), half.min_element(), limits::LENGTH);
        }
        if let Some(scale) = c.scale {
            checker.positive(&key("scale"), scale, 1.0e4);
        }
        if let Some(rotation) = c.rotation {
            checker.number(&key("rotation"), rotation, -360.0, 360.0);
        }
        if let Some(path) = &c.path
            && path.trim().is_empty()
        {
            checker.fail(&key("path"), "must name an OBJ file relative to the scene file");
        }
        checker.number(&key("friction"), c.friction, 0.0, 10.0);
        checker.number(&key("restitution"), c.restitution, 0.0, 1.0);
    }
}

fn validate_pin(scene: &Scene, checker: &mut Checker) {
    match &scene.cloth.pin {
        Pin::Named(name) => {
            if PinSpec::from_name(name).is_none() {
                checker.fail(
                    "cloth.pin",
                    format!("unknown pin choice {name:?}; expected one of {} or a list of particle indices", PinSpec::NAMED.join(", ")),
                );
            }
        }
        Pin::Indices(list) => {
            if let Some(n) = particle_count(scene)
                && let Some(bad) = list.iter().find(|&&i| i >= n)
            {
                checker.fail("cloth.pin", format!("particle index {bad} is out of range: this cloth has {n} particles (0..={})", n - 1));
            }
        }
    }
    if let Some(n) = particle_count(scene)
        && n > MAX_PARTICLES as u64
    {
        checker.fail(
            if scene.cloth.shape == Shape::Rope { "cloth.segments" } else { "cloth.resolution" },
            format!("{n} particles is more than the limit of {MAX_PARTICLES}"),
        );
    }
}

/// The pin choice as the library's type (after validation).
pub(crate) fn pin_spec(pin: &Pin) -> PinSpec {
    match pin {
        Pin::Named(name) => PinSpec::from_name(name).unwrap_or(PinSpec::None),
        Pin::Indices(list) => PinSpec::Indices(list.iter().map(|&i| i as u32).collect()),
    }
}
