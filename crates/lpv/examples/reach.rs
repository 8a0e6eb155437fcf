//! How far propagation carries light, on the CPU reference alone (issue 10, "transport").
//!
//! One VPL (flux 1 W, normal +x) in an empty volume of 1 m cells, no occlusion: the irradiance
//! the propagated volume gives a surface facing it, at distance r along its normal and at 45
//! degrees from it, over what the VPL gives there in vacuum, `I(theta) / r^2` with
//! `I(theta) = Phi cos(theta) / pi`. 1 is exact transport; the table shows how the ratio falls
//! with distance and how many iterations it takes to build up.
//!
//! `cargo run --release -p lpv --example reach [six | five | cascade K1 K2 | squares]`: the
//! six-direction scheme (default), the five-face one, `squares` (below), or a two-level trial: K1 steps on the 64^3 grid, then
//! the light still in flight (the last step's result) continued for K2 steps on a 32^3 grid of
//! 2 m cells, whose accumulated radiance adds to the fine grid's. Restriction adds the eight
//! children's intensities, so the coarse radiance `I / (2h)^2` is their radiance summed over 4;
//! a coarse cell carries the in-flight flux of a one-cell-thick front through 2h per step, so its
//! accumulated radiance matches the fine grid's where both are smooth (docs/results.md, Reach).
//!
//! `squares` compares the propagation with the sweep transport (`reference::sweep`), whose
//! light arrives in beams (ray effects), so that a single point's irradiance says little: the
//! power a square of cells facing the VPL receives at distance r on its axis (side 2 r + 1, at
//! most the volume's), summed over the square's cells, over the vacuum's two-band value there,
//! `sum (1/4 + (1/2) w.x) I2(w) / d^2`: a beam's irradiance in two bands (the clamped cosine's
//! bands 0 and 1) from the VPL's two-band intensity `I2` as injected, so that 1 is exact
//! transport of what was injected.

use glam::{DVec3, IVec3, Vec3};
use lpv::grid::GridPlacement;
use lpv::reference::{self, PropagationScheme, ShGrid, Vpl};
use lpv::sh::Sh4;

const N: u32 = 64;
const SOURCE: DVec3 = DVec3::new(4.5, 32.5, 32.5);
const DISTANCES: [f64; 7] = [2.0, 4.0, 8.0, 16.0, 24.0, 32.0, 48.0];

fn add_scaled(sum: &mut [Sh4; 3], add: &[Sh4; 3], s: f64) {
    for (a, b) in sum.iter_mut().zip(add) {
        for (x, y) in a.iter_mut().zip(b) {
            *x += s * y;
        }
    }
}

fn add(sum: &mut ShGrid, g: &ShGrid) {
    for (a, b) in sum.cells.iter_mut().zip(&g.cells) {
        add_scaled(a, b, 1.0);
    }
}

/// The irradiance ratio at each distance along `dir` from the volumes' accumulated radiance.
fn row(levels: &[(&ShGrid, &GridPlacement)], dir: DVec3) -> String {
    let cells: Vec<String> = DISTANCES
        .iter()
        .map(|&r| {
            let p = SOURCE + dir * r;
            if !levels[0].1.contains_cell(levels[0].1.cell_of(p)) {
                return "-".into();
            }
            let mut l = [[0.0; 4]; 3];
            for (g, placement) in levels {
                add_scaled(&mut l, &reference::sample_trilinear(g, placement, p), 1.0);
            }
            let got = reference::irradiance(&l, -dir).x;
            format!("{:.3}", got / (dir.x / std::f64::consts::PI / (r * r)))
        })
        .collect();
    cells.join(" | ")
}

const DIRECTIONS: [(&str, DVec3); 2] = [
    ("on the axis", DVec3::X),
    ("at 45 degrees", DVec3::new(std::f64::consts::FRAC_1_SQRT_2, std::f64::consts::FRAC_1_SQRT_2, 0.0)),
];

