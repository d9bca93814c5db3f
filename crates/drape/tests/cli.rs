//! The `drape` command line, run as a user would.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn drape(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_drape")).args(args).env("CI", "true").output().expect("drape runs")
}

fn scenes() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes")
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

fn count_prefix(obj: &str, prefix: &str) -> usize {
    obj.lines().filter(|l| l.starts_with(prefix)).count()
}

#[test]
fn run_writes_one_obj_per_frame_and_a_summary() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("frames");
    let summary = dir.path().join("s.json");
    let scene = scenes().join("default.toml");
    let result = drape(&[
        "run",
        scene.to_str().unwrap(),
        "--duration",
        "0.1",
        "--out",
        out.to_str().unwrap(),
        "--summary",
        summary.to_str().unwrap(),
    ]);
    assert!(result.status.success(), "{}", text(&result.stderr));
    let mut names: Vec<String> = std::fs::read_dir(&out).unwrap().map(|e| e.unwrap().file_name().into_string().unwrap()).collect();
    names.sort();
    assert_eq!(names, (0..=6).map(|k| format!("frame_{k:05}.obj")).collect::<Vec<_>>());
    for name in &names {
        let obj = std::fs::read_to_string(out.join(name)).unwrap();
        assert_eq!(
            (count_prefix(&obj, "v "), count_prefix(&obj, "vn "), count_prefix(&obj, "vt "), count_prefix(&obj, "f ")),
            (1024, 1024, 1024, 1922)
        );
        let finite = obj
            .lines()
            .filter(|l| l.starts_with("v "))
            .flat_map(|l| l.split_whitespace().skip(1))
            .all(|v| v.parse::<f32>().is_ok_and(f32::is_finite));
        assert!(finite, "{name}");
    }
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    assert_eq!(json["integrator"], "backward-euler");
    assert_eq!(json["particles"], 1024);
    assert_eq!(json["triangles"], 1922);
    assert_eq!(json["frames"], 7);
    assert_eq!(json["steps"], 24);
    assert_eq!(json["stable"], true);
    assert!((json["sim_seconds"].as_f64().unwrap() - 0.1).abs() < 1e-6);
    for key in ["center_of_mass", "max_stretch", "kinetic_energy", "min_height"] {
        assert!(!json["final"][key].is_null(), "final.{key}");
    }
    let leftovers: Vec<_> =
        std::fs::read_dir(dir.path()).unwrap().filter(|e| e.as_ref().unwrap().file_name().to_string_lossy().ends_with(".tmp")).collect();
    assert!(leftovers.is_empty(), "no temporary files left");
}

#[test]
fn run_without_a_scene_uses_the_built_in_default_and_resolution_overrides() {
    let result = drape(&["run", "--duration", "0.05", "--resolution", "8", "--summary", "-"]);
    assert!(result.status.success(), "{}", text(&result.stderr));
    let json: serde_json::Value = serde_json::from_str(&text(&result.stdout)).unwrap();
    assert_eq!(json["scene"], "Curtain");
    assert_eq!(json["particles"], 64);
}

#[test]
fn unstable_run_writes_its_summary_and_exits_non_zero() {
    let dir = tempfile::tempdir().unwrap();
    let summary = dir.path().join("s.json");
    // A dropped cloth passes 1 m/s after 0.1 s of its fall: with `max_speed = 1` that counts
    // as a blow-up. (Forward Euler takes the substeps its stability bound asks for, so it
    // does not blow up by itself.)
    let scene = dir.path().join("falling.toml");
    std::fs::write(&scene, "[cloth]\nplane = \"xz\"\npin = \"none\"\n[solver]\nmax_speed = 1.0\n").unwrap();
    let result = drape(&[
        "run",
        scene.to_str().unwrap(),
        "--integrator",
        "forward-euler",
        "--duration",
        "1",
        "--summary",
        summary.to_str().unwrap(),
    ]);
    assert_eq!(result.status.code(), Some(1), "{}", text(&result.stderr));
    assert!(text(&result.stderr).contains("unstable at t ="), "{}", text(&result.stderr));
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    assert_eq!(json["stable"], false);
    assert!(json["failure"]["time"].as_f64().unwrap() < 1.0);
    assert!(json["failure"]["message"].as_str().unwrap().contains("forward-euler"));
}

