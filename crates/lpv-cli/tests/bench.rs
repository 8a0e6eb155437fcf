//! `lpv bench` and `lpv bench-report` as tools/bench-compare.sh runs them.

use std::path::PathBuf;
use std::process::Command;

mod common;
use common::read_exr;

fn lpv() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_lpv"));
    c.env("WGPU_BACKEND", "vulkan");
    c
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("lpv-bench-test-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn read_json(path: &std::path::Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{} is not JSON: {e}", path.display()))
}

#[test]
fn bench_times_every_pass_against_a_positive_roofline() {
    let dir = temp_dir("run");
    let json = dir.join("bench.json");
    // Light maps drawn every frame, so that their passes are timed too.
    let out = lpv()
        .args(["bench", "cornell", "--frames", "3", "--width", "64", "--height", "36", "--redraw-light-maps", "--json"])
        .arg(&json)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "lpv bench failed: {stderr}");
    // stderr is no terminal here: no bar, one summary line.
    assert_eq!(stderr.trim_end().lines().count(), 1, "stderr:\n{stderr}");
    assert!(stderr.contains("frame median"), "stderr: {stderr}");

    let v = read_json(&json);
    assert_eq!(v["backend"], "vulkan");
    assert!(v["adapter"].as_str().is_some_and(|a| !a.is_empty()));
    assert_eq!((v["width"].as_u64(), v["height"].as_u64(), v["frames"].as_u64()), (Some(64), Some(36), Some(3)));
    assert_eq!(v["settings"]["grid"], 32);
    assert_eq!(v["redraw_light_maps"], true);
    let roof = &v["roofline"];
    for k in ["bandwidth_gb_s", "gflop_s"] {
        let x = roof[k].as_f64().unwrap_or(f64::NAN);
        assert!(x.is_finite() && x > 0.0, "roofline {k} = {x}");
    }
    assert!(roof["method"].as_str().is_some_and(|m| m.contains("copy")));

    let passes = v["passes"].as_object().expect("passes");
    let lpv_passes =
        ["downsample", "inject", "geometry_inject", "geometry_resolve", "propagate", "apply", "direct", "composite"];
    for key in lpv_passes.iter().chain(&["shadow", "rsm", "gbuffer"]) {
        let p = passes.get(*key).unwrap_or_else(|| panic!("pass {key} missing from {v}"));
        assert!(p["label"].as_str().is_some_and(|l| l.ends_with(key)), "{key}: {p}");
        let (m, p10, p90) = (p["median_ms"].as_f64(), p["p10_ms"].as_f64(), p["p90_ms"].as_f64());
        let (m, p10, p90) = (m.unwrap_or(-1.0), p10.unwrap_or(-1.0), p90.unwrap_or(-1.0));
        assert!(m >= 0.0 && p10 >= 0.0 && p10 <= m && m <= p90, "{key}: median {m}, p10 {p10}, p90 {p90}");
        if let Some(f) = p["fraction"].as_f64() {
            assert!(f.is_finite() && f > 0.0, "{key}: fraction {f}");
        }
    }
    // The compute passes have a cost and a roofline; the raster passes none.
    for key in lpv_passes {
        let p = &passes[key];
        assert!(p["bytes_read"].as_u64().is_some_and(|b| b > 0), "{key}: {p}");
        assert!(p["flops"].as_u64().is_some_and(|f| f > 0), "{key}: {p}");
        assert!(p["roofline_ms"].as_f64().is_some_and(|t| t.is_finite() && t > 0.0), "{key}: {p}");
    }
    for key in ["shadow", "rsm", "gbuffer"] {
        assert!(passes[key]["roofline_ms"].is_null(), "{key}: {}", passes[key]);
    }
    assert!(v["frame"]["median_ms"].as_f64().is_some_and(|f| f > 0.0), "frame: {}", v["frame"]);
    let leftovers: Vec<_> = std::fs::read_dir(&dir).unwrap().filter_map(|e| e.ok()).map(|e| e.file_name()).collect();
    assert_eq!(leftovers.len(), 1, "partial files left: {leftovers:?}");

    // The table on stdout: a header, a rule, one row per pass and the frame.
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.starts_with("| pass | median ms |"), "stdout:\n{stdout}");
    assert_eq!(stdout.lines().count(), 2 + passes.len() + 1, "stdout:\n{stdout}");
    assert!(stdout.contains("| lpv.propagate |") && stdout.contains("| render.gbuffer |"), "stdout:\n{stdout}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_frame_counts_are_one_line_errors() {
    for frames in ["0", "100001"] {
        let out = lpv().args(["bench", "--frames", frames]).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "--frames {frames}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "--frames {frames}: stderr is not one line:\n{err}");
        assert!(err.contains(&format!("--frames {frames}")), "{err}");
        assert!(out.stdout.is_empty(), "--frames {frames} printed a table");
    }
}

