//! Everything the app knows apart from the GPU: the scene, the running simulation, the view,
//! and what the user is doing. Panels and input edit a `Session`; tests drive it directly.

use std::path::{Path, PathBuf};
use web_time::Instant;

use drape_render::{BuiltinTexture, ViewSettings};
use drape_scene::{Scene, SceneFile};
use drape_sim::glam::Vec3;
use drape_sim::{PinSpec, Simulation};
use image::RgbaImage;

use crate::look::{scene_view, texture_choice, view_settings};

use super::history::History;
use super::messages::Messages;

/// What the movement keys move.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ControlTarget {
    /// The fixed particles (W/S/A/D/Q/E move, Z/C rotate).
    Cloth,
    /// The wind source.
    Wind,
    /// The point light.
    Light,
    /// The camera.
    Camera,
    /// The collider chosen in the Colliders section (the sphere, or one of the list).
    Collider,
}

impl ControlTarget {
    /// All targets in menu order.
    pub const ALL: [ControlTarget; 5] =
        [ControlTarget::Cloth, ControlTarget::Wind, ControlTarget::Light, ControlTarget::Camera, ControlTarget::Collider];

    /// Menu label.
    pub fn label(self) -> &'static str {
        match self {
            ControlTarget::Cloth => "Cloth (pins)",
            ControlTarget::Wind => "Wind source",
            ControlTarget::Light => "Light",
            ControlTarget::Camera => "Camera",
            ControlTarget::Collider => "Collider",
        }
    }
}

pub use crate::look::TextureChoice;

/// Cloth edits that need a rebuild, applied by [`Session::rebuild`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClothEdit {
    /// Grid particles per row and rows.
    pub resolution: [u64; 2],
    /// Grid width and height, m.
    pub size: [f32; 2],
}

/// Speeds of keyboard motion, per second of real time.
pub const MOVE_SPEED: f32 = 0.6;
/// Degrees per second for Z/C.
pub const TURN_SPEED: f32 = 60.0;
/// Longest physics time per frame before the simulation runs slower than real time, s.
const PHYSICS_BUDGET: f64 = 0.025;

/// The app's state.
pub struct Session {
    /// The scene as loaded (settings edited live are written back on save).
    pub file: SceneFile,
    /// The running simulation.
    pub sim: Simulation,
    /// Camera, light, draw mode.
    pub view: ViewSettings,
    /// The cloth's texture.
    pub texture: TextureChoice,
    /// A texture decoded and waiting for the renderer to upload it.
    pub pending_texture: Option<RgbaImage>,
    /// Step length, s.
    pub dt: f32,
    /// Physics paused.
    pub paused: bool,
    /// What the movement keys move.
    pub target: ControlTarget,
    /// The collider the Collider target moves: one of the list, or the sphere (`None`).
    pub collider: Option<usize>,
    /// Left mouse drags the cloth instead of orbiting.
    pub grab_mode: bool,
    /// Pending grid edits.
    pub cloth_edit: ClothEdit,
    /// Energy over the last seconds.
    pub history: History,
    /// Notices for the user.
    pub messages: Messages,
    /// Path typed into the texture field.
    pub texture_path: String,
    /// Path typed into the scene field.
    pub scene_path: String,
    /// Physics milliseconds spent in the last frame.
    pub physics_ms: f32,
    /// Simulated seconds per real second over the last frame (1 = real time).
    pub speed: f32,
    accumulator: f64,
    /// Each pin's share of its move for each step of the frame (kept to avoid allocation).
    pin_moves: Vec<Vec3>,
}

impl Session {
    /// A session on `file`.
    pub fn new(file: SceneFile) -> Result<Session, String> {
        let sim = file.simulation().map_err(|e| e.to_string())?;
        let scene = &file.scene;
        let texture = texture_choice(&scene.view.texture, &file.base_dir);
        let mut session = Session {
            view: view_settings(&scene.view),
            dt: scene.solver.dt,
            cloth_edit: ClothEdit { resolution: scene.cloth.resolution, size: scene.cloth.size.to_array() },
            scene_path: if file.origin.starts_with('<') { "scene.toml".into() } else { file.origin.clone() },
            texture_path: String::new(),
            sim,
            file,
            texture: TextureChoice::Builtin(BuiltinTexture::Gingham),
            pending_texture: None,
            paused: false,
            target: ControlTarget::Cloth,
            collider: None,
            grab_mode: false,
            history: History::new(600),
            messages: Messages::default(),
            physics_ms: 0.0,
            speed: 1.0,
            accumulator: 0.0,
            pin_moves: Vec::new(),
        };
        session.set_texture(texture);
        Ok(session)
    }

