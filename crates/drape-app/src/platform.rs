//! What the desktop and the browser do differently: where a saved file goes.

use std::path::Path;

/// Whether the app can read and write files by path (the desktop); the page gets files
/// dropped on it and saves by download.
pub const HAS_FILES: bool = !cfg!(target_arch = "wasm32");

/// Writes `text` to `path` whole or not at all; says what was done.
#[cfg(not(target_arch = "wasm32"))]
pub fn save_text(path: &Path, text: &str) -> Result<String, String> {
    drape_run::export::atomic::write(path, |w| w.write_all(text.as_bytes())).map_err(|e| format!("{e:#}"))?;
    Ok(format!("Saved {}", path.display()))
}

/// Offers `text` as a download named after `path`'s file name (the page cannot write files).
#[cfg(target_arch = "wasm32")]
pub fn save_text(path: &Path, text: &str) -> Result<String, String> {
    use wasm_bindgen::JsCast;
    let name = path.file_name().map_or_else(|| "scene.toml".to_string(), |n| n.to_string_lossy().into_owned());
    let fail = |what: &str| format!("cannot download {name}: {what}");
    let parts = js_sys::Array::of1(&wasm_bindgen::JsValue::from_str(text));
    let options = web_sys::BlobPropertyBag::new();
    options.set_type("application/toml");
    let blob = web_sys::Blob::new_with_str_sequence_and_options(&parts, &options).map_err(|_| fail("no Blob"))?;
    let url = web_sys::Url::create_object_url_with_blob(&blob).map_err(|_| fail("no object URL"))?;
    let document = web_sys::window().and_then(|w| w.document()).ok_or_else(|| fail("no document"))?;
    let anchor: web_sys::HtmlAnchorElement =
        document.create_element("a").map_err(|_| fail("no link"))?.dyn_into().map_err(|_| fail("no link"))?;
    anchor.set_href(&url);
    anchor.set_download(&name);
    anchor.click();
    let _ = web_sys::Url::revoke_object_url(&url);
    Ok(format!("Downloaded {name}"))
}

/// Mirrors the notices on the screen into the page's `#messages` element (read by screen
/// readers, as a live region, and by the browser test); the desktop shows them only on the
/// canvas.
#[cfg(target_arch = "wasm32")]
pub fn mirror_notices(texts: &[String]) {
    if let Some(element) = web_sys::window().and_then(|w| w.document()).and_then(|d| d.get_element_by_id("messages")) {
        element.set_text_content(Some(&texts.join("\n")));
    }
}

/// The desktop has no page to mirror notices into.
#[cfg(not(target_arch = "wasm32"))]
pub fn mirror_notices(_texts: &[String]) {}

/// Notes on the page (`<html data-first-frame="MS">`, milliseconds since the page started
/// loading) when the first frame was presented: the browser test's start-up figure.
#[cfg(target_arch = "wasm32")]
pub fn note_first_frame() {
    let Some(window) = web_sys::window() else { return };
    let (Some(performance), Some(root)) = (window.performance(), window.document().and_then(|d| d.document_element())) else { return };
    let _ = root.set_attribute("data-first-frame", &format!("{:.0}", performance.now()));
}

/// The desktop has no page to note it on.
#[cfg(not(target_arch = "wasm32"))]
pub fn note_first_frame() {}
