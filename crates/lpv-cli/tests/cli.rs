//! The `lpv` binary as a user runs it: the default render and what it must show, and bad input.

use glam::{Vec3, Vec4};
use std::path::{Path, PathBuf};
use std::process::Command;

mod common;
use common::read_exr;

fn lpv() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_lpv"));
    c.env("WGPU_BACKEND", "vulkan");
    c
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("lpv-cli-test-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Where each pixel's camera ray meets the inside of the ceiling (y = 1), if it sees it.
fn ceiling_points(width: usize, height: usize) -> Vec<Option<Vec3>> {
    let scene = lpv_scene::Scene::builtin("cornell").unwrap();
    let cam = scene.cameras[0].as_ref().unwrap();
    let world_from_clip = lpv_render::views::camera_clip_from_world(cam, width as f32 / height as f32).inverse();
    let mut out = Vec::with_capacity(width * height);
    for y in 0..height {
        for x in 0..width {
            let ndc = |z: f32| {
                Vec4::new(
                    (x as f32 + 0.5) / width as f32 * 2.0 - 1.0,
                    1.0 - (y as f32 + 0.5) / height as f32 * 2.0,
                    z,
                    1.0,
                )
            };
            let far = world_from_clip * ndc(1.0);
            let dir = (far.truncate() / far.w - cam.eye).normalize();
            let t = (1.0 - cam.eye.y) / dir.y;
            let p = cam.eye + dir * t;
            // Inside the box, 2 cm from the walls and the opening (x -0.45..-0.10, z -0.2..0.15),
            // entering through the open front below the ceiling.
            let front_y = cam.eye.y + dir.y * (0.5 - cam.eye.z) / dir.z;
            let in_box = dir.y > 0.0 && p.x.abs() < 0.48 && p.z.abs() < 0.48 && front_y < 0.99;
            let in_opening = p.x > -0.47 && p.x < -0.08 && p.z > -0.22 && p.z < 0.17;
            out.push((in_box && !in_opening).then_some(p));
        }
    }
    out
}

#[test]
fn default_render_writes_four_files_and_shows_colour_bleeding() {
    let out = temp_dir("default");
    let status = lpv().args(["render", "--width", "320", "--height", "180", "--out"]).arg(&out).output().unwrap();
    assert!(status.status.success(), "lpv render failed: {}", String::from_utf8_lossy(&status.stderr));
    for f in ["final.png", "direct.exr", "indirect.exr", "timings.json"] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let leftovers: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().starts_with('.'))
        .collect();
    assert!(leftovers.is_empty(), "partial files left: {leftovers:?}");

    let t: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("timings.json")).unwrap()).unwrap();
    assert_eq!(t["backend"], "vulkan");
    assert_eq!((t["width"].as_u64(), t["height"].as_u64()), (Some(320), Some(180)));
    assert!(t["device"].as_str().is_some_and(|d| !d.is_empty()));
    assert!(t["lpv_bytes"].as_u64().is_some_and(|b| b > 0));
    // The shadow map and the RSM are drawn once, in the untimed first frame: the sun and the
    // volume stay put (`lpv bench --redraw-light-maps` times them).
    for pass in ["shadow", "rsm"] {
        assert!(t["passes"].get(pass).is_none(), "{pass} timed although its view did not change: {t}");
    }
    for pass in ["gbuffer", "downsample", "inject", "propagate", "apply", "direct", "composite", "frame"] {
        let ms = t["passes"][pass].as_f64().unwrap_or_else(|| panic!("timings.json lacks passes.{pass}: {t}"));
        assert!(ms.is_finite() && ms >= 0.0, "{pass}: {ms}");
    }

    let png = image::open(out.join("final.png")).unwrap();
    assert_eq!((png.width(), png.height()), (320, 180));

    let (w, h, ind) = read_exr(&out.join("indirect.exr"));
    let (dw, dh, direct) = read_exr(&out.join("direct.exr"));
    assert_eq!((w, h, dw, dh), (320, 180, 320, 180));
    assert!(ind.iter().chain(&direct).all(|p| p.iter().all(|v| v.is_finite() && *v >= 0.0)));

    // The ceiling is lit only indirectly, and red light from the sunlit red wall reaches it.
    let pts = ceiling_points(w, h);
    for (p, d) in pts.iter().zip(&direct) {
        if let Some(p) = p {
            assert_eq!(*d, [0.0; 3], "ceiling point {p} receives direct light");
        }
    }
    let (left, right) = ceiling_halves(&pts, &ind);
    assert!(left.x > 1e-4, "left ceiling indirect {left}");
    // More red light on the red wall's side, as much as the path tracer puts there (its
    // reference, the same camera and size: 1.55x the right half's red, red 2.97x green): within
    // a fifth of both. Measured: 1.36x and 2.87x; 1.76x and 3.54x before the sweep emitted lobes
    // (docs/technique.md 4d); the propagation's light reached only the left half.
    let reference = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tools/reference/cornell/indirect.exr");
    let (rw, rh, ref_ind) = read_exr(&reference);
    assert_eq!((rw, rh), (w, h));
    let (ref_left, ref_right) = ceiling_halves(&pts, &ref_ind);
    let (ratio, ref_ratio) = (left.x / right.x, ref_left.x / ref_right.x);
    let (tint, ref_tint) = (left.x / left.y, ref_left.x / ref_left.y);
    println!("ceiling: left over right red {ratio:.3} (reference {ref_ratio:.3}), left red over green {tint:.3} ({ref_tint:.3})");
    assert!(
        (ratio / ref_ratio - 1.0).abs() < 0.2,
        "left half of the ceiling {left} against the right {right}: {ratio:.3}x red, the path tracer {ref_ratio:.3}x"
    );
    assert!(
        (tint / ref_tint - 1.0).abs() < 0.2,
        "left ceiling light {left}: red {tint:.3}x green, the path tracer {ref_tint:.3}x"
    );
    std::fs::remove_dir_all(&out).ok();
}

/// Mean indirect radiance of the ceiling points left (x < 0) and right of the middle.
fn ceiling_halves(pts: &[Option<Vec3>], ind: &[[f32; 3]]) -> (Vec3, Vec3) {
    let (mut left, mut right, mut nl, mut nr) = (Vec3::ZERO, Vec3::ZERO, 0, 0);
    for (p, c) in pts.iter().zip(ind) {
        let Some(p) = p else { continue };
        if p.x < 0.0 {
            left += Vec3::from(*c);
            nl += 1;
        } else {
            right += Vec3::from(*c);
            nr += 1;
        }
    }
    assert!(nl > 200 && nr > 200, "ceiling pixels: {nl} left, {nr} right");
    (left / nl as f32, right / nr as f32)
}

