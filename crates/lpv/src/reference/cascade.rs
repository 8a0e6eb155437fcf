//! Nested cascades (N.6.4): where each cascade is trusted, how the lookups combine, and which
//! VPLs each cascade's second volume holds. The f64 reference of `lpv.apply` with cascades and
//! of the ring injection (docs/technique.md, section 6b).
//!
//! Cascade `c` (0 the finest) holds two volumes:
//! - `A_c`, the transport of every VPL inside its box;
//! - for `c >= 1`, `D_c`, the transport of the VPLs inside its box but outside cascade
//!   `c - 1`'s (the *ring*).
//!
//! A point in cascade `j`'s region reads `A_j + sum_{c > j} D_c`. Telescoping over the nested
//! boxes, that holds every VPL inside the outermost box exactly once, at the finest resolution
//! that holds it: a VPL in box `j` arrives through `A_j` alone, one in box `c` but not box
//! `c - 1` (for `c > j`) through `D_c` alone. Near an inner cascade's border the regions blend
//! with weights that sum to one, so no light is counted twice there either.

use super::{indirect_radiance_with, LookupRule, ShGrid, Vpl};
use crate::grid::GridPlacement;
use glam::DVec3;

/// Cells inside an inner cascade's faces where its weight is still 0: the reach of its lookup
/// (the trilinear footprint of half a cell, plus the half-cell lookup offset) stays inside the
/// box beyond this.
pub const BORDER_CELLS: f64 = 1.0;

/// `3 x^2 - 2 x^3` on `[0, 1]`, clamped: continuous with a continuous derivative.
pub fn smoothstep(x: f64) -> f64 {
    let t = x.clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// How far inside `g`'s box `p` lies, in `g`'s cells (negative outside): the distance to the
/// nearest face.
pub fn depth_in_cells(p: DVec3, g: &GridPlacement) -> f64 {
    let c = g.grid_from_world(p);
    let n = g.resolution as f64;
    c.min_element().min((DVec3::splat(n) - c).min_element())
}

/// The weight an inner cascade claims at `p`: 0 within [`BORDER_CELLS`] of its faces (and
/// outside), rising by a smoothstep over `band_cells` to 1.
pub fn coverage(p: DVec3, g: &GridPlacement, band_cells: f64) -> f64 {
    smoothstep((depth_in_cells(p, g) - BORDER_CELLS) / band_cells)
}

/// Each cascade's region weight at `p` (`levels` finest first): `w_j = s_j prod_{i<j} (1 - s_i)`
/// with `s` the [`coverage`], and the outermost takes the rest. They sum to one.
pub fn weights(p: DVec3, levels: &[GridPlacement], band_cells: f64) -> Vec<f64> {
    let mut rest = 1.0;
    let mut out = Vec::with_capacity(levels.len());
    for (j, g) in levels.iter().enumerate() {
        let s = if j + 1 == levels.len() { 1.0 } else { coverage(p, g, band_cells) };
        out.push(s * rest);
        rest *= 1.0 - s;
    }
    out
}

/// The weight of cascade `c`'s ring volume `D_c` at `p`: the weight of the regions finer than
/// `c`, `1 - prod_{i<c} (1 - s_i)` (0 for the finest).
pub fn ring_weight(p: DVec3, levels: &[GridPlacement], c: usize, band_cells: f64) -> f64 {
    1.0 - levels[..c].iter().map(|g| 1.0 - coverage(p, g, band_cells)).product::<f64>()
}

/// Whether cascade `hole`'s injection holds a VPL at `p`: the cell of `p` lies in its box (the
/// test `reference::inject` makes).
pub fn holds(hole: &GridPlacement, p: DVec3) -> bool {
    hole.contains_cell(hole.cell_of(p))
}

/// `reference::inject` of the VPLs that `hole` does not hold: a ring volume.
pub fn inject_ring(vpls: &[Vpl], grid: &GridPlacement, hole: &GridPlacement) -> ShGrid {
    let outside: Vec<Vpl> = vpls.iter().filter(|v| !holds(hole, v.position)).copied().collect();
    super::inject(&outside, grid)
}

/// One cascade's volumes, as `lpv.apply` reads them.
pub struct Level<'a> {
    pub grid: GridPlacement,
    /// `A_c`: every VPL in the box.
    pub all: &'a ShGrid,
    /// `D_c` (cascades after the first): the VPLs outside the next finer box.
    pub ring: Option<&'a ShGrid>,
}

