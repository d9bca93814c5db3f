//! `drape render`: simulate a scene and render every frame offscreen to PNG with the app's
//! renderer (camera, light, texture and draw mode from the scene's `[view]`).

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use drape_render::{Gpu, Overlay, RenderTarget, Renderer};

use drape_run::export::atomic;
use drape_run::{Summary, Timeline, Verbosity, summarise, write_summary};

use super::driver;
use crate::cli::RenderArgs;
use drape_app::look;

/// Renders the frames; with `--video`, encodes them with ffmpeg afterwards.
pub fn render(args: &RenderArgs, verbosity: Verbosity) -> Result<Summary> {
    let started = Instant::now();
    if args.video.is_some() && !ffmpeg_available() {
        bail!(
            "--video needs ffmpeg, which is not on PATH (install it, e.g. `apt-get install ffmpeg`, or leave out --video; the PNG frames need nothing else)"
        );
    }
    let driver::Prepared { file, scene, mut sim } = driver::prepare(&args.scene)?;
    let gpu = Gpu::headless()?;
    if verbosity != Verbosity::Quiet {
        eprintln!("rendering with {}", gpu.adapter);
    }
    let mut renderer = Renderer::new(&gpu.device, &gpu.queue);
    let texture = look::texture_choice(&scene.view.texture, &file.base_dir);
    let image = texture.image().with_context(|| format!("`view.texture` in {}", file.origin))?;
    renderer.set_texture(&gpu.device, &gpu.queue, &image);
    let view = look::view_settings(&scene.view);
    let target = RenderTarget::new(&gpu.device, args.size.0, args.size.1);
    std::fs::create_dir_all(&args.out).with_context(|| format!("cannot create output folder {}", args.out.display()))?;

    let timeline = Timeline::new(args.time.duration, args.time.fps, scene.solver.dt as f64);
    timeline.note_adjusted(scene.solver.dt, args.time.fps, verbosity);
    let outcome = drape_run::frames::drive(&mut sim, &timeline, verbosity, &driver::interrupted, |sim, frame| {
        renderer.draw(&gpu.device, &gpu.queue, &target, sim, &view, &Overlay::default());
        let png = encode_png(&target.read(&gpu.device, &gpu.queue)?)?;
        atomic::write(&args.out.join(format!("frame_{frame:05}.png")), |w| w.write_all(&png))
    })?;
    if let Some(video) = &args.video {
        encode_video(&args.out, args.time.fps, video)?;
    }
    let summary = summarise(&scene.name, &sim, &timeline, args.time.fps, outcome, started.elapsed().as_secs_f64());
    if let Some(path) = &args.summary {
        write_summary(path, &summary)?;
    }
    Ok(summary)
}

fn encode_png(image: &image::RgbaImage) -> Result<Vec<u8>> {
    let mut bytes = Vec::new();
    image.write_to(&mut std::io::Cursor::new(&mut bytes), image::ImageFormat::Png)?;
    Ok(bytes)
}

fn ffmpeg_available() -> bool {
    Command::new("ffmpeg").arg("-version").stdout(Stdio::null()).stderr(Stdio::null()).status().is_ok_and(|s| s.success())
}

/// Encodes `dir/frame_%05d.png` into `video` (H.264, yuv420p) through a temporary file.
fn encode_video(dir: &Path, fps: f64, video: &Path) -> Result<()> {
    let extension = video.extension().and_then(|e| e.to_str()).unwrap_or("mp4");
    let temp = video.with_extension(format!("partial.{extension}"));
    let status = Command::new("ffmpeg")
        .args(["-y", "-loglevel", "error", "-framerate", &fps.to_string(), "-i"])
        .arg(dir.join("frame_%05d.png"))
        .args(["-pix_fmt", "yuv420p", "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2"])
        .arg(&temp)
        .status()
        .context("cannot run ffmpeg")?;
    if !status.success() {
        let _ = std::fs::remove_file(&temp);
        bail!("ffmpeg failed to encode {}", video.display());
    }
    std::fs::rename(&temp, video).with_context(|| format!("cannot write {}", video.display()))
}
