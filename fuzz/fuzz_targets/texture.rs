//! Textures: decoding arbitrary bytes as PNG/JPEG never panics and never returns an image
//! over the size limit.
#![no_main]

use drape_render::texture::{MAX_TEXTURE_SIDE, decode_texture};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(image) = decode_texture(data, "fuzz.png") {
        assert!(image.width() <= MAX_TEXTURE_SIDE && image.height() <= MAX_TEXTURE_SIDE);
        assert!(image.width() > 0 && image.height() > 0);
    }
});