#[test]
fn report_divides_old_by_new_medians_over_rounds() {
    let dir = temp_dir("report");
    // The old build: `lpv render` timings.json, plain numbers with the frame among the passes.
    let old: Vec<PathBuf> = [(4.0, 10.0), (6.0, 12.0), (5.0, 100.0)]
        .iter()
        .enumerate()
        .map(|(i, (p, f))| {
            let path = dir.join(format!("old{i}.json"));
            let v = serde_json::json!({ "passes": { "propagate": p, "apply": 1.0, "frame": f } });
            std::fs::write(&path, v.to_string()).unwrap();
            path
        })
        .collect();
    // The new build: bench JSON, objects with the frame apart.
    let new: Vec<PathBuf> = [(2.0, 5.0), (2.5, 6.0), (50.0, 4.0)]
        .iter()
        .enumerate()
        .map(|(i, (p, f))| {
            let path = dir.join(format!("new{i}.json"));
            let v = serde_json::json!({
                "passes": {
                    "propagate": { "label": "lpv.propagate", "median_ms": p },
                    "direct": { "label": "render.direct", "median_ms": 3.0 },
                },
                "frame": { "median_ms": f },
            });
            std::fs::write(&path, v.to_string()).unwrap();
            path
        })
        .collect();
    let json = dir.join("report.json");
    let out = lpv().arg("bench-report").arg("--json").arg(&json).args(&old).arg("--").args(&new).output().unwrap();
    assert!(out.status.success(), "bench-report failed: {}", String::from_utf8_lossy(&out.stderr));
    let v = read_json(&json);
    let p = &v["passes"];
    // Medians over rounds: propagate old 5, new 2.5; frame old 12, new 5.
    assert_eq!(p["propagate"]["old_ms"], 5.0);
    assert_eq!(p["propagate"]["new_ms"], 2.5);
    assert_eq!(p["propagate"]["speedup"], 2.0);
    assert_eq!(p["frame"]["speedup"], 12.0 / 5.0);
    // A pass only one build has gets no ratio.
    assert!(p["apply"]["speedup"].is_null() && p["apply"]["old_ms"] == 1.0, "{p}");
    assert!(p["direct"]["speedup"].is_null() && p["direct"]["new_ms"] == 3.0, "{p}");
    assert_eq!(v["rounds"]["old"], 3);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("| propagate | 5.000 | 2.500 | 2.00x |"), "stdout:\n{stdout}");
    assert!(stdout.trim_end().lines().last().is_some_and(|l| l.starts_with("| frame |")), "stdout:\n{stdout}");

    let missing = lpv().args(["bench-report", "nosuch.json", "--"]).arg(&new[0]).output().unwrap();
    let err = String::from_utf8_lossy(&missing.stderr);
    assert_eq!(missing.status.code(), Some(1), "{err}");
    assert!(err.trim_end().lines().count() == 1 && err.contains("nosuch.json"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

/// `--cascades 1,2`: both counts timed in one run, the cascade table printed, each count's passes
/// in the JSON; two cascades run every technique pass and more propagation work than one.
#[test]
fn bench_times_each_cascade_count_in_one_run() {
    let dir = temp_dir("cascades");
    let json = dir.join("bench.json");
    let out = lpv()
        .args(["bench", "cornell", "--cascades", "1,2", "--frames", "2", "--width", "64", "--height", "36", "--json"])
        .arg(&json)
        .output()
        .unwrap();
    assert!(out.status.success(), "lpv bench failed: {}", String::from_utf8_lossy(&out.stderr));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("| pass (median ms) | 1 | 2 |"), "no cascade table:\n{stdout}");
    let v = read_json(&json);
    let runs = v["cascades"].as_array().expect("a cascades array");
    assert_eq!(runs.len(), 2);
    for (run, count) in runs.iter().zip([1, 2]) {
        assert_eq!(run["cascades"], count);
        for key in ["inject", "propagate", "apply", "geometry_resolve"] {
            let ms = run["passes"][key]["median_ms"].as_f64().unwrap_or(f64::NAN);
            assert!(ms.is_finite() && ms >= 0.0, "{count} cascade(s): {key} {ms}");
        }
    }
    let flops = |i: usize| runs[i]["passes"]["propagate"]["flops"].as_u64().unwrap();
    assert!(flops(1) >= 3 * flops(0) - 1, "two cascades' propagation counts {} against {}", flops(1), flops(0));
}

#[test]
fn bench_lights_times_both_ways_and_scores_the_cache_against_the_deferred_lights() {
    let dir = temp_dir("lights");
    let json = dir.join("lights.json");
    let images = dir.join("images");
    let out = lpv()
        .args(["bench-lights", "cornell", "--counts", "5,40", "--radius-cells", "2", "--frames", "2"])
        .args(["--width", "96", "--height", "54", "--json"])
        .arg(&json)
        .arg("--images")
        .arg(&images)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "lpv bench-lights failed: {}", String::from_utf8_lossy(&out.stderr));
    assert!(stdout.contains("| lights |") && stdout.contains("| 40 |"), "stdout:\n{stdout}");
    let v = read_json(&json);
    assert_eq!(v["backend"], "vulkan");
    assert!((v["radius_m"].as_f64().unwrap() / v["cell_m"].as_f64().unwrap() - 2.0).abs() < 1e-5);
    let counts = v["counts"].as_array().expect("counts");
    assert_eq!(counts.len(), 2);
    for c in counts {
        for k in ["frame_without_ms", "deferred_frame_ms", "cached_frame_ms", "rel_mae", "energy"] {
            let x = c[k].as_f64().unwrap_or(f64::NAN);
            assert!(x.is_finite() && x > 0.0, "{k} = {x} in {c}");
        }
        // Two-cell lights keep most of their light in the volume (docs/results.md: 0.95 in cornell).
        let e = c["energy"].as_f64().unwrap();
        assert!((0.7..1.4).contains(&e), "cached energy {e} of the deferred lights'");
    }
    // --images: the largest count's two images, whose luminance sums give its energy.
    let lum = |name: &str| {
        let (w, h, px) = read_exr(&images.join(name));
        assert_eq!((w, h), (96, 54), "{name}");
        px.iter().map(|p| lpv_render::luminance(*p) as f64).sum::<f64>()
    };
    let (cached, deferred) = (lum("cached.exr"), lum("deferred.exr"));
    let e = counts[1]["energy"].as_f64().unwrap();
    assert!(deferred > 0.0 && (cached / deferred - e).abs() <= 1e-4 * e, "images {cached} / {deferred} against {e}");
    let left: Vec<_> = std::fs::read_dir(&images).unwrap().map(|f| f.unwrap().file_name()).collect();
    assert_eq!(left.len(), 2, "only the two images, no partial files: {left:?}");
    for bad in [&["--radius-cells", "3"][..], &["--radius", "1"], &["--counts", "0"], &["--frames", "0"]] {
        let out =
            lpv().args(["bench-lights", "cornell", "--width", "32", "--height", "18"]).args(bad).output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success() && stderr.trim().lines().count() == 1, "{bad:?}: {stderr}");
    }
}