fn header() {
    let h: Vec<String> = DISTANCES.iter().map(|r| format!("r = {r}")).collect();
    println!("| steps | {} |", h.join(" | "));
    println!("|---|{}", "---|".repeat(DISTANCES.len()));
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let fine = GridPlacement { origin: Vec3::ZERO, cell_size: 1.0, resolution: N };
    let vpl = Vpl { position: SOURCE, normal: DVec3::X, flux: DVec3::ONE };
    let injected = reference::inject(&[vpl], &fine);
    if args.first().map(String::as_str) == Some("squares") {
        squares(&injected, &fine);
        return;
    }
    let scheme = match args.first().map(String::as_str) {
        None | Some("six") | Some("cascade") => PropagationScheme::SixDirection,
        Some("five") => PropagationScheme::FiveFace,
        Some(other) => {
            eprintln!("error: unknown mode '{other}' (six, five, cascade K1 K2 or squares)");
            std::process::exit(2);
        }
    };
    if args.first().map(String::as_str) == Some("cascade") {
        let k: Vec<u32> = args[1..].iter().filter_map(|s| s.parse().ok()).collect();
        let [k1, k2] = k[..] else {
            eprintln!("error: cascade needs K1 and K2, the fine and coarse step counts");
            std::process::exit(2);
        };
        cascade(&injected, &fine, k1, k2);
        return;
    }
    println!("{scheme:?}: irradiance from the volume over the VPL's own, I(theta) / r^2");
    for (label, dir) in DIRECTIONS {
        println!("\n{label}:\n");
        header();
        let (mut sum, mut step, mut done) = (injected.clone(), injected.clone(), 0);
        for k in [8u32, 16, 32, 64, 128, 256] {
            while done < k {
                step = reference::propagate_step_with(&step, scheme);
                add(&mut sum, &step);
                done += 1;
            }
            println!("| {k} | {} |", row(&[(&sum, &fine)], dir));
        }
    }
}

fn cascade(injected: &ShGrid, fine: &GridPlacement, k1: u32, k2: u32) {
    let coarse = GridPlacement { origin: Vec3::ZERO, cell_size: 2.0, resolution: N / 2 };
    let scheme = PropagationScheme::SixDirection;
    let (mut sum, mut step) = (injected.clone(), injected.clone());
    for _ in 0..k1 {
        step = reference::propagate_step_with(&step, scheme);
        add(&mut sum, &step);
    }
    let mut in_flight = ShGrid::zeros(N / 2);
    for z in 0..N as i32 {
        for y in 0..N as i32 {
            for x in 0..N as i32 {
                let child = step.get(IVec3::new(x, y, z)).expect("inside");
                let i = coarse.cell_index(IVec3::new(x / 2, y / 2, z / 2));
                add_scaled(&mut in_flight.cells[i], child, 0.25);
            }
        }
    }
    let mut coarse_sum = ShGrid::zeros(N / 2);
    for _ in 0..k2 {
        in_flight = reference::propagate_step_with(&in_flight, scheme);
        add(&mut coarse_sum, &in_flight);
    }
    println!("{k1} steps on 64^3, then {k2} on 32^3 (cost of {:.1} fine steps):", k1 as f64 + k2 as f64 / 8.0);
    for (label, dir) in DIRECTIONS {
        println!("\n{label}:\n");
        header();
        println!("| {k1} + {k2} | {} |", row(&[(&sum, fine), (&coarse_sum, &coarse)], dir));
    }
}

/// The `squares` table: propagation at 32 and 256 steps against the sweep with 2, 4 and 6 bins
/// per face side.
fn squares(injected: &ShGrid, fine: &GridPlacement) {
    // The VPL's two-band intensity per watt (normal +x): its cosine lobe over pi.
    let vpl_lobe = lpv::sh::sh_project_cosine_lobe(DVec3::X).map(|c| c / std::f64::consts::PI);
    let ratio = |g: &ShGrid| -> String {
        let cells: Vec<String> = DISTANCES
            .iter()
            .map(|&r| {
                let x = SOURCE.x + r;
                if !fine.contains_cell(fine.cell_of(DVec3::new(x, SOURCE.y, SOURCE.z))) {
                    return "-".into();
                }
                let half = (r as i32).min(31);
                let (mut got, mut want) = (0.0, 0.0);
                for j in -half..=half {
                    for i in -half..=half {
                        let p = DVec3::new(x, SOURCE.y + i as f64, SOURCE.z + j as f64);
                        let c = g.get(fine.cell_of(p)).expect("inside");
                        got += lpv::sh::sh_irradiance(&c[0], DVec3::X);
                        let d = p - SOURCE;
                        let w = d.normalize();
                        let intensity = lpv::sh::sh_eval(&vpl_lobe, w);
                        want += (0.25 + 0.5 * w.x) * intensity / d.length_squared();
                    }
                }
                format!("{:.3}", got / want)
            })
            .collect();
        cells.join(" | ")
    };
    println!("Power on a square of cells facing the VPL at distance r, over the vacuum's (two bands, as injected)\n");
    let h: Vec<String> = DISTANCES.iter().map(|r| format!("r = {r}")).collect();
    println!("| transport | {} |", h.join(" | "));
    println!("|---|{}", "---|".repeat(DISTANCES.len()));
    let (mut sum, mut step) = (injected.clone(), injected.clone());
    for k in 1..=256u32 {
        step = reference::propagate_step_with(&step, PropagationScheme::SixDirection);
        add(&mut sum, &step);
        if k == 32 || k == 256 {
            println!("| propagation, {k} steps | {} |", ratio(&sum));
        }
    }
    for k in [2, 4, 6] {
        let swept = reference::sweep::sweep(injected, k, None);
        println!("| sweep, k = {k} | {} |", ratio(&swept));
    }
}
