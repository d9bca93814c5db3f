//! Cloth textures: built-in procedural patterns, and images loaded from PNG/JPEG files.

use std::path::Path;

use image::RgbaImage;

/// Largest accepted texture side, pixels (images above it are refused before decoding).
pub const MAX_TEXTURE_SIDE: u32 = 8192;

/// The built-in textures.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum BuiltinTexture {
    /// Red and cream gingham, like a picnic tablecloth.
    Gingham,
    /// A checkerboard that shows stretch and shear clearly.
    Checker,
    /// Indigo denim twill.
    Denim,
    /// Broad awning stripes.
    Stripes,
    /// A plain, slightly woven white.
    Linen,
}

impl BuiltinTexture {
    /// All built-ins, in menu order.
    pub const ALL: [BuiltinTexture; 5] =
        [BuiltinTexture::Gingham, BuiltinTexture::Checker, BuiltinTexture::Denim, BuiltinTexture::Stripes, BuiltinTexture::Linen];

    /// Name for menus and scene files.
    pub fn name(self) -> &'static str {
        match self {
            BuiltinTexture::Gingham => "gingham",
            BuiltinTexture::Checker => "checker",
            BuiltinTexture::Denim => "denim",
            BuiltinTexture::Stripes => "stripes",
            BuiltinTexture::Linen => "linen",
        }
    }

    /// Renders the pattern at 512 × 512.
    pub fn image(self) -> RgbaImage {
        const SIZE: u32 = 512;
        RgbaImage::from_fn(SIZE, SIZE, |x, y| {
            let (u, v) = (x as f32 / SIZE as f32, y as f32 / SIZE as f32);
            let rgb = match self {
                BuiltinTexture::Gingham => gingham(u, v),
                BuiltinTexture::Checker => checker(u, v),
                BuiltinTexture::Denim => denim(x, y),
                BuiltinTexture::Stripes => stripes(u),
                BuiltinTexture::Linen => linen(x, y),
            };
            image::Rgba([rgb[0], rgb[1], rgb[2], 255])
        })
    }
}

fn gingham(u: f32, v: f32) -> [u8; 3] {
    let band = |t: f32| ((t * 16.0).floor() as i32 & 1) == 0;
    match (band(u), band(v)) {
        (true, true) => [170, 30, 40],
        (true, false) | (false, true) => [222, 140, 140],
        (false, false) => [250, 244, 232],
    }
}

fn checker(u: f32, v: f32) -> [u8; 3] {
    let odd = (((u * 8.0).floor() + (v * 8.0).floor()) as i32 & 1) == 1;
    if odd { [40, 90, 160] } else { [235, 235, 230] }
}

fn denim(x: u32, y: u32) -> [u8; 3] {
    let twill = ((x + 2 * y) / 3) % 4 < 2;
    let n = hash(x, y) % 24;
    let base = if twill { [36, 58, 104] } else { [58, 84, 134] };
    [base[0] + n as u8 / 2, base[1] + n as u8 / 2, base[2] + n as u8]
}

fn stripes(u: f32) -> [u8; 3] {
    if ((u * 10.0).floor() as i32 & 1) == 0 { [32, 120, 90] } else { [246, 240, 220] }
}

fn linen(x: u32, y: u32) -> [u8; 3] {
    let weave = if (x % 4 < 2) ^ (y % 4 < 2) { 8 } else { 0 };
    let n = (hash(x, y) % 14) as u8;
    let c = 224 + weave + n;
    [c, c - 4, c - 12]
}

fn hash(x: u32, y: u32) -> u32 {
    let mut h = x.wrapping_mul(0x9E37_79B9) ^ y.wrapping_mul(0x85EB_CA6B);
    h ^= h >> 15;
    h = h.wrapping_mul(0x2C1B_3C6D);
    h ^ (h >> 12)
}

/// Why a texture file could not be used.
#[derive(Debug, thiserror::Error)]
pub enum TextureError {
    /// The file could not be opened or read.
    #[error("cannot read texture {path}: {cause}")]
    Io {
        /// File.
        path: String,
        /// Cause (named so that error chains do not print it twice).
        cause: std::io::Error,
    },
    /// Not a PNG or JPEG, or corrupt.
    #[error("cannot decode texture {path}: {message}")]
    Decode {
        /// File.
        path: String,
        /// Decoder's message.
        message: String,
    },
    /// Larger than [`MAX_TEXTURE_SIDE`].
    #[error("texture {path} is {width} x {height} pixels; the limit is {MAX_TEXTURE_SIDE} per side")]
    TooLarge {
        /// File.
        path: String,
        /// Width.
        width: u32,
        /// Height.
        height: u32,
    },
}

