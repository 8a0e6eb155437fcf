//! The `lpv` binary as a user runs it: the default render and what it must show, and bad input.

use glam::{Vec3, Vec4};
use std::path::{Path, PathBuf};
use std::process::Command;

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

fn read_exr(path: &Path) -> (usize, usize, Vec<[f32; 3]>) {
    let img = exr::prelude::read_first_rgba_layer_from_file(
        path,
        |res, _| (res.width(), vec![[0.0f32; 3]; res.width() * res.height()]),
        |(w, px), pos, (r, g, b, _a): (f32, f32, f32, f32)| px[pos.y() * *w + pos.x()] = [r, g, b],
    )
    .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    let size = img.layer_data.size;
    (size.width(), size.height(), img.layer_data.channel_data.pixels.1)
}

/// Where each pixel's camera ray meets the inside of the ceiling (y = 1), if it sees it.
fn ceiling_points(width: usize, height: usize) -> Vec<Option<Vec3>> {
    let scene = lpv_scene::Scene::builtin("cornell").unwrap();
    let cam = &scene.cameras[0];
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
    let (mut left, mut right, mut nl, mut nr) = (Vec3::ZERO, Vec3::ZERO, 0, 0);
    for (p, (c, d)) in pts.iter().zip(ind.iter().zip(&direct)) {
        let Some(p) = p else { continue };
        assert_eq!(*d, [0.0; 3], "ceiling point {p} receives direct light");
        if p.x < 0.0 {
            left += Vec3::from(*c);
            nl += 1;
        } else {
            right += Vec3::from(*c);
            nr += 1;
        }
    }
    assert!(nl > 200 && nr > 200, "ceiling pixels: {nl} left, {nr} right");
    let (left, right) = (left / nl as f32, right / nr as f32);
    assert!(left.x > 1e-4, "left ceiling indirect {left}");
    assert!(left.x > 2.0 * right.x, "left half of the ceiling {left} is not redder than the right {right}");
    assert!(left.x > 1.2 * left.y, "left ceiling light {left} is not red-tinted");
    std::fs::remove_dir_all(&out).ok();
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

#[test]
fn unknown_scene_is_a_one_line_error() {
    assert_one_line_failure(&["render", "nosuchscene"], &[], "nosuchscene");
}

#[test]
fn zero_width_is_a_one_line_error() {
    assert_one_line_failure(&["render", "--width", "0"], &[], "0x720");
}

#[test]
fn unparsable_and_absurd_settings_are_one_line_errors() {
    assert_one_line_failure(&["render", "--width", "abc"], &[], "abc");
    assert_one_line_failure(&["render", "--grid", "1"], &[], "grid resolution 1");
    assert_one_line_failure(&["render", "--iterations", "100000"], &[], "100000");
    assert_one_line_failure(&["render", "--frames", "3"], &[], "--frames 3");
    assert_one_line_failure(&["render", "--frames", "100000"], &[], "--frames 100000");
    assert_one_line_failure(&["render", "--eye", "0,0,1", "--target", "0,0,1"], &[], "same point");
    assert_one_line_failure(&["render", "--eye", "0,0,1", "--target", "0,0,0", "--fov", "180"], &[], "field of view");
    assert_one_line_failure(&["render", "--exposure", "-1"], &[], "--exposure");
    assert_one_line_failure(&["render", "--multiple-bounces", "on", "--occlusion", "off"], &[], "geometry volume");
    assert_one_line_failure(&["render", "--light-shift", "inf"], &[], "inf");
    assert_one_line_failure(&["render", "--preset", "best"], &[], "best");
    assert_one_line_failure(&["render", "--occlusion", "maybe"], &[], "maybe");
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
    let dir = temp_dir("broken-gltf");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("broken.gltf");
    std::fs::write(
        &path,
        "{\"asset\": {\"version\": \"2.0\"}, \"buffers\": [{\"uri\": \"gone.bin\", \"byteLength\": 12}]",
    )
    .unwrap();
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
