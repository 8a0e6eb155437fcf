//! How far propagation carries light, on the CPU reference alone (issue 10, "transport").
//!
//! One VPL (flux 1 W, normal +x) in an empty volume of 1 m cells, no occlusion: the irradiance
//! the propagated volume gives a surface facing it, at distance r along its normal and at 45
//! degrees from it, over what the VPL gives there in vacuum, `I(theta) / r^2` with
//! `I(theta) = Phi cos(theta) / pi`. 1 is exact transport; the table shows how the ratio falls
//! with distance and how many iterations it takes to build up.
//!
//! `cargo run --release -p lpv --example reach [SCHEME]` (SCHEME: six, the default, or five).

use glam::{DVec3, Vec3};
use lpv::grid::GridPlacement;
use lpv::reference::{self, PropagationScheme, Vpl};

const N: u32 = 64;
const SOURCE: DVec3 = DVec3::new(4.5, 32.5, 32.5);

fn main() {
    let scheme = match std::env::args().nth(1).as_deref() {
        None | Some("six") => PropagationScheme::SixDirection,
        Some("five") => PropagationScheme::FiveFace,
        Some(other) => {
            eprintln!("error: unknown scheme '{other}' (six or five)");
            std::process::exit(2);
        }
    };
    let grid = GridPlacement { origin: Vec3::ZERO, cell_size: 1.0, resolution: N };
    let vpl = Vpl { position: SOURCE, normal: DVec3::X, flux: DVec3::ONE };
    let injected = reference::inject(&[vpl], &grid);
    let distances = [2.0, 4.0, 8.0, 16.0, 24.0, 32.0, 48.0];
    let iterations = [8u32, 16, 32, 64, 128, 256];
    println!("{scheme:?}: irradiance from the volume over the VPL's own, I(theta) / r^2");
    for (label, dir) in [("on the axis", DVec3::X), ("at 45 degrees", DVec3::new(1.0, 1.0, 0.0).normalize())] {
        println!("\n{label}:\n");
        let header: Vec<String> = distances.iter().map(|r| format!("r = {r}")).collect();
        println!("| iterations | {} |", header.join(" | "));
        println!("|---|{}", "---|".repeat(distances.len()));
        let mut sum = injected.clone();
        let mut step = injected.clone();
        let mut done = 0;
        for &k in &iterations {
            while done < k {
                step = reference::propagate_step_with(&step, scheme);
                for (acc, add) in sum.cells.iter_mut().zip(&step.cells) {
                    for (a, b) in acc.iter_mut().zip(add) {
                        for (x, y) in a.iter_mut().zip(b) {
                            *x += y;
                        }
                    }
                }
                done += 1;
            }
            let row: Vec<String> = distances
                .iter()
                .map(|&r| {
                    let p = SOURCE + dir * r;
                    if !grid.contains_cell(grid.cell_of(p)) {
                        return "-".into();
                    }
                    let got = reference::irradiance(&reference::sample_trilinear(&sum, &grid, p), -dir).x;
                    let want = dir.x / std::f64::consts::PI / (r * r);
                    format!("{:.3}", got / want)
                })
                .collect();
            println!("| {k} | {} |", row.join(" | "));
        }
    }
}
