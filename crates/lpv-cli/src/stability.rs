//! `lpv stability`: flicker of the indirect light while the volume follows a point that moves
//! in sub-cell steps (what stabilization removes), while the sun turns slowly (what RSM
//! resampling costs), and while the camera orbits slowly (the geometry volume takes the
//! camera's surfels), each with stabilization on and off.
//!
//! Flicker of a run = mean over consecutive frame pairs of
//! `mean |Y(t) - Y(t-1)| / mean (Y(t) + Y(t-1)) / 2`, with `Y` the indirect luminance per pixel.

use crate::{settings_json, SceneArgs, TechniqueArgs};
use anyhow::{bail, Result};
use glam::Vec3;
use lpv_render::{luminance, Renderer};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct StabilityArgs {
    #[command(flatten)]
    view: SceneArgs,
    #[command(flatten)]
    technique: TechniqueArgs,
    #[arg(long, default_value_t = 320)]
    width: u32,
    #[arg(long, default_value_t = 180)]
    height: u32,
    /// Frames per run (2 to 10000). The point goes once round a circle of 1.5 cells' radius,
    /// so each frame moves it 3 pi / N cells (0.2 cells at the default 48).
    #[arg(long, default_value_t = 48)]
    frames: u32,
    /// Degrees the sun's azimuth turns per frame in the sun-turning runs.
    #[arg(long, default_value_t = 0.25, allow_hyphen_values = true)]
    sun_step: f32,
    /// Degrees the camera orbits its target (about its up axis) per frame in the camera runs,
    /// the sun and the volume still: the geometry volume takes the camera's surfels, so the
    /// light can change when only the camera moves.
    #[arg(long, default_value_t = 0.25, allow_hyphen_values = true)]
    camera_step: f32,
    /// Also write the figures as JSON to this file.
    #[arg(long)]
    json: Option<PathBuf>,
}

/// Radius (cells) of the circle the volume's centre follows.
const RADIUS_CELLS: f32 = 1.5;

/// Frames rendered before each run: two periods of the sweep's direction jitter.
const WARM_UP_FRAMES: u32 = 2 * lpv::reference::sweep::JITTER_PERIOD;

/// Flicker between two indirect images.
fn flicker(prev: &[[f32; 3]], cur: &[[f32; 3]]) -> f64 {
    let (mut diff, mut sum) = (0.0f64, 0.0f64);
    for (a, b) in prev.iter().zip(cur) {
        let (ya, yb) = (luminance(*a) as f64, luminance(*b) as f64);
        diff += (ya - yb).abs();
        sum += 0.5 * (ya + yb);
    }
    if sum > 0.0 {
        diff / sum
    } else {
        0.0
    }
}

struct Runs {
    moving: f64,
    sun: f64,
    camera: f64,
}