    /// Advances the physics by `real_dt` seconds of wall time (unless paused), in steps of
    /// `dt`, spending at most 25 ms; beyond that the simulation runs slower than real time.
    pub fn advance(&mut self, real_dt: f64) {
        self.physics_ms = 0.0;
        if self.paused || self.sim.failure().is_some() {
            self.accumulator = 0.0;
            return;
        }
        self.accumulator = (self.accumulator + real_dt.min(0.1)).min(0.25);
        let started = Instant::now();
        let mut simulated = 0.0;
        let steps = (self.accumulator / self.dt as f64).floor() as usize;
        self.spread_pin_moves(steps);
        let mut taken = 0;
        while self.accumulator >= self.dt as f64 {
            self.advance_pins(1);
            taken += 1;
            if !self.step_physics() {
                break;
            }
            self.accumulator -= self.dt as f64;
            simulated += self.dt as f64;
            if started.elapsed().as_secs_f64() > PHYSICS_BUDGET {
                self.accumulator = 0.0;
                break;
            }
        }
        // Steps the frame did not take (out of time, or unstable) leave their moves to the next.
        self.advance_pins(steps.saturating_sub(taken));
        self.physics_ms = started.elapsed().as_secs_f32() * 1000.0;
        if real_dt > 0.0 {
            self.speed = (simulated / real_dt.min(0.1)) as f32;
        }
    }

    /// Takes back the pins' moves since the last frame (the keys move their targets by speed ×
    /// frame time) and keeps each pin's share for each of the frame's `steps` steps, so that
    /// the pins move at the keys' speed through the frame. (A target is
    /// reached at the end of the next step: moved all at once, the pins jumped in the frame's
    /// first step, at 60 fps a pulse of four times the speed every fourth step of 1/240 s,
    /// and stood still in the others.) Without a step this frame, the moves wait for the next.
    fn spread_pin_moves(&mut self, steps: usize) {
        self.pin_moves.clear();
        if steps == 0 {
            return;
        }
        let positions = &self.sim.state.positions;
        for pin in &mut self.sim.control.pins {
            let at = positions.get(pin.particle as usize).copied().unwrap_or(pin.target);
            self.pin_moves.push((pin.target - at) / steps as f32);
            pin.target = at;
        }
    }

    /// Moves each pin's target by `steps` of its shares ([`Self::spread_pin_moves`]).
    fn advance_pins(&mut self, steps: usize) {
        for (pin, share) in self.sim.control.pins.iter_mut().zip(&self.pin_moves) {
            pin.target += *share * steps as f32;
        }
    }

    /// One step; reports instability as a message. Returns whether it succeeded.
    fn step_physics(&mut self) -> bool {
        match self.sim.step(self.dt) {
            Ok(_) => {
                self.history.record(&self.sim);
                true
            }
            Err(e) => {
                self.messages.error(format!("{e}. Reset (R) to continue."));
                false
            }
        }
    }

    /// A single step while paused (the Step button).
    pub fn step_once(&mut self) {
        let started = Instant::now();
        self.step_physics();
        self.physics_ms = started.elapsed().as_secs_f32() * 1000.0;
    }

    /// Back to the initial state.
    pub fn reset(&mut self) {
        self.sim.reset();
        self.history.clear();
        self.accumulator = 0.0;
    }

    /// Changes the pins while running.
    pub fn set_pins(&mut self, pins: PinSpec) {
        if let Err(e) = self.sim.set_pins(&pins) {
            self.messages.error(e.to_string());
        }
    }

    /// Moves the current control target by `delta` (m, world axes; the camera moves in its
    /// own frame) and, for the cloth, turns it by `turn` radians about the vertical.
    pub fn move_target(&mut self, delta: Vec3, turn: f32) {
        match self.target {
            ControlTarget::Cloth => {
                self.sim.translate_pins(delta);
                if turn != 0.0 {
                    self.sim.rotate_pins(turn);
                }
            }
            ControlTarget::Wind => self.sim.control.wind.source += delta,
            ControlTarget::Light => self.view.light.position += delta,
            ControlTarget::Camera => self.view.camera.translate(delta),
            ControlTarget::Collider => self.move_collider(self.collider, delta),
        }
    }

    /// Moves collider `which` (one of the list, or the sphere: `None`) by `delta`.
    pub fn move_collider(&mut self, which: Option<usize>, delta: Vec3) {
        match which {
            // Moved over the next step, so that the cloth feels the collider's velocity.
            Some(i) => self.sim.move_collider(i, delta),
            None => self.sim.model.environment.sphere.center += delta,
        }
    }

    /// The collider `ray` meets first, if any, and the ray parameter there: one of the list
    /// (`Some(i)`), or the sphere (`None`) when it is on.
    pub fn collider_under(&self, ray: drape_sim::Ray) -> Option<(Option<usize>, f32)> {
        const FAR: f32 = 1e4;
        let env = &self.sim.model.environment;
        let sphere = env.sphere.enabled.then(|| drape_sim::pick::ray_ball(ray, env.sphere.center, env.sphere.radius)).flatten();
        let listed = env.colliders.iter().enumerate().filter_map(|(i, c)| c.ray_hit(ray, FAR).map(|t| (Some(i), t)));
        sphere.map(|t| (None, t)).into_iter().chain(listed).min_by(|a, b| a.1.total_cmp(&b.1))
    }

