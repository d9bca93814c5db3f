//! The desktop window: eframe's native runner, with a lost GPU device reported as an error.

use std::sync::{Arc, Mutex};

use drape_render::gpu::DeviceWatch;
use drape_scene::SceneFile;

use crate::DrapeApp;
use crate::session::Session;

/// Opens the window on `file` and runs until it is closed.
pub fn run_native(file: SceneFile) -> anyhow::Result<()> {
    let session = Session::new(file).map_err(anyhow::Error::msg)?;
    let watch = DeviceWatch::default();
    let app_watch = watch.clone();
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default().with_title("Drape").with_inner_size([1280.0, 800.0]).with_min_inner_size([640.0, 420.0]),
        renderer: eframe::Renderer::Wgpu,
        ..Default::default()
    };
    // On a lost device egui's own renderer may panic while painting the last frame. Panics
    // during the run are therefore held (message, place, backtrace) until it is clear
    // whether the device was lost: then the loss is reported as an error; otherwise the
    // panic is printed as usual and goes on.
    let held: Arc<Mutex<Option<String>>> = Arc::default();
    let hook_held = held.clone();
    std::panic::set_hook(Box::new(move |info| {
        let text = format!("{info}\n{}", std::backtrace::Backtrace::capture());
        if let Ok(mut slot) = hook_held.lock() {
            slot.get_or_insert(text);
        }
    }));
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        eframe::run_native("Drape", options, Box::new(move |cc| Ok(Box::new(DrapeApp::new(cc, session, app_watch)?))))
    }));
    let _ = std::panic::take_hook(); // back to the default hook
    match (result, watch.check()) {
        (_, Some(reason)) => {
            Err(anyhow::anyhow!("the GPU device was lost ({reason}); Drape closed its window (nothing was saved or changed on disk)"))
        }
        (Ok(run), None) => run.map_err(|e| anyhow::anyhow!("cannot open the window: {e}")),
        (Err(panic), None) => {
            if let Some(text) = held.lock().ok().and_then(|slot| slot.clone()) {
                eprintln!("{text}");
            }
            std::panic::resume_unwind(panic)
        }
    }
}