/// A failing command: non-zero exit, one line on stderr that names the problem, no panic,
/// no files.
fn assert_one_line_failure(args: &[&str], env: &[(&str, &str)], needle: &str) {
    let out = temp_dir(&needle.replace(' ', "_"));
    let mut cmd = lpv();
    cmd.args(args).arg("--out").arg(&out);
    for (k, v) in env {
        cmd.env(k, v);
    }
    let r = cmd.output().unwrap();
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(!r.status.success(), "{args:?} succeeded");
    assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: stderr is not one line:\n{err}");
    assert!(err.contains(needle), "{args:?}: '{err}' does not mention '{needle}'");
    assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
    assert!(!out.join("final.png").exists() && !out.join("timings.json").exists(), "{args:?} wrote output");
}

/// The catalogue of absurd settings (issue 15), the part clap refuses: values it cannot parse get
/// its own message (its first line names the value) and exit code 2; and an output folder that
/// cannot be made. The settings refused by lpv's checks are in
/// `settings_are_refused_before_the_scene_loads`.
#[test]
fn catalogue_of_absurd_settings() {
    let unparsed: &[(&[&str], &str)] = &[
        (&["--sun", "30,60,-1"], "invalid value '30,60,-1' for '--sun <SUN>'"),
        (&["--sun", "30,60,nan"], "invalid value '30,60,nan' for '--sun <SUN>'"),
        (&["--sun", "30,60,1e6"], "invalid value '30,60,1e6' for '--sun <SUN>'"),
        (&["--eye", "nan,0,0", "--target", "0,0,0"], "invalid value 'nan,0,0' for '--eye <EYE>'"),
        (&["--iterations", "-1"], "'-1'"),
    ];
    for (args, needle) in unparsed {
        let all: Vec<&str> = ["render", "cornell"].iter().chain(args.iter()).copied().collect();
        assert_usage_error(&all, &[needle]);
        let r = lpv().args(&all).output().unwrap();
        let first = String::from_utf8_lossy(&r.stderr).lines().next().unwrap_or_default().to_string();
        assert!(first.starts_with("error: ") && first.contains(needle), "{all:?}: {first}");
    }
    // An output folder that cannot be made: one line, and nothing half-written.
    let r = lpv()
        .args(["render", "cornell", "--width", "32", "--height", "18", "--out", "/proc/lpv-cannot"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        !r.status.success() && err.trim_end().lines().count() == 1 && err.contains("cannot create output folder"),
        "{err}"
    );
}

#[test]
fn unknown_scene_is_a_one_line_error() {
    assert_one_line_failure(&["render", "nosuchscene"], &[], "nosuchscene");
}

#[test]
fn zero_width_is_a_one_line_error() {
    assert_one_line_failure(&["render", "--width", "0"], &[], "0x720");
}

#[test]
fn absurd_settings_are_one_line_errors_that_name_the_setting_and_its_range() {
    assert_one_line_failure(&["render", "--grid", "1"], &[], "grid resolution 1 is out of range (2 to 256)");
    assert_one_line_failure(
        &["render", "--iterations", "100000"],
        &[],
        "100000 propagation iterations is out of range",
    );
    assert_one_line_failure(&["render", "--frames", "0"], &[], "--frames 0 is out of range (1 to 10000)");
    assert_one_line_failure(&["render", "--frames", "100000"], &[], "--frames 100000 is out of range");
    assert_one_line_failure(&["render", "--max-cell", "0"], &[], "maximum cell size 0 m is out of range");
    assert_one_line_failure(&["render", "--eye", "0,0,1", "--target", "0,0,1"], &[], "same point");
    assert_one_line_failure(
        &["render", "--eye", "0,0,1", "--target", "0,0,0", "--fov", "180"],
        &[],
        "--fov 180 is out of range",
    );
    assert_one_line_failure(&["render", "--exposure", "-1"], &[], "--exposure");
    assert_one_line_failure(&["render", "--multiple-bounces", "on", "--occlusion", "off"], &[], "geometry volume");
    assert_one_line_failure(&["render", "--light-shift", "inf"], &[], "light shift inf cells is out of range");
}

/// A command line clap refuses: exit 2, clap's whole message on stderr (usage and hints), no
/// panic, nothing written.
fn assert_usage_error(args: &[&str], needles: &[&str]) {
    let r = lpv().args(args).output().unwrap();
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{args:?}: {err}");
    for needle in needles {
        assert!(err.contains(needle), "{args:?}: '{err}' does not mention '{needle}'");
    }
    assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
}

#[test]
fn parse_errors_print_clap_whole_message() {
    assert_usage_error(&["export", "cornell"], &["--out <OUT>", "Usage: lpv export"]);
    assert_usage_error(&["render", "--preset", "best"], &["'best'", "[possible values: default, paper]"]);
    assert_usage_error(&["render", "--occlusion", "maybe"], &["'maybe'", "[possible values: on, off]"]);
    assert_usage_error(&["render", "--width", "abc"], &["'abc'", "--width"]);
    assert_usage_error(&["rendr"], &["similar subcommand exists: 'render'"]);
    assert_usage_error(&["render", "--frame", "2"], &["--frames"]);
}

#[test]
fn lpv_alone_prints_the_usage_with_its_commands() {
    let r = lpv().output().unwrap();
    let text = format!("{}{}", String::from_utf8_lossy(&r.stdout), String::from_utf8_lossy(&r.stderr));
    assert_eq!(r.status.code(), Some(2), "{text}");
    for needle in ["Usage: lpv <COMMAND>", "Commands:", "render", "bench", "compare", "export"] {
        assert!(text.contains(needle), "'{needle}' missing from:\n{text}");
    }
}

/// A broken glTF file: loading it is an error naming the file.
fn broken_gltf(name: &str) -> PathBuf {
    let dir = temp_dir(name);
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("broken.gltf");
    std::fs::write(
        &path,
        "{\"asset\": {\"version\": \"2.0\"}, \"buffers\": [{\"uri\": \"gone.bin\", \"byteLength\": 12}]",
    )
    .unwrap();
    path
}

#[test]
fn settings_are_refused_before_the_scene_loads() {
    // The scene is broken; the refused setting must be the error all the same.
    let scene = broken_gltf("before-load");
    let scene = scene.to_str().unwrap();
    for (args, needle) in [
        (&["--grid", "300"][..], "grid resolution 300"),
        (&["--iterations", "5000"], "5000 propagation iterations"),
        (&["--max-cell", "-1"], "maximum cell size -1 m"),
        (&["--width", "0"], "image size 0x720"),
        (&["--multiple-bounces", "on", "--occlusion", "off"], "geometry volume"),
        (&["--multiple-bounces", "on"], "need the propagation transport"),
        (&["--sweep-bins", "3"], "sweep bins 3 per cube-face side"),
        (&["--lookup-offset", "5"], "lookup offset 5 cells"),
        (&["--cascades", "0"], "--cascades 0 is out of range (1 to 8)"),
        (&["--cascades", "9"], "--cascades 9 is out of range (1 to 8)"),
        (&["--cascades", "2,3"], "--cascades takes one count for lpv render"),
        (&["--cascades", "3", "--cascade-blend", "20"], "cascade blend band 20 cells is out of range"),
        (&["--cascade-shift", "0.9"], "cascade view shift 0.9 is out of range"),
        (&["--frames", "0"], "--frames 0 is out of range"),
        (&["--eye", "0,0,1", "--target", "0,0,1"], "same point"),
        (&["--eye", "0,0,1", "--target", "0,0,0", "--fov", "180"], "--fov 180 is out of range"),
        (&["--exposure", "0"], "--exposure 0 is out of range"),
        // The catalogue of absurd settings (issue 15).
        (&["--grid", "0"], "grid resolution 0 is out of range"),
        (&["--grid", "4096"], "grid resolution 4096 is out of range"),
        (&["--iterations", "1000000"], "1000000 propagation iterations is out of range"),
        (&["--width", "100000"], "image size 100000x720 is out of range"),
        (&["--height", "0"], "image size 1280x0 is out of range"),
        (&["--fov", "0", "--eye", "0,0.5,2", "--target", "0,0.5,0"], "--fov 0 is out of range"),
        (&["--exposure", "nan"], "--exposure NaN is out of range"),
        (&["--ssao", "on", "--ssao-radius", "nan"], "SSAO radius NaN cells is out of range"),
        (&["--fog", "-1"], "fog density -1 per metre is out of range"),
        (&["--vpl-budget", "0"], "VPL budget 0 is out of range"),
        (&["--cascades", "99"], "--cascades 99 is out of range"),
        (&["--probe", "0,0,0,nan"], "radius NaN is unusable"),
    ] {
        let mut full = vec!["render", scene];
        full.extend_from_slice(args);
        assert_one_line_failure(&full, &[], needle);
    }
}

#[test]
fn one_frame_renders_the_same_picture_as_many() {
    // Without the sweep's temporal jitter, which blends the frames (one frame is then one
    // jittered frame, docs/technique.md 4e).
    let run = |frames: &str| {
        let out = temp_dir(&format!("frames-{frames}"));
        let r = lpv()
            .args(["render", "--temporal", "0", "--width", "160", "--height", "90", "--frames", frames, "--out"])
            .arg(&out)
            .output()
            .unwrap();
        assert!(r.status.success(), "--frames {frames}: {}", String::from_utf8_lossy(&r.stderr));
        // Not a terminal: nothing on stderr, one summary line on stdout.
        assert!(r.stderr.is_empty(), "--frames {frames} printed on stderr: {}", String::from_utf8_lossy(&r.stderr));
        assert_eq!(String::from_utf8_lossy(&r.stdout).trim_end().lines().count(), 1);
        out
    };
    let (one, two) = (run("1"), run("2"));
    let t: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(one.join("timings.json")).unwrap()).unwrap();
    assert_eq!(t["frames"], 1);
    assert!(t["timing"].as_str().is_some_and(|s| s.contains("one frame")), "{t}");
    assert!(t["passes"]["frame"].as_f64().is_some_and(|f| f > 0.0), "{t}");
    let t2: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(two.join("timings.json")).unwrap()).unwrap();
    assert_eq!(t["exposure"], t2["exposure"], "one frame and two set the same exposure");
    for f in ["direct.exr", "indirect.exr"] {
        let (a, b) = (read_exr(&one.join(f)).2, read_exr(&two.join(f)).2);
        let diff = a.iter().zip(&b).flat_map(|(p, q)| (0..3).map(move |c| (p[c] - q[c]).abs())).fold(0.0f32, f32::max);
        let peak = b.iter().flatten().fold(0.0f32, |m, v| m.max(*v));
        assert!(peak > 0.0 && diff <= 1e-5 * peak, "{f}: one frame differs from two by {diff} (peak {peak})");
    }
    let png = |d: &Path| image::open(d.join("final.png")).unwrap().to_rgba8().into_raw();
    let (a, b) = (png(&one), png(&two));
    assert!(a.iter().zip(&b).all(|(x, y)| x.abs_diff(*y) <= 1), "final.png of one frame differs from two frames'");
    for d in [one, two] {
        std::fs::remove_dir_all(d).ok();
    }
}

