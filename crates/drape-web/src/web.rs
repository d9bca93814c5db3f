//! The entry point the page's script calls once the module is loaded.

use drape_app::DrapeApp;
use drape_app::session::Session;
use drape_render::gpu::DeviceWatch;
use drape_scene::SceneFile;
use wasm_bindgen::JsCast;
use wasm_bindgen::prelude::*;

// The threaded build's pool: the page awaits `initThreadPool(n)` (wasm-bindgen-rayon's export,
// linked in by this `use`) before `start`, so that rayon's global pool is n Web Workers sharing
// the module's memory (the page's own thread only hands them work and waits, spinning, as a
// browser's main thread may not block).
#[cfg(feature = "threads")]
use wasm_bindgen_rayon as _;

/// Starts Drape on the canvas `#drape`; failures are written into `#status`. The page calls
/// it once the module is loaded (and, in the threaded build, its pool started).
#[wasm_bindgen]
pub fn start() {
    wasm_bindgen_futures::spawn_local(async {
        if let Err(message) = run().await {
            show_status(&message);
        }
    });
}

async fn run() -> Result<(), String> {
    let document = web_sys::window().and_then(|w| w.document()).ok_or("no document")?;
    let canvas = document
        .get_element_by_id("drape")
        .ok_or("the page has no <canvas id=\"drape\">")?
        .dyn_into::<web_sys::HtmlCanvasElement>()
        .map_err(|_| "#drape is not a canvas")?;
    let mut session = Session::new(SceneFile::built_in())?;
    if let Some(name) = preset_asked(&document) {
        session.open_built_in(&name);
    }
    let runner = eframe::WebRunner::new();
    let started = runner
        .start(canvas, eframe::WebOptions::default(), Box::new(move |cc| Ok(Box::new(DrapeApp::new(cc, session, DeviceWatch::default())?))))
        .await;
    if let Err(e) = started {
        return Err(format!(
            "Drape needs WebGPU or WebGL2 to draw the cloth, and this browser offers neither (or they are turned off). \
             Try a current Firefox, Chrome, Edge or Safari. (Details: {})",
            e.as_string().unwrap_or_else(|| format!("{e:?}"))
        ));
    }
    hide_loading();
    watch_panics(runner);
    Ok(())
}

/// The preset the page's address asks for with `?scene=NAME`, if any.
fn preset_asked(document: &web_sys::Document) -> Option<String> {
    let search = document.location()?.search().ok()?;
    let query = search.strip_prefix('?')?;
    query.split('&').find_map(|pair| pair.strip_prefix("scene=")).map(|name| name.to_string())
}

/// Steps the benchmark cloth (`scenes/bench-hang.toml`) at `n` × `n` with the fast method
/// (XPBD) for `seconds` at 60 frames per second and returns the physics milliseconds per
/// frame: the browser test's speed figure, to compare with `drape run` natively on one thread.
#[wasm_bindgen]
pub fn bench_fast_ms_per_frame(n: u32, seconds: f64) -> Result<f64, JsValue> {
    let mut sim = bench_fast(n)?;
    let frames = (seconds * 60.0).round().max(1.0) as u32;
    let started = web_time::Instant::now();
    step_frames(&mut sim, frames)?;
    Ok(started.elapsed().as_secs_f64() * 1e3 / frames as f64)
}

/// The positions (x, y, z per particle, flattened) of the benchmark cloth at `n` × `n` with
/// the fast method (XPBD) after `frames` steps of 1/60 s: the browser test compares them bit for
/// bit with `drape run`'s on one thread natively.
#[wasm_bindgen]
pub fn bench_fast_positions(n: u32, frames: u32) -> Result<Vec<f32>, JsValue> {
    let mut sim = bench_fast(n)?;
    step_frames(&mut sim, frames)?;
    Ok(sim.state.positions.iter().flat_map(|p| p.to_array()).collect())
}

/// The benchmark cloth at `n` × `n` with the fast method (XPBD) at one substep per step, as
/// `drape run scenes/bench-hang.toml --integrator xpbd --substeps 1 --resolution N` builds it.
fn bench_fast(n: u32) -> Result<drape_sim::Simulation, JsValue> {
    let mut file = SceneFile::bench();
    file.scene.set_resolution(n as u64);
    file.scene.solver.integrator = drape_sim::IntegratorKind::Xpbd;
    file.scene.solver.substeps = drape_scene::Substeps::Count(1);
    file.simulation().map_err(|e| JsValue::from_str(&e.to_string()))
}

/// `frames` steps of 1/60 s (the benchmark's one step per frame at 60 fps).
fn step_frames(sim: &mut drape_sim::Simulation, frames: u32) -> Result<(), JsValue> {
    for _ in 0..frames {
        sim.step(1.0 / 60.0).map_err(|e| JsValue::from_str(&e.to_string()))?;
    }
    Ok(())
}

/// How many threads the physics runs on: rayon's pool, one thread in the build without
/// threads (and in the threaded one before `initThreadPool`).
#[wasm_bindgen]
pub fn physics_threads() -> usize {
    rayon::current_num_threads()
}

/// Panics, as a bug in Drape would: the browser test calls it to check that the page then
/// says that Drape stopped, and why.
#[wasm_bindgen]
pub fn raise_test_panic() {
    panic!("a panic raised on purpose by the browser test");
}

/// Writes `message` into the page's `#status` and shows it.
fn show_status(message: &str) {
    let Some(document) = web_sys::window().and_then(|w| w.document()) else { return };
    if let Some(status) = document.get_element_by_id("status") {
        status.set_text_content(Some(message));
        let _ = status.set_attribute("class", "error");
    }
}

fn hide_loading() {
    if let Some(status) = web_sys::window().and_then(|w| w.document()).and_then(|d| d.get_element_by_id("status")) {
        status.set_text_content(None);
        let _ = status.set_attribute("class", "hidden");
    }
}

/// Polls the runner for a panic and shows it on the page (the canvas stops drawing).
fn watch_panics(runner: eframe::WebRunner) {
    let tick = Closure::<dyn FnMut()>::new(move || {
        if let Some(summary) = runner.panic_summary() {
            show_status(&format!("Drape stopped with an error (reload the page to start again): {}", summary.message()));
        }
    });
    if let Some(window) = web_sys::window() {
        let _ = window.set_interval_with_callback_and_timeout_and_arguments_0(tick.as_ref().unchecked_ref(), 500);
    }
    tick.forget();
}
