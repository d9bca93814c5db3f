//! `drape.Simulation`: a running cloth, stepped with the GIL released, its state as NumPy arrays.

use std::path::PathBuf;
use std::sync::Mutex;

use drape_run::{Timeline, Verbosity};
use drape_scene::{Scene, SceneFile};
use drape_sim::glam::Vec3;
use drape_sim::{Grab, Ray, Simulation};
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::errors::{bad_argument, positive, scene_error, sim_error};
use crate::recording::Recording;
use crate::scene::PyScene;
use crate::{arrays, convert};

/// A running simulation of a scene.
///
/// State arrays (``positions``, ``velocities``, ``normals`` ...) are copies taken when read:
/// they do not change as the simulation steps on, and writing to them changes nothing.
/// ``step`` and ``run`` release the GIL: other Python threads run meanwhile (a second thread
/// touching the *same* simulation during a step gets a ``RuntimeError``: it is borrowed).
#[pyclass(name = "Simulation", module = "drape")]
pub struct PySimulation {
    sim: Simulation,
    scene: Scene,
    origin: String,
    base_dir: PathBuf,
}

impl PySimulation {
    /// A new simulation of `file`.
    pub fn build(py: Python<'_>, file: &SceneFile) -> PyResult<Self> {
        let sim = py.detach(|| file.simulation()).map_err(|e| scene_error(py, &e))?;
        Ok(PySimulation { sim, scene: file.scene.clone(), origin: file.origin.clone(), base_dir: file.base_dir.clone() })
    }

    /// Steps `seconds` at `fps` frames per second from the current state (frame 0), keeping
    /// every frame in a recording; the GIL is released while stepping and Python signals
    /// (Ctrl-C) are checked between frames.
    fn record(&mut self, py: Python<'_>, seconds: f64, fps: f64, with_diagnostics: bool) -> PyResult<Recording> {
        positive("seconds", seconds, 1e6)?;
        positive("fps", fps, 1e4)?;
        let timeline = Timeline::new(seconds, fps, self.scene.solver.dt as f64);
        let mut recording = Recording::new(self.sim.model.particle_count(), with_diagnostics);
        let signal = Mutex::new(None);
        let sim = &mut self.sim;
        let outcome = py.detach(|| {
            drape_run::frames::drive(sim, &timeline, Verbosity::Quiet, &|| python_signal(&signal), |sim, _| {
                recording.frame(sim);
                Ok(())
            })
        });
        let outcome = outcome.map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(format!("{e:#}")))?;
        if let Some(err) = signal.into_inner().unwrap_or_else(|p| p.into_inner()) {
            return Err(err);
        }
        if let Some(failure) = &outcome.failure {
            let err = sim_error(py, failure);
            err.value(py).setattr("frames", recording.positions(py)?)?;
            return Err(err);
        }
        Ok(recording)
    }
}

/// Runs Python's signal handlers from a thread without the GIL; keeps the first error
/// (KeyboardInterrupt) and says to stop.
pub fn python_signal(slot: &Mutex<Option<PyErr>>) -> bool {
    Python::attach(|py| match py.check_signals() {
        Ok(()) => false,
        Err(e) => {
            slot.lock().unwrap_or_else(|p| p.into_inner()).get_or_insert(e);
            true
        }
    })
}

fn vec3(name: &str, v: [f32; 3]) -> PyResult<Vec3> {
    let v = Vec3::from_array(v);
    if v.is_finite() { Ok(v) } else { Err(bad_argument(name, format!("must be finite, got {v}"))) }
}

