//! # drape-web: Drape in the browser
//!
//! The same app as the desktop ([`drape_app::DrapeApp`]) started by eframe's web runner on the
//! page's `<canvas id="drape">`, drawing with wgpu (WebGPU where the browser has it, WebGL2
//! otherwise). `scripts/web.sh build` compiles it to WebAssembly and writes the site into
//! `dist/`, twice: without threads (the physics on the page's one thread; rayon's pool is a
//! single thread in WebAssembly without atomics) and, with the `threads` feature on nightly
//! with atomics, with rayon's pool on Web Workers (`wasm-bindgen-rayon`) for pages that are
//! cross-origin isolated. Both give the native run's results bit for bit.
//!
//! The page (`web/index.html`) shows what went wrong when the app cannot start — no
//! WebGPU or WebGL2, or a panic — in its `#status` element instead of a blank canvas.

#[cfg(target_arch = "wasm32")]
mod web;
