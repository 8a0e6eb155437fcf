//! Renders against path-traced references: cornell_sun (../shared/scenes/cornell_sun) and the
//! built-in scenes (tools/reference/), the figures of docs/results.md, guarded.

use std::path::PathBuf;
use std::process::Command;

fn shared_scene() -> PathBuf {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/scenes/cornell_sun");
    assert!(
        p.join("scene.gltf").is_file(),
        "{} is missing: the accuracy tests need shared/ beside the repository",
        p.display()
    );
    p
}

/// The indirect relative MAE recorded in docs/results.md ("No light shift") for the defaults
/// (32^3, the sweep transport with 4 bins per face side and its temporal jitter, geometry
/// volume, no light shift, the lookup half a cell out over the cells in front weighed by the
/// surfaces in the cells, read by axis; 0.224 with the half-cell light shift, 0.225 with it and
/// without the surfaces).
const RECORDED_INDIRECT_REL_MAE: f64 = 0.198;

#[test]
fn cornell_sun_matches_the_path_tracer() {
    let scene = shared_scene();
    let out = std::env::temp_dir().join(format!("lpv-accuracy-{}", std::process::id()));
    let lpv = env!("CARGO_BIN_EXE_lpv");
    let r = Command::new(lpv)
        .env("WGPU_BACKEND", "vulkan")
        .arg("render")
        .arg(scene.join("scene.gltf"))
        .args(["--width", "256", "--height", "256", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(r.status.success(), "render failed: {}", String::from_utf8_lossy(&r.stderr));
    let c = Command::new(lpv).arg("compare").arg(&out).arg(scene.join("reference")).arg("--json").output().unwrap();
    assert!(c.status.success(), "compare failed: {}", String::from_utf8_lossy(&c.stderr));
    let m: serde_json::Value = serde_json::from_slice(&c.stdout).unwrap();
    println!("{m}");
    let f = |k: &str, f: &str| m[k][f].as_f64().unwrap_or_else(|| panic!("{k}.{f} missing in {m}"));
    let e = |k: &str| m[k]["energy"]["luminance"].as_f64().unwrap();

    // Units, camera, light and shadow conventions: against the pixel-centre reference.
    assert!((0.97..=1.03).contains(&e("direct_center")), "direct energy ratio {}", e("direct_center"));
    assert!(f("direct_center", "rel_mae") <= 0.06, "direct rel MAE {}", f("direct_center", "rel_mae"));
    // No unit or 1/pi error in the indirect light, and no NaN anywhere; issue 10's bounds: the
    // energy within 0.8 to 1.25, directly lit pixels at most 1.3x, the MAE at most 70 %.
    assert!((0.8..=1.25).contains(&e("indirect")), "indirect energy ratio {}", e("indirect"));
    assert!(e("indirect_on_lit") <= 1.3, "indirect on lit pixels {}", e("indirect_on_lit"));
    assert!(f("indirect", "rel_mae") <= 0.7, "indirect rel MAE {}", f("indirect", "rel_mae"));
    assert_eq!(m["indirect"]["non_finite"], 0);
    assert_eq!(m["direct"]["non_finite"], 0);
    // LPV is an approximation: guard the recorded error, do not let it grow.
    let mae = f("indirect", "rel_mae");
    assert!(
        mae <= RECORDED_INDIRECT_REL_MAE + 0.05,
        "indirect rel MAE {mae:.3} rose more than 5 points above the recorded {RECORDED_INDIRECT_REL_MAE}"
    );
    // Issue 23: what a person sees, guarded at the recorded figures (docs/results.md, "No light
    // shift"): FLIP of the picture 0.270, band-pass error of the indirect light 0.099 (0.279 and
    // 0.127 with the half-cell light shift, 0.278 and 0.130 with it and without the surfaces;
    // read from two SH bands: 0.367 and 0.148).
    let p = &m["perceptual"];
    let (flip, band) = (p["picture_flip"].as_f64().unwrap(), p["indirect_bandpass"].as_f64().unwrap());
    assert!(flip <= 0.270 + 0.02, "picture FLIP {flip:.3} rose above the recorded 0.270");
    assert!(band <= 0.099 + 0.01, "indirect band-pass error {band:.3} rose above the recorded 0.099");
    assert!(out.join("error_indirect.png").is_file() && out.join("error_direct.png").is_file());
    assert!(out.join("error_bandpass.exr").is_file(), "lpv compare wrote no error_bandpass.exr");
    std::fs::remove_dir_all(&out).ok();
}

/// Renders `args` at the reference's size and returns `lpv compare --json` against `reference`.
fn render_and_compare(name: &str, args: &[&str], reference: &std::path::Path) -> serde_json::Value {
    render_and_compare_region(name, args, reference, "0,0,1,1")
}

/// [`render_and_compare`] with `lpv compare --region REGION` (`indirect_in_region`).
fn render_and_compare_region(
    name: &str,
    args: &[&str],
    reference: &std::path::Path,
    region: &str,
) -> serde_json::Value {
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(reference.join("meta.json")).unwrap()).unwrap();
    let (w, h) = (meta["width"].to_string(), meta["height"].to_string());
    let out = std::env::temp_dir().join(format!("lpv-accuracy-{name}-{}", std::process::id()));
    let lpv = env!("CARGO_BIN_EXE_lpv");
    let r = Command::new(lpv)
        .env("WGPU_BACKEND", "vulkan")
        .arg("render")
        .args(args)
        .args(["--width", &w, "--height", &h, "--frames", "10", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(r.status.success(), "render failed: {}", String::from_utf8_lossy(&r.stderr));
    let c = Command::new(lpv)
        .arg("compare")
        .arg(&out)
        .arg(reference)
        .args(["--json", "--region", region])
        .output()
        .unwrap();
    assert!(c.status.success(), "compare failed: {}", String::from_utf8_lossy(&c.stderr));
    std::fs::remove_dir_all(&out).ok();
    serde_json::from_slice(&c.stdout).unwrap()
}

fn builtin_reference(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tools/reference").join(name)
}

/// Direct light against a pixel-averaged reference (no pixel-centre one here): units and
/// conventions within a few percent; the indirect error guarded at its recorded figure.
fn guard_builtin(m: &serde_json::Value, recorded_indirect_mae: f64) {
    println!("{m}");
    let e = m["direct"]["energy"]["luminance"].as_f64().unwrap();
    let mae = m["direct"]["rel_mae"].as_f64().unwrap();
    assert!((0.95..=1.1).contains(&e), "direct energy ratio {e}");
    assert!(mae <= 0.12, "direct rel MAE {mae}");
    assert_eq!(m["indirect"]["non_finite"], 0);
    let imae = m["indirect"]["rel_mae"].as_f64().unwrap();
    assert!(
        imae <= recorded_indirect_mae + 0.05,
        "indirect rel MAE {imae:.3} rose more than 5 points above {recorded_indirect_mae}"
    );
}

#[test]
fn builtin_cornell_against_its_reference() {
    let m = render_and_compare("cornell", &["cornell"], &builtin_reference("cornell"));
    guard_builtin(&m, 0.40);
    let e = m["indirect"]["energy"]["luminance"].as_f64().unwrap();
    assert!((0.5..=2.0).contains(&e), "indirect energy ratio {e}");
    // The bounce light reaches across the box (issue 10): each of the middle three fifths of
    // the width, which the box spans, within 0.5x to 2x of the path tracer's.
    let cols = &m["indirect_columns"];
    for i in 1..4 {
        let (ours, reference) = (cols["ours"][i].as_f64().unwrap(), cols["reference"][i].as_f64().unwrap());
        assert!((0.5..=2.0).contains(&(ours / reference)), "fifth {}: {ours} vs the path tracer's {reference}", i + 1);
    }
}

#[test]
fn builtin_atrium_against_its_reference() {
    // The shaded gallery: without occlusion LPV's leaks through the gallery roof, thinner than a
    // cell, dominate (7.49 with --preset paper); the geometry volume stops them (docs/results.md).
    let m = render_and_compare("atrium", &["atrium", "--camera", "1"], &builtin_reference("atrium"));
    guard_builtin(&m, 0.40);
    let e = m["indirect"]["energy"]["luminance"].as_f64().unwrap();
    assert!((0.67..=1.5).contains(&e), "indirect energy ratio {e}");
}

/// The box lit by a spot light and by a point light (issue 12) against their path-traced
/// references (tools/reference/cornell-spot and cornell-point, made with glTF's spot falloff):
/// direct energy within 3 %, indirect energy 0.67 to 1.5, and the indirect error guarded at its
/// recorded figure (spot 11.8 %, point 9.9 %, docs/results.md "No light shift"; 12.4 % and 9.0 %
/// with the half-cell light shift, 12.5 % and 9.1 % with it and without the surfaces, 18.9 % and
/// 14.5 % read from two SH bands).
#[test]
fn spot_and_point_lit_boxes_against_their_references() {
    for (name, recorded) in [("cornell-spot", 0.118), ("cornell-point", 0.099)] {
        let m = render_and_compare(name, &[name], &builtin_reference(name));
        println!("{name}: {m}");
        let e = m["direct"]["energy"]["luminance"].as_f64().unwrap();
        assert!((0.97..=1.03).contains(&e), "{name}: direct energy ratio {e}");
        let ie = m["indirect"]["energy"]["luminance"].as_f64().unwrap();
        assert!((0.67..=1.5).contains(&ie), "{name}: indirect energy ratio {ie}");
        assert_eq!(m["indirect"]["non_finite"], 0);
        let imae = m["indirect"]["rel_mae"].as_f64().unwrap();
        assert!(imae <= recorded + 0.05, "{name}: indirect rel MAE {imae:.3} rose more than 5 points above {recorded}");
    }
}

/// The held-out scenes (issue 23, part 5: references of our own that no default was tuned on;
/// tools/reference/README.md): the indirect energy within 0.1 of its recorded figure and the
/// MAE at most 5 points above it (docs/results.md, "No light shift": thin-wall's room A 0.978 and
/// 15.6 %, the atrium's courtyard 1.005 and 19.8 %, the room lit through its roof 0.978 and
/// 18.8 %; with the half-cell light shift 1.004 and 15.7 %, 1.003 and 21.9 %, 0.984 and 19.0 %;
/// with it and without the surfaces 1.003 and 15.7 %, 0.990 and 22.5 %, 1.080 and
/// 28.7 %; read from two SH bands 0.897 and 20.7 %, 0.924 and 21.8 %,
/// 1.055 and 38.2 %; the last 0.672 and 80.7 % before a lit roof's light stopped crossing the
/// roof). The same room with its box and pillar turned (docs/results.md, "The first moment of
/// the irradiance by axis"): 0.960 and 18.7 % (0.955 and 19.4 % before the first moment's term).
#[test]
fn held_out_scenes_against_their_references() {
    let scene = |file: &str| {
        let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tools/reference/scenes").join(file);
        p.to_str().unwrap().to_string()
    };
    let (roof, turned) = (scene("roof_room.gltf"), scene("roof_room_turned.gltf"));
    for (name, args, energy, mae) in [
        ("thin-wall-a", vec!["thin-wall", "--camera", "0"], 0.978, 0.156),
        ("atrium-courtyard", vec!["atrium", "--camera", "0"], 1.005, 0.198),
        ("roof-room", vec![roof.as_str()], 0.978, 0.188),
        ("roof-room-turned", vec![turned.as_str()], 0.960, 0.187),
    ] {
        let m = render_and_compare(name, &args, &builtin_reference(name));
        let e = m["indirect"]["energy"]["luminance"].as_f64().unwrap();
        let got = m["indirect"]["rel_mae"].as_f64().unwrap();
        println!("{name}: indirect energy {e:.3}, MAE {got:.3}");
        assert_eq!(m["indirect"]["non_finite"], 0);
        assert!((e - energy).abs() <= 0.1, "{name}: indirect energy {e:.3}, recorded {energy}");
        assert!(got <= mae + 0.05, "{name}: indirect rel MAE {got:.3} rose more than 5 points above {mae}");
    }
}

/// Three cascades on the atrium's shaded gallery (issue 11): no worse than one volume overall,
/// and better on the right 30 % of the image (the near wall and floor, which the finest cascade
/// lights). Recorded (tools/cascades.sh): overall 38.5 % -> 34.9 %, right 30 % 27.8 % -> 20.2 %,
/// with the plain lookup; with the lookup in front (issue 23; docs/results.md, "The picture"),
/// at 10 frames: one volume 41.0 % (right 34.6 %), three cascades 35.7 % (right 27.0 %): the
/// near wall lies in the back halves of the finest cascade's cells, whose cells behind it had
/// given it a tenth of its light. With the sweep's own light occluded in the bins it faces away
/// from (issue 23, a lit roof's light through the roof): one volume 39.3 % (right 33.2 %), three
/// cascades 36.2 % (right 29.1 %); with each face taking the blocking of the surfaces that
/// cross it and the sweep emitting lobes (issue 23): one volume 26.5 % (right 17.1 %), three
/// cascades 24.1 % (right 14.8 %). Read by axis (issue 23): one volume 25.5 % (right 21.3 %),
/// three cascades 25.1 % (right 22.6 %): the near wall reads 1.18x and 1.21x the path tracer's
/// light, the head-on light of the field that two bands read at 3/4 (0.95x and 0.98x before),
/// and the finest cascade no longer wins there. Without the light shift (docs/results.md, "No
/// light shift"): one volume 22.6 % (right 18.8 %), three cascades 21.7 % (right 16.9 %), the
/// finest cascade ahead near the camera again. Guarded: three cascades no worse than one volume
/// overall, near the camera within two points of it, both at most two points above the record.
#[test]
fn three_cascades_against_one_volume_near_the_camera_in_the_atrium() {
    let reference = builtin_reference("atrium");
    let run = |cascades: &str| {
        let m = render_and_compare_region(
            &format!("atrium-cascades-{cascades}"),
            &["atrium", "--camera", "1", "--cascades", cascades],
            &reference,
            "0.7,0,1,1",
        );
        (m["indirect"]["rel_mae"].as_f64().unwrap(), m["indirect_in_region"]["rel_mae"].as_f64().unwrap())
    };
    let (one, one_near) = run("1");
    let (three, three_near) = run("3");
    println!("one volume {one:.3} (near {one_near:.3}), three cascades {three:.3} (near {three_near:.3})");
    assert!(three <= one + 0.005, "three cascades' indirect MAE {three:.3} is worse than one volume's {one:.3}");
    assert!(three_near <= one_near + 0.02, "near the camera: three cascades {three_near:.3}, one volume {one_near:.3}");
    assert!(three <= 0.237 && three_near <= 0.189, "three cascades rose above the recorded 21.7 % and 16.9 %");
}

fn lpv() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_lpv"));
    c.env("WGPU_BACKEND", "vulkan");
    c
}

fn mean_indirect_luminance(dir: &std::path::Path) -> f64 {
    let path = dir.join("indirect.exr");
    let img = exr::prelude::read_first_rgba_layer_from_file(
        &path,
        |res, _| (res.width(), vec![0.0f64; res.width() * res.height()]),
        |(w, px), pos, (r, g, b, _a): (f32, f32, f32, f32)| {
            px[pos.y() * *w + pos.x()] = 0.2126 * r as f64 + 0.7152 * g as f64 + 0.0722 * b as f64
        },
    )
    .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    let px = &img.layer_data.channel_data.pixels.1;
    px.iter().sum::<f64>() / px.len() as f64
}

/// Leak = mean indirect luminance seen from room B / seen from room A of `thin-wall`.
fn thin_wall_leak(name: &str, args: &[&str]) -> (f64, f64, f64) {
    let mut rooms = [0.0; 2];
    for (camera, room) in rooms.iter_mut().enumerate() {
        let out = std::env::temp_dir().join(format!("lpv-thin-wall-{name}-{camera}-{}", std::process::id()));
        let r = lpv()
            .args(["render", "thin-wall", "--camera", &camera.to_string()])
            .args(["--width", "160", "--height", "90", "--frames", "10"])
            .args(args)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        *room = mean_indirect_luminance(&out);
        std::fs::remove_dir_all(&out).ok();
    }
    assert!(rooms[0] > 1e-4, "{name}: room A shows no indirect light ({})", rooms[0]);
    (rooms[1] / rooms[0], rooms[0], rooms[1])
}

/// cornell_sun's indirect energy ratio and relative MAE against the path tracer.
fn cornell_sun_indirect(name: &str, args: &[&str]) -> (f64, f64) {
    let scene = shared_scene();
    let gltf = scene.join("scene.gltf").to_string_lossy().into_owned();
    let all: Vec<&str> = std::iter::once(gltf.as_str()).chain(args.iter().copied()).collect();
    let m = render_and_compare(name, &all, &scene.join("reference"));
    (m["indirect"]["energy"]["luminance"].as_f64().unwrap(), m["indirect"]["rel_mae"].as_f64().unwrap())
}

/// What the defaults must show against `--preset paper` at the same grid and iterations, all
/// measured in this one run (docs/results.md has the full table).
#[test]
fn defaults_beat_the_paper_preset() {
    let paper = ["--preset", "paper"];
    let (leak_paper, ..) = thin_wall_leak("paper", &paper);
    let (leak, room_a, room_b) = thin_wall_leak("default", &[]);
    let (energy_paper, mae_paper) = cornell_sun_indirect("paper", &paper);
    let (energy, mae) = cornell_sun_indirect("default", &[]);
    let json = std::env::temp_dir().join(format!("lpv-stability-{}.json", std::process::id()));
    let r = lpv()
        .args(["stability", "cornell", "--frames", "24", "--width", "160", "--height", "90", "--json"])
        .arg(&json)
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    std::fs::remove_file(&json).ok();
    let (snapped, unsnapped) = (s["flicker_snapped"].as_f64().unwrap(), s["flicker_unsnapped"].as_f64().unwrap());
    println!(
        "thin-wall leak: default {leak:.4} (room A {room_a:.5}, room B {room_b:.6}), paper {leak_paper:.4}, ratio {:.3}",
        leak / leak_paper
    );
    println!(
        "cornell_sun indirect: default energy {energy:.3} MAE {mae:.3}, paper energy {energy_paper:.3} MAE {mae_paper:.3}, MAE ratio {:.3}",
        mae / mae_paper
    );
    println!(
        "flicker (cornell, 24 frames): snapped {snapped:.5}, unsnapped {unsnapped:.5}, {:.1}x",
        unsnapped / snapped
    );
    assert!(leak <= 0.25 * leak_paper, "leak {leak} is more than a quarter of the paper's {leak_paper}");
    // Issue 10: the sweep transport leaks no more than the propagation did (0.109).
    assert!(leak <= 0.109, "thin-wall leak {leak} above 0.109");
    // Issue 23: at most 0.01 (0.0034 before each face took only the blocking of the surfaces
    // that cross it and the sweep emitted lobes; 0.0093 since).
    assert!(leak <= 0.01, "thin-wall leak {leak} above issue 23's 0.01");
    assert!(mae <= 0.75 * mae_paper, "cornell_sun MAE {mae} is more than 3/4 of the paper's {mae_paper}");
    assert!((0.67..=1.5).contains(&energy), "cornell_sun indirect energy ratio {energy}");
    // Issue 23: in both phases no more flicker than the old defaults' (895db23: the volume moving
    // 0.0131 snapped and 0.392 unsnapped, the sun turning 0.0448 and 0.170); recorded 0.0059 and
    // 0.277, 0.0296 and 0.0476 (docs/results.md, "No light shift"). A snapped volume's
    // whole-cell moves once restarted the sweep's history and gave 0.026.
    let sun = &s["sun_turning"];
    let (sun_snapped, sun_unsnapped) =
        (sun["flicker_snapped"].as_f64().unwrap(), sun["flicker_unsnapped"].as_f64().unwrap());
    println!("flicker, the sun turning: snapped {sun_snapped:.5}, unsnapped {sun_unsnapped:.5}");
    assert!(snapped <= 0.0131, "snapped flicker {snapped} above the old defaults' 0.0131");
    assert!(unsnapped <= 0.392, "unsnapped flicker {unsnapped} above the old defaults' 0.392");
    assert!(sun_snapped <= 0.0448, "flicker with the sun turning, snapped, {sun_snapped} above the old 0.0448");
    assert!(sun_unsnapped <= 0.170, "flicker with the sun turning, unsnapped, {sun_unsnapped} above the old 0.170");
    assert!(
        unsnapped >= 4.0 * snapped,
        "snapping cuts flicker only {:.2}x ({snapped} vs {unsnapped})",
        unsnapped / snapped
    );
}

/// Issue 13's bar for SSGI: on cornell_sun, the volume plus SSGI at its default radius is no
/// worse than the volume alone by relative MAE, and better on the directly lit pixels, where
/// the near field the grid cannot hold is brightest (docs/results.md "SSGI").
#[test]
fn ssgi_helps_cornell_sun_on_the_directly_lit_pixels() {
    let scene = shared_scene();
    let gltf = scene.join("scene.gltf").to_string_lossy().into_owned();
    let off = render_and_compare("ssgi-off", &[&gltf], &scene.join("reference"));
    let on = render_and_compare("ssgi-on", &[&gltf, "--ssgi", "on"], &scene.join("reference"));
    let mae = |m: &serde_json::Value, key: &str| m[key]["rel_mae"].as_f64().unwrap();
    println!(
        "indirect MAE off {:.4} on {:.4}; on the lit pixels off {:.4} on {:.4}",
        mae(&off, "indirect"),
        mae(&on, "indirect"),
        mae(&off, "indirect_on_lit"),
        mae(&on, "indirect_on_lit")
    );
    assert!(mae(&on, "indirect") <= mae(&off, "indirect"), "SSGI raised the indirect error");
    assert!(
        mae(&on, "indirect_on_lit") < mae(&off, "indirect_on_lit") - 0.01,
        "SSGI did not lower the error on the lit pixels by a point"
    );
    assert_eq!(on["indirect"]["non_finite"], 0);
}