#[test]
fn bad_scene_file_gets_file_line_and_key_and_exit_code_2() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("bad.toml");
    std::fs::write(&scene, "name = \"bad\"\n[cloth]\nmass = -0.2\n").unwrap();
    for command in ["run", "check"] {
        let result = drape(&[command, scene.to_str().unwrap()]);
        assert_eq!(result.status.code(), Some(2));
        let err = text(&result.stderr);
        assert!(err.contains("bad.toml:3:1") && err.contains("cloth.mass") && err.contains("greater than 0"), "{command}: {err}");
    }
    let missing = drape(&["run", "/no/such/scene.toml"]);
    assert_eq!(missing.status.code(), Some(2));
    assert!(text(&missing.stderr).contains("/no/such/scene.toml"));
}

#[test]
fn check_refuses_an_oversized_or_missing_texture_from_its_header() {
    let dir = tempfile::tempdir().unwrap();
    // A PNG whose header claims 50 000 x 50 000 pixels (valid CRC, no pixel data to speak of).
    let mut png = Vec::new();
    image::RgbaImage::new(1, 1).write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png).unwrap();
    png[16..20].copy_from_slice(&50_000u32.to_be_bytes());
    png[20..24].copy_from_slice(&50_000u32.to_be_bytes());
    let crc = crc32fast::hash(&png[12..29]);
    png[29..33].copy_from_slice(&crc.to_be_bytes());
    std::fs::write(dir.path().join("huge.png"), &png).unwrap();
    for (texture, expected) in [("huge.png", "the limit is 8192 per side"), ("missing.png", "cannot read texture")] {
        let scene = dir.path().join("scene.toml");
        std::fs::write(&scene, format!("[view]\ntexture = \"{texture}\"\n")).unwrap();
        let result = drape(&["check", scene.to_str().unwrap()]);
        assert_eq!(result.status.code(), Some(2), "{texture}");
        let err = text(&result.stderr);
        assert!(err.contains("view.texture") && err.contains(expected), "{texture}: {err}");
    }
}

#[test]
fn check_accepts_every_preset() {
    let mut args = vec!["check".to_string()];
    for entry in std::fs::read_dir(scenes()).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            args.push(path.to_string_lossy().into_owned());
        }
    }
    let result = Command::new(env!("CARGO_BIN_EXE_drape")).args(&args).output().unwrap();
    assert!(result.status.success(), "{}", text(&result.stderr));
    assert_eq!(text(&result.stdout).lines().filter(|l| l.contains(": ok")).count(), args.len() - 1);
}

#[test]
fn rope_frames_are_polylines() {
    let dir = tempfile::tempdir().unwrap();
    let scene = scenes().join("rope.toml");
    let result = drape(&["run", scene.to_str().unwrap(), "--duration", "0.05", "--out", dir.path().to_str().unwrap()]);
    assert!(result.status.success(), "{}", text(&result.stderr));
    let obj = std::fs::read_to_string(dir.path().join("frame_00003.obj")).unwrap();
    assert_eq!(count_prefix(&obj, "v "), 49);
    assert_eq!(count_prefix(&obj, "l "), 1);
}

#[test]
fn bad_flags_are_refused_with_the_range() {
    for (flag, value) in [("--duration", "-1"), ("--fps", "0"), ("--resolution", "100000"), ("--integrator", "rk4")] {
        let result = drape(&["run", flag, value]);
        assert_eq!(result.status.code(), Some(2), "{flag} {value}");
        assert!(!text(&result.stderr).is_empty());
    }
}