#[test]
fn sponza_in_one_frame_writes_its_files_with_progress_on_a_terminal() {
    let sponza = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/scenes/sponza/Sponza.gltf");
    assert!(sponza.is_file(), "{} is missing: this test needs shared/ beside the repository", sponza.display());
    let out = temp_dir("sponza-progress");
    // `script` (util-linux) runs the command on a pseudo-terminal and copies what it prints.
    let cmd = format!(
        "{} render '{}' --frames 1 --sun 30,70 --out '{}'",
        env!("CARGO_BIN_EXE_lpv"),
        sponza.display(),
        out.display()
    );
    let r = Command::new("script").args(["-qec", &cmd, "/dev/null"]).env("WGPU_BACKEND", "vulkan").output();
    let r = r.expect("`script` (util-linux) runs the command on a terminal; install bsdutils");
    let text = String::from_utf8_lossy(&r.stdout);
    assert!(r.status.success(), "{text}");
    for f in ["final.png", "direct.exr", "indirect.exr", "timings.json"] {
        assert!(out.join(f).is_file(), "{f} missing:\n{text}");
    }
    for needle in ["loaded ", "Sponza.gltf", "building the renderer", "rendering", "1/1 frames", "wrote "] {
        assert!(text.contains(needle), "'{needle}' not shown on the terminal:\n{text}");
    }
    std::fs::remove_dir_all(&out).ok();
}