/// Indirect radiance at `p` (normal `n`) from nested cascades, finest first: the sum over
/// cascades of `w_c A_c + ring_weight_c D_c`, each looked up as [`indirect_radiance_with`]
/// does in its own cells (zero outside its box).
pub fn cascaded_radiance(
    levels: &[Level],
    p: DVec3,
    n: DVec3,
    albedo: DVec3,
    rule: LookupRule,
    band_cells: f64,
) -> DVec3 {
    let grids: Vec<GridPlacement> = levels.iter().map(|l| l.grid).collect();
    let w = weights(p, &grids, band_cells);
    let mut sum = DVec3::ZERO;
    for (c, level) in levels.iter().enumerate() {
        let look = |g: &ShGrid| indirect_radiance_with(g, &level.grid, p, n, albedo, rule);
        if w[c] > 0.0 {
            sum += w[c] * look(level.all);
        }
        if let Some(ring) = level.ring {
            let r = ring_weight(p, &grids, c, band_cells);
            if r > 0.0 {
                sum += r * look(ring);
            }
        }
    }
    sum
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cascade::{place, PlaceInputs};
    use glam::Vec3;
    use rand::{Rng, SeedableRng};

    fn nested(count: u32) -> Vec<GridPlacement> {
        place(&PlaceInputs {
            eye: Vec3::new(0.3, 1.1, -0.7),
            forward: Vec3::new(0.6, -0.2, 0.8).normalize(),
            scene: (Vec3::splat(-100.0), Vec3::splat(100.0)),
            resolution: 16,
            count,
            outer_cell: 2.0,
            view_shift: 0.25,
            inner_margin_cells: 3.0,
            snap: true,
        })
    }

    #[test]
    fn weights_sum_to_one_and_favour_the_finest() {
        let levels = nested(4);
        let mut rng = rand::rngs::StdRng::seed_from_u64(3);
        for _ in 0..2000 {
            let p =
                DVec3::new(rng.random_range(-20.0..20.0), rng.random_range(-20.0..20.0), rng.random_range(-20.0..20.0));
            let w = weights(p, &levels, 2.0);
            assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-12, "weights {w:?} at {p}");
            assert!(w.iter().all(|&x| (0.0..=1.0).contains(&x)));
            for (j, g) in levels.iter().enumerate().take(levels.len() - 1) {
                let d = depth_in_cells(p, g);
                if d < BORDER_CELLS {
                    assert_eq!(w[j], 0.0, "cascade {j} used {d} cells from its face");
                }
                if d >= BORDER_CELLS + 2.0 {
                    assert!(w[j + 1..].iter().all(|&x| x == 0.0), "coarser cascades used deep inside {j}");
                }
            }
            // The ring weights are the weights of the finer regions.
            for c in 0..levels.len() {
                let finer: f64 = w[..c].iter().sum();
                assert!((ring_weight(p, &levels, c, 2.0) - finer).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn coverage_is_continuous_across_the_band() {
        let g = GridPlacement { origin: glam::Vec3::ZERO, cell_size: 0.5, resolution: 16 };
        let mut last = coverage(DVec3::new(-0.1, 4.0, 4.0), &g, 2.0);
        for i in 0..=4000 {
            let x = i as f64 * 0.001;
            let s = coverage(DVec3::new(x, 4.0, 4.0), &g, 2.0);
            // The smoothstep's steepest slope is 1.5 per band: 1.5 / (2 cells * 0.5 m) per metre.
            assert!((s - last).abs() <= 1.5 * 0.001 + 1e-12, "jump at x = {x}");
            last = s;
        }
        assert_eq!(coverage(DVec3::new(0.49, 4.0, 4.0), &g, 2.0), 0.0);
        assert_eq!(coverage(DVec3::new(1.5, 4.0, 4.0), &g, 2.0), 1.0);
    }

    /// Each VPL reaches every point once: summed over the volumes a point reads, with their
    /// weights, the count of volumes holding a given VPL is exactly one.
    #[test]
    fn every_vpl_is_counted_once_at_every_point() {
        let levels = nested(4);
        let mut rng = rand::rngs::StdRng::seed_from_u64(9);
        let outer = levels.last().unwrap();
        let inside = |rng: &mut rand::rngs::StdRng| {
            let u = DVec3::new(rng.random(), rng.random(), rng.random());
            outer.origin.as_dvec3() + u * outer.extent() as f64
        };
        for _ in 0..500 {
            let (v, p) = (inside(&mut rng), inside(&mut rng));
            let w = weights(p, &levels, 2.0);
            let mut count = 0.0;
            for (c, g) in levels.iter().enumerate() {
                let in_all = holds(g, v);
                let in_ring = c > 0 && in_all && !holds(&levels[c - 1], v);
                count += w[c] * in_all as u32 as f64 + ring_weight(p, &levels, c, 2.0) * in_ring as u32 as f64;
            }
            assert!((count - 1.0).abs() < 1e-12, "VPL at {v} counted {count} times at {p}");
        }
    }
}