#[test]
fn unwritable_output_is_reported_with_the_path() {
    let dir = tempfile::tempdir().unwrap();
    let blocker = dir.path().join("file");
    std::fs::write(&blocker, "x").unwrap();
    let out = blocker.join("frames");
    let result = drape(&["run", "--duration", "0.02", "--out", out.to_str().unwrap()]);
    assert_eq!(result.status.code(), Some(2));
    assert!(text(&result.stderr).contains(out.to_str().unwrap()), "{}", text(&result.stderr));
}

#[test]
fn exports_ply_frames_and_an_animated_gltf_that_reload() {
    let dir = tempfile::tempdir().unwrap();
    let scene = scenes().join("flag.toml");
    let result =
        drape(&["run", scene.to_str().unwrap(), "--duration", "0.25", "--out", dir.path().to_str().unwrap(), "--format", "ply,gltf"]);
    assert!(result.status.success(), "{}", text(&result.stderr));
    let plys: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().ends_with(".ply"))
        .collect();
    assert_eq!(plys.len(), 16, "frames 0..=15");
    let mut file = std::io::BufReader::new(std::fs::File::open(dir.path().join("frame_00015.ply")).unwrap());
    let ply = ply_rs_bw::parser::Parser::<ply_rs_bw::ply::DefaultElement>::new().read_ply(&mut file).unwrap();
    assert_eq!(ply.header.encoding, ply_rs_bw::ply::Encoding::BinaryLittleEndian);
    let vertices = &ply.payload["vertex"];
    assert_eq!(vertices.len(), 864);
    assert_eq!(ply.payload["face"].len(), 1610);
    for v in vertices {
        for key in ["x", "y", "z", "nx", "ny", "nz", "s", "t"] {
            let ply_rs_bw::ply::Property::Float(value) = v[key] else { panic!("{key} is not a float") };
            assert!(value.is_finite());
        }
    }
    let (document, buffers, _) = gltf::import(dir.path().join("animation.glb")).expect("the glTF loads and validates");
    let mesh = document.meshes().next().unwrap();
    let primitive = mesh.primitives().next().unwrap();
    let reader = primitive.reader(|b| Some(&buffers[b.index()]));
    assert_eq!(reader.read_positions().unwrap().count(), 864);
    assert_eq!(reader.read_normals().unwrap().count(), 864);
    assert_eq!(reader.read_tex_coords(0).unwrap().into_f32().count(), 864);
    assert_eq!(primitive.morph_targets().count(), 16, "one morph target per frame");
    let animation = document.animations().next().unwrap();
    let channel = animation.channels().next().unwrap();
    let times: Vec<f32> = channel.reader(|b| Some(&buffers[b.index()])).read_inputs().unwrap().collect();
    assert_eq!(times.len(), 16);
    assert!((times[15] - 0.25).abs() < 1e-5);
    for (positions, normals, _) in reader.read_morph_targets() {
        assert_eq!(positions.expect("target positions").count(), 864);
        assert_eq!(normals.expect("target normals").count(), 864);
    }
    let mode = std::fs::metadata(dir.path().join("animation.glb")).unwrap().permissions();
    #[cfg(unix)]
    assert_eq!(std::os::unix::fs::PermissionsExt::mode(&mode) & 0o777, 0o644);
}