/// cornell_sun's folder, and a temporary folder `name` holding its buffer, with its glTF document
/// to change and write there.
fn cornell_sun_copy(name: &str) -> (PathBuf, PathBuf, serde_json::Value) {
    let src = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/scenes/cornell_sun");
    let dir = temp_dir(name);
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::copy(src.join("scene.bin"), dir.join("scene.bin")).unwrap();
    let doc = serde_json::from_str(&std::fs::read_to_string(src.join("scene.gltf")).unwrap()).unwrap();
    (src, dir, doc)
}

/// cornell_sun with a second camera placed before the file's own: `--camera N` is the file's
/// `cameras[N]`, whatever order the nodes come in.
fn two_camera_gltf() -> PathBuf {
    let (_, dir, mut doc) = cornell_sun_copy("two-cameras");
    let second =
        serde_json::json!({"name": "side", "type": "perspective", "perspective": {"yfov": 0.9, "znear": 0.01}});
    doc["cameras"].as_array_mut().unwrap().push(second);
    let nodes = doc["nodes"].as_array_mut().unwrap();
    nodes.push(serde_json::json!({"name": "side", "camera": 1, "translation": [1.5, 0.5, 0.5]}));
    let side = nodes.len() - 1;
    doc["scenes"][0]["nodes"].as_array_mut().unwrap().insert(0, serde_json::json!(side));
    let path = dir.join("two.gltf");
    std::fs::write(&path, serde_json::to_string(&doc).unwrap()).unwrap();
    path
}

#[test]
fn cameras_are_listed_and_picked_by_their_number_in_the_file() {
    let file = two_camera_gltf();
    let r = lpv().args(["render", file.to_str().unwrap(), "--list-cameras"]).output().unwrap();
    let text = String::from_utf8_lossy(&r.stdout);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 2, "{text}");
    assert!(lines[0].starts_with("0: cam0 at (0.000, 0.500, 1.950)"), "{text}");
    assert!(lines[1].starts_with("1: side at (1.500, 0.500, 0.500)"), "{text}");
    assert!(lines[1].contains("looking along (0.000, 0.000, -1.000)"), "{text}");
    // The picture from camera 1 is not the one from camera 0.
    let mean = |camera: &str| {
        let out = temp_dir(&format!("camera-{camera}"));
        let r = lpv()
            .args(["render", file.to_str().unwrap(), "--camera", camera, "--frames", "1"])
            .args(["--width", "64", "--height", "64", "--out"])
            .arg(&out)
            .output()
            .unwrap();
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        let t: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("timings.json")).unwrap()).unwrap();
        std::fs::remove_dir_all(&out).ok();
        t["exposure"].as_f64().unwrap()
    };
    assert_ne!(mean("0"), mean("1"));
    assert_one_line_failure(
        &["render", file.to_str().unwrap(), "--camera", "2"],
        &[],
        "--camera 2 is out of range (0 to 1",
    );
    std::fs::remove_dir_all(file.parent().unwrap()).ok();
}

#[test]
fn no_vulkan_adapter_is_a_one_line_error() {
    let missing = "/nonexistent/lpv-no-driver.json";
    assert_one_line_failure(
        &["render"],
        &[("VK_ICD_FILENAMES", missing), ("VK_DRIVER_FILES", missing)],
        "no GPU adapter",
    );
}

#[test]
fn broken_gltf_is_a_one_line_error() {
    let path = broken_gltf("broken-gltf");
    assert_one_line_failure(&["render", path.to_str().unwrap()], &[], "broken.gltf");
}

#[test]
fn export_writes_the_scene_as_rendered() {
    let out = temp_dir("export");
    let r = lpv().args(["export", "cornell", "--out"]).arg(&out).output().unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("scene.json")).unwrap()).unwrap();
    let scene = lpv_scene::Scene::builtin("cornell").unwrap();
    assert_eq!(doc["meshes"].as_array().unwrap().len(), scene.meshes.len());
    assert_eq!(doc["lights"][0]["type"], "directional");
    assert_eq!(doc["lights"][0]["irradiance"][0], 10.0);
    // Every PLY holds the mesh's vertices and triangles.
    for (m, entry) in scene.meshes.iter().zip(doc["meshes"].as_array().unwrap()) {
        let bytes = std::fs::read(out.join(entry["file"].as_str().unwrap())).unwrap();
        let header =
            String::from_utf8_lossy(&bytes[..bytes.windows(10).position(|w| w == b"end_header").unwrap()]).to_string();
        assert!(header.contains(&format!("element vertex {}", m.positions.len())), "{header}");
        assert!(header.contains(&format!("element face {}", m.indices.len() / 3)), "{header}");
        let body = bytes.len() - header.len() - "end_header\n".len();
        assert_eq!(body, m.positions.len() * 32 + m.indices.len() / 3 * 13);
    }
    std::fs::remove_dir_all(&out).ok();
}

#[test]
fn stability_reports_flicker_snapped_and_unsnapped() {
    let dir = temp_dir("stability");
    std::fs::create_dir_all(&dir).unwrap();
    let json = dir.join("flicker.json");
    let r = lpv()
        .args(["stability", "cornell", "--grid", "12", "--iterations", "6", "--frames", "5"])
        .args(["--width", "48", "--height", "27", "--json"])
        .arg(&json)
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let m: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(m["frames"], 5);
    let f = |k: &str| m[k].as_f64().unwrap_or_else(|| panic!("{k} missing in {m}"));
    let t = |k: &str| m["sun_turning"][k].as_f64().unwrap_or_else(|| panic!("sun_turning.{k} missing in {m}"));
    for v in [f("flicker_snapped"), f("flicker_unsnapped"), t("flicker_snapped"), t("flicker_unsnapped")] {
        assert!(v.is_finite() && v >= 0.0, "{m}");
    }
    assert!(f("flicker_unsnapped") > 0.0, "an unsnapped moving volume cannot give identical frames: {m}");
    std::fs::remove_dir_all(&dir).ok();
    for bad in [&["--frames", "1"][..], &["--sun-step", "nan"], &["--grid", "6"]] {
        let r = lpv().args(["stability", "cornell", "--width", "16", "--height", "16"]).args(bad).output().unwrap();
        assert_eq!(r.status.code(), Some(1), "{bad:?}");
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(err.trim().lines().count(), 1, "{bad:?}: {err}");
    }
}

