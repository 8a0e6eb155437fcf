//! What the near-field examples (`nearfield`, `corner`) share.

use glam::DVec3;
use lpv::grid::GridPlacement;
use lpv::reference::geometry::Surfel;
use lpv::reference::{self, InjectionShift, Vpl};
use std::f64::consts::PI;

/// The surfels of a rectangle (corner `c`, edges `a` and `b`, normal `n`, albedo 1/2), `per` to
/// a metre, added to `surfels`; where it sends out radiance `l` (Lambertian), their VPLs too,
/// injected at `shift`.
#[allow(clippy::too_many_arguments)]
pub fn rect(
    surfels: &mut Vec<Surfel>,
    vpls: &mut Vec<Vpl>,
    grid: &GridPlacement,
    (c, a, b): (DVec3, DVec3, DVec3),
    n: DVec3,
    l: f64,
    per: f64,
    shift: &InjectionShift,
) {
    let (na, nb) = ((a.length() * per).round() as usize, (b.length() * per).round() as usize);
    let area = a.length() * b.length() / (na * nb) as f64;
    for i in 0..na {
        for j in 0..nb {
            let p = c + a * ((i as f64 + 0.5) / na as f64) + b * ((j as f64 + 0.5) / nb as f64);
            surfels.push(Surfel { position: p, normal: n, area, albedo: Some(DVec3::splat(0.5)) });
            if l > 0.0 {
                vpls.push(reference::vpl_from_surfel(p, n, DVec3::splat(PI * l * area), grid, shift));
            }
        }
    }
}