#[test]
fn render_writes_png_frames_showing_the_cloth() {
    let dir = tempfile::tempdir().unwrap();
    let result = drape(&["render", "--duration", "0.05", "--out", dir.path().to_str().unwrap(), "--size", "320x200"]);
    assert!(result.status.success(), "{}", text(&result.stderr));
    for k in 0..=3 {
        let image = image::open(dir.path().join(format!("frame_{k:05}.png"))).expect("PNG decodes").to_rgb8();
        assert_eq!(image.dimensions(), (320, 200));
        let red = image.pixels().filter(|p| p.0[0] > 120 && p.0[1] < 90 && p.0[0] as i32 - p.0[1] as i32 > 60).count();
        assert!(red > 500, "frame {k}: the gingham cloth is visible ({red} red pixels)");
    }
    let bad = drape(&["render", "--out", dir.path().to_str().unwrap(), "--size", "99999x2"]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(text(&bad.stderr).contains("between 16 and 8192"));
}

/// In a headless shell (no XDG_RUNTIME_DIR) a successful render prints no error line: Mesa's
/// device-select layer used to print "error: XDG_RUNTIME_DIR is invalid" twice.
#[test]
fn a_headless_render_prints_no_error() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    let result = Command::new(env!("CARGO_BIN_EXE_drape"))
        .args(["render", "--duration", "0.02", "--out", out, "--size", "64x48", "-q"])
        .env("CI", "true")
        .env_remove("XDG_RUNTIME_DIR")
        .env_remove("NODEVICE_SELECT")
        .output()
        .expect("drape runs");
    assert!(result.status.success(), "{}", text(&result.stderr));
    assert!(!text(&result.stderr).contains("error"), "stderr: {}", text(&result.stderr));
}

#[test]
fn render_video_needs_ffmpeg_and_says_so() {
    let has_ffmpeg = Command::new("ffmpeg").arg("-version").output().is_ok_and(|o| o.status.success());
    let dir = tempfile::tempdir().unwrap();
    let video = dir.path().join("out.mp4");
    let result = drape(&[
        "render",
        "--duration",
        "0.05",
        "--out",
        dir.path().to_str().unwrap(),
        "--size",
        "64x64",
        "--video",
        video.to_str().unwrap(),
    ]);
    if has_ffmpeg {
        assert!(result.status.success(), "{}", text(&result.stderr));
        assert!(std::fs::metadata(&video).unwrap().len() > 0);
    } else {
        assert_eq!(result.status.code(), Some(2));
        assert!(text(&result.stderr).contains("ffmpeg"), "{}", text(&result.stderr));
        assert!(!video.exists());
    }
}

#[test]
fn ctrl_c_stops_cleanly_leaving_only_whole_files() {
    let dir = tempfile::tempdir().unwrap();
    let summary = dir.path().join("summary.json");
    let out = dir.path().join("frames");
    let mut child = Command::new(env!("CARGO_BIN_EXE_drape"))
        .args(["run", "--duration", "150", "--format", "obj,gltf", "--fps", "10"])
        .arg("--out")
        .arg(&out)
        .arg("--summary")
        .arg(&summary)
        .env("CI", "true")
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(1500));
    let _ = Command::new("kill").args(["-INT", &child.id().to_string()]).status();
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(130));
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    assert_eq!(json["interrupted"], true);
    let frames = json["frames"].as_u64().unwrap();
    let mut objs = 0;
    for entry in std::fs::read_dir(&out).unwrap() {
        let name = entry.unwrap().file_name().into_string().unwrap();
        assert!(!name.ends_with(".tmp"), "left a temporary file {name}");
        if name.ends_with(".obj") {
            objs += 1;
            let obj = std::fs::read_to_string(out.join(&name)).unwrap();
            assert_eq!((count_prefix(&obj, "v "), count_prefix(&obj, "f ")), (1024, 1922), "{name} is whole");
        }
    }
    assert_eq!(objs as u64, frames);
    let (document, _, _) = gltf::import(out.join("animation.glb")).expect("the glTF of the frames so far loads");
    assert_eq!(document.meshes().next().unwrap().primitives().next().unwrap().morph_targets().count() as u64, frames);
}