/// `--debug cascades` writes cascades.png beside the other files: with three cascades, pixels of
/// the finest (red), of the next (green) and of the outermost (blue) all appear; timings.json
/// lists the three nested placements.
#[test]
fn debug_cascades_colours_each_pixel_by_its_cascade() {
    let out = temp_dir("debug-cascades");
    let r = lpv()
        .args(["render", "atrium", "--camera", "1", "--cascades", "3", "--debug", "cascades"])
        .args(["--width", "160", "--height", "90", "--frames", "1", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(r.status.success(), "render failed: {}", String::from_utf8_lossy(&r.stderr));
    assert!(String::from_utf8_lossy(&r.stdout).contains("cascades.png"));
    let img = image::open(out.join("cascades.png")).unwrap().to_rgb8();
    assert_eq!(img.dimensions(), (160, 90));
    let mut dominant = [0usize; 3];
    for p in img.pixels() {
        let c = p.0;
        let max = *c.iter().max().unwrap();
        if max > 40 {
            let i = c.iter().position(|&v| v == max).unwrap();
            if c.iter().filter(|&&v| v as u32 * 2 > max as u32).count() == 1 {
                dominant[i] += 1;
            }
        }
    }
    assert!(dominant.iter().all(|&n| n > 100), "pixels per cascade colour (r, g, b): {dominant:?}");
    let t: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("timings.json")).unwrap()).unwrap();
    let levels = t["cascades"].as_array().unwrap();
    assert_eq!(levels.len(), 3);
    let cell = |i: usize| levels[i]["cell_size"].as_f64().unwrap();
    assert!((cell(1) - 2.0 * cell(0)).abs() < 1e-6 && (cell(2) - 2.0 * cell(1)).abs() < 1e-6);
    assert_eq!(t["settings"]["cascades"], 3);
}

