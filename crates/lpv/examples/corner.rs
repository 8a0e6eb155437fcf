//! The near field at a contact, on the CPU reference alone (issue 23, part 4).
//!
//! A wall (normal +x, 8 m high) meets a floor (normal +z) in a volume of 16 cells of 1 m; the
//! wall sends out radiance `L` (Lambertian), the floor `L` or nothing. Both are the geometry
//! volume's occluders. The swept volume (k = 4, the irradiance by axis, the mean of a jitter
//! period) is read by the default lookup (half a cell in front, the cells in front) for points
//! on the floor at `x` m from the wall, and for points on the wall at `z` m above the floor; each
//! is printed over `pi L` beside the exact view factor of the other surface,
//! `(1 - x / sqrt(x^2 + H^2)) / 2` (`H` the wall's height for the floor, the floor's 10 m depth
//! for the wall, when the floor is lit). Both surfaces lie at the fraction `d` of a cell given
//! per row.
//!
//! `cargo run --release -p lpv --example corner [ORIGIN] [GEOMETRY] [D,D,...] [LIGHT_SHIFT] [SURFACES]`: the
//! corner at `ORIGIN + d` m on x and z (default 2; 0 puts it on the volume's faces), `GEOMETRY`
//! `all` (default) or `none` (no occlusion), the fractions `d` (default 0, 0.25, 0.5, 0.75), the
//! VPLs' shift towards the light in cells (`Settings::light_shift_cells`; default 0, the light
//! along [`SUN`]) besides the half cell along the normal, `SURFACES` `on` (default) or `off`: the
//! read's cells weighed by the surfaces between them and the lookup point
//! (`Settings::lookup_surfaces`, from the same surfels; only with the geometry).
use glam::{DVec3, DVec4, Vec3};
use lpv::grid::GridPlacement;
use lpv::reference::geometry::{self, OcclusionModel};
use lpv::reference::{self, sweep, InjectionShift, LookupRule};

const HEIGHT: f64 = 8.0;
/// The direction towards the sun when the VPLs are also shifted towards it: cornell_sun's sun,
/// which lights its red wall and floor, turned into this example's frame (the wall's normal +x,
/// the floor's +z), normalised.
const SUN: DVec4 = DVec4::new(0.451, 0.0, 0.892, 0.0);
const DISTANCES: [f64; 8] = [0.05, 0.15, 0.3, 0.5, 0.75, 1.0, 1.5, 2.0];

mod common;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let origin: f64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(2.0);
    let occl = args.get(2).map(String::as_str) != Some("none");
    let light_cells: f64 = args.get(4).and_then(|s| s.parse().ok()).unwrap_or(0.0);
    let seen = args.get(5).map(String::as_str) != Some("off");
    let h = 1.0;
    let n = 16;
    let grid = GridPlacement { origin: Vec3::ZERO, cell_size: h as f32, resolution: n };
    println!("corner at {origin} m, occlusion {occl}, light shift {light_cells} cells, surfaces {seen}; floor E/(pi L) at x m from the wall; then the wall's at z m above the floor");
    let ds: Vec<f64> =
        args.get(3).map(|s| s.split(',').map(|x| x.parse().unwrap()).collect()).unwrap_or(vec![0.0, 0.25, 0.5, 0.75]);
    let shift = InjectionShift { normal_cells: 0.5, light_cells, light: SUN };
    for d in ds {
        for floor_l in [0.0, 1.0] {
            let (x0, z0) = (origin + d * h, origin + d * h);
            let (mut surfels, mut vpls) = (Vec::new(), Vec::new());
            let per = 4.0;
            let len = n as f64 - x0;
            let corner = DVec3::new(x0, 0.0, z0);
            let floor = (corner, DVec3::X * len, DVec3::Y * n as f64);
            common::rect(&mut surfels, &mut vpls, &grid, floor, DVec3::Z, floor_l, per, &shift);
            let wall = (corner, DVec3::Y * n as f64, DVec3::Z * HEIGHT.min(n as f64 - z0));
            common::rect(&mut surfels, &mut vpls, &grid, wall, DVec3::X, 1.0, per, &shift);
            let injected = reference::inject(&vpls, &grid);
            let cell_surfaces = geometry::cell_surfaces(std::slice::from_ref(&surfels), &grid);
            let surfaces = (occl && seen).then_some(&cell_surfaces);
            let gv = geometry::inject_geometry(&[surfels], &grid, OcclusionModel::AbsCosine);
            let (faces, bins) = (geometry::face_transmittance(&gv, n), sweep::bin_transmittance(&gv, n, 4));
            let occlusion = occl.then_some(sweep::SweepOcclusion { bins: &bins, faces: &faces });
            let period = sweep::JITTER_PERIOD;
            let mut axes = reference::AxisGrid::zeros(n);
            for f in 0..period {
                let b = sweep::jittered_bins(4, f);
                let one = sweep::sweep_axes_along(&injected, &b, Some(sweep::dither_phase(f)), occlusion);
                for (a, o) in axes.cells.iter_mut().zip(&one.cells) {
                    for (x, y) in a.iter_mut().flatten().zip(o.iter().flatten()) {
                        *x += y / period as f64;
                    }
                }
            }
            let sh = reference::ShGrid::zeros(n);
            let rule = LookupRule { offset_cells: 0.5, in_front: true, dampening: false };
            // Albedo 1: E / pi.
            let read = |p: DVec3, nrm: DVec3| {
                reference::indirect_radiance_by_axis_seen(&sh, &axes, &grid, p, nrm, DVec3::ONE, rule, surfaces).x
            };
            print!("d {d:.2} floor lit {floor_l}: floor");
            for x in DISTANCES {
                print!(" {:6.3}", read(DVec3::new(x0 + x, 8.0, z0), DVec3::Z));
            }
            print!(" | wall");
            for z in DISTANCES {
                print!(" {:6.3}", read(DVec3::new(x0, 8.0, z0 + z), DVec3::X));
            }
            println!();
        }
    }
    print!("exact floor         ");
    for x in DISTANCES {
        print!(" {:6.3}", 0.5 * (1.0 - x / (x * x + HEIGHT * HEIGHT).sqrt()));
    }
    print!(" | wall (floor lit) ");
    for z in DISTANCES {
        print!(" {:6.3}", 0.5 * (1.0 - z / (z * z + 100.0f64).sqrt()));
    }
    println!();
}