    /// Makes the cloth of `fabric` (or custom springs with `None`) and rebuilds it: the
    /// fabric's springs and density replace the current springs and mass.
    pub fn set_fabric(&mut self, fabric: Option<String>) {
        let mut scene = self.current_scene();
        if fabric.is_some() {
            scene.springs = drape_scene::Springs::default();
            scene.cloth.mass = None;
        } else {
            scene.springs = drape_scene::Springs::all(&self.sim.model.materials);
            scene.cloth.mass = Some(self.sim.model.total_mass());
        }
        scene.cloth.fabric = fabric;
        self.rebuild_from(scene);
    }

    /// Rebuilds the cloth with the pending edits (resolution, size), keeping every setting.
    pub fn rebuild(&mut self) {
        let scene = self.current_scene();
        self.rebuild_from(scene);
    }

    fn rebuild_from(&mut self, mut scene: Scene) {
        scene.cloth.resolution = self.cloth_edit.resolution;
        scene.cloth.size = self.cloth_edit.size.into();
        match Scene::parse(&scene.to_toml(), "rebuild")
            .and_then(|s| s.simulation(&self.file.base_dir, &self.file.origin).map(|sim| (s, sim)))
        {
            Ok((scene, sim)) => {
                let integrator = self.sim.integrator();
                self.sim = sim;
                self.sim.set_integrator(integrator);
                self.file.scene = scene;
                self.history.clear();
                self.messages.info(format!(
                    "Rebuilt: {} particles, {} springs",
                    self.sim.model.particle_count(),
                    self.sim.model.springs.len()
                ));
            }
            Err(e) => self.messages.error(e.to_string()),
        }
    }

    /// The scene as it stands now: the loaded cloth with every live setting and the view.
    pub fn current_scene(&self) -> Scene {
        let mut scene = self.file.scene.clone();
        scene.capture_settings(&self.sim);
        scene.solver.dt = self.dt;
        scene.view = scene_view(&self.view, &self.texture, &scene.view.texture);
        scene
    }

    /// Saves the current scene as TOML at `path` (written whole or not at all; in the
    /// browser, downloaded under the path's file name).
    pub fn save_scene(&mut self, path: &Path) {
        let text = format!("# Saved by Drape\n{}", self.current_scene().to_toml());
        match crate::platform::save_text(path, &text) {
            Ok(done) => self.messages.info(done),
            Err(e) => self.messages.error(e),
        }
    }

    /// Opens the scene at `path`, or the built-in one for `None`; on failure nothing changes.
    pub fn open_scene(&mut self, path: Option<&Path>) {
        let file = match path {
            Some(p) => SceneFile::load(p).map_err(|e| e.to_string()),
            None => Ok(SceneFile::built_in()),
        };
        self.replace_with(file);
    }

    /// Opens a scene given as TOML text (a file dropped on the browser page, a built-in
    /// preset); `origin` names it in messages, exactly as a file of that name would be
    /// reported. Mesh paths in it resolve against the working folder.
    pub fn open_scene_text(&mut self, text: &str, origin: &str) {
        let file = Scene::parse(text, origin)
            .map(|scene| SceneFile { scene, origin: origin.to_string(), base_dir: PathBuf::from(".") })
            .map_err(|e| e.to_string());
        self.replace_with(file);
    }

    /// Opens the built-in preset `name` ([`drape_scene::built_in`]), or says which there are.
    pub fn open_built_in(&mut self, name: &str) {
        match drape_scene::built_in::scene(name) {
            Some(file) => self.replace_with(file.map_err(|e| e.to_string())),
            None => {
                let names: Vec<&str> = drape_scene::built_in::SCENES.iter().map(|(n, _)| *n).collect();
                self.messages.error(format!("no preset scene {name:?}; there are: {}", names.join(", ")));
            }
        }
    }

    /// Switches to a session on `file`, keeping the messages and grab mode; on an error,
    /// nothing changes but the message.
    fn replace_with(&mut self, file: Result<SceneFile, String>) {
        match file.and_then(Session::new) {
            Ok(mut fresh) => {
                fresh.messages = std::mem::take(&mut self.messages);
                fresh.messages.info(format!("Opened \"{}\"", fresh.file.scene.name));
                fresh.grab_mode = self.grab_mode;
                *self = fresh;
            }
            Err(e) => self.messages.error(e),
        }
    }

    /// Uses the PNG or JPEG `bytes` (a file named `name` dropped or picked) as the texture;
    /// an unreadable image leaves the current texture and says why.
    pub fn set_texture_bytes(&mut self, bytes: &[u8], name: &str) {
        match drape_render::texture::decode_texture(bytes, name) {
            Ok(image) => {
                self.pending_texture = Some(image);
                self.texture = TextureChoice::File(PathBuf::from(name));
                self.messages.info(format!("Texture {name}"));
            }
            Err(e) => self.messages.error(e.to_string()),
        }
    }

    /// Switches texture; a file that cannot be read leaves the current texture and says why.
    pub fn set_texture(&mut self, choice: TextureChoice) {
        match choice.image().map_err(|e| e.to_string()) {
            Ok(image) => {
                self.pending_texture = Some(image);
                self.texture = choice;
            }
            Err(e) => self.messages.error(e),
        }
    }
}
