//! Small point lights cached in the volume (N.5.6.1; `lpv.lights`), in f64.
//!
//! A point light of radiant intensity `I` (W/sr) and range `R` gives, at a point `x` at
//! distance `r < R`, radiance arriving from the single direction `w = (x - p) / r` (of travel):
//! `L(x, v) = I W(r) / r^2 delta(v - w)`, with the KHR_lights_punctual window
//! `W(r) = 1 - (r / R)^4`. Its two-band SH vector is `I W(r) / r^2 Y(w)`. A cell holds the mean
//! of that vector over its own box, the way a VPL lands in the cell that contains it:
//!
//! `v_c = 1/h^3 int_cell I W(r) / r^2 Y(w) dx = I/h^3 int_S2 int_0^R 1_cell(p + r w) W(r) Y(w) dr dw`
//!
//! (the `r^2` of the volume element cancels the inverse square: no singularity at the light).
//! The volume integral of the field is kept exactly: summed over all cells, band 0 is
//! `I SH_C0 4 pi 0.8 R / h^3` (`int_0^R W = 0.8 R`), band 1 is zero.
//!
//! The GPU evaluates the integral with a fixed rule ([`rule_samples`]): `SHELLS` radii
//! stratified by `W` (equal weights) on each of `2 P` rays, a spherical Fibonacci set of `P`
//! directions and their antipodes (so that band 1 sums to exactly zero over a cell holding the
//! whole light). `P` grows with the square of the range in cells ([`direction_pairs_for`]), so
//! that at least five rays cross a cell at the range's distance. [`inject`] is that rule, tested against the integral by Sobol' sampling in
//! (direction, distance).

use super::{AxisGrid, ShGrid};
use crate::grid::GridPlacement;
use crate::sh::{self, Sh4};
use glam::{DVec3, IVec3};
use std::f64::consts::PI;

/// Radial strata per ray.
pub const SHELLS: usize = 8;
/// Rays of the longest ranges: this many directions and their antipodes.
pub const DIRECTION_PAIRS: usize = 128;
/// The direction sets of the rule, smallest first (lights.wgsl holds them one after another).
pub const PAIR_SETS: [usize; 4] = [16, 32, 64, 128];
/// Samples of the rule for the longest ranges.
pub const SAMPLES: usize = SHELLS * 2 * DIRECTION_PAIRS;
/// `int_0^1 (1 - t^4) dt`: the window's mean over the range.
pub const WINDOW_MEAN: f64 = 0.8;
/// The largest range, in cells, the GPU's footprint of `FOOTPRINT_SIDE^3` cells holds:
/// a ball of radius `R` touches at most `floor(2 R / h) + 2` cells along an axis.
pub const MAX_RANGE_CELLS: f64 = 2.0;
/// Cells per axis of one light's footprint on the GPU (lights.wgsl, `SIDE`).
pub const FOOTPRINT_SIDE: u32 = 6;

/// One cached point light.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointLight {
    pub position: DVec3,
    /// Radiant intensity, W/sr per channel.
    pub intensity: DVec3,
    /// Distance (m) at which the window reaches zero.
    pub range: f64,
}

/// The cumulative window over the range, `F(t) = (t - t^5 / 5) / 0.8` for `t = r / R`.
fn window_cdf(t: f64) -> f64 {
    (t - t.powi(5) / 5.0) / WINDOW_MEAN
}

/// The radii of the shells as fractions of the range: `F(t_g) = (g + 1/2) / SHELLS`, so every
/// shell carries the same share of `int W`.
pub fn shell_fractions() -> [f64; SHELLS] {
    std::array::from_fn(|g| {
        let u = (g as f64 + 0.5) / SHELLS as f64;
        // F is increasing with F' = (1 - t^4) / 0.8 > 0 below 1: Newton from u converges.
        let mut t = u;
        for _ in 0..50 {
            t -= (window_cdf(t) - u) * WINDOW_MEAN / (1.0 - t.powi(4));
            t = t.clamp(0.0, 0.999_999);
        }
        t
    })
}

