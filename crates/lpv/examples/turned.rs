//! A wall turned against the grid, on the CPU reference alone (issue 23: the bands on
//! cornell_sun's tall block).
//!
//! A floor (normal +z, radiance `L`, Lambertian) fills a volume of 24 cells of 1 m; a wall
//! stands on it, turned by `THETA` degrees about the vertical against the grid's x axis. The
//! floor in front of the wall lights it. Along a horizontal line on the wall at `HEIGHT` m the
//! exact irradiance changes slowly (it is `pi L / 2` for an endless floor), so whatever the
//! lookup adds in steps as the wall crosses the cells is the artefact. Printed per position `s`
//! along the wall: the default lookup's irradiance over `pi L` (the swept irradiance by axis,
//! the mean of a jitter period, read half a cell in front over the cells in front and the
//! surfaces between), the exact one (a 400^2 midpoint rule over the floor in front of the wall)
//! and their ratio; then the ratio's mean and its deviation from its own trend (the mean over
//! one period of the wall's crossing of the cell rows, `1 / sin THETA` cells).
//!
//! `cargo run --release -p lpv --example turned [THETA] [HEIGHT] [OFFSET] [GEOMETRY] [cells]`:
//! `OFFSET` moves the wall along its normal by that fraction of a cell (default 0), `GEOMETRY`
//! `all` (default) or `none` (no occlusion). `cells`: instead, the irradiance toward the wall
//! (the slot facing +y) of the cells at that height by their centre's distance in front of
//! the wall's plane.

use glam::{DVec3, DVec4, Vec3};
use lpv::grid::GridPlacement;
use lpv::reference::geometry::{self, OcclusionModel};
use lpv::reference::{self, sweep, AxisGrid, InjectionShift, LookupRule, ShGrid};
use std::f64::consts::PI;

mod common;

const N: u32 = 24;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let arg = |i: usize, d: f64| args.get(i).and_then(|s| s.parse().ok()).unwrap_or(d);
    let theta = arg(1, 17.0).to_radians();
    let height = arg(2, 1.5);
    let offset = arg(3, 0.0);
    let occluded = args.get(4).map(String::as_str) != Some("none");
    let by_cell = args.get(5).map(String::as_str) == Some("cells");
    let grid = GridPlacement { origin: Vec3::ZERO, cell_size: 1.0, resolution: N };
    let shift = InjectionShift { normal_cells: 0.5, light_cells: 0.0, light: DVec4::Z };
    let (t, nw) = (DVec3::new(theta.cos(), theta.sin(), 0.0), DVec3::new(-theta.sin(), theta.cos(), 0.0));
    let z0 = 2.3;
    let centre = DVec3::new(12.0, 11.0, z0) + nw * offset;
    let (mut surfels, mut vpls) = (Vec::new(), Vec::new());
    let floor = (DVec3::new(1.0, 1.0, z0), DVec3::X * 22.0, DVec3::Y * 22.0);
    common::rect(&mut surfels, &mut vpls, &grid, floor, DVec3::Z, 1.0, 4.0, &shift);
    let wall = (centre - t * 10.0, t * 20.0, DVec3::Z * 12.0);
    common::rect(&mut surfels, &mut vpls, &grid, wall, nw, 0.0, 8.0, &shift);
    let injected = reference::inject(&vpls, &grid);
    let gv = geometry::inject_geometry(std::slice::from_ref(&surfels), &grid, OcclusionModel::AbsCosine);
    let (faces, bins) = (geometry::face_transmittance(&gv, N), sweep::bin_transmittance(&gv, N, 4));
    let occlusion = occluded.then_some(sweep::SweepOcclusion { bins: &bins, faces: &faces });
    let surfaces = geometry::cell_surfaces(std::slice::from_ref(&surfels), &grid);
    let period = sweep::JITTER_PERIOD;
    let mut axes = AxisGrid::zeros(N);
    for f in 0..period {
        let one =
            sweep::sweep_axes_along(&injected, &sweep::jittered_bins(4, f), Some(sweep::dither_phase(f)), occlusion);
        for (a, b) in axes.cells.iter_mut().zip(&one.cells) {
            for (x, y) in a.iter_mut().flatten().zip(b.iter().flatten()) {
                *x += y / period as f64;
            }
        }
    }
    if by_cell {
        let zc = (z0 + height).floor() as u32;
        let mut rows = Vec::new();
        for x in 4..20 {
            for y in 4..20 {
                let c = DVec3::new(x as f64 + 0.5, y as f64 + 0.5, zc as f64 + 0.5);
                let d = (c - centre).dot(nw);
                if (-1.0..2.5).contains(&d) {
                    let i = ((zc * N + y) * N + x) as usize;
                    rows.push((d, x, y, axes.cells[i][reference::axis_slot(1, true)][0]));
                }
            }
        }
        rows.sort_by(|a, b| a.0.total_cmp(&b.0));
        println!("cells at height {height} m: distance in front of the wall (cells), the slot facing +y");
        for (d, x, y, v) in rows {
            println!("cell {x:2} {y:2}  d {d:6.3}  {v:7.4}");
        }
        return;
    }
    let rule = LookupRule { offset_cells: 0.5, in_front: true, dampening: false };
    let empty = ShGrid::zeros(N);
    println!("wall turned {:.1} deg, height {height} m, offset {offset} cells; E / (pi L)", theta.to_degrees());
    println!("{:>7} {:>7} {:>7} {:>7}", "s", "lpv", "exact", "ratio");
    let mut ratios = Vec::new();
    let step = 0.125;
    for i in -48..=48 {
        let s = i as f64 * step;
        let p = centre + t * s + DVec3::Z * height;
        let e =
            reference::indirect_radiance_by_axis_seen(&empty, &axes, &grid, p, nw, DVec3::ONE, rule, Some(&surfaces)).x;
        let x = exact(p, nw, z0);
        ratios.push(e / x);
        println!("{s:7.3} {e:7.4} {x:7.4} {:7.4}", e / x);
    }
    let half = ((0.5 / theta.sin()) / step).round() as usize;
    let dev: Vec<f64> = (half..ratios.len() - half)
        .map(|i| {
            let mean = ratios[i - half..=i + half].iter().sum::<f64>() / (2 * half + 1) as f64;
            (ratios[i] / mean - 1.0).abs()
        })
        .collect();
    let mean_dev = dev.iter().sum::<f64>() / dev.len() as f64;
    let max_dev = dev.iter().cloned().fold(0.0, f64::max);
    let mean_ratio = ratios.iter().sum::<f64>() / ratios.len() as f64;
    println!("mean ratio {mean_ratio:.4}; deviation from the trend: mean {mean_dev:.4}, max {max_dev:.4}");
}

/// The exact irradiance over `pi L` at `p` (normal `n`) from the floor at `z0` in front of the
/// wall's plane, over the floor's square: a 400 x 400 midpoint rule.
fn exact(p: DVec3, n: DVec3, z0: f64) -> f64 {
    let g = 400;
    let (lo, size) = (1.0, 22.0);
    let da = (size / g as f64).powi(2);
    let mut sum = 0.0;
    for i in 0..g {
        for j in 0..g {
            let q = DVec3::new(lo + size * (i as f64 + 0.5) / g as f64, lo + size * (j as f64 + 0.5) / g as f64, z0);
            let d = q - p;
            let r = d.length();
            let cw = d.dot(n) / r;
            if cw > 0.0 {
                sum += cw * ((p.z - z0) / r) / (r * r) * da;
            }
        }
    }
    sum / PI
}
