//! The near field of the lookup, on the CPU reference alone (issue 23, part 3).
//!
//! A floor (normal +z) meets a wall (normal +x, 8 m high) in a volume of 20 m; the wall's
//! surfels send out radiance `L` (Lambertian), the floor's none. Both are the geometry volume's
//! occluders. The swept volume (k = 4, the mean of a jitter period of 16 frames) is read for
//! points on the floor at distances `x` from the wall, and the irradiance over `pi L` is printed
//! beside the exact view factor of the wall, `(1 - x / sqrt(x^2 + H^2)) / 2`. The floor and wall
//! lie at the fraction `d` of a cell given per row: where a surface lies in its cell is what a
//! derived lookup must not depend on.
//!
//! `cargo run --release -p lpv --example nearfield [CELLS_PER_METRE] [GEOMETRY] [self]`:
//! `GEOMETRY` `all` (default), `none` (no occlusion) or `wall` (the receiver's own surfels left
//! out of the geometry volume: what the floor's own blocking costs it). `self`: the floor lit
//! and the wall not, where the exact answer is 0 (what a surface reads of its own light).
//! Rows: `plain` the trilinear read half a cell in front (the default before issue 23),
//! `in front` the read over the cells in front of the surface (`reference::sample_in_front`),
//! `bins` the same read of the floor's irradiance summed per cell from the sweep's bins
//! (`sweep::sweep_visiting`: each bin's arriving radiance times `int_bin max(0, -w.z) dw`) plus
//! the cell's injected light with band 1 at 3/4, instead of from the cell's two bands: what an
//! irradiance volume by axis (six values a cell and channel) would read.

use glam::{DVec3, DVec4, Vec3};
use lpv::grid::GridPlacement;
use lpv::reference::geometry::{self, OcclusionModel};
use lpv::reference::{self, sweep, InjectionShift, ShGrid};
use std::f64::consts::PI;

const HEIGHT: f64 = 8.0;
const DISTANCES: [f64; 10] = [0.1, 0.3, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0, 4.0, 6.0];