/// The direction pairs of a light of `range` in cells of `cell`: the smallest set of
/// [`PAIR_SETS`] with `P >= 32 (R / h)^2` (at least `10 pi (R / h)^2`), so that
/// `2 P / (4 pi (R / h)^2) >= 5` rays cross a cell at the range's distance.
pub fn direction_pairs_for(range: f64, cell: f64) -> usize {
    let need = 32.0 * (range / cell).powi(2);
    PAIR_SETS.into_iter().find(|&p| p as f64 >= need).unwrap_or(DIRECTION_PAIRS)
}

/// The spherical Fibonacci set of `DIRECTION_PAIRS` unit vectors (the rays are these and their
/// negatives).
pub fn direction_pairs() -> Vec<DVec3> {
    fibonacci(DIRECTION_PAIRS)
}

/// The spherical Fibonacci set of `n` unit vectors.
pub fn fibonacci(n: usize) -> Vec<DVec3> {
    let golden = PI * (3.0 - 5f64.sqrt());
    (0..n)
        .map(|i| {
            let z = 1.0 - (2.0 * i as f64 + 1.0) / n as f64;
            let s = (1.0 - z * z).max(0.0).sqrt();
            let phi = golden * i as f64;
            DVec3::new(s * phi.cos(), s * phi.sin(), z)
        })
        .collect()
}

/// Every sample of the rule with `pairs` direction pairs: (direction, distance from the light in
/// units of the range).
pub fn rule_samples(pairs: usize) -> Vec<(DVec3, f64)> {
    let shells = shell_fractions();
    let pairs = fibonacci(pairs);
    let mut out = Vec::with_capacity(SHELLS * 2 * pairs.len());
    for sign in [1.0, -1.0] {
        for w in &pairs {
            for &t in &shells {
                out.push((*w * sign, t));
            }
        }
    }
    out
}

/// The factor from a sum of `Y(w)` over samples to a cell's radiance SH:
/// `I 4 pi 0.8 R / (h^3 N)` per channel, `N` the light's samples.
pub fn sample_weight(light: &PointLight, cell_size: f64) -> DVec3 {
    let samples = SHELLS * 2 * direction_pairs_for(light.range, cell_size);
    light.intensity * (4.0 * PI * WINDOW_MEAN * light.range / (cell_size.powi(3) * samples as f64))
}

/// The rule's SH shape per cell (`sum Y(w)` over the samples that fall in it), keyed by cell.
pub fn rule_shape(light: &PointLight, grid: &GridPlacement) -> Vec<(IVec3, Sh4)> {
    let mut cells: Vec<(IVec3, Sh4)> = Vec::new();
    for (w, t) in rule_samples(direction_pairs_for(light.range, grid.cell_size as f64)) {
        let c = grid.cell_of(light.position + w * (t * light.range));
        let y = sh::sh_basis(w);
        match cells.iter_mut().find(|(k, _)| *k == c) {
            Some((_, acc)) => sh::sh_add_scaled(acc, &y, 1.0),
            None => cells.push((c, y)),
        }
    }
    cells
}

/// `lights` injected by the rule into a volume at `grid` (cells outside it dropped); with
/// `hole`, the lights whose position that placement holds are left out (a ring volume,
/// `reference::cascade`).
pub fn inject(lights: &[PointLight], grid: &GridPlacement, hole: Option<&GridPlacement>) -> ShGrid {
    let mut out = ShGrid::zeros(grid.resolution);
    for light in lights {
        if hole.is_some_and(|h| super::cascade::holds(h, light.position)) {
            continue;
        }
        let weight = sample_weight(light, grid.cell_size as f64);
        for (c, shape) in rule_shape(light, grid) {
            if let Some(i) = out.index(c) {
                for ch in 0..3 {
                    sh::sh_add_scaled(&mut out.cells[i][ch], &shape, weight[ch]);
                }
            }
        }
    }
    out
}

