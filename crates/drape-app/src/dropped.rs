//! Files dropped on the window (desktop) or on the page, or picked with the page's file
//! chooser (browser): a scene file opens, a PNG or JPEG becomes the cloth's texture. The
//! desktop opens the file by its path (so a scene's mesh paths resolve next to it); the
//! browser reads its bytes, which it can only do asynchronously, so they arrive a frame or
//! two later.

use crate::session::Session;

/// What kind of file a name is.
enum Kind {
    Scene,
    Image,
    Other,
}

fn kind(name: &str) -> Kind {
    let lower = name.to_ascii_lowercase();
    if lower.ends_with(".toml") {
        Kind::Scene
    } else if [".png", ".jpg", ".jpeg"].iter().any(|e| lower.ends_with(e)) {
        Kind::Image
    } else {
        Kind::Other
    }
}

fn unsupported(session: &mut Session, name: &str) {
    session.messages.error(format!("{name}: Drape opens scene files (.toml) and PNG or JPEG textures"));
}

/// A file read in the browser: its name and contents, or why it could not be read.
#[cfg(target_arch = "wasm32")]
type Read = (String, Result<Vec<u8>, String>);

#[cfg(target_arch = "wasm32")]
thread_local! {
    /// Files read in the browser (dropped or picked), waiting for the next frame. The page
    /// has one thread.
    static ARRIVED: std::cell::RefCell<Vec<Read>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// Opens what was dropped this frame (desktop), or what has been read since the last frame
/// (browser).
pub fn handle(ctx: &egui::Context, session: &mut Session) {
    for file in ctx.input(|i| i.raw.dropped_files.clone()) {
        take(file, session);
    }
    #[cfg(target_arch = "wasm32")]
    for (name, bytes) in ARRIVED.with_borrow_mut(std::mem::take) {
        match bytes {
            Ok(bytes) => open_bytes(session, &name, &bytes),
            Err(e) => session.messages.error(format!("{name}: {e}")),
        }
    }
}

#[cfg(not(target_arch = "wasm32"))]
fn take(file: egui::DroppedFileHandle, session: &mut Session) {
    open_path(session, file.path());
}

#[cfg(target_arch = "wasm32")]
fn take(file: egui::DroppedFileHandle, _session: &mut Session) {
    wasm_bindgen_futures::spawn_local(async move {
        let bytes = file.bytes_async().await;
        ARRIVED.with_borrow_mut(|a| a.push((file.path().display().to_string(), bytes)));
    });
}

/// The id of the page's hidden file input ([`pick`]).
#[cfg(target_arch = "wasm32")]
const CHOOSER_ID: &str = "drape-file-chooser";

/// Opens the page's file chooser for files of `accept` (an `<input type="file">` filter such
/// as `.toml`); the chosen file is read and opened like a dropped one. Must be called from a
/// click (browsers open choosers only on a user's gesture).
#[cfg(target_arch = "wasm32")]
pub fn pick(accept: &str) {
    use wasm_bindgen::JsCast;
    use wasm_bindgen::closure::Closure;
    let Some(document) = web_sys::window().and_then(|w| w.document()) else { return };
    // One hidden input in the page, made on first use: some browsers (and Playwright's file
    // chooser) open choosers only for inputs that are in the document.
    let input = match document.get_element_by_id(CHOOSER_ID) {
        Some(existing) => existing.unchecked_into::<web_sys::HtmlInputElement>(),
        None => {
            let Ok(input) = document.create_element("input").map(|e| e.unchecked_into::<web_sys::HtmlInputElement>()) else { return };
            input.set_id(CHOOSER_ID);
            input.set_type("file");
            let _ = input.set_attribute("style", "display: none");
            if let Some(body) = document.body() {
                let _ = body.append_child(&input);
            }
            input
        }
    };
    input.set_accept(accept);
    // The same file chosen twice still fires `change`.
    input.set_value("");
    let chooser = input.clone();
    let on_change = Closure::once_into_js(move || {
        let Some(file) = chooser.files().and_then(|list| list.get(0)) else { return };
        wasm_bindgen_futures::spawn_local(async move {
            let read = wasm_bindgen_futures::JsFuture::from(file.array_buffer()).await;
            let bytes =
                read.map(|buffer| js_sys::Uint8Array::new(&buffer).to_vec()).map_err(|_| "the browser could not read the file".to_string());
            ARRIVED.with_borrow_mut(|a| a.push((file.name(), bytes)));
        });
    });
    input.set_onchange(Some(on_change.unchecked_ref()));
    input.click();
}

/// Opens the file at `path` by what its name says it is.
#[cfg(not(target_arch = "wasm32"))]
fn open_path(session: &mut Session, path: &std::path::Path) {
    match kind(&path.to_string_lossy()) {
        Kind::Scene => session.open_scene(Some(path)),
        Kind::Image => session.set_texture(crate::session::TextureChoice::File(path.to_path_buf())),
        Kind::Other => unsupported(session, &path.display().to_string()),
    }
}

/// Opens a file named `name` with contents `bytes` by what its name says it is (the browser's
/// way; the desktop opens by path, and its tests call this).
#[cfg_attr(not(target_arch = "wasm32"), allow(dead_code))]
pub fn open_bytes(session: &mut Session, name: &str, bytes: &[u8]) {
    match kind(name) {
        Kind::Scene => match std::str::from_utf8(bytes) {
            Ok(text) => session.open_scene_text(text, name),
            Err(_) => session.messages.error(format!("{name}: a scene file is TOML text, and this is not text")),
        },
        Kind::Image => session.set_texture_bytes(bytes, name),
        Kind::Other => unsupported(session, name),
    }
}

#[cfg(test)]
mod tests {
    use drape_scene::SceneFile;

    use super::open_bytes;
    use crate::session::{Session, TextureChoice};

    #[test]
    fn a_dropped_scene_opens_and_a_bad_one_reports_the_files_line_and_key() {
        let mut session = Session::new(SceneFile::built_in()).unwrap();
        open_bytes(&mut session, "flag.toml", include_bytes!("../../../scenes/flag.toml"));
        assert_eq!(session.file.origin, "flag.toml");
        let name = session.file.scene.name.clone();
        open_bytes(&mut session, "bad.toml", b"[cloth]\nmass = -1.0\n");
        assert_eq!(session.file.scene.name, name, "a bad scene changes nothing");
        let last = session.messages.list.last().unwrap();
        assert_eq!(last.text, "bad.toml:2:1: `cloth.mass`: must be greater than 0 and at most 10000, got -1");
    }

    #[test]
    fn a_dropped_image_becomes_the_texture_and_other_files_are_refused() {
        let mut session = Session::new(SceneFile::built_in()).unwrap();
        let mut png = Vec::new();
        image::RgbaImage::from_pixel(4, 4, image::Rgba([10, 200, 30, 255]))
            .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
            .unwrap();
        open_bytes(&mut session, "green.png", &png);
        assert_eq!(session.texture, TextureChoice::File("green.png".into()));
        assert!(session.pending_texture.is_some());
        open_bytes(&mut session, "notes.txt", b"hello");
        assert!(session.messages.list.last().unwrap().text.contains("scene files (.toml) and PNG or JPEG"));
        open_bytes(&mut session, "broken.png", b"not a png");
        assert!(session.messages.list.last().unwrap().text.contains("broken.png"));
    }
}
