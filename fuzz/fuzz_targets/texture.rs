//! Textures: decoding arbitrary bytes as PNG/JPEG never panics out of `decode_texture` and
//! never returns an image over the size limit.
#![no_main]

use std::sync::Once;

use drape_render::texture::{MAX_TEXTURE_SIDE, decode_texture};
use libfuzzer_sys::fuzz_target;

static QUIET: Once = Once::new();

fuzz_target!(|data: &[u8]| {
    // libfuzzer-sys aborts in its panic hook, which would count the decoder panics that
    // `decode_texture` deliberately catches (png 0.18.1 has some; see fuzz/regressions).
    // With a silent hook, a panic that escapes still aborts the run in libfuzzer-sys.
    QUIET.call_once(|| std::panic::set_hook(Box::new(|_| {})));
    if let Ok(image) = decode_texture(data, "fuzz.png") {
        assert!(image.width() <= MAX_TEXTURE_SIDE && image.height() <= MAX_TEXTURE_SIDE);
        assert!(image.width() > 0 && image.height() > 0);
    }
});