/// How far along a surface's axis normal, in cells, the lookup's trilinear weights lie from the
/// surface on average over the surface's place in the cells (the centroid of the read's kernel,
/// with `offset_cells` and `in_front` of [`super::LookupRule`]): storing a field that far along
/// the normal makes the read of a field that varies linearly across the cells exact on the
/// average over places. Without the lookup in front the read's weights are a trilinear hat about
/// the lookup point: `o`. In front, for `o < 1`: with `f` the lookup point's place above the
/// lower cell centre (uniform), both cells are kept while `f < o` (centroid `o`), only the upper
/// one at `o + 1 - f` otherwise; averaged, `o^2 + int_o^1 (o + 1 - f) df = 1/2 + o^2 / 2`
/// (0.625 for the default `o = 1/2`). From `o = 1` on, no cell behind the surface has weight.
pub fn read_centroid_cells(offset_cells: f64, in_front: bool) -> f64 {
    if in_front && offset_cells < 1.0 {
        0.5 + 0.5 * offset_cells * offset_cells
    } else {
        offset_cells
    }
}

/// The rule's irradiance-by-axis shape per cell (`sum c(w)_m` over the samples, `c(w)_m =
/// max(0, -w.m)` for the six axis normals `m` in [`AxisGrid`]'s order: a sample is light
/// travelling along `w`), keyed by cell: [`rule_shape`]'s twin for
/// [`crate::LookupBasis::Axes`]. Slot `m`'s share of a sample at `x` lands in the cell that holds
/// `x + shift_cells h m`: a surface of normal `m` at `x` reads cells [`read_centroid_cells`] in
/// front of itself on average, so the light it receives is stored where its read looks
/// (docs/technique.md 1c, "Where the light is read").
pub fn rule_axes_shape(light: &PointLight, grid: &GridPlacement, shift_cells: f64) -> Vec<(IVec3, [f64; 6])> {
    let mut cells: Vec<(IVec3, [f64; 6])> = Vec::new();
    let shift = shift_cells * grid.cell_size as f64;
    for (w, t) in rule_samples(direction_pairs_for(light.range, grid.cell_size as f64)) {
        let x = light.position + w * (t * light.range);
        for slot in 0..6usize {
            let (axis, sign) = (slot / 2, if slot.is_multiple_of(2) { 1.0 } else { -1.0 });
            let share = (-sign * w[axis]).max(0.0);
            if share == 0.0 {
                continue;
            }
            let mut m = DVec3::ZERO;
            m[axis] = sign;
            let c = grid.cell_of(x + m * shift);
            match cells.iter_mut().find(|(k, _)| *k == c) {
                Some((_, acc)) => acc[slot] += share,
                None => {
                    let mut acc = [0.0; 6];
                    acc[slot] = share;
                    cells.push((c, acc));
                }
            }
        }
    }
    cells
}

/// [`inject`]'s irradiance by axis: the same samples and weights through [`rule_axes_shape`]
/// (slots stored `shift_cells` cells along their normal).
pub fn inject_axes(
    lights: &[PointLight],
    grid: &GridPlacement,
    hole: Option<&GridPlacement>,
    shift_cells: f64,
) -> AxisGrid {
    let mut out = AxisGrid::zeros(grid.resolution);
    let n = grid.resolution as i32;
    for light in lights {
        if hole.is_some_and(|h| super::cascade::holds(h, light.position)) {
            continue;
        }
        let weight = sample_weight(light, grid.cell_size as f64);
        for (c, shape) in rule_axes_shape(light, grid, shift_cells) {
            if c.cmplt(IVec3::ZERO).any() || c.cmpge(IVec3::splat(n)).any() {
                continue;
            }
            let i = c.x as usize + grid.resolution as usize * (c.y as usize + grid.resolution as usize * c.z as usize);
            for (slot, v) in out.cells[i].iter_mut().zip(shape) {
                for ch in 0..3 {
                    slot[ch] += v * weight[ch];
                }
            }
        }
    }
    out
}

