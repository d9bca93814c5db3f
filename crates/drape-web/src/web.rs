//! The entry point the page's script calls once the module is loaded.

use drape_app::DrapeApp;
use drape_app::session::Session;
use drape_render::gpu::DeviceWatch;
use drape_scene::SceneFile;
use wasm_bindgen::JsCast;
use wasm_bindgen::prelude::*;

/// Starts Drape on the canvas `#drape`; failures are written into `#status`.
#[wasm_bindgen(start)]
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
    let session = Session::new(SceneFile::built_in())?;
    let runner = eframe::WebRunner::new();
    let started = runner
        .start(canvas, eframe::WebOptions::default(), Box::new(move |cc| Ok(Box::new(DrapeApp::new(cc, session, DeviceWatch::default())?))))
        .await;
    if let Err(e) = started {
        return Err(format!(
            "Drape could not start: {}. It needs WebGPU or WebGL2; this browser offers neither (or they are turned off).",
            e.as_string().unwrap_or_else(|| format!("{e:?}"))
        ));
    }
    hide_loading();
    watch_panics(runner);
    Ok(())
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
            show_status(&format!("Drape stopped with an error: {}", summary.message()));
        }
    });
    if let Some(window) = web_sys::window() {
        let _ = window.set_interval_with_callback_and_timeout_and_arguments_0(tick.as_ref().unchecked_ref(), 500);
    }
    tick.forget();
}