fn measure(args: &StabilityArgs, stabilize: bool) -> Result<(Runs, lpv_render::RenderSettings, String)> {
    args.technique.one_cascade_count("stability")?;
    let (mut settings, ctx) = args.technique.settings_and_gpu(&args.view, args.width, args.height)?;
    settings.stabilize = stabilize;
    let (scene, camera) = args.view.load()?;
    let mut r = Renderer::new(&ctx, &scene, &settings)?;
    if let Some(cam) = &camera {
        r.set_camera(cam)?;
    }
    let suns = r.suns();
    let Some(&(sun0, _)) = suns.first() else {
        bail!("the sun-turning measurement needs a directional light; the scene has none (try --sun)");
    };
    // A volume like the one the view gets, with room for the circle: the scene's extent over
    // n - 2 (radius + 1) cells, so that the circle never moves scene geometry out of it.
    let base = r.placement();
    let n = base.resolution as f32;
    let slack = 2.0 * (RADIUS_CELLS + 1.0);
    if n <= slack + 1.0 {
        bail!("--grid {} is too small for the stability path (at least {})", base.resolution, (slack + 2.0) as u32);
    }
    let cell = base.cell_size * n / (n - slack);
    let centre = base.centre();
    // A plane tilted against all three axes, so that every axis sees sub-cell moves.
    let normal = Vec3::new(1.0, 2.0, 3.0).normalize();
    let u = normal.cross(Vec3::Y).normalize();
    let v = normal.cross(u);
    let bar = crate::progress::bar(3 * args.frames as u64, "frames");
    bar.set_message(if stabilize { "stabilization on " } else { "stabilization off" });
    let frame = |r: &mut Renderer| -> Result<Vec<[f32; 3]>> {
        r.render(&ctx, None)?;
        bar.inc(1);
        Ok(r.read_images(&ctx)?.indirect)
    };

    // Each run starts once the sweep's history has settled at its first position (two jitter
    // periods): the runs measure an animation under way, not the convergence after a cut
    // (docs/technique.md, "Temporal jitter of the sweep", states that).
    let settle = |r: &mut Renderer| -> Result<()> {
        for _ in 0..WARM_UP_FRAMES {
            r.render(&ctx, None)?;
        }
        Ok(())
    };
    r.set_volume_centre(centre + RADIUS_CELLS * cell * u, cell)?;
    settle(&mut r)?;
    let mut prev: Option<Vec<[f32; 3]>> = None;
    let mut moving = 0.0;
    for t in 0..args.frames {
        let a = std::f32::consts::TAU * t as f32 / args.frames as f32;
        r.set_volume_centre(centre + RADIUS_CELLS * cell * (a.cos() * u + a.sin() * v), cell)?;
        let img = frame(&mut r)?;
        if let Some(p) = &prev {
            moving += flicker(p, &img);
        }
        prev = Some(img);
    }

    r.set_volume_centre(centre, cell)?;
    r.set_sun_direction(0, sun0)?;
    settle(&mut r)?;
    let mut prev: Option<Vec<[f32; 3]>> = None;
    let mut sun = 0.0;
    for t in 0..args.frames {
        let turn = glam::Quat::from_rotation_y((args.sun_step * t as f32).to_radians());
        r.set_sun_direction(0, turn * sun0)?;
        let img = frame(&mut r)?;
        if let Some(p) = &prev {
            sun += flicker(p, &img);
        }
        prev = Some(img);
    }

    r.set_sun_direction(0, sun0)?;
    let Some(cam0) = camera.clone().or_else(|| scene.cameras.iter().flatten().next().cloned()) else {
        bail!("the camera-orbiting measurement needs a camera; the scene has none (try --eye and --target)");
    };
    r.set_camera(&cam0)?;
    settle(&mut r)?;
    let mut prev: Option<Vec<[f32; 3]>> = None;
    let mut orbit = 0.0;
    for t in 0..args.frames {
        let turn = glam::Quat::from_axis_angle(cam0.up.normalize(), (args.camera_step * t as f32).to_radians());
        let cam = lpv_scene::Camera { eye: cam0.target + turn * (cam0.eye - cam0.target), ..cam0.clone() };
        r.set_camera(&cam)?;
        let img = frame(&mut r)?;
        if let Some(p) = &prev {
            orbit += flicker(p, &img);
        }
        prev = Some(img);
    }
    bar.finish_and_clear();
    let pairs = (args.frames - 1) as f64;
    Ok((Runs { moving: moving / pairs, sun: sun / pairs, camera: orbit / pairs }, settings, ctx.info.name.clone()))
}

pub fn run(args: &StabilityArgs) -> Result<()> {
    if !(2..=10_000).contains(&args.frames) {
        bail!("--frames {} is out of range (2 to 10000)", args.frames);
    }
    if !(args.sun_step.is_finite() && args.sun_step.abs() <= 45.0) {
        bail!("--sun-step {} must be a number of degrees between -45 and 45", args.sun_step);
    }
    if !(args.camera_step.is_finite() && args.camera_step.abs() <= 45.0) {
        bail!("--camera-step {} must be a number of degrees between -45 and 45", args.camera_step);
    }
    let (snapped, settings, device) = measure(args, true)?;
    let (unsnapped, _, _) = measure(args, false)?;
    let ratio = |a: f64, b: f64| if b > 0.0 { a / b } else { f64::INFINITY };
    println!(
        "{}: {} frames, volume moving {:.3} cells per frame: flicker {:.5} snapped, {:.5} unsnapped ({:.1}x less)",
        args.view.scene,
        args.frames,
        std::f32::consts::TAU * RADIUS_CELLS / args.frames as f32,
        snapped.moving,
        unsnapped.moving,
        ratio(unsnapped.moving, snapped.moving)
    );
    println!(
        "{}: sun turning {} degrees per frame: flicker {:.5} snapped, {:.5} unsnapped",
        args.view.scene, args.sun_step, snapped.sun, unsnapped.sun
    );
    println!(
        "{}: camera orbiting {} degrees per frame: flicker {:.5} snapped, {:.5} unsnapped",
        args.view.scene, args.camera_step, snapped.camera, unsnapped.camera
    );
    if let Some(path) = &args.json {
        let json = serde_json::json!({
            "scene": args.view.scene,
            "device": device,
            "width": args.width,
            "height": args.height,
            "frames": args.frames,
            "flicker_snapped": snapped.moving,
            "flicker_unsnapped": unsnapped.moving,
            "path": {
                "radius_cells": RADIUS_CELLS,
                "cells_per_frame": std::f32::consts::TAU * RADIUS_CELLS / args.frames as f32,
            },
            "sun_turning": {
                "degrees_per_frame": args.sun_step,
                "flicker_snapped": snapped.sun,
                "flicker_unsnapped": unsnapped.sun,
            },
            "camera_orbiting": {
                "degrees_per_frame": args.camera_step,
                "flicker_snapped": snapped.camera,
                "flicker_unsnapped": unsnapped.camera,
            },
            "settings": settings_json(&settings.lpv),
        });
        crate::bench::write_json_atomically(path, &json)?;
    }
    Ok(())
}