/// Loads a PNG or JPEG file, refusing images over [`MAX_TEXTURE_SIDE`] before decoding them.
pub fn load_texture(path: &Path) -> Result<RgbaImage, TextureError> {
    let name = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|cause| TextureError::Io { path: name.clone(), cause })?;
    decode_texture(&bytes, &name)
}

/// Checks that the file at `path` is a PNG or JPEG within [`MAX_TEXTURE_SIDE`] by reading
/// only its header (for `drape check`); returns its size.
pub fn probe_texture(path: &Path) -> Result<(u32, u32), TextureError> {
    let name = path.display().to_string();
    let file = std::fs::File::open(path).map_err(|cause| TextureError::Io { path: name.clone(), cause })?;
    header(image::ImageReader::new(std::io::BufReader::new(file)), &name)
}

/// The size in the header of a PNG or JPEG `reader`, refused when not PNG/JPEG or too large.
fn header<R: std::io::BufRead + std::io::Seek>(reader: image::ImageReader<R>, name: &str) -> Result<(u32, u32), TextureError> {
    let decode = |e: &dyn std::fmt::Display| TextureError::Decode { path: name.to_string(), message: e.to_string() };
    let reader = reader.with_guessed_format().map_err(|e| decode(&e))?;
    match reader.format() {
        Some(image::ImageFormat::Png | image::ImageFormat::Jpeg) => {}
        _ => return Err(decode(&"not a PNG or JPEG image")),
    }
    let (width, height) = reader.into_dimensions().map_err(|e| decode(&e))?;
    if width > MAX_TEXTURE_SIDE || height > MAX_TEXTURE_SIDE || width == 0 || height == 0 {
        return Err(TextureError::TooLarge { path: name.to_string(), width, height });
    }
    Ok((width, height))
}

/// Decodes PNG or JPEG bytes (see [`load_texture`]); `name` appears in errors.
pub fn decode_texture(bytes: &[u8], name: &str) -> Result<RgbaImage, TextureError> {
    let decode = |e: image::ImageError| TextureError::Decode { path: name.to_string(), message: e.to_string() };
    header(image::ImageReader::new(std::io::Cursor::new(bytes)), name)?;
    let reader = image::ImageReader::new(std::io::Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| TextureError::Decode { path: name.to_string(), message: e.to_string() })?;
    // The decoders are third-party code fed untrusted bytes: png 0.18.1 panics on some
    // corrupt palette images (found by `fuzz/`, kept in fuzz/regressions/texture). A panic
    // there must be an error for this file, not a crash of the app.
    let decoded = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| reader.decode()))
        .map_err(|_| TextureError::Decode { path: name.to_string(), message: "the image decoder failed on corrupt data".into() })?;
    Ok(decoded.map_err(decode)?.to_rgba8())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtins_are_distinct_patterns() {
        let images: Vec<RgbaImage> = BuiltinTexture::ALL.iter().map(|t| t.image()).collect();
        for i in 0..images.len() {
            for j in i + 1..images.len() {
                assert_ne!(images[i], images[j]);
            }
        }
    }

    #[test]
    fn fuzzer_found_inputs_are_errors_not_crashes() {
        for corrupt_palette in [
            &include_bytes!("../../../fuzz/regressions/texture/png-palette-panic.png")[..],
            &include_bytes!("../../../fuzz/regressions/texture/png-palette-panic-2.png")[..],
        ] {
            assert!(matches!(decode_texture(corrupt_palette, "corrupt.png"), Err(TextureError::Decode { .. })));
        }
    }

    #[test]
    fn garbage_and_oversized_textures_are_refused() {
        assert!(matches!(decode_texture(b"not an image", "x.png"), Err(TextureError::Decode { .. })));
        let mut png = Vec::new();
        RgbaImage::new(4, 4).write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png).unwrap();
        assert_eq!(decode_texture(&png, "ok.png").unwrap().dimensions(), (4, 4));
        // A PNG header claiming 50 000 x 50 000 pixels is refused before any pixel is decoded.
        let mut huge = png.clone();
        huge[16..20].copy_from_slice(&50_000u32.to_be_bytes());
        huge[20..24].copy_from_slice(&50_000u32.to_be_bytes());
        // A valid header: the IHDR chunk's CRC (over type and data, bytes 12..29) recomputed.
        let crc = crc32fast::hash(&huge[12..29]);
        huge[29..33].copy_from_slice(&crc.to_be_bytes());
        let error = decode_texture(&huge, "huge.png").unwrap_err();
        assert!(matches!(error, TextureError::TooLarge { width: 50_000, height: 50_000, .. }), "{error}");
        assert!(error.to_string().contains("8192"), "the message names the limit: {error}");
    }
}
