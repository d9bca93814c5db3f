//! The real app in a real X window (Xvfb), driven with xdotool and checked by screenshots:
//! holding D moves the fixed points right; a grab-mode drag pulls the cloth.
//!
//! Needs `Xvfb`, `xdotool` and ImageMagick's `import`, which `scripts/setup.sh` installs; a
//! missing tool fails the test with its name. Screenshots are kept in `target/ui-test/`.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::thread::sleep;
use std::time::{Duration, Instant};

use image::RgbImage;

const DISPLAY: &str = ":97";
/// The viewport is left of the 350-point control panel in a 1280-wide window.
const VIEWPORT_RIGHT: u32 = 900;

struct Killer(Vec<Child>);

impl Drop for Killer {
    fn drop(&mut self) {
        for child in self.0.iter_mut().rev() {
            // SIGTERM, so that Xvfb removes its lock file.
            let _ = Command::new("kill").arg("-TERM").arg(child.id().to_string()).status();
            let _ = child.wait();
        }
    }
}

fn xdotool(args: &[&str]) -> String {
    let out = Command::new("xdotool").args(args).env("DISPLAY", DISPLAY).output().expect("xdotool runs");
    assert!(out.status.success(), "xdotool {args:?}: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stdout).trim().to_string()
}

fn screenshot(dir: &Path, name: &str) -> RgbImage {
    let path = dir.join(name);
    let status = Command::new("import").args(["-window", "root"]).arg(&path).env("DISPLAY", DISPLAY).status().expect("import runs");
    assert!(status.success());
    image::open(&path).expect("screenshot decodes").to_rgb8()
}

/// Centroid (x, y) and count of viewport pixels matching `pick`.
fn centroid(image: &RgbImage, pick: impl Fn([u8; 3]) -> bool) -> (f32, f32, usize) {
    let (mut sx, mut sy, mut n) = (0.0, 0.0, 0usize);
    for (x, y, p) in image.enumerate_pixels() {
        if x < VIEWPORT_RIGHT && pick(p.0) {
            sx += x as f32;
            sy += y as f32;
            n += 1;
        }
    }
    (sx / n.max(1) as f32, sy / n.max(1) as f32, n)
}

/// The red pin dots (linear 0.95, 0.2, 0.15 → sRGB about 250, 124, 108).
fn pin(p: [u8; 3]) -> bool {
    p[0] > 225 && (95..160).contains(&p[1]) && (80..145).contains(&p[2])
}

/// The gingham's red squares.
fn cloth_red(p: [u8; 3]) -> bool {
    p[0] > 90 && p[1] < 80 && p[2] < 90 && p[0] as i32 - p[1] as i32 > 50
}

fn hold_key(key: &str, seconds: f32) {
    xdotool(&["keydown", key]);
    sleep(Duration::from_secs_f32(seconds));
    xdotool(&["keyup", key]);
}

fn require(tool: &str) {
    let found = Command::new("sh").arg("-c").arg(format!("command -v {tool}")).stdout(Stdio::null()).status().is_ok_and(|s| s.success());
    assert!(found, "`{tool}` is not installed: run `bash scripts/setup.sh` (Debian: apt-get install xvfb xauth imagemagick xdotool)");
}

/// Starts a virtual X server on `display` (":N") and waits for its socket.
fn xvfb(display: &str) -> Killer {
    let number = display.trim_start_matches(':');
    let _ = std::fs::remove_file(format!("/tmp/.X{number}-lock"));
    let server = Command::new("Xvfb")
        .args([display, "-screen", "0", "1280x800x24", "-nolisten", "tcp"])
        .stderr(Stdio::null())
        .spawn()
        .expect("Xvfb starts");
    let socket = PathBuf::from(format!("/tmp/.X11-unix/X{number}"));
    let started = Instant::now();
    while !socket.exists() && started.elapsed() < Duration::from_secs(10) {
        sleep(Duration::from_millis(100));
    }
    Killer(vec![server])
}

#[test]
fn a_lost_gpu_device_closes_the_app_with_a_message_instead_of_hanging() {
    require("Xvfb");
    let display = ":98";
    let mut guard = xvfb(display);
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../target/ui-test");
    std::fs::create_dir_all(&dir).unwrap();
    let log_path = dir.join("device-lost.log");
    let log = std::fs::File::create(&log_path).unwrap();
    let app = Command::new(env!("CARGO_BIN_EXE_drape"))
        .env("DISPLAY", display)
        .env("DRAPE_LOSE_DEVICE_AFTER_FRAMES", "20")
        .stdout(Stdio::null())
        .stderr(log)
        .spawn()
        .expect("app starts");
    guard.0.push(app);
    let started = Instant::now();
    let status = loop {
        if let Some(status) = guard.0.last_mut().unwrap().try_wait().unwrap() {
            break status;
        }
        assert!(started.elapsed() < Duration::from_secs(60), "the app still runs a minute after losing its device");
        sleep(Duration::from_millis(100));
    };
    let stderr = std::fs::read_to_string(&log_path).unwrap();
    assert!(!status.success(), "a lost device is an error exit: {status}");
    assert!(stderr.contains("the GPU device was lost"), "the message says why: {stderr}");
    assert!(!stderr.contains("panicked"), "no panic is shown: {stderr}");
}

#[test]
fn real_window_moves_pins_with_keys_and_cloth_with_a_grab_drag() {
    for tool in ["Xvfb", "xdotool", "import"] {
        require(tool);
    }
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../target/ui-test");
    std::fs::create_dir_all(&dir).unwrap();
    let mut guard = xvfb(DISPLAY);
    let log = std::fs::File::create(dir.join("app.log")).unwrap();
    let app =
        Command::new(env!("CARGO_BIN_EXE_drape")).env("DISPLAY", DISPLAY).stdout(Stdio::null()).stderr(log).spawn().expect("app starts");
    guard.0.push(app);
    let window = xdotool(&["search", "--sync", "--onlyvisible", "--name", "^Drape$"]);
    let window = window.lines().next().unwrap().to_string();
    xdotool(&["windowfocus", "--sync", &window]);
    sleep(Duration::from_secs(6));

    let start = screenshot(&dir, "1-start.png");
    let (pin_x0, _, pins0) = centroid(&start, pin);
    assert!(pins0 > 50, "the pins are visible ({pins0} px)");
    let (_, _, cloth0) = centroid(&start, cloth_red);
    assert!(cloth0 > 2000, "the cloth is visible ({cloth0} px)");

    hold_key("d", 1.5);
    sleep(Duration::from_secs(2));
    let moved = screenshot(&dir, "2-after-d.png");
    let (pin_x1, _, _) = centroid(&moved, pin);
    assert!(pin_x1 > pin_x0 + 15.0, "holding D moved the pins right: {pin_x0} -> {pin_x1}");

    xdotool(&["key", "g"]);
    sleep(Duration::from_millis(500));
    let (cx, cy, _) = centroid(&moved, cloth_red);
    let (cx, cy) = (cx.round() as i32, (cy + 60.0).round() as i32);
    xdotool(&["mousemove", &cx.to_string(), &cy.to_string()]);
    sleep(Duration::from_millis(300));
    xdotool(&["mousedown", "1"]);
    for step in 1..=10 {
        xdotool(&["mousemove", &(cx - 22 * step).to_string(), &(cy - 8 * step).to_string()]);
        sleep(Duration::from_millis(150));
    }
    sleep(Duration::from_secs(2));
    let grabbed = screenshot(&dir, "3-grab-drag.png");
    xdotool(&["mouseup", "1"]);
    let (gx, _, _) = centroid(&grabbed, cloth_red);
    let (mx, _, _) = centroid(&moved, cloth_red);
    assert!(gx < mx - 10.0, "dragging left in grab mode pulled the cloth left: {mx} -> {gx}");
}
