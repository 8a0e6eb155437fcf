//! `lpv bench-lights`: many small point lights on what the camera sees, rendered as deferred
//! lights (`render.lights`, the light-volume pass) and cached in the volume (`lpv.lights`,
//! N.5.6.1) in one run: per light count, each way's GPU time and the cached light's error
//! against the deferred one.

use crate::bench::{write_json_atomically, MAX_SPANS};
use crate::compare::metrics_of;
use crate::{settings_json, SceneArgs, TechniqueArgs};
use anyhow::{bail, Context, Result};
use glam::Vec3;
use lpv::timing::{median, FrameTimes, GpuTimer};
use lpv::CachedLight;
use lpv_render::Renderer;
use rand::{Rng, SeedableRng};
use std::path::PathBuf;

#[derive(clap::Args)]
pub(crate) struct BenchLightsArgs {
    #[command(flatten)]
    view: SceneArgs,
    #[command(flatten)]
    technique: TechniqueArgs,
    /// Light counts to time, each with the first lights of one random list.
    #[arg(long, value_delimiter = ',', default_value = "100,300,1000,3000")]
    counts: Vec<usize>,
    /// Every light's range (m). Default: one cell of the finest cascade. At most two cells,
    /// the most a light cached in the volume may reach.
    #[arg(long, value_name = "R", conflicts_with = "radius_cells")]
    radius: Option<f32>,
    /// Every light's range in cells of the finest cascade, instead of --radius (0 to 2).
    #[arg(long, value_name = "CELLS")]
    radius_cells: Option<f32>,
    #[arg(long, default_value_t = 1280)]
    width: u32,
    #[arg(long, default_value_t = 720)]
    height: u32,
    /// Timed frames of each way (without the lights, deferred, cached) per count, in two
    /// interleaved blocks each after a warm-up frame (1 to 10000).
    #[arg(long, default_value_t = 16)]
    frames: u32,
    /// Seed of the lights' positions and colours.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Also write the results to FILE as JSON.
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
    /// Also write the largest count's light into DIR, both ways, as linear radiance
    /// (W m^-2 sr^-1): `cached.exr` (the indirect image with the lights cached minus without)
    /// and `deferred.exr` (the deferred lights' own output), the two images the error compares.
    #[arg(long, value_name = "DIR")]
    images: Option<PathBuf>,
}

/// One light count's results.
struct Row {
    count: usize,
    none_frame_ms: f64,
    deferred_frame_ms: f64,
    cached_frame_ms: f64,
    deferred_pass_ms: f64,
    cached_pass_ms: f64,
    rel_mae: f64,
    energy: f64,
}

impl Row {
    /// What the lights add to the frame, each way (ms).
    fn costs(&self) -> (f64, f64) {
        (self.deferred_frame_ms - self.none_frame_ms, self.cached_frame_ms - self.none_frame_ms)
    }
}

/// The deferred cost over the cached one, or a dash where the cached cost is within the
/// frames' noise: under 2 % of the frame without the lights (medians of 0.5 s frames move by
/// about that much between blocks on lavapipe).
fn speedup(deferred: f64, cached: f64, frame: f64) -> String {
    if cached > 0.02 * frame {
        format!("{:.1}x", deferred / cached)
    } else {
        "-".into()
    }
}

/// `cached.exr` and `deferred.exr` into `dir`, both or neither (each written beside its name
/// and renamed into place once both are written).
fn write_pair(
    dir: &std::path::Path,
    width: u32,
    height: u32,
    cached: &[[f32; 3]],
    deferred: &[[f32; 3]],
) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create output folder '{}'", dir.display()))?;
    let files = [("cached.exr", cached), ("deferred.exr", deferred)];
    let partial = |name: &str| dir.join(format!(".{name}.partial"));
    let written = files.iter().try_for_each(|(name, rgb)| crate::output::write_exr(&partial(name), width, height, rgb));
    if let Err(e) = written {
        for (name, _) in &files {
            let _ = std::fs::remove_file(partial(name));
        }
        return Err(e);
    }
    for (name, _) in &files {
        std::fs::rename(partial(name), dir.join(name))
            .with_context(|| format!("cannot write {}", dir.join(name).display()))?;
    }
    Ok(())
}

/// Median over `frames` of the summed time of the spans labelled `label` (0 where none ran).
fn pass_median(frames: &[FrameTimes], label: &str) -> f64 {
    let mut v: Vec<f64> =
        frames.iter().map(|f| f.spans.iter().filter(|s| s.label == label).map(|s| s.ms).sum()).collect();
    median(&mut v)
}

/// One warm-up frame (dropped) and `frames` timed ones.
fn time_frames(
    ctx: &lpv::context::GpuContext,
    r: &mut Renderer,
    timer: &mut GpuTimer,
    frames: u32,
) -> Result<Vec<FrameTimes>> {
    r.render(ctx, Some(timer))?;
    timer.finish().context("reading GPU timestamps")?;
    let mut out = Vec::with_capacity(frames as usize);
    for _ in 0..frames {
        r.render(ctx, Some(timer))?;
        out.extend(timer.poll().context("reading GPU timestamps")?);
    }
    out.extend(timer.finish().context("reading GPU timestamps")?);
    if out.len() != frames as usize {
        bail!("{} of {frames} frames came back from the GPU with timestamps", out.len());
    }
    Ok(out)
}