#[test]
fn bench_prints_a_table_and_writes_json() {
    let dir = tempfile::tempdir().unwrap();
    let json_path = dir.path().join("bench.json");
    let result = drape(&[
        "bench",
        "--sizes",
        "8,12",
        "--integrators",
        "xpbd,backward-euler",
        "--duration",
        "0.1",
        "--json",
        json_path.to_str().unwrap(),
    ]);
    assert!(result.status.success(), "{}", text(&result.stderr));
    let table = text(&result.stdout);
    assert!(table.contains("wall/sim s") && table.lines().count() == 6, "{table}");
    assert!(table.lines().next().unwrap().contains("threads"), "the first line names the machine: {table}");
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json_path).unwrap()).unwrap();
    assert!(["AVX2", "SSE2", "baseline"].contains(&json["vectors"].as_str().unwrap()));
    let rows = json["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 4);
    for row in rows {
        assert_eq!(row["stable"], true);
        assert!(row["wall_per_sim_second"].as_f64().unwrap() > 0.0);
        assert!(row["particle_substeps_per_second"].as_f64().unwrap() > 0.0);
    }
    assert_eq!(rows[0]["particles"], 64);
    let bad = drape(&["bench", "--integrators", "rk4"]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(text(&bad.stderr).contains("rk4"));
}

#[test]
fn bench_compares_with_the_converged_reference() {
    let dir = tempfile::tempdir().unwrap();
    let json_path = dir.path().join("bench.json");
    let args = ["bench", "--sizes", "8", "--integrators", "symplectic-euler,bdf2,xpbd", "--duration", "0.5", "--reference", "-q", "--json"];
    let result = drape(&[&args[..], &[json_path.to_str().unwrap()]].concat());
    assert!(result.status.success(), "{}", text(&result.stderr));
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json_path).unwrap()).unwrap();
    let rows = json["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 4, "three methods and the reference");
    let reference = rows.iter().find(|r| r["integrator"].as_str().unwrap().starts_with("reference")).unwrap();
    assert!(reference["versus_reference"].is_null());
    let row = |name: &str| rows.iter().find(|r| r["integrator"] == name).unwrap();
    // Symplectic Euler at its own bound converges on the reference as h → 0: its reach
    // differs by O(h) (the fidelity tests bound it), far less than a centimetre.
    let symplectic = &row("symplectic-euler")["versus_reference"];
    assert!(symplectic["reach_error"].as_f64().unwrap().abs() < 0.01, "{symplectic}");
    let ratio = symplectic["final_ratio"].as_f64().unwrap();
    assert!(ratio > 0.0 && ratio.is_finite(), "{symplectic}");
    // BDF2 reports the error it estimates, XPBD the error its accuracy check measures
    // (drape_sim::accuracy), in the same units; the explicit methods have none.
    assert!(row("bdf2")["residual"].as_f64().unwrap() >= 0.0);
    assert!(row("xpbd")["residual"].as_f64().unwrap() > 0.0);
    assert!(row("symplectic-euler")["residual"].is_null());
}

/// A glTF export that would hold more frames, or more memory, than it may is refused before
/// anything is simulated or written, naming what it would need.
#[test]
fn an_oversized_gltf_export_is_refused_up_front() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("frames");
    let out = out.to_str().unwrap();
    let many = drape(&["run", "--duration", "40", "--out", out, "--format", "gltf", "--resolution", "4"]);
    assert_eq!(many.status.code(), Some(2), "{}", text(&many.stderr));
    assert!(text(&many.stderr).contains("limited to 2000 frames"), "{}", text(&many.stderr));
    // 512 x 512 particles: 6.3 MB a frame, 1201 frames: 7.6 GB.
    let large = drape(&["run", "--duration", "20", "--out", out, "--format", "gltf", "--resolution", "512"]);
    assert_eq!(large.status.code(), Some(2), "{}", text(&large.stderr));
    assert!(text(&large.stderr).contains("7.6 GB"), "{}", text(&large.stderr));
    assert!(!std::path::Path::new(out).join("animation.glb").exists());
}