/// `--debug rsm-flux` (and the other views of the technique's inputs and volumes) writes the
/// view as a PNG of the image's size beside an unchanged final.png; the geometry volume's view
/// with occlusion off is refused in one line.
#[test]
fn render_writes_the_debug_views_of_the_rsm_and_the_volumes() {
    let out = temp_dir("debug-views");
    let views = ["rsm-flux", "rsm-normal", "rsm-depth", "volume", "geometry"];
    let mut cmd = lpv();
    cmd.args(["render", "cornell", "--width", "96", "--height", "64", "--out"]).arg(&out);
    for v in views {
        cmd.args(["--debug", v]);
    }
    let r = cmd.output().unwrap();
    assert!(r.status.success(), "render failed: {}", String::from_utf8_lossy(&r.stderr));
    let plain = temp_dir("debug-views-plain");
    let p = lpv().args(["render", "cornell", "--width", "96", "--height", "64", "--out"]).arg(&plain).output().unwrap();
    assert!(p.status.success());
    let final_png = image::open(out.join("final.png")).unwrap().to_rgb8();
    assert_eq!(final_png, image::open(plain.join("final.png")).unwrap().to_rgb8(), "the debug views changed final.png");
    let mut seen: Vec<image::RgbImage> = vec![final_png];
    for v in views {
        let img = image::open(out.join(format!("{v}.png"))).unwrap().to_rgb8();
        assert_eq!(img.dimensions(), (96, 64));
        // The square of 64 x 64 in the middle holds the view, the bars beside it are grey.
        assert_eq!(img.get_pixel(0, 32).0, [32, 32, 32], "{v}: no border");
        let colours: std::collections::HashSet<[u8; 3]> = img.pixels().map(|p| p.0).collect();
        assert!(colours.len() >= 3, "{v}: {} colours", colours.len());
        assert!(seen.iter().all(|o| *o != img), "{v} repeats another image");
        seen.push(img);
    }
    let bad = lpv()
        .args(["render", "cornell", "--width", "32", "--height", "18", "--occlusion", "off", "--debug", "geometry"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&bad.stderr);
    assert!(
        !bad.status.success() && stderr.contains("occlusion off") && stderr.trim().lines().count() == 1,
        "{stderr}"
    );
}

/// `--ssao on --debug ssao` writes the factor as ssao.png and times `render.ssao`;
/// `--debug gbuffer` writes each pixel's world position, normal and albedo: on cornell's
/// ceiling, where each pixel's camera ray meets the plane y = 1 and the normal points down.
#[test]
fn gbuffer_debug_images_are_where_the_camera_rays_meet_the_ceiling() {
    let out = temp_dir("gbuffer");
    let (w, h) = (96, 54);
    let r = lpv()
        .args(["render", "cornell", "--debug", "gbuffer", "--width", "96", "--height", "54", "--frames", "1", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(r.status.success(), "render failed: {}", String::from_utf8_lossy(&r.stderr));
    let stdout = String::from_utf8_lossy(&r.stdout);
    assert!(stdout.contains("position.exr, normal.exr, albedo.exr"), "{stdout}");
    let (position, normal, albedo) =
        (read_exr(&out.join("position.exr")), read_exr(&out.join("normal.exr")), read_exr(&out.join("albedo.exr")));
    assert_eq!((position.0, position.1, normal.0, albedo.1), (w, h, w, h));
    let mut on_ceiling = 0;
    for (i, expected) in ceiling_points(w, h).into_iter().enumerate() {
        let n = Vec3::from(normal.2[i]);
        if n == Vec3::ZERO {
            // The background: all three zero.
            assert!(position.2[i] == [0.0; 3] && albedo.2[i] == [0.0; 3] && expected.is_none(), "pixel {i}");
            continue;
        }
        assert!((n.length() - 1.0).abs() < 1e-3, "pixel {i}: normal {n}");
        assert!(
            albedo.2[i].iter().all(|&a| (0.0..=1.0).contains(&a)) && albedo.2[i][1] > 0.0,
            "pixel {i}: {:?}",
            albedo.2[i]
        );
        if let Some(p) = expected {
            let got = Vec3::from(position.2[i]);
            assert!(got.distance(p) < 2e-3, "pixel {i}: position {got}, the ray meets the ceiling at {p}");
            assert!(n.dot(Vec3::NEG_Y) > 0.999, "pixel {i}: ceiling normal {n}");
            on_ceiling += 1;
        }
    }
    assert!(on_ceiling > w * h / 20, "{on_ceiling} ceiling pixels");
}

/// `--debug volume-axes` writes the irradiance by axis, `n` wide and `6 n^2` high, finite and
/// not negative, some of it lit; without the sweep it is refused in one line.
#[test]
fn volume_axes_debug_image_is_the_volume_s_six_slots() {
    let out = temp_dir("volume-axes");
    let r = lpv()
        .args(["render", "cornell", "--grid", "8", "--debug", "volume-axes", "--width", "32", "--height", "18"])
        .args(["--frames", "1", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(r.status.success(), "render failed: {}", String::from_utf8_lossy(&r.stderr));
    let (w, h, axes) = read_exr(&out.join("volume_axes.exr"));
    assert_eq!((w, h), (8, 6 * 8 * 8));
    assert!(axes.iter().flatten().all(|v| v.is_finite() && *v >= 0.0));
    // Every slot lit somewhere: light travels every way in a closed box.
    for slot in axes.chunks(8 * 8 * 8) {
        assert!(slot.iter().any(|c| c[1] > 0.0), "a slot with no light");
    }
    let bad = lpv()
        .args(["render", "cornell", "--transport", "propagation", "--debug", "volume-axes", "--width", "32"])
        .args(["--height", "18"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&bad.stderr);
    assert!(
        !bad.status.success() && stderr.contains("--transport sweep") && stderr.trim().lines().count() == 1,
        "{stderr}"
    );
}

/// `lpv compare --ssao-mask` scores the occluded pixels; `--debug ssao` alone is refused.
#[test]
fn ssao_debug_image_timing_and_compare_mask() {
    let out = temp_dir("ssao");
    let r = lpv()
        .args(["render", "cornell", "--ssao", "on", "--ssao-radius", "3", "--debug", "ssao"])
        .args(["--width", "96", "--height", "54", "--frames", "2", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(r.status.success(), "render failed: {}", String::from_utf8_lossy(&r.stderr));
    let img = image::open(out.join("ssao.png")).unwrap().to_luma8();
    assert_eq!(img.dimensions(), (96, 54));
    let dark = img.pixels().filter(|p| p.0[0] < 192).count();
    assert!(dark > 50 && dark < 96 * 54 / 2, "{dark} occluded pixels");
    let t: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("timings.json")).unwrap()).unwrap();
    assert!(t.to_string().contains("ssao"), "no ssao pass timed: {t}");
    // The render against itself: no error on the occluded pixels.
    let c = lpv().args(["compare"]).arg(&out).arg(&out).arg("--ssao-mask").arg(out.join("ssao.png")).output().unwrap();
    let stdout = String::from_utf8_lossy(&c.stdout);
    assert!(c.status.success(), "compare failed: {}", String::from_utf8_lossy(&c.stderr));
    let line = stdout.lines().find(|l| l.starts_with("indirect_occluded")).expect("an occluded row");
    assert!(line.contains(" 0.0%"), "{line}");
    let bad = lpv().args(["render", "cornell", "--debug", "ssao", "--width", "32", "--height", "18"]).output().unwrap();
    let stderr = String::from_utf8_lossy(&bad.stderr);
    assert!(!bad.status.success() && stderr.contains("--ssao on") && stderr.trim().lines().count() == 1, "{stderr}");
}

/// `--ssgi on --debug ssgi` writes the screen-space light as ssgi.exr, which indirect.exr
/// includes, and times `render.ssgi`; `--debug ssgi` alone and a radius of 0 are refused.
#[test]
fn ssgi_debug_image_and_timing() {
    let out = temp_dir("ssgi");
    let r = lpv()
        .args(["render", "cornell-point", "--ssgi", "on", "--ssgi-radius", "0.75", "--debug", "ssgi"])
        .args(["--width", "192", "--height", "108", "--frames", "2", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(r.status.success(), "render failed: {}", String::from_utf8_lossy(&r.stderr));
    let (gi, indirect) = (read_exr(&out.join("ssgi.exr")).2, read_exr(&out.join("indirect.exr")).2);
    let lit = gi.iter().filter(|c| c[1] > 0.0).count();
    assert!(lit > 50 && lit < 192 * 108 / 2, "{lit} pixels gather light");
    assert!(gi.iter().zip(&indirect).all(|(g, i)| (0..3).all(|c| g[c] >= 0.0 && g[c] <= i[c] * (1.0 + 1e-6))));
    let t: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("timings.json")).unwrap()).unwrap();
    assert!(t["passes"]["ssgi"].as_f64().is_some_and(|ms| ms >= 0.0), "no ssgi pass timed: {t}");
    for args in [&["--debug", "ssgi"][..], &["--ssgi", "on", "--ssgi-radius", "0"]] {
        let bad = lpv().args(["render", "cornell", "--width", "32", "--height", "18"]).args(args).output().unwrap();
        let stderr = String::from_utf8_lossy(&bad.stderr);
        assert!(!bad.status.success() && stderr.contains("SSGI") | stderr.contains("--ssgi on"), "{stderr}");
        assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
    }
}

/// `--glossy on` writes specular.exr (finite, not negative, some light in it) and times
/// `render.glossy`; off, no specular.exr; a march length out of range is refused in one line.
#[test]
fn glossy_writes_specular_exr_and_times_its_pass() {
    let out = temp_dir("glossy");
    let r = lpv()
        .args(["render", "cornell", "--glossy", "on", "--width", "64", "--height", "36", "--frames", "2", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(r.status.success(), "render failed: {}", String::from_utf8_lossy(&r.stderr));
    let (w, h, spec) = read_exr(&out.join("specular.exr"));
    assert_eq!((w, h), (64, 36));
    assert!(spec.iter().flatten().all(|v| v.is_finite() && *v >= 0.0));
    assert!(spec.iter().filter(|c| c[1] > 0.0).count() > 64 * 36 / 4, "little specular light");
    let t: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("timings.json")).unwrap()).unwrap();
    assert!(t["passes"]["glossy"].as_f64().is_some(), "no glossy pass timed: {t}");
    let off = temp_dir("glossy-off");
    let r = lpv()
        .args(["render", "cornell", "--width", "32", "--height", "18", "--frames", "1", "--out"])
        .arg(&off)
        .output()
        .unwrap();
    assert!(r.status.success() && !off.join("specular.exr").exists());
    let bad = lpv().args(["render", "cornell", "--glossy", "on", "--glossy-cells", "40"]).output().unwrap();
    let stderr = String::from_utf8_lossy(&bad.stderr);
    assert!(!bad.status.success() && stderr.contains("glossy") && stderr.trim().lines().count() == 1, "{stderr}");
}

/// `--fog D` writes fog.exr (not negative, light in the sun's beam) and fog_transmittance.exr
/// (exp(-D length) within 0 and 1) and times `render.fog`; bad densities and albedos are
/// refused in one line.
#[test]
fn fog_writes_its_images_and_times_its_pass() {
    let out = temp_dir("fog");
    let r = lpv()
        .args(["render", "cornell", "--fog", "1.5", "--fog-albedo", "0.9,0.8,0.7", "--fog-steps", "8"])
        .args(["--width", "64", "--height", "36", "--frames", "2", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(r.status.success(), "render failed: {}", String::from_utf8_lossy(&r.stderr));
    let (_, _, fog) = read_exr(&out.join("fog.exr"));
    let (_, _, t) = read_exr(&out.join("fog_transmittance.exr"));
    assert!(fog.iter().flatten().all(|v| v.is_finite() && *v >= 0.0));
    assert!(fog.iter().filter(|c| c[0] > 0.0).count() > 64 * 36 / 4, "little light in the fog");
    // Cornell is 1.1 m across: every ray crosses less than sqrt(3) 1.1 m of fog.
    let least = (-1.5f32 * 1.1 * 3f32.sqrt()).exp();
    assert!(t.iter().all(|c| c[0] >= least * 0.999 && c[0] <= 1.0), "transmittance out of range");
    let timings: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("timings.json")).unwrap()).unwrap();
    assert!(timings["passes"]["fog"].as_f64().is_some(), "no fog pass timed: {timings}");
    for args in
        [&["--fog", "-1"][..], &["--fog", "1", "--fog-albedo", "0.5,0.5"], &["--fog", "1", "--fog-albedo", "1.5"]]
    {
        let bad = lpv().args(["render", "cornell", "--width", "32", "--height", "18"]).args(args).output().unwrap();
        let stderr = String::from_utf8_lossy(&bad.stderr);
        assert!(!bad.status.success() && stderr.contains("fog"), "{args:?}: {stderr}");
        assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
    }
}

/// `--probe X,Y,Z,R` (repeatable) captures and applies probes, timed as `probes`; malformed or
/// unusable probes are refused in one line.
#[test]
fn probes_from_the_command_line() {
    let out = temp_dir("probes");
    let r = lpv()
        .args(["render", "cornell", "--probe", "0,0.5,0,0.4", "--probe", "0.2,0.3,-0.2,0.3", "--debug", "probes"])
        .args(["--width", "64", "--height", "36", "--frames", "2", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(r.status.success(), "render failed: {}", String::from_utf8_lossy(&r.stderr));
    let t: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("timings.json")).unwrap()).unwrap();
    assert!(t["passes"]["probes"].as_f64().is_some(), "no probes pass timed: {t}");
    let (_, _, added) = read_exr(&out.join("probes.exr"));
    assert!(added.iter().flatten().all(|v| v.is_finite()) && added.iter().any(|c| c[1] != 0.0), "probes.exr is empty");
    let r = lpv().args(["render", "cornell", "--width", "32", "--height", "18", "--debug", "probes"]).output().unwrap();
    let stderr = String::from_utf8_lossy(&r.stderr);
    assert!(!r.status.success() && stderr.contains("needs probes") && stderr.trim().lines().count() == 1, "{stderr}");
    for bad in ["1,2,3", "a,b,c,d", "0,0,0,-1", "0,0,0,inf"] {
        let r = lpv().args(["render", "cornell", "--width", "32", "--height", "18", "--probe", bad]).output().unwrap();
        let stderr = String::from_utf8_lossy(&r.stderr);
        assert!(!r.status.success() && stderr.contains("probe"), "{bad}: {stderr}");
        assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
    }
}

/// `lpv view` in its scripted mode (run under Xvfb by scripts/test.sh): the screenshot has the
/// window's size, is not blank, shows the settings panel beside the image, and a setting
/// changed with --set changes the image; unknown settings are refused in one line.
#[test]
fn view_renders_scripted_frames_into_a_screenshot() {
    let out = temp_dir("view");
    std::fs::create_dir_all(&out).unwrap();
    let shot = |name: &str, extra: &[&str]| {
        let path = out.join(name);
        let r = lpv()
            .args(["view", "cornell", "--frames", "3", "--width", "480", "--height", "270", "--screenshot"])
            .arg(&path)
            .args(extra)
            .output()
            .unwrap();
        assert!(r.status.success(), "lpv view failed: {}", String::from_utf8_lossy(&r.stderr));
        image::open(&path).unwrap().to_rgb8()
    };
    let a = shot("default.png", &["--set", "exposure=40"]);
    assert_eq!(a.dimensions(), (480, 270));
    let lum = |p: &image::Rgb<u8>| (p.0[0] as f64 + p.0[1] as f64 + p.0[2] as f64) / 3.0;
    let mean = a.pixels().map(lum).sum::<f64>() / (480.0 * 270.0);
    let var = a.pixels().map(|p| (lum(p) - mean).powi(2)).sum::<f64>() / (480.0 * 270.0);
    assert!(var > 100.0, "a blank screenshot (variance {var})");
    // The panel (left, egui's dark grey with text) and the image (right) differ.
    let region = |img: &image::RgbImage, x0: u32, x1: u32| {
        let mut s = 0.0;
        for y in 0..270 {
            for x in x0..x1 {
                s += lum(img.get_pixel(x, y));
            }
        }
        s / ((x1 - x0) * 270) as f64
    };
    assert!((region(&a, 0, 200) - region(&a, 300, 480)).abs() > 5.0, "no panel beside the image");
    let b = shot("no-occlusion.png", &["--set", "exposure=40", "--set", "occlusion=off"]);
    let diff: f64 = a.pixels().zip(b.pixels()).map(|(p, q)| (lum(p) - lum(q)).abs()).sum::<f64>();
    assert!(diff / (480.0 * 270.0) > 0.5, "turning occlusion off changed nothing ({diff})");
    let c = shot("orbit.png", &["--set", "exposure=40", "--orbit", "20"]);
    assert!(a.pixels().zip(c.pixels()).any(|(p, q)| p != q), "orbiting changed nothing");
    // Holding W flies the camera into the box.
    let d = shot("fly.png", &["--set", "exposure=40", "--hold", "w"]);
    assert!(a.pixels().zip(d.pixels()).filter(|(p, q)| p != q).count() > 1000, "flying changed nothing");
    // Each debug view shows something else than the image and than the other views.
    let image_area = |img: &image::RgbImage| -> Vec<u8> {
        let mut v = Vec::new();
        for y in 0..270 {
            for x in 262..480 {
                v.extend_from_slice(&img.get_pixel(x, y).0);
            }
        }
        v
    };
    let mut seen = vec![image_area(&a)];
    for view in ["direct", "indirect", "cascades", "rsm-flux", "rsm-normal", "rsm-depth", "volume", "geometry"] {
        let slice = if matches!(view, "volume" | "geometry") { "--set=slice=3" } else { "--set=cascade=0" };
        let img = shot(&format!("{view}.png"), &["--set", "exposure=40", "--set", &format!("view={view}"), slice]);
        let area = image_area(&img);
        for (k, other) in seen.iter().enumerate() {
            let differ = area.iter().zip(other).filter(|(p, q)| p != q).count();
            // Direct and indirect differ from the image on the sunlit strip alone (a few %).
            assert!(differ > area.len() / 100, "view {view} looks like view {k} ({differ} bytes differ)");
        }
        seen.push(area);
    }
    for (args, what) in [
        (&["--set", "bogus=1"][..], "bogus"),
        (&["--hold", "wx"][..], "fly key"),
        (&["--set", "view=nonsense"][..], "view=nonsense"),
        (&["--set", "grid=1"][..], "grid=1"),
    ] {
        let bad = lpv().args(["view", "cornell", "--frames", "1"]).args(args).output().unwrap();
        let stderr = String::from_utf8_lossy(&bad.stderr);
        assert!(
            !bad.status.success() && stderr.contains(what) && stderr.trim().lines().count() == 1,
            "{args:?}: {stderr}"
        );
    }
}

/// `lpv soak` (issue 15): a short run with the sun and camera moving finds no NaN, no error,
/// and host memory flat within 5 % past its first tenth (lavapipe's recompiles of shaders that
/// branched on uniform-buffer values grew it 2.6 MiB a frame at grids 16 and 32); its own
/// settings are checked first.
#[test]
fn soak_runs_clean_and_reports() {
    let dir = temp_dir("soak");
    std::fs::create_dir_all(&dir).unwrap();
    let json = dir.join("soak.json");
    let r = lpv()
        .args(["soak", "cornell", "--frames", "40", "--samples", "20", "--grid", "8", "--max-growth", "5"])
        .arg("--json")
        .arg(&json)
        .output()
        .unwrap();
    let (out, err) = (String::from_utf8_lossy(&r.stdout), String::from_utf8_lossy(&r.stderr));
    assert!(r.status.success(), "{out}\n{err}");
    assert!(out.contains("non-finite texels: 0") && out.contains("validation errors: 0"), "{out}");
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(v["frames"], 40);
    assert_eq!(v["non_finite_texels"], 0);
    assert_eq!(v["validation_errors"], 0);
    let samples = v["samples"].as_array().unwrap();
    assert_eq!(samples.len(), 20);
    assert_eq!(samples.last().unwrap()["frame"], 40);
    // Every texture the frame writes is searched: the direct light and the volume's at least.
    let textures = v["non_finite_by_texture"].as_object().unwrap();
    assert!(textures.contains_key("direct") && textures.contains_key("cascade 0 volume r"), "{textures:?}");
    assert!(samples.iter().all(|s| s["host_bytes"].as_u64().unwrap_or(0) > 0), "{samples:?}");
    for bad in [
        (&["soak", "cornell", "--frames", "0"][..], "--frames 0 is out of range"),
        (&["soak", "cornell", "--samples", "1"][..], "--samples 1 is out of range"),
        (&["soak", "cornell", "--max-growth", "nan"][..], "--max-growth NaN is out of range"),
        (&["soak", "cornell", "--grid", "0"][..], "grid resolution 0 is out of range"),
    ] {
        let r = lpv().args(bad.0).output().unwrap();
        let err = String::from_utf8_lossy(&r.stderr);
        assert!(!r.status.success() && err.trim_end().lines().count() == 1 && err.contains(bad.1), "{bad:?}: {err}");
    }
}

/// cornell_sun with 300 spot lights (a 20 x 15 grid under the ceiling, pointing down): the 24 of
/// most flux get RSMs, the other 276 are deferred lights, with a one-line warning; before, the
/// scene was refused.
#[test]
fn a_scene_with_300_spot_lights_renders_past_the_rsm_budget() {
    let (src, dir, mut doc) = cornell_sun_copy("300-spots");
    let mut added = Vec::new();
    for i in 0..300 {
        let (x, z) = ((i % 20) as f64 * 0.045 - 0.43, (i / 20) as f64 * 0.06 - 0.42);
        // A little brighter to the left: the flux decides which 24 get RSMs.
        let intensity = 0.2 + 0.01 * (i % 20) as f64;
        let lights = doc["extensions"]["KHR_lights_punctual"]["lights"].as_array_mut().unwrap();
        lights.push(serde_json::json!({"name": format!("lamp{i}"), "type": "spot", "intensity": intensity,
            "range": 1.2, "spot": {"innerConeAngle": 0.3, "outerConeAngle": 0.6}}));
        let light = lights.len() - 1;
        let nodes = doc["nodes"].as_array_mut().unwrap();
        // -90 degrees about x: the spot's -z axis to -y.
        nodes.push(serde_json::json!({"name": format!("lamp{i}"), "translation": [x, 0.95, z],
            "rotation": [-std::f64::consts::FRAC_1_SQRT_2, 0.0, 0.0, std::f64::consts::FRAC_1_SQRT_2],
            "extensions": {"KHR_lights_punctual": {"light": light}}}));
        added.push(nodes.len() - 1);
    }
    doc["scenes"][0]["nodes"].as_array_mut().unwrap().extend(added.into_iter().map(|n| serde_json::json!(n)));
    let file = dir.join("spots.gltf");
    std::fs::write(&file, serde_json::to_string(&doc).unwrap()).unwrap();
    let direct_mean = |scene: &Path, name: &str| {
        let out = dir.join(name);
        let r = lpv()
            .args(["render", scene.to_str().unwrap(), "--frames", "1", "--width", "64", "--height", "64", "--out"])
            .arg(&out)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&r.stderr).to_string();
        assert!(r.status.success(), "{err}");
        let (_, _, px) = read_exr(&out.join("direct.exr"));
        (px.iter().map(|p| p[0] as f64).sum::<f64>() / px.len() as f64, err)
    };
    let (plain, plain_err) = direct_mean(&src.join("scene.gltf"), "plain");
    assert!(!plain_err.contains("past the budget"), "{plain_err}");
    let (lit, err) = direct_mean(&file, "spots");
    let warning: Vec<&str> = err.lines().filter(|l| l.contains("past the budget")).collect();
    assert_eq!(warning.len(), 1, "{err}");
    assert!(
        warning[0].starts_with("warning: 276 of the scene's 300 spot and point lights are past the budget of 24 RSMs"),
        "{err}"
    );
    assert!(lit > plain * 1.2, "the spots add too little direct light: {lit} against {plain} without them");
    std::fs::remove_dir_all(&dir).ok();
}