mod common;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let scale: u32 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(1);
    let geometry_of = args.get(2).map(String::as_str).unwrap_or("all");
    let own = args.get(3).map(String::as_str) == Some("self");
    let (wall_l, floor_l) = if own { (0.0, 1.0) } else { (1.0, 0.0) };
    let h = 1.0 / scale as f64;
    let n = 20 * scale;
    let grid = GridPlacement { origin: Vec3::ZERO, cell_size: h as f32, resolution: n };
    println!("{} cells of {h} m, geometry: {geometry_of}; E / (pi L) on the floor at x m from the wall", n);
    print!("{:18}", "x (m)");
    DISTANCES.iter().for_each(|x| print!(" {x:6.2}"));
    println!();
    let shift = InjectionShift { normal_cells: 0.5, light_cells: 0.0, light: DVec4::Z };
    for d in [0.0, 0.25, 0.5, 0.75] {
        let (x0, z0) = (2.0 + d * h, 2.0 + d * h);
        let (mut surfels, mut vpls) = (Vec::new(), Vec::new());
        let per = 4.0 * scale as f64;
        let corner = DVec3::new(x0, 1.0, z0);
        let floor = (corner, DVec3::X * (18.0 - x0), DVec3::Y * 18.0);
        common::rect(&mut surfels, &mut vpls, &grid, floor, DVec3::Z, floor_l, per, &shift);
        let floor_surfels = surfels.len();
        let wall = (corner, DVec3::Y * 18.0, DVec3::Z * HEIGHT);
        common::rect(&mut surfels, &mut vpls, &grid, wall, DVec3::X, wall_l, per, &shift);
        let injected = reference::inject(&vpls, &grid);
        let occluders = if geometry_of == "wall" { surfels[floor_surfels..].to_vec() } else { surfels };
        let gv = geometry::inject_geometry(&[occluders], &grid, OcclusionModel::AbsCosine);
        let (faces, bins) = (geometry::face_transmittance(&gv, n), sweep::bin_transmittance(&gv, n, 4));
        let occlusion = (geometry_of != "none").then_some(sweep::SweepOcclusion { bins: &bins, faces: &faces });
        let period = sweep::JITTER_PERIOD;
        let mut volume = ShGrid::zeros(n);
        // The floor's irradiance per cell from the bins themselves, not from two bands: each
        // bin's arriving radiance times int_bin max(0, -w.z) dw (exact per bin), plus the cell's
        // injected light in two bands with its band 1 at 3/4 (a lit plane's field, which gives
        // the plane itself nothing).
        let weights = floor_weights(4);
        let mut cube = ShGrid::zeros(n);
        for f in 0..period {
            let bins = sweep::jittered_bins(4, f);
            let one = sweep::sweep_along(&injected, &bins, Some(sweep::dither_phase(f)), occlusion);
            for (a, b) in volume.cells.iter_mut().zip(&one.cells) {
                for (x, y) in a.iter_mut().flatten().zip(b.iter().flatten()) {
                    *x += y / period as f64;
                }
            }
            sweep::sweep_visiting(&injected, &bins, Some(sweep::dither_phase(f)), occlusion, |idx, bin, l| {
                let w = weights[(bin.axis * 2 + (bin.sign < 0) as usize) * 16 + (bin.p + 4 * bin.q) as usize];
                cube.cells[idx][1][0] += l[1] * w / period as f64;
            });
        }
        for (c, inj) in cube.cells.iter_mut().zip(&injected.cells) {
            let field = [inj[1][0], 0.75 * inj[1][1], 0.75 * inj[1][2], 0.75 * inj[1][3]];
            c[1][0] += lpv::sh::sh_irradiance(&field, -DVec3::Z);
        }
        for in_front in [false, true] {
            print!("d {d:.2} {:10}", if in_front { "in front" } else { "plain" });
            for x in DISTANCES {
                let p = DVec3::new(x0 + x, 10.0, z0);
                let q = reference::lookup_point(p, DVec3::Z, h, 0.5);
                let l = if in_front {
                    reference::sample_in_front(&volume, &grid, q, p, DVec3::Z)
                } else {
                    reference::sample_trilinear(&volume, &grid, q)
                };
                print!(" {:6.3}", lpv::sh::sh_irradiance(&l[1], -DVec3::Z) / PI);
            }
            println!();
        }
        print!("d {d:.2} {:10}", "bins");
        for x in DISTANCES {
            let p = DVec3::new(x0 + x, 10.0, z0);
            let q = reference::lookup_point(p, DVec3::Z, h, 0.5);
            let e = reference::sample_in_front(&cube, &grid, q, p, DVec3::Z);
            print!(" {:6.3}", e[1][0] / PI);
        }
        println!();
    }
    print!("{:18}", "exact");
    for x in DISTANCES {
        print!(" {:6.3}", wall_l * 0.5 * (1.0 - x / (x * x + HEIGHT * HEIGHT).sqrt()));
    }
    println!();
}

/// `int_bin max(0, -w.z) dw` of each bin of `sweep_bins(k)` (k = 4), by a 32 x 32 midpoint rule
/// over its square: what a floor receives of each bin's radiance.
fn floor_weights(k: u32) -> Vec<f64> {
    sweep::sweep_bins(k)
        .iter()
        .map(|b| {
            let (u0, u1, v0, v1) = sweep::bin_square(b, k);
            let g = 32;
            let mut sum = 0.0;
            for i in 0..g {
                for j in 0..g {
                    let u = u0 + (u1 - u0) * (i as f64 + 0.5) / g as f64;
                    let v = v0 + (v1 - v0) * (j as f64 + 0.5) / g as f64;
                    let r2 = 1.0 + u * u + v * v;
                    let dw = (u1 - u0) * (v1 - v0) / (g * g) as f64 / (r2 * r2.sqrt());
                    sum += dw * (-sweep::face_direction(b.axis, b.sign, u, v).z).max(0.0);
                }
            }
            sum
        })
        .collect()
}