#[test]
fn run_help_names_every_integrator() {
    let help = drape(&["run", "--help"]);
    assert!(help.status.success());
    let text = text(&help.stdout);
    for kind in drape_sim::IntegratorKind::ALL {
        assert!(text.contains(&kind.to_string()), "`drape run --help` does not name {kind}: {text}");
    }
}

#[test]
fn writing_the_summary_to_dev_null_leaves_dev_null_a_device() {
    let result = drape(&["run", "--duration", "0.02", "--resolution", "4", "--summary", "/dev/null"]);
    assert!(result.status.success(), "{}", text(&result.stderr));
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        let kind = std::fs::metadata("/dev/null").unwrap().file_type();
        assert!(kind.is_char_device(), "/dev/null must stay a character device");
    }
}

#[test]
fn an_xpbd_run_reports_how_far_its_cloth_is_from_the_materials() {
    let scene = scenes().join("default.toml");
    let run = |extra: &[&str]| {
        let args = [&["run", scene.to_str().unwrap(), "--integrator", "xpbd", "--duration", "0.6", "--summary", "-"], extra].concat();
        let result = drape(&args);
        assert!(result.status.success(), "{}", text(&result.stderr));
        let json: serde_json::Value = serde_json::from_str(&text(&result.stdout)).unwrap();
        let accuracy = json["accuracy"].clone();
        let (tolerance, worst) = (accuracy["tolerance"].as_f64().unwrap(), accuracy["worst_residual"].as_f64().unwrap());
        let peak = json["peak_stretch"].as_f64().unwrap();
        (tolerance, worst, accuracy["unconverged_steps"].as_u64().unwrap(), text(&result.stderr), peak)
    };
    // With 1 substep given, the default scene's XPBD cloth is stretched tens of times the
    // material's (19 % at the worst against 0.13 %): reported, with a warning.
    let (tolerance, worst, above, stderr, _) = run(&["--substeps", "1"]);
    assert!(worst > 10.0 * tolerance && above >= 1, "worst {worst}, {above} checks above");
    assert!(stderr.contains("warning: XPBD's cloth was measured up to") && stderr.contains("bdf2 meets the tolerance"), "{stderr}");
    // Left to choose its substeps, it starts at the most and meets the tolerance at every
    // check: no warning, and the closing line gives the error against the tolerance. Its peak
    // stretch within 1.5× the material's (0.132 %, BDF2 at a tolerance of 10⁻⁵) plus 0.2
    // points: 0.32 %, where starting at the fewest substeps overshot to 3.7 % and letting the
    // first check (of a cloth that has not moved yet) lower them to 0.63 %.
    let (tolerance, worst, above, stderr, peak) = run(&[]);
    assert!(peak <= 1.5 * 0.00132 + 0.002, "peak stretch {:.3} %", peak * 100.0);
    assert!(worst <= tolerance && above == 0, "worst {worst}, {above} checks above");
    assert!(!stderr.contains("warning") && stderr.contains("estimated error at most"), "{stderr}");
    assert!(stderr.contains("most 64"), "{stderr}");
}

#[test]
fn run_on_sse2_only_gives_the_same_frames() {
    // XPBD's grid sweeps and the spring pass are the vectorised loops; the flag gives them four
    // lanes where the CPU has eight, and must change no bit.
    let scene = scenes().join("bench-hang.toml");
    let frames = |extra: &[&str]| {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().to_str().unwrap();
        let args = [
            &["run", scene.to_str().unwrap(), "--integrator", "xpbd", "--resolution", "24", "--duration", "0.2"][..],
            &["--out", out, "--format", "ply"],
            extra,
        ]
        .concat();
        let result = drape(&args);
        assert!(result.status.success(), "{}", text(&result.stderr));
        std::fs::read(dir.path().join("frame_00012.ply")).unwrap()
    };
    assert_eq!(frames(&[]), frames(&["--no-avx"]));
}