/// `t` with `F(t) = u` (bisection: exact to 1e-15 for any `u` in [0, 1]).
pub fn inverse_window_cdf(u: f64) -> f64 {
    let (mut lo, mut hi) = (0.0, 1.0);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if window_cdf(mid) < u {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The irradiance the light itself gives a surface at `x` with normal `n`:
/// `I W(r) / r^2 max(0, n.(p - x) / r)` (zero beyond the range): what a deferred light computes.
pub fn irradiance(light: &PointLight, x: DVec3, n: DVec3) -> DVec3 {
    let d = light.position - x;
    let r = d.length();
    if !(r > 0.0 && r < light.range) {
        return DVec3::ZERO;
    }
    let window = 1.0 - (r / light.range).powi(4);
    light.intensity * (window / (r * r) * n.dot(d / r).max(0.0))
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    /// `1/h^3 int_cell W(r) / r^2 Y(w) dx` for a light of unit intensity, per cell it reaches, by `n` Sobol' samples in
    /// (direction, distance) about the light: direction uniform on the sphere, distance with density
    /// `W(r) / (0.8 R)` (inverted numerically).
    fn projection_qmc(light: &PointLight, grid: &GridPlacement, n: u32) -> Vec<(IVec3, Sh4)> {
        let mut cells: Vec<(IVec3, Sh4)> = Vec::new();
        for i in 0..n {
            // Owen-scrambled Sobol', 2^16 points per scramble seed.
            let (index, seed) = (i & 0xffff, 11 + (i >> 16));
            let u = sobol_burley::sample(index, 0, seed) as f64;
            let v = sobol_burley::sample(index, 1, seed) as f64;
            let s = sobol_burley::sample(index, 2, seed) as f64;
            let z = 1.0 - 2.0 * u;
            let rho = (1.0 - z * z).max(0.0).sqrt();
            let phi = 2.0 * PI * v;
            let w = DVec3::new(rho * phi.cos(), rho * phi.sin(), z);
            let t = inverse_window_cdf(s);
            let c = grid.cell_of(light.position + w * (t * light.range));
            match cells.iter_mut().find(|(k, _)| *k == c) {
                Some((_, acc)) => sh::sh_add_scaled(acc, &sh::sh_basis(w), 1.0),
                None => cells.push((c, sh::sh_basis(w))),
            }
        }
        let scale = 4.0 * PI * WINDOW_MEAN * light.range / ((grid.cell_size as f64).powi(3) * n as f64);
        cells.into_iter().map(|(c, acc)| (c, acc.map(|v| v * scale))).collect()
    }

    fn cell_of(projection: &[(IVec3, Sh4)], cell: IVec3) -> Sh4 {
        projection.iter().find(|(c, _)| *c == cell).map_or([0.0; 4], |(_, v)| *v)
    }

    fn grid() -> GridPlacement {
        GridPlacement { origin: Vec3::ZERO, cell_size: 0.5, resolution: 8 }
    }

    /// Slot `slot`'s normal as a cell step.
    fn slot_step(slot: usize) -> IVec3 {
        let mut m = IVec3::ZERO;
        m[slot / 2] = if slot.is_multiple_of(2) { 1 } else { -1 };
        m
    }

    #[test]
    fn the_axes_shift_moves_each_slot_along_its_normal_and_keeps_its_total() {
        let grid = grid();
        let light = PointLight { position: DVec3::new(1.93, 2.21, 2.07), intensity: DVec3::ONE, range: 0.8 };
        let plain = rule_axes_shape(&light, &grid, 0.0);
        let whole = rule_axes_shape(&light, &grid, 1.0);
        let part = rule_axes_shape(&light, &grid, 0.37);
        let at = |shape: &[(IVec3, [f64; 6])], c: IVec3, slot: usize| {
            shape.iter().find(|(k, _)| *k == c).map_or(0.0, |(_, v)| v[slot])
        };
        let mut checked = 0;
        for slot in 0..6 {
            let total = |shape: &[(IVec3, [f64; 6])]| shape.iter().map(|(_, v)| v[slot]).sum::<f64>();
            // Every slot gets the samples travelling against its normal: a quarter of the
            // clamped cosine's integral over the sphere, pi / (4 pi), of all the samples.
            let samples = (SHELLS * 2 * direction_pairs_for(light.range, grid.cell_size as f64)) as f64;
            assert!((total(&plain) / samples - 0.25).abs() < 0.01, "slot {slot}: {}", total(&plain) / samples);
            for shifted in [&whole, &part] {
                assert!((total(shifted) - total(&plain)).abs() < 1e-9 * total(&plain), "slot {slot}");
            }
            for (c, v) in &plain {
                assert_eq!(at(&whole, *c + slot_step(slot), slot), v[slot], "slot {slot} cell {c}");
                checked += (v[slot] > 0.0) as usize;
            }
        }
        assert!(checked > 20, "the light reached {checked} slots of cells");
        // A shift of part of a cell moves some samples only: the shape changes.
        assert!(plain.iter().any(|(c, v)| (0..6).any(|s| at(&part, *c, s) != v[s])));
    }

    #[test]
    fn the_read_s_centroid_is_where_the_lookup_reads_a_linear_field() {
        use super::super::{lookup_point, sample_in_front, sample_trilinear_clamped, ShGrid};
        // Band 0 of every cell is its centre's height in cells: the read of a floor at height
        // y is the mean height of its weights.
        let grid = GridPlacement { origin: Vec3::ZERO, cell_size: 1.0, resolution: 8 };
        let mut g = ShGrid::zeros(8);
        for (i, cell) in g.cells.iter_mut().enumerate() {
            cell[0][0] = (i / 8 % 8) as f64 + 0.5;
        }
        for offset in [0.0, 0.25, 0.5, 0.9, 1.3] {
            for in_front in [false, true] {
                let places = 1000;
                let mean = (0..places)
                    .map(|k| {
                        let p = DVec3::new(3.3, 3.0 + (k as f64 + 0.5) / places as f64, 4.1);
                        let q = lookup_point(p, DVec3::Y, 1.0, offset);
                        let read = if in_front {
                            sample_in_front(&g, &grid, q, p, DVec3::Y)
                        } else {
                            sample_trilinear_clamped(&g, &grid, q)
                        };
                        read[0][0] - p.y
                    })
                    .sum::<f64>()
                    / places as f64;
                let want = read_centroid_cells(offset, in_front);
                assert!((mean - want).abs() < 1e-3, "offset {offset} in front {in_front}: {mean} against {want}");
            }
        }
    }

    /// The flux a light of range `range_cells` cells, half its range above an open floor
    /// (normal +y), gives the floor through the volume read by `rule`, over the exact flux: the
    /// mean over `placements` places of the light in its cell (the read's sums over the floor
    /// and the exact one on the same points).
    fn floor_flux_ratio(range_cells: f64, rule: super::super::LookupRule, shift_cells: f64, placements: u32) -> f64 {
        let mut sum = 0.0;
        for k in 0..placements {
            // A Kronecker sequence of the light's place in its cell.
            let f = |a: f64| (0.5 + a * (k as f64 + 1.0)).fract();
            let grid = GridPlacement {
                origin: Vec3::new(-4.0 - f(0.7548776) as f32, -4.0 - f(0.5698403) as f32, -4.0 - f(0.4142135) as f32),
                cell_size: 1.0,
                resolution: 8,
            };
            let light = PointLight {
                position: DVec3::new(0.0, 0.5 * range_cells, 0.0),
                intensity: DVec3::ONE,
                range: range_cells,
            };
            let axes = inject_axes(&[light], &grid, None, shift_cells);
            let sh = inject(&[light], &grid, None);
            let (span, steps) = (range_cells + 1.5, 48);
            let (mut got, mut want) = (0.0, 0.0);
            for i in 0..steps {
                for j in 0..steps {
                    let at = |i: usize| span * (2.0 * (i as f64 + 0.5) / steps as f64 - 1.0);
                    let p = DVec3::new(at(i), 0.0, at(j));
                    got += super::super::indirect_radiance_by_axis(&sh, &axes, &grid, p, DVec3::Y, DVec3::ONE, rule).x;
                    want += irradiance(&light, p, DVec3::Y).x / PI;
                }
            }
            sum += got / want;
        }
        sum / placements as f64
    }

    /// docs/technique.md 1c, "Where the light is read": lpv.apply reads a surface half a cell in
    /// front of itself (and only the cells in front of it), so a floor below a small light read
    /// cells nearer the light than the ones its light was stored in: two-cell lights gave it
    /// 1.45 times its light, one-cell lights 0.71 (mean over 12 places of the light in its cell).
    /// Stored the read's centroid (5/8 of a cell) along each slot's normal, two-cell lights keep
    /// it within 10 %; one-cell lights come nearer but stay low (docs/results.md).
    #[test]
    fn storing_the_light_where_the_lookup_reads_it_brings_a_floor_its_flux() {
        let rule = super::super::LookupRule { offset_cells: 0.5, in_front: true, dampening: false };
        let shift = read_centroid_cells(rule.offset_cells, rule.in_front);
        assert_eq!(shift, 0.625);
        let ratio = |range, shift| floor_flux_ratio(range, rule, shift, 12);
        let (two_before, two_after) = (ratio(2.0, 0.0), ratio(2.0, shift));
        let (one_before, one_after) = (ratio(1.0, 0.0), ratio(1.0, shift));
        eprintln!("two cells {two_before:.3} -> {two_after:.3}, one cell {one_before:.3} -> {one_after:.3}");
        assert!(two_before > 1.3 && (0.9..1.1).contains(&two_after), "two cells {two_before} -> {two_after}");
        assert!(one_before < 0.75 && one_after > one_before + 0.05, "one cell {one_before} -> {one_after}");
    }

    #[test]
    fn shells_split_the_window_evenly() {
        let t = shell_fractions();
        for (g, &tg) in t.iter().enumerate() {
            assert!((window_cdf(tg) - (g as f64 + 0.5) / SHELLS as f64).abs() < 1e-12, "shell {g}: {tg}");
        }
        assert!(t.windows(2).all(|p| p[0] < p[1]) && t[SHELLS - 1] < 1.0);
        assert!((inverse_window_cdf(window_cdf(0.37)) - 0.37).abs() < 1e-12);
    }

    #[test]
    fn rays_are_unit_and_antipodal() {
        let s = rule_samples(DIRECTION_PAIRS);
        assert_eq!(s.len(), SAMPLES);
        for p in PAIR_SETS {
            let sum: DVec3 = rule_samples(p).iter().map(|(w, _)| *w).sum();
            assert!(sum.length() < 1e-9, "{p} pairs: the directions sum to {sum}");
        }
        assert_eq!(direction_pairs_for(2.0, 1.0), 128);
        assert_eq!(direction_pairs_for(1.0, 1.0), 32);
        assert_eq!(direction_pairs_for(0.5, 1.0), 16);
        for r in [0.1, 0.5, 0.7, 1.0, 1.3, 2.0] {
            let p = direction_pairs_for(r, 1.0) as f64;
            assert!(2.0 * p / (4.0 * PI * r * r) >= 5.0, "range {r}: {p} pairs");
        }
        let mut sum = DVec3::ZERO;
        for (w, _) in &s {
            assert!((w.length() - 1.0).abs() < 1e-12);
            sum += *w;
        }
        assert!(sum.length() < 1e-9, "the rays' directions sum to {sum}");
    }

    #[test]
    fn a_light_inside_one_cell_puts_its_closed_form_there() {
        // Range 0.1 m around the centre of a 0.5 m cell: every sample in that cell.
        let g = grid();
        let light =
            PointLight { position: DVec3::new(1.25, 1.25, 1.25), intensity: DVec3::new(2.0, 1.0, 0.5), range: 0.1 };
        let v = inject(&[light], &g, None);
        let c = g.cell_index(IVec3::new(2, 2, 2));
        for ch in 0..3 {
            let want = light.intensity[ch] * sh::SH_C0 * 4.0 * PI * WINDOW_MEAN * light.range / 0.125;
            assert!((v.cells[c][ch][0] - want).abs() < 1e-12 * want, "band 0 {} vs {want}", v.cells[c][ch][0]);
            for k in 1..4 {
                assert!(v.cells[c][ch][k].abs() < 1e-12 * want, "band 1 is {}", v.cells[c][ch][k]);
            }
        }
        let qmc = cell_of(&projection_qmc(&light, &g, 1 << 12), IVec3::new(2, 2, 2));
        assert!((qmc[0] - v.cells[c][1][0]).abs() < 1e-9 * v.cells[c][1][0]);
    }

    #[test]
    fn the_rule_matches_qmc_integration_per_cell() {
        // Random lights of range up to two cells anywhere in a cell: each cell's projection by
        // the 2048-sample rule against 2^18 Sobol' samples of the integral. The rule's error is
        // that of 256 rays crossing a cell's faces: bounded by 3 % of the light's total band 0.
        use rand::{Rng, SeedableRng};
        let g = grid();
        let mut rng = rand::rngs::StdRng::seed_from_u64(12);
        for _ in 0..6 {
            let light = PointLight {
                position: DVec3::new(
                    rng.random_range(1.5..2.5),
                    rng.random_range(1.5..2.5),
                    rng.random_range(1.5..2.5),
                ),
                intensity: DVec3::ONE,
                range: rng.random_range(0.2..1.0),
            };
            let total = sh::SH_C0 * 4.0 * PI * WINDOW_MEAN * light.range / 0.125;
            let rule = inject(&[light], &g, None);
            let mut checked = 0;
            let qmc = projection_qmc(&light, &g, 1 << 18);
            for (c, _) in rule_shape(&light, &g) {
                let want = cell_of(&qmc, c);
                let got = rule.get(c).unwrap()[0];
                for k in 0..4 {
                    assert!(
                        (got[k] - want[k]).abs() < 0.03 * total,
                        "light {light:?} cell {c} coefficient {k}: rule {} QMC {} (total {total})",
                        got[k],
                        want[k]
                    );
                }
                checked += 1;
            }
            assert!(checked >= 2, "the light should span cells");
            // Both keep the volume integral: band 0 summed over the cells is the closed form.
            let sum: f64 = rule.cells.iter().map(|c| c[0][0]).sum();
            assert!((sum - total).abs() < 1e-9 * total, "rule sum {sum} vs {total}");
        }
    }

    #[test]
    fn far_from_a_light_a_cell_holds_its_radiance_in_the_light_s_direction() {
        // A cell two cells from a light whose range reaches twice as far: the mean over the cell of
        // I W / r^2 Y(w) is close to its value at the centre.
        let g = grid();
        let light = PointLight { position: DVec3::new(1.25, 2.25, 2.25), intensity: DVec3::ONE, range: 2.0 };
        let c = IVec3::new(4, 4, 4);
        let qmc = cell_of(&projection_qmc(&light, &g, 1 << 18), c);
        let x = g.cell_centre(c);
        let d = x - light.position;
        let r = d.length();
        let want = sh::sh_basis(d / r).map(|y| y * (1.0 - (r / light.range).powi(4)) / (r * r));
        for k in 0..4 {
            assert!((qmc[k] - want[k]).abs() < 0.15 * want[0], "coefficient {k}: {} vs {}", qmc[k], want[k]);
        }
    }
}