/// `count` lights of range `radius` half a range in front of random visible surfaces (the
/// volume holds each: the caller's choice of surfaces), each
/// with the intensity that gives 10 W/m^2 (times a random colour) straight below it.
fn place_lights(surfaces: &[(Vec3, Vec3)], count: usize, radius: f32, seed: u64) -> Vec<CachedLight> {
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    (0..count)
        .map(|_| {
            let (p, n) = surfaces[rng.random_range(0..surfaces.len())];
            let colour = Vec3::new(rng.random_range(0.2..1.0), rng.random_range(0.2..1.0), rng.random_range(0.2..1.0));
            let d = 0.5 * radius;
            CachedLight::new(p + n * d, colour * (10.0 * d * d), radius)
        })
        .collect()
}

pub(crate) fn run(args: &BenchLightsArgs) -> Result<()> {
    if !(1..=10_000).contains(&args.frames) {
        bail!("--frames {} is out of range: lpv bench-lights times 1 to 10000 frames per count", args.frames);
    }
    if args.counts.is_empty() || args.counts.iter().any(|&c| !(1..=1_000_000).contains(&c)) {
        bail!("--counts needs light counts from 1 to 1000000");
    }
    if let Some(r) = args.radius {
        if !(r.is_finite() && r > 0.0) {
            bail!("--radius {r} is out of range (a positive number of metres)");
        }
    }
    if let Some(k) = args.radius_cells {
        if !(k > 0.0 && k <= lpv::lights::MAX_RANGE_CELLS) {
            bail!("--radius-cells {k} is out of range (more than 0, at most {})", lpv::lights::MAX_RANGE_CELLS);
        }
    }
    if let Some(path) = &args.json {
        if path.is_dir() {
            bail!("--json {} is a folder; give a file name", path.display());
        }
    }
    if let Some(dir) = &args.images {
        crate::output::check_writable(dir)?;
    }
    args.technique.cascade_counts()?;
    let (mut settings, ctx) = args.technique.settings_and_gpu(&args.view, args.width, args.height)?;
    // The cache's light is the difference of two frames, with and without the lights: without
    // the sweep's temporal jitter, whose history would blend either with the frames before it
    // (it costs the same either way: the timings compare the three ways at equal settings).
    settings.lpv.temporal_window = 0;
    let (scene, camera) = args.view.load()?;
    let mut timer = GpuTimer::new(&ctx.device, &ctx.queue, MAX_SPANS).ok_or_else(|| {
        anyhow::anyhow!("adapter '{}' has no timestamp queries, which lpv bench-lights needs", ctx.info.name)
    })?;
    let mut r = Renderer::new(&ctx, &scene, &settings)?;
    if let Some(cam) = &camera {
        r.set_camera(cam)?;
    }
    // The frame without the lights: what the cached lights' indirect image is measured against.
    r.render(&ctx, None)?;
    let base = r.read_images(&ctx)?.indirect;
    let surfaces: Vec<(Vec3, Vec3)> = r.read_surfaces(&ctx)?.into_iter().flatten().collect();
    if surfaces.is_empty() {
        bail!("the camera sees no surface of '{}' to put lights on", args.view.scene);
    }
    let cell = r.placement().cell_size;
    let radius = args.radius.unwrap_or(cell * args.radius_cells.unwrap_or(1.0));
    let most = lpv::lights::MAX_RANGE_CELLS * cell;
    if radius > most {
        bail!(
            "--radius {radius} m is more than {} cells of the finest cascade ({cell} m): such lights cannot be cached",
            lpv::lights::MAX_RANGE_CELLS
        );
    }
    // Lights only where the volume holds them: the renderer draws a light outside every
    // cascade's box as a deferred light, which would compare the deferred pass with itself.
    let outer = *r.placements().last().expect("a renderer has at least one cascade");
    let d = 0.5 * radius;
    let held: Vec<(Vec3, Vec3)> = surfaces.iter().copied().filter(|&(p, n)| outer.holds(p + n * d)).collect();
    if held.is_empty() {
        bail!("no surface the camera sees of '{}' has room in the volume for a light in front of it", args.view.scene);
    }
    let all = place_lights(&held, *args.counts.iter().max().expect("checked"), radius, args.seed);
    // Frames without small lights, with them deferred and with them cached, in interleaved
    // blocks (a warm-up frame first in each, dropped: it also clears the deferred lights'
    // output when they go): each way's cost is its frame median over the one without lights.
    // The frame (first to last timestamp) is exact on every adapter; on lavapipe a compute
    // pass's own span can miss its work (README, lpv bench), so `lpv.lights` is shown beside it.
    const ROUNDS: u32 = 2;
    let per_block = args.frames.div_ceil(ROUNDS);
    let mut rows = Vec::with_capacity(args.counts.len());
    let largest = *args.counts.iter().max().expect("checked");
    let mut saved = false;
    for &count in &args.counts {
        let (mut none, mut deferred, mut cached) = (Vec::new(), Vec::new(), Vec::new());
        let (mut want, mut with) = (Vec::new(), Vec::new());
        for round in 0..ROUNDS {
            // The images are the same every round: read back (a stall) in the last alone.
            let last = round + 1 == ROUNDS;
            r.set_small_lights(&[])?;
            none.extend(time_frames(&ctx, &mut r, &mut timer, per_block)?);
            r.set_small_lights(&all[..count])?;
            r.set_light_cache_cells(0.0)?;
            deferred.extend(time_frames(&ctx, &mut r, &mut timer, per_block)?);
            if r.small_light_split() != (0, count as u32) {
                bail!("internal: {count} lights were not all drawn as deferred lights");
            }
            if last {
                want = r.read_deferred_lights(&ctx)?;
            }
            r.set_light_cache_cells(lpv::lights::MAX_RANGE_CELLS)?;
            cached.extend(time_frames(&ctx, &mut r, &mut timer, per_block)?);
            if r.small_light_split() != (count as u32, 0) {
                bail!("internal: {count} lights were not all cached");
            }
            if last {
                with = r.read_images(&ctx)?.indirect;
            }
        }
        let got: Vec<[f32; 3]> = with.iter().zip(&base).map(|(a, b)| [a[0] - b[0], a[1] - b[1], a[2] - b[2]]).collect();
        let m = metrics_of(&got, &want, &vec![true; got.len()], "render.lights");
        if let (Some(dir), false) = (&args.images, saved || count != largest) {
            write_pair(dir, settings.width, settings.height, &got, &want)?;
            saved = true;
        }
        let frame = |f: &[FrameTimes]| median(&mut f.iter().map(|t| t.frame_ms).collect::<Vec<_>>());
        rows.push(Row {
            count,
            none_frame_ms: frame(&none),
            deferred_frame_ms: frame(&deferred),
            cached_frame_ms: frame(&cached),
            deferred_pass_ms: pass_median(&deferred, Renderer::SMALL_LIGHTS_PASS),
            cached_pass_ms: pass_median(&cached, lpv::Lpv::LIGHTS_PASS),
            rel_mae: m.rel_mae,
            energy: m.energy.luminance,
        });
        eprintln!("bench-lights: {count} lights done");
    }
    println!(
        "{} lights of range {radius:.4} m ({:.2} cells of {cell:.4} m) on '{}' at {}x{}, {} frames each way, on {}, \
         put before the {:.1} % of visible surface points where the volume holds them:\n",
        args.counts.iter().map(|c| c.to_string()).collect::<Vec<_>>().join("/"),
        radius / cell,
        args.view.scene,
        settings.width,
        settings.height,
        args.frames,
        ctx.info.name,
        100.0 * held.len() as f64 / surfaces.len() as f64
    );
    println!(
        "| lights | frame without ms | deferred: frame ms | cost ms | cached: frame ms | cost ms | speed-up | render.lights span ms | lpv.lights span ms | relative MAE | energy |"
    );
    println!("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    for row in &rows {
        let (d, c) = row.costs();
        println!(
            "| {} | {:.1} | {:.1} | {d:.1} | {:.1} | {c:.1} | {} | {:.2} | {:.2} | {:.1} % | {:.3} |",
            row.count,
            row.none_frame_ms,
            row.deferred_frame_ms,
            row.cached_frame_ms,
            speedup(d, c, row.none_frame_ms),
            row.deferred_pass_ms,
            row.cached_pass_ms,
            100.0 * row.rel_mae,
            row.energy
        );
    }
    if let Some(path) = &args.json {
        let json = serde_json::json!({
            "adapter": ctx.info.name,
            "backend": ctx.backend_name(),
            "driver": ctx.info.driver,
            "driver_info": ctx.info.driver_info,
            "scene": args.view.scene,
            "width": settings.width,
            "height": settings.height,
            "frames": args.frames,
            "seed": args.seed,
            "radius_m": radius,
            "cell_m": cell,
            "held_surface_fraction": held.len() as f64 / surfaces.len() as f64,
            "settings": settings_json(&settings.lpv),
            "counts": rows.iter().map(|row| serde_json::json!({
                "lights": row.count,
                "frame_without_ms": row.none_frame_ms,
                "deferred_frame_ms": row.deferred_frame_ms,
                "cached_frame_ms": row.cached_frame_ms,
                "deferred_cost_ms": row.costs().0,
                "cached_cost_ms": row.costs().1,
                "deferred_pass_ms": row.deferred_pass_ms,
                "cached_pass_ms": row.cached_pass_ms,
                "rel_mae": row.rel_mae,
                "energy": row.energy,
            })).collect::<Vec<_>>(),
        });
        write_json_atomically(path, &json)?;
    }
    Ok(())
}