#[pymethods]
impl PySimulation {
    /// Advances by ``dt`` seconds (default: the scene's ``solver.dt``) with the GIL released.
    /// Returns the step's statistics (substeps, iterations, residual, measured,
    /// linear_iterations, raised, retaken): ``residual`` is BDF2's estimated error, backward
    /// Euler's CG residual or XPBD's measured strain error (measured twice a second of
    /// simulated time, ``measured`` says whether this step did; ``raised``, that XPBD left to
    /// choose its substeps took more to meet the tolerance; the README's "XPBD's accuracy
    /// check"); ``retaken``, the pieces of the step taken again in halves because
    /// self-collision left contacts passed through (the README's "Contact").
    /// Raises :class:`drape.UnstableError` when the step fails; the state before it is kept.
    #[pyo3(signature = (dt = None))]
    fn step<'py>(&mut self, py: Python<'py>, dt: Option<f32>) -> PyResult<Bound<'py, PyDict>> {
        let dt = dt.unwrap_or(self.scene.solver.dt);
        let sim = &mut self.sim;
        let stats = py.detach(|| sim.step(dt)).map_err(|e| sim_error(py, &e))?;
        let d = PyDict::new(py);
        d.set_item("substeps", stats.substeps)?;
        d.set_item("iterations", stats.iterations)?;
        d.set_item("residual", stats.residual)?;
        d.set_item("measured", stats.measured)?;
        d.set_item("linear_iterations", stats.linear_iterations)?;
        d.set_item("raised", stats.raised)?;
        d.set_item("retaken", stats.retaken)?;
        Ok(d)
    }

    /// Runs ``seconds`` more at ``fps`` and returns the frames, a (frames + 1, n, 3) float32
    /// array whose frame 0 is the state before the call (what ``drape run`` exports). Steps
    /// are the scene's ``solver.dt`` adjusted so that every frame falls on one. Raises
    /// :class:`drape.UnstableError` (with the frames so far as ``e.frames``) on a failure.
    #[pyo3(signature = (seconds, fps = 60.0))]
    fn run<'py>(&mut self, py: Python<'py>, seconds: f64, fps: f64) -> PyResult<Bound<'py, PyAny>> {
        self.record(py, seconds, fps, false)?.positions(py)
    }

    /// Like :meth:`run`, returning a dict of arrays: ``world_pos`` (frames + 1, n, 3), ``time``
    /// and per-frame diagnostics (``kinetic_energy``, ``gravitational_energy``,
    /// ``elastic_energy``, ``total_energy``, ``max_stretch``, ``min_height``: (frames + 1,);
    /// ``center_of_mass``: (frames + 1, 3)).
    #[pyo3(signature = (seconds, fps = 60.0))]
    fn record_frames<'py>(&mut self, py: Python<'py>, seconds: f64, fps: f64) -> PyResult<Bound<'py, PyDict>> {
        self.record(py, seconds, fps, true)?.into_dict(py)
    }

    /// Changes a scene key on the running simulation: materials, solver, air, wind, ground,
    /// sphere, collision, ``cloth.pin`` and ``cloth.pin_turn_rate`` take effect at the next
    /// step. Keys that change the cloth itself (its shape, size, resolution, mesh) or the
    /// ``[[collider]]`` list need a new simulation: set them on a :class:`Scene` instead.
    fn set(&mut self, py: Python<'_>, key: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
        let value = convert::to_toml(key, value)?;
        let next = self.scene.with_key(key, value, &self.origin).map_err(|e| scene_error(py, &e))?;
        let mut same_cloth = next.cloth.clone();
        same_cloth.pin = self.scene.cloth.pin.clone();
        same_cloth.pin_turn_rate = self.scene.cloth.pin_turn_rate;
        if same_cloth != self.scene.cloth || next.colliders != self.scene.colliders {
            return Err(bad_argument(
                key,
                "changes the cloth or the colliders themselves, which a running simulation cannot: set it on the Scene and call scene.simulation()",
            ));
        }
        if next.cloth.pin != self.scene.cloth.pin {
            self.sim.set_pins(&next.pin_spec()).map_err(|e| bad_argument(key, e))?;
        }
        next.apply_settings(&mut self.sim);
        self.scene = next;
        Ok(())
    }

    /// The value of a scene key as the simulation has it now.
    fn get<'py>(&self, py: Python<'py>, key: &str) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.current_scene().get(key).map(|v| convert::to_python(py, &v)).transpose()
    }

    /// The scene with the simulation's live settings (moved colliders included), e.g. to save.
    #[getter]
    fn scene(&self) -> PyScene {
        PyScene { file: SceneFile { scene: self.current_scene(), origin: self.origin.clone(), base_dir: self.base_dir.clone() } }
    }

    /// Back to the initial state and pins; clears a failure and the grab.
    fn reset(&mut self) {
        self.sim.reset();
    }

    /// Particle positions, m: (n, 3) float32, a copy.
    #[getter]
    fn positions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        arrays::vec3s(py, &self.sim.state.positions)
    }

    /// Particle velocities, m/s: (n, 3) float32, a copy.
    #[getter]
    fn velocities<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        arrays::vec3s(py, &self.sim.state.velocities)
    }

    /// Smooth unit vertex normals: (n, 3) float32, a copy.
    #[getter]
    fn normals<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        arrays::vec3s(py, &self.sim.state.normals)
    }

    /// Rest positions (the cloth as built), m: (n, 3) float32.
    #[getter]
    fn rest_positions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        arrays::vec3s(py, &self.sim.model.rest)
    }

    /// Texture coordinates: (n, 2) float32.
    #[getter]
    fn uv<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        arrays::vec2s(py, &self.sim.model.uv)
    }

    /// Triangles as particle indices: (m, 3) uint32 (counter-clockwise seen from the normal).
    #[getter]
    fn triangles<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<u32>>> {
        arrays::rows(py, &self.sim.model.triangles)
    }

    /// Springs as particle index pairs: (k, 2) uint32.
    #[getter]
    fn springs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<u32>>> {
        let pairs: Vec<[u32; 2]> = self.sim.model.springs.iter().map(|s| [s.a, s.b]).collect();
        arrays::rows(py, &pairs)
    }

    /// Each spring's kind: (k,) uint8, 0 structural, 1 shear, 2 bending.
    #[getter]
    fn spring_kinds<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u8>> {
        let kinds: Vec<u8> = self.sim.model.springs.iter().map(|s| s.kind as u8).collect();
        PyArray1::from_vec(py, kinds)
    }

    /// Each spring's rest length, m: (k,) float32.
    #[getter]
    fn spring_rest_lengths<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f32>> {
        let rest: Vec<f32> = self.sim.model.springs.iter().map(|s| s.rest).collect();
        PyArray1::from_vec(py, rest)
    }

    /// Particle masses, kg: (n,) float32.
    #[getter]
    fn masses<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f32>> {
        PyArray1::from_slice(py, &self.sim.model.mass)
    }

    /// Whether each particle is pinned: (n,) bool.
    #[getter]
    fn pinned<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<bool>> {
        PyArray1::from_slice(py, &self.sim.model.fixed)
    }

    /// The pinned particles' indices: (p,) uint32, in the order of ``pin_targets``.
    #[getter]
    fn pin_indices<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u32>> {
        let indices: Vec<u32> = self.sim.control.pins.iter().map(|p| p.particle).collect();
        PyArray1::from_vec(py, indices)
    }

    /// Where each pinned particle is held, m: (p, 3) float32. Assign a (p, 3) array to move
    /// them; the pins reach their new targets over the next step.
    #[getter]
    fn pin_targets<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let targets: Vec<Vec3> = self.sim.control.pins.iter().map(|p| p.target).collect();
        arrays::vec3s(py, &targets)
    }

    #[setter]
    fn set_pin_targets(&mut self, targets: Vec<[f32; 3]>) -> PyResult<()> {
        let count = self.sim.control.pins.len();
        if targets.len() != count {
            return Err(bad_argument("pin_targets", format!("expected {count} rows (one per pinned particle), got {}", targets.len())));
        }
        let targets: Vec<Vec3> = targets.into_iter().map(|t| vec3("pin_targets", t)).collect::<PyResult<_>>()?;
        for (pin, target) in self.sim.control.pins.iter_mut().zip(targets) {
            pin.target = target;
        }
        Ok(())
    }

    /// Moves every pin target by ``delta`` (m).
    fn translate_pins(&mut self, delta: [f32; 3]) -> PyResult<()> {
        self.sim.translate_pins(vec3("delta", delta)?);
        Ok(())
    }

    /// Turns the pin targets by ``angle`` radians about the vertical through their centre
    /// (counter-clockwise seen from above).
    fn rotate_pins(&mut self, angle: f32) -> PyResult<()> {
        if !angle.is_finite() {
            return Err(bad_argument("angle", format!("must be finite, got {angle}")));
        }
        self.sim.rotate_pins(angle);
        Ok(())
    }

    /// Unpins everything: the cloth drops.
    fn drop_cloth(&mut self) {
        self.sim.drop_cloth();
    }

    /// Grabs the free particle nearest the ray from ``origin`` along ``direction`` (what a
    /// mouse drag does). Returns its index, or ``None`` on a miss or a pinned particle.
    fn grab(&mut self, origin: [f32; 3], direction: [f32; 3]) -> PyResult<Option<u32>> {
        let direction = vec3("direction", direction)?;
        if direction.length_squared() == 0.0 {
            return Err(bad_argument("direction", "must not be zero"));
        }
        let ray = Ray { origin: vec3("origin", origin)?, direction: direction.normalize() };
        Ok(self.sim.grab(ray).map(|p| p.particle))
    }

    /// Grabs particle ``index`` directly; it is pulled towards :meth:`move_grab`'s target by
    /// the grab spring.
    fn grab_particle(&mut self, index: usize) -> PyResult<()> {
        let n = self.sim.model.particle_count();
        if index >= n {
            return Err(bad_argument("index", format!("must be below the particle count {n}, got {index}")));
        }
        if self.sim.model.fixed[index] {
            return Err(bad_argument("index", format!("particle {index} is pinned; pinned particles follow pin_targets")));
        }
        let s = self.sim.grab_settings;
        let target = self.sim.state.positions[index];
        self.sim.control.grab = Some(Grab { particle: index as u32, target, stiffness: s.stiffness, damping: s.damping });
        Ok(())
    }

    /// Moves the grab target (m); no effect without a grab.
    fn move_grab(&mut self, target: [f32; 3]) -> PyResult<()> {
        self.sim.move_grab(vec3("target", target)?);
        Ok(())
    }

    /// Lets go of the grabbed particle.
    fn release(&mut self) {
        self.sim.release();
    }

    /// The grabbed particle, or ``None``.
    #[getter]
    fn grabbed(&self) -> Option<u32> {
        self.sim.control.grab.map(|g| g.particle)
    }

    /// Moves ``[[collider]]`` number ``index`` by ``delta`` (m) over the next step.
    fn move_collider(&mut self, index: usize, delta: [f32; 3]) -> PyResult<()> {
        let count = self.sim.model.environment.colliders.len();
        if index >= count {
            return Err(bad_argument("index", format!("the scene has {count} colliders, got index {index}")));
        }
        self.sim.move_collider(index, vec3("delta", delta)?);
        Ok(())
    }

    /// Energies (J), stretch, centre of mass (m), lowest point (m) and momentum of the
    /// current state, and the simulation's time, steps and self-contacts.
    fn diagnostics<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = self.sim.diagnostics();
        let out = PyDict::new(py);
        out.set_item("time", self.sim.time())?;
        out.set_item("steps", self.sim.steps())?;
        out.set_item("kinetic_energy", d.kinetic_energy)?;
        out.set_item("gravitational_energy", d.gravitational_energy)?;
        out.set_item("elastic_energy", d.elastic_energy)?;
        out.set_item("total_energy", d.total_energy())?;
        out.set_item("max_stretch", d.max_stretch)?;
        out.set_item("center_of_mass", d.center_of_mass.to_array())?;
        out.set_item("min_height", d.min_height)?;
        out.set_item("momentum", d.momentum.to_array())?;
        out.set_item("self_contacts", self.sim.self_contacts())?;
        out.set_item("sharp_contacts", self.sim.sharp_contacts())?;
        Ok(out)
    }

    /// Simulated time, s.
    #[getter]
    fn time(&self) -> f64 {
        self.sim.time()
    }

    /// Steps taken since the start or the last reset.
    #[getter]
    fn steps(&self) -> u64 {
        self.sim.steps()
    }

    /// The scene's time step ``solver.dt``, s (``step()``'s default).
    #[getter]
    fn dt(&self) -> f32 {
        self.scene.solver.dt
    }

    /// The integrator's scene-file name; assign one to switch (as ``set("solver.integrator", name)``).
    #[getter]
    fn integrator(&self) -> &'static str {
        self.sim.integrator().name()
    }

    #[setter]
    fn set_integrator(&mut self, py: Python<'_>, name: &str) -> PyResult<()> {
        let value = pyo3::types::PyString::new(py, name);
        self.set(py, "solver.integrator", value.as_any())
    }

    /// Number of particles.
    #[getter]
    fn particle_count(&self) -> usize {
        self.sim.model.particle_count()
    }

    /// The failure that stopped the simulation (its message), or ``None``.
    #[getter]
    fn failure(&self) -> Option<String> {
        self.sim.failure().map(|e| e.to_string())
    }

    fn __len__(&self) -> usize {
        self.sim.model.particle_count()
    }

    fn __repr__(&self) -> String {
        format!(
            "Simulation(scene={:?}, particles={}, integrator={:?}, time={:.4})",
            self.scene.name,
            self.sim.model.particle_count(),
            self.sim.integrator().name(),
            self.sim.time()
        )
    }
}

impl PySimulation {
    fn current_scene(&self) -> Scene {
        let mut scene = self.scene.clone();
        scene.capture_settings(&self.sim);
        scene
    }
}
