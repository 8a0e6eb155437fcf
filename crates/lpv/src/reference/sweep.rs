//! CPU reference of the sweep transport (issue 10): light carried through the volume along
//! discrete directions, ballistically, instead of re-emitted at every step.
//!
//! The sphere of directions is cut into bins by a cube map: each of the six faces (dominant
//! axis `a`, sign `s`) into `k x k` squares of its plane coordinates `(u, v)`, the direction
//! `s e_a + u e1 + v e2` over `|.|` with `e1 = e[(a + 1) % 3]`, `e2 = e[(a + 2) % 3]` and
//! `u, v` in `[-1, 1]`. A bin holds, per cell and colour, the radiance travelling in it (its
//! mean over the bin's solid angle). Light of a face's bins is carried slice by slice along
//! the face's axis (a sweep): from the plane of cell centres at slice `t` to the next it moves
//! by the bin's mean tangent `(u_m, v_m)` across, read back by bilinear interpolation in the
//! previous slice. Radiance is constant along a ray, so nothing spreads but the interpolation,
//! and light crosses the whole volume in one sweep, whatever the distance.
//!
//! Per bin `m` the quantities (docs/technique.md, "Sweep transport"):
//! - `basis_m = int_bin Y(w) dw`: a cell of SH radiance `L` emits into the bin the flux per
//!   `h^2` of `L . basis_m`, and bin radiance `L_m` adds `L_m basis_m` to a cell's SH radiance;
//! - `projected_m = int_bin |w.e_a| dw`: radiance `L_m` carries the flux `L_m projected_m h^2`
//!   through one cell's face of a slice, so a source's bin radiance is
//!   `L . basis_m / projected_m` and the flux through every slice is the flux emitted;
//! - the shift `(u_m, v_m)`: the bin's mean direction `int_bin w dw` in plane coordinates.
//!
//! Units as in the rest of the reference: the volume holds SH radiance `I / h^2`.

use super::geometry::{face_blocking, FaceTransmittance, GeometryVolume};
use super::{AxisGrid, ShGrid};
use crate::sh::{self, Sh4};
use glam::{DVec2, DVec3, IVec3};

/// Largest `k` (bins per cube-face side) the GPU supports: `6 k^2` bins.
pub const MAX_BINS_PER_SIDE: u32 = 6;

/// One direction bin of the sweep.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SweepBin {
    /// The dominant axis (0, 1, 2) and its sign (+1, -1).
    pub axis: usize,
    pub sign: i32,
    /// The square within the face: `p` along `e1`, `q` along `e2`, each `0..k`.
    pub p: u32,
    pub q: u32,
    /// Unit mean direction, `int_bin w dw` normalised.
    pub direction: DVec3,
    /// Solid angle (sr).
    pub solid_angle: f64,
    /// `int_bin Y(w) dw`.
    pub basis: Sh4,
    /// `int_bin |w.e_a| dw`.
    pub projected: f64,
    /// Cells moved along `e1` and `e2` per cell along the axis.
    pub shift: DVec2,
}

/// Gauss-Legendre nodes and weights on `[-1, 1]` (Newton on the Legendre recurrence).
fn gauss_legendre(m: usize) -> Vec<(f64, f64)> {
    (0..m)
        .map(|i| {
            let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (m as f64 + 0.5)).cos();
            let mut dp = 1.0;
            for _ in 0..100 {
                let (mut p0, mut p1) = (1.0, x);
                for j in 2..=m {
                    let p2 = ((2 * j - 1) as f64 * x * p1 - (j - 1) as f64 * p0) / j as f64;
                    p0 = p1;
                    p1 = p2;
                }
                dp = m as f64 * (x * p1 - p0) / (x * x - 1.0);
                let dx = p1 / dp;
                x -= dx;
                if dx.abs() < 1e-16 {
                    break;
                }
            }
            (x, 2.0 / ((1.0 - x * x) * dp * dp))
        })
        .collect()
}

/// The unit direction of plane coordinates `(u, v)` on the face of `axis` and `sign`.
pub fn face_direction(axis: usize, sign: i32, u: f64, v: f64) -> DVec3 {
    let mut w = DVec3::ZERO;
    w[axis] = sign as f64;
    w[(axis + 1) % 3] = u;
    w[(axis + 2) % 3] = v;
    w.normalize()
}

/// The `6 k^2` bins, face by face in the order `+x, -x, +y, -y, +z, -z`, within a face `p`
/// fastest. Integrals by 24-point Gauss-Legendre per coordinate over each square, with
/// `dw = du dv / (1 + u^2 + v^2)^(3/2)`: exact to about 1e-13 for these smooth integrands.
pub fn sweep_bins(k: u32) -> Vec<SweepBin> {
    let gl = gauss_legendre(24);
    let mut bins = Vec::with_capacity(6 * (k * k) as usize);
    for axis in 0..3 {
        for sign in [1, -1] {
            for q in 0..k {
                for p in 0..k {
                    let edge = |i: u32| -1.0 + 2.0 * i as f64 / k as f64;
                    let (u0, u1, v0, v1) = (edge(p), edge(p + 1), edge(q), edge(q + 1));
                    let (mut omega, mut basis, mut projected, mut mean) = (0.0, [0.0; 4], 0.0, DVec3::ZERO);
                    for &(x, wx) in &gl {
                        for &(y, wy) in &gl {
                            let u = 0.5 * (u0 + u1) + 0.5 * (u1 - u0) * x;
                            let v = 0.5 * (v0 + v1) + 0.5 * (v1 - v0) * y;
                            let r2 = 1.0 + u * u + v * v;
                            let dw = wx * wy * 0.25 * (u1 - u0) * (v1 - v0) / (r2 * r2.sqrt());
                            let w = face_direction(axis, sign, u, v);
                            omega += dw;
                            sh::sh_add_scaled(&mut basis, &sh::sh_basis(w), dw);
                            projected += dw * w[axis].abs();
                            mean += w * dw;
                        }
                    }
                    let direction = mean.normalize();
                    let along = direction[axis].abs();
                    let shift = DVec2::new(direction[(axis + 1) % 3] / along, direction[(axis + 2) % 3] / along);
                    bins.push(SweepBin { axis, sign, p, q, direction, solid_angle: omega, basis, projected, shift });
                }
            }
        }
    }
    bins
}

/// Frames after which the sweep's direction jitter repeats: the first 16 points of a 2D Sobol
/// sequence, one in each of a 4 x 4 grid of strata of every bin (a (0, 4, 2)-net, Owen
/// scrambled per bin), so that 16 frames carry each bin's light along 16 directions spread over
/// it (docs/technique.md, "Temporal jitter").
pub const JITTER_PERIOD: u32 = 16;

/// `int_0^U int_0^V du dv / (1 + u^2 + v^2)^2`, odd in `U` and `V`: the cube face's projected
/// solid angle `int |w.e_a| dw` over the rectangle from the face centre to `(U, V)`.
fn projected_corner(u: f64, v: f64) -> f64 {
    let f = |a: f64, b: f64| {
        let s = (1.0 + a * a).sqrt();
        a / s * (b / s).atan()
    };
    0.5 * (f(u, v) + f(v, u))
}

/// `int_0^U du / (a^2 + u^2)^2`, `a^2 = 1 + v^2`: the density of [`projected_corner`] along `u`
/// at fixed `v`.
fn projected_along_u(u: f64, v: f64) -> f64 {
    let a2 = 1.0 + v * v;
    let a = a2.sqrt();
    u / (2.0 * a2 * (a2 + u * u)) + (u / a).atan() / (2.0 * a2 * a)
}

/// The `x` in `[lo, hi]` where the increasing `f` reaches `target` (bisection to f64's
/// resolution).
fn invert(f: impl Fn(f64) -> f64, target: f64, (mut lo, mut hi): (f64, f64)) -> f64 {
    for _ in 0..64 {
        let mid = 0.5 * (lo + hi);
        if f(mid) < target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The edges `(u0, u1, v0, v1)` of `bin`'s square in its face's plane coordinates.
pub fn bin_square(bin: &SweepBin, k: u32) -> (f64, f64, f64, f64) {
    let edge = |i: u32| -1.0 + 2.0 * i as f64 / k as f64;
    (edge(bin.p), edge(bin.p + 1), edge(bin.q), edge(bin.q + 1))
}

/// The shift of one direction of `bin` drawn from `xi` in `[0, 1)^2` with density proportional
/// to `|w.e_a| dw`, the flux its radiance carries across the slices per direction: `v` by the
/// inverse of its marginal distribution, then `u` by the inverse of the conditional one (both
/// closed forms, inverted by bisection). A direction `(s e_a + u e1 + v e2) / |.|` moves by
/// `(u, v)` cells across per cell along the axis. `xi` is kept off the square's edges by 1e-6
/// of its side, so that `|u|, |v| < 1` (the sweep's bilinear read stays within the cell and
/// its neighbour on the shift's side).
pub fn jitter_shift(bin: &SweepBin, k: u32, xi: [f64; 2]) -> DVec2 {
    let (u0, u1, v0, v1) = bin_square(bin, k);
    let xi = xi.map(|x| x.clamp(1e-6, 1.0 - 1e-6));
    let rect = |v: f64| {
        projected_corner(u1, v) - projected_corner(u0, v) - projected_corner(u1, v0) + projected_corner(u0, v0)
    };
    let v = invert(rect, xi[1] * rect(v1), (v0, v1));
    let along = |u: f64| projected_along_u(u, v) - projected_along_u(u0, v);
    let u = invert(along, xi[0] * along(u1), (u0, u1));
    DVec2::new(u, v)
}

/// The bins of frame `frame` of the jitter: [`sweep_bins`] with each shift replaced by
/// [`jitter_shift`] of the Sobol point `frame % JITTER_PERIOD`, Owen scrambled with the bin's
/// index as the seed, so that bins do not jitter in step.
pub fn jittered_bins(k: u32, frame: u32) -> Vec<SweepBin> {
    let index = frame % JITTER_PERIOD;
    sweep_bins(k)
        .into_iter()
        .enumerate()
        .map(|(m, mut bin)| {
            let seed = 0x9e37_79b9u32.wrapping_mul(m as u32 + 1);
            let xi = [0, 1].map(|d| sobol_burley::sample(index, d, seed) as f64);
            bin.shift = jitter_shift(&bin, k, xi);
            bin
        })
        .collect()
}

/// The temporal blend of the swept sums: per cell `c`, `history` read at `c + offset` (the
/// previous volume's cells, trilinear), plus `alpha` of the difference to `current`. A cell
/// whose read needs a cell outside the previous volume (with a non-zero weight) takes `current`
/// alone; so does every cell when `alpha` is 1.
pub fn temporal_blend(history: &ShGrid, current: &ShGrid, offset: DVec3, alpha: f64) -> ShGrid {
    let mut out = current.clone();
    if alpha >= 1.0 {
        return out;
    }
    let n = current.resolution as i32;
    for z in 0..n {
        for y in 0..n {
            for x in 0..n {
                let p = DVec3::new(x as f64, y as f64, z as f64) + offset;
                let p0 = p.floor();
                let f = p - p0;
                let mut h = [[0.0; 4]; 3];
                let mut inside = true;
                for corner in 0..8 {
                    let d = IVec3::new(corner & 1, (corner >> 1) & 1, corner >> 2);
                    let w = (0..3).map(|a| if d[a] == 1 { f[a] } else { 1.0 - f[a] }).product::<f64>();
                    if w == 0.0 {
                        continue;
                    }
                    match history.get(p0.as_ivec3() + d) {
                        Some(cell) => {
                            for (acc, c) in h.iter_mut().zip(cell) {
                                sh::sh_add_scaled(acc, c, w);
                            }
                        }
                        None => inside = false,
                    }
                }
                if inside {
                    let i = out.index(IVec3::new(x, y, z)).expect("inside");
                    for (o, hc) in out.cells[i].iter_mut().zip(h) {
                        for (ov, hv) in o.iter_mut().zip(hc) {
                            *ov = hv + alpha * (*ov - hv);
                        }
                    }
                }
            }
        }
    }
    out
}

/// Per light-volume cell `c` (0 to `n` per axis, as [`super::geometry::FaceTransmittance`]),
/// the transmittance of the face on its minus side along each axis for the directions of the
/// `k^2` bins of that axis's plus face (blocking is even, so the bin `(k-1-p, k-1-q)` of the
/// minus face has the same). `[cell][axis][p + k q]`.
#[derive(Clone, Debug, PartialEq)]
pub struct BinTransmittance {
    pub resolution: u32,
    pub k: u32,
    pub values: Vec<f64>,
}

impl BinTransmittance {
    fn index(&self, owner: IVec3, axis: usize, slot: u32) -> usize {
        let m = self.resolution as i32 + 1;
        let cell = (owner.x + m * (owner.y + m * owner.z)) as usize;
        (cell * 3 + axis) * (self.k * self.k) as usize + slot as usize
    }

    /// The transmittance of the face light of `bin` crosses leaving cell `c` downstream.
    pub fn leaving(&self, c: IVec3, bin: &SweepBin) -> f64 {
        let mut owner = c;
        if bin.sign > 0 {
            owner[bin.axis] += 1;
        }
        self.values[self.index(owner, bin.axis, transmittance_slot(bin, self.k))]
    }
}

/// The slot of [`BinTransmittance`] that holds `bin`'s direction.
pub fn transmittance_slot(bin: &SweepBin, k: u32) -> u32 {
    if bin.sign > 0 {
        bin.p + k * bin.q
    } else {
        (k - 1 - bin.p) + k * (k - 1 - bin.q)
    }
}

/// [`BinTransmittance`] of a geometry volume, by the same face blocking as the propagation
/// faces' ([`face_blocking`]) in each plus-face bin's mean direction.
pub fn bin_transmittance(gv: &GeometryVolume, resolution: u32, k: u32) -> BinTransmittance {
    let n = resolution as i32;
    let bins = sweep_bins(k);
    let kk = (k * k) as usize;
    let mut out = BinTransmittance { resolution, k, values: vec![1.0; (resolution as usize + 1).pow(3) * 3 * kk] };
    for z in 0..=n {
        for y in 0..=n {
            for x in 0..=n {
                let c = IVec3::new(x, y, z);
                for axis in 0..3 {
                    if c[(axis + 1) % 3] >= n || c[(axis + 2) % 3] >= n {
                        continue;
                    }
                    for bin in bins.iter().filter(|b| b.axis == axis && b.sign > 0) {
                        let i = out.index(c, axis, bin.p + k * bin.q);
                        out.values[i] = 1.0 - face_blocking(gv, c, axis, bin.direction);
                    }
                }
            }
        }
    }
    out
}

/// The cell at slice `s` along `axis` and `(i, j)` along `e1`, `e2`.
fn cell_at(axis: usize, s: i32, i: i32, j: i32) -> IVec3 {
    let mut c = IVec3::ZERO;
    c[axis] = s;
    c[(axis + 1) % 3] = i;
    c[(axis + 2) % 3] = j;
    c
}

/// What occludes the sweep: the bins' transmittance of the faces along each bin's own axis,
/// and the straight-through transmittance of every face (slot 0 of the propagation's
/// [`FaceTransmittance`]) for the faces a slanted beam crosses sideways.
#[derive(Clone, Copy, Debug)]
pub struct SweepOcclusion<'a> {
    pub bins: &'a BinTransmittance,
    pub faces: &'a FaceTransmittance,
}

impl SweepOcclusion<'_> {
    /// The straight-through transmittance of the face between `c + o e_axis` and
    /// `c + (o + 1) e_axis`: the minus face of the latter; open outside the volume (a cell past
    /// 0 to n on an axis), where no geometry is.
    fn face(&self, c: IVec3, axis: usize, o: i32) -> f64 {
        let mut owner = c;
        owner[axis] += o + 1;
        let n = self.faces.resolution as i32;
        if owner.min_element() < 0 || owner.max_element() > n {
            return 1.0;
        }
        self.faces.at(owner)[axis][0]
    }
}

/// What reaches cell `(i, j)` of a slice from the previous one: the bilinear read at
/// `(i - u, j - v)` (`slice` covers the volume and a border of one cell, zero beyond it;
/// `|u|, |v|` below 1.5 cells, so the taps lie at
/// most two columns away), where the part read from another column or row crossed the faces
/// between it and the cell's, times their straight-through transmittance (`side(axis, o)`: the
/// face between the columns `o` and `o + 1` cells from the cell's along `e1` (axis 1) or `e2`
/// (axis 2); a diagonal corner crosses both rows and columns).
fn arriving(
    slice: &[[f64; 3]],
    n: i32,
    (i, j): (i32, i32),
    shift: DVec2,
    side: impl Fn(usize, i32) -> f64,
) -> [f64; 3] {
    let (x, y) = (i as f64 - shift.x, j as f64 - shift.y);
    let (x0, y0) = (x.floor(), y.floor());
    let (fx, fy) = (x - x0, y - y0);
    let mut out = [0.0; 3];
    for (dy, wy) in [(0, 1.0 - fy), (1, fy)] {
        for (dx, wx) in [(0, 1.0 - fx), (1, fx)] {
            let (ci, cj) = (x0 as i32 + dx, y0 as i32 + dy);
            let w = wx * wy;
            if w == 0.0 || ci < -1 || cj < -1 || ci > n || cj > n {
                continue;
            }
            // Every face between the tap's column (row) and the cell's.
            let mut t = 1.0;
            for c in ci.min(i)..ci.max(i) {
                t *= side(1, c - i);
            }
            for c in cj.min(j)..cj.max(j) {
                t *= side(2, c - j);
            }
            for (o, v) in out.iter_mut().zip(slice[((ci + 1) + (n + 2) * (cj + 1)) as usize]) {
                *o += w * t * v;
            }
        }
    }
    out
}

/// The sweep: the injected volume plus, per cell, `sum_m L_m basis_m` over the light that
/// reaches it in every bin. Each bin's light starts at its source cells, `L . basis_m /
/// projected_m`, and is carried from slice to slice; the face it crosses leaving a cell along
/// the bin's axis multiplies what arrived there (the light emitted in a cell crosses its first
/// face unoccluded in the part of each bin it faces, [`own_light_unoccluded_share`]), and the faces
/// it crosses sideways into the next slice's cell multiply what moved across. A cell counts
/// what arrives, not what it emits.
pub fn sweep(injected: &ShGrid, k: u32, occlusion: Option<SweepOcclusion>) -> ShGrid {
    sweep_along(injected, &sweep_bins(k), None, occlusion)
}

/// The flux (per `h^2`) a cell of injected SH radiance `l` (one channel) emits into `bin`: the
/// integral over the bin of the non-negative radiance with the same bands 0 and 1 that is most
/// like its VPLs' cosine lobes, `alpha` of a clamped cosine lobe `K max(0, d.w)` about the
/// band-1 direction `d` and `1 - alpha` of a constant, `alpha = |l1| / (ratio l0)` at most 1,
/// `ratio = (2 / sqrt 3)` the lobe's band 1 over its band 0 and `K = 4 Y0,0 l0` its flux. A cell
/// of one surface's VPLs (`alpha = 1`) then sends nothing behind it and little along its own
/// plane, where the two-band reconstruction `l . basis_m` sent a quarter of its strength
/// along it and negative light behind: that light, read back by the neighbouring cells of the
/// same surface at a quarter of its strength again, lit a lit floor by its own light, and
/// brightened a floor beside a lit wall. The lobe's integral over the bin is taken at its mean
/// direction, `max(0, d . int_bin w dw)`, exact where the bin lies wholly on one side of the
/// lobe's horizon. Where `l1 = 0` or `l0 <= 0`: `l . basis_m`.
pub fn emitted_into(l: &Sh4, bin: &SweepBin) -> f64 {
    let band1 = (l[1] * l[1] + l[2] * l[2] + l[3] * l[3]).sqrt();
    if l[0] <= 0.0 || band1 == 0.0 {
        return sh::sh_dot(l, &bin.basis);
    }
    let ratio = 2.0 / 3f64.sqrt();
    let alpha = (band1 / (ratio * l[0])).min(1.0);
    // d . int_bin w dw: the bin's band-1 basis is SH_C1 times that integral, l1 is |l1| d.
    let along = (l[1] * bin.basis[1] + l[2] * bin.basis[2] + l[3] * bin.basis[3]) / (sh::SH_C1 * band1);
    (1.0 - alpha) * l[0] * bin.basis[0] + alpha * 4.0 * sh::SH_C0 * l[0] * along.max(0.0)
}

/// The share of a cell's own light (its injected volume, `cell`) that crosses its first face
/// unoccluded in `bin`: the part of the bin on the side its injected light faces, `n . w > 0`
/// with `n` the direction of the band-1 parts summed over the channels. A VPL's surface lies
/// behind it: on that side the surface's own blocking of the cell's faces (the geometry volume
/// rounds a surface to the nearest face, and blocks the side faces of the cells beside it) would
/// stop its own light. On the other side the surface is in the way: a lit roof's light, whose
/// two-band lobe stays positive to 120 degrees from its normal, would otherwise cross the roof
/// through the face it lies on into the room below wherever its VPLs land in the cell above
/// that face.
///
/// The plane `n . w = 0` is a great circle, which the cube face's gnomonic map draws as a
/// straight line across the bin's square, `n_a s + n_1 u + n_2 v = 0`; the share is the part of
/// the square's area on `n`'s side, in closed form ([`square_share`]). It is continuous in the
/// cell's light, so the rounding of the injection's float atomics, or a surface moving or
/// turning within its cell, moves it by as little (a test of `n . d > 0` at the bin's mean
/// direction flipped a whole bin's own light). An axis-aligned surface's horizon runs along the
/// bins' edges (`k` is even): all or nothing, as before. By area, not by solid angle (whose
/// density falls to a third across a corner bin of `k = 4`; summing the clipped square's
/// spherical triangles instead made the sweep 1.17x slower on lavapipe): within 0.152, 0.086
/// and 0.060 of the solid angle's share for `k = 2, 4, 6`, 0.064, 0.014 and 0.006 on average,
/// where the step was off by a half. 1/2 where the band-1 parts cancel.
pub fn own_light_unoccluded_share(cell: &[Sh4; 3], bin: &SweepBin, k: u32) -> f64 {
    let n = DVec3::new(
        cell[0][3] + cell[1][3] + cell[2][3],
        cell[0][1] + cell[1][1] + cell[2][1],
        cell[0][2] + cell[1][2] + cell[2][2],
    );
    unoccluded_share(bin, k, n)
}

/// The part of `bin`'s square (of a set with `k` bins a face side), by area on its cube face,
/// where `n . w > 0` (1/2 for `n = 0`): [`own_light_unoccluded_share`].
pub fn unoccluded_share(bin: &SweepBin, k: u32, n: DVec3) -> f64 {
    if n == DVec3::ZERO {
        return 0.5;
    }
    let (u0, u1, v0, v1) = bin_square(bin, k);
    let (g0, g1, g2) = (n[bin.axis] * bin.sign as f64, n[(bin.axis + 1) % 3], n[(bin.axis + 2) % 3]);
    square_share(g0 + g1 * u0 + g2 * v0, g1 * (u1 - u0), g2 * (v1 - v0))
}

/// The area of `{(s, t) in [0, 1]^2 : a + b s + c t > 0}`. With `b, c >= 0` (a negative one
/// flips its coordinate, moving `a` to the other corner) it is the second difference of
/// `R(x) = max(x, 0)^2 / 2` over the square's corners divided by `b c`, that is
/// `(R(a + b + c) - R(a + b) - R(a + c) + R(a)) / (b c)`; 1 where the lowest corner `a` is not
/// negative, 0 where the highest `a + b + c` is not positive. Where `c` is under 1e-3 of `b`
/// (the line nearly along `t`), the strip's mean, `(max(a' + b, 0) - max(a', 0)) / b` at
/// `a' = a + c / 2`, exact to `(c / b)^2` and free of the second difference's cancellation in
/// f32.
pub fn square_share(a: f64, b: f64, c: f64) -> f64 {
    let (mut a, mut b, mut c) = (a, b, c);
    if b < 0.0 {
        a += b;
        b = -b;
    }
    if c < 0.0 {
        a += c;
        c = -c;
    }
    if b < c {
        std::mem::swap(&mut b, &mut c);
    }
    // The lowest corner on the positive side, or the highest not: all or nothing (a touching
    // corner has no area). Also where b = c = 0, which leaves a's sign.
    if a >= 0.0 && a + b + c > 0.0 {
        return 1.0;
    }
    if a + b + c <= 0.0 {
        return 0.0;
    }
    if c <= 1e-3 * b {
        let a = a + 0.5 * c;
        return ((a + b).max(0.0) - a.max(0.0)) / b;
    }
    let r = |x: f64| 0.5 * x.max(0.0) * x.max(0.0);
    ((r(a + b + c) - r(a + b) - r(a + c) + r(a)) / (b * c)).clamp(0.0, 1.0)
}

/// `k^2` of a list of `6 k^2` bins.
fn bin_count_per_face(bins: usize) -> u32 {
    (bins / 6) as u32
}

/// The dither of the carry's offset at step phase `q`, in cells across `e1` and `e2`: in turn
/// from slice to slice `(-3, -1), (3, 1), (-1, 3), (1, -3)` eighths. The bilinear carry of a
/// constant shift spreads a beam by `f (1 - f)` cells^2 per slice, `f` the shift's fraction:
/// nothing for a shift near a whole number of cells (a pencil, as with an odd `k`, that piles
/// light up on the planes through its source), most near half a cell. Dithered, each slice's
/// fraction takes four evenly spaced values, whose `f (1 - f)` averages `1/6` to within
/// `1 / (16 pi^2) = 0.0063` for any shift (the Fourier series of `f (1 - f)` has no terms below
/// the fourth harmonic left), so every direction spreads alike. Each axis's offsets sum to 0
/// over four slices and stray at most 3/8 of a cell from the beam's line; the two axes'
/// products sum to 0, so the spread is round.
pub fn dither(q: u32) -> DVec2 {
    let (u, v) = [(-3.0, -1.0), (3.0, 1.0), (-1.0, 3.0), (1.0, -3.0)][(q % 4) as usize];
    DVec2::new(u, v) / 8.0
}

/// The dither's phase of frame `frame` (added to the slice step and the bin's index): a
/// different start each frame of a jitter period, so the beams' zig-zag about their lines
/// averages out.
pub fn dither_phase(frame: u32) -> u32 {
    frame % 4
}

/// [`sweep`] along the bins of [`jittered_bins`]: each bin's light carried along one direction
/// sampled within it, the carry dithered ([`dither`]) with the frame's `phase` (`None`: not).
pub fn sweep_along(
    injected: &ShGrid,
    bins: &[SweepBin],
    phase: Option<u32>,
    occlusion: Option<SweepOcclusion>,
) -> ShGrid {
    let mut out = injected.clone();
    sweep_visiting(injected, bins, phase, occlusion, |idx, bin, arriving| {
        for (cell, l) in out.cells[idx].iter_mut().zip(arriving) {
            sh::sh_add_scaled(cell, &bin.basis, l);
        }
    });
    out
}

/// `int_bin max(0, -w.m) dw` for the six axis normals `m`, in [`AxisGrid`]'s slot order: what
/// a surface facing `m` receives from a unit radiance in the bin. The bins of an even `k` have
/// their edges on the axis planes, so each lies on one side of every one of them and the clamp
/// can be taken of the integral: `max(0, -m . int_bin w dw)`, whose components are the bin's
/// band-1 basis over `SH_C1` (exact, no quadrature of its own).
pub fn axis_weights(bin: &SweepBin) -> [f64; 6] {
    let mean = DVec3::new(bin.basis[3], bin.basis[1], bin.basis[2]) / sh::SH_C1;
    std::array::from_fn(|s| {
        let v = mean[s / 2];
        if s % 2 == 0 {
            (-v).max(0.0)
        } else {
            v.max(0.0)
        }
    })
}

/// The irradiance by axis of [`sweep`]'s volume (what the GPU's sweep sums beside the SH):
/// per cell, what arrives in every bin ([`sweep_visiting`]) and the cell's own light in every
/// bin (its flux [`emitted_into`] the bin over the bin's solid angle: the bin's mean radiance),
/// each times [`axis_weights`]. Light that leaves a lit surface travels away from it and adds
/// nothing to its slot, where two SH bands read it as `-pi / 12` of its strength in each band.
pub fn sweep_axes(injected: &ShGrid, k: u32, occlusion: Option<SweepOcclusion>) -> AxisGrid {
    sweep_axes_along(injected, &sweep_bins(k), None, occlusion)
}

/// [`sweep_axes`] along `bins` with the dither's `phase`, as [`sweep_along`].
pub fn sweep_axes_along(
    injected: &ShGrid,
    bins: &[SweepBin],
    phase: Option<u32>,
    occlusion: Option<SweepOcclusion>,
) -> AxisGrid {
    let mut out = AxisGrid::zeros(injected.resolution);
    let weights: Vec<[f64; 6]> = bins.iter().map(axis_weights).collect();
    for (cell, own) in out.cells.iter_mut().zip(&injected.cells) {
        for (bin, w) in bins.iter().zip(&weights) {
            for ch in 0..3 {
                let radiance = emitted_into(&own[ch], bin) / bin.solid_angle;
                for s in 0..6 {
                    cell[s][ch] += radiance * w[s];
                }
            }
        }
    }
    sweep_visiting(injected, bins, phase, occlusion, |idx, bin, arriving| {
        for (slot, w) in out.cells[idx].iter_mut().zip(axis_weights(bin)) {
            for (v, l) in slot.iter_mut().zip(arriving) {
                *v += l * w;
            }
        }
    });
    out
}

/// [`temporal_blend`] of the irradiance by axis (the GPU's resolve blends it alike).
pub fn temporal_blend_axes(history: &AxisGrid, current: &AxisGrid, offset: DVec3, alpha: f64) -> AxisGrid {
    let (ha, hb) = history.split();
    let (ca, cb) = current.split();
    AxisGrid::join(&temporal_blend(&ha, &ca, offset, alpha), &temporal_blend(&hb, &cb, offset, alpha))
}

/// [`sweep_along`]'s transport, handing each cell's arriving radiance per bin (rgb, what
/// `sweep_along` adds times the bin's basis) to `visit(cell index, bin, radiance)` instead of
/// summing it: for measures of the light by direction that two bands do not keep.
pub fn sweep_visiting(
    injected: &ShGrid,
    bins: &[SweepBin],
    phase: Option<u32>,
    occlusion: Option<SweepOcclusion>,
    mut visit: impl FnMut(usize, &SweepBin, [f64; 3]),
) {
    let n = injected.resolution as i32;
    let k = (bin_count_per_face(bins.len()) as f64).sqrt().round() as u32;
    // Each slice with a border of one cell (-1 to n across): light the dither moves out across
    // the volume's sides comes back; the border is carried like the slice, receives nothing and
    // holds no geometry.
    let m = n + 2;
    for (b, &bin) in bins.iter().enumerate() {
        // Bins in the order of sweep_bins: the index within its face is what the GPU adds.
        let within = (b as u32) % (bin_count_per_face(bins.len()));
        let mut previous = vec![[0.0; 3]; (m * m) as usize];
        for t in 0..n {
            let s = if bin.sign > 0 { t } else { n - 1 - t };
            let mut next = vec![[0.0; 3]; (m * m) as usize];
            for j in -1..=n {
                for i in -1..=n {
                    let c = cell_at(bin.axis, s, i, j);
                    let side =
                        |along: usize, o: i32| occlusion.map_or(1.0, |occ| occ.face(c, (bin.axis + along) % 3, o));
                    let shift = bin.shift + phase.map_or(DVec2::ZERO, |p| dither(t as u32 + p + within));
                    let arriving = if t == 0 { [0.0; 3] } else { arriving(&previous, n, (i, j), shift, side) };
                    let at = ((i + 1) + m * (j + 1)) as usize;
                    let Some(idx) = injected.index(c) else {
                        next[at] = arriving;
                        continue;
                    };
                    let leaving = occlusion.map_or(1.0, |o| o.bins.leaving(c, &bin));
                    let share = own_light_unoccluded_share(&injected.cells[idx], &bin, k);
                    let own = share + (1.0 - share) * leaving;
                    visit(idx, &bin, arriving);
                    for ch in 0..3 {
                        let emitted = emitted_into(&injected.cells[idx][ch], &bin) / bin.projected;
                        next[at][ch] = leaving * arriving[ch] + own * emitted;
                    }
                }
            }
            previous = next;
        }
    }
}

#[cfg(test)]
mod emission_tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use std::f64::consts::{PI, TAU};

    /// One surface's VPLs in a cell: the clamped cosine lobe about `n`, as injection writes it.
    fn lobe(n: DVec3) -> Sh4 {
        [sh::LOBE_C0, sh::LOBE_C1 * n.y, sh::LOBE_C1 * n.z, sh::LOBE_C1 * n.x]
    }

    /// The part of `bin` (the square `p, q` of its face, `k` a side) with `n . w > 0`, by a
    /// 128 x 128 midpoint rule over the square weighted by solid angle.
    fn share_by_quadrature(bin: &SweepBin, k: u32, n: DVec3) -> f64 {
        let g = 128;
        let (mut inside, mut all) = (0.0, 0.0);
        for a in 0..g {
            for b in 0..g {
                let u = -1.0 + 2.0 * (bin.p as f64 + (a as f64 + 0.5) / g as f64) / k as f64;
                let v = -1.0 + 2.0 * (bin.q as f64 + (b as f64 + 0.5) / g as f64) / k as f64;
                let r2 = 1.0 + u * u + v * v;
                let dw = 1.0 / (r2 * r2.sqrt());
                all += dw;
                if face_direction(bin.axis, bin.sign, u, v).dot(n) > 0.0 {
                    inside += dw;
                }
            }
        }
        inside / all
    }

    /// The bins' axis weights are the clamped cosine's integrals over each bin (a 128^2
    /// quadrature of `max(0, -w.m)` by solid angle) and sum to `pi` over the sphere.
    #[test]
    fn axis_weights_are_the_clamped_cosine_over_each_bin() {
        let g = 128;
        for k in [2, 4, 6] {
            let bins = sweep_bins(k);
            let mut total = [0.0; 6];
            for b in &bins {
                let w = axis_weights(b);
                let mut want = [0.0; 6];
                for x in 0..g {
                    for y in 0..g {
                        let u = -1.0 + 2.0 * (b.p as f64 + (x as f64 + 0.5) / g as f64) / k as f64;
                        let v = -1.0 + 2.0 * (b.q as f64 + (y as f64 + 0.5) / g as f64) / k as f64;
                        let r2 = 1.0 + u * u + v * v;
                        let dw = (2.0 / (k as f64 * g as f64)).powi(2) / (r2 * r2.sqrt());
                        let d = face_direction(b.axis, b.sign, u, v);
                        for (s, acc) in want.iter_mut().enumerate() {
                            let m = DVec3::AXES[s / 2] * if s % 2 == 0 { 1.0 } else { -1.0 };
                            *acc += (-d.dot(m)).max(0.0) * dw;
                        }
                    }
                }
                for s in 0..6 {
                    assert!(
                        (w[s] - want[s]).abs() < 1e-4 * b.solid_angle,
                        "k {k} bin {:?} slot {s}: {} against {}",
                        b.direction,
                        w[s],
                        want[s]
                    );
                    total[s] += w[s];
                }
                // A bin reaches three slots, one per axis.
                assert_eq!(w.iter().filter(|&&v| v > 0.0).count(), 3);
            }
            for t in total {
                assert!((t - PI).abs() < 1e-9, "k {k}: {t}");
            }
        }
    }

    /// A lit floor's own VPLs (a lobe about +y in one cell of an empty volume) add nothing to
    /// the floor's slot by axis, where two SH bands read them as negative irradiance; the slot
    /// facing them gets their light, and nothing travels down to the cell below.
    #[test]
    fn a_surface_s_own_light_adds_nothing_to_its_slot() {
        let n = 6;
        let mut g = ShGrid::zeros(n);
        let c = IVec3::new(2, 1, 3);
        let i = g.index(c).unwrap();
        g.cells[i] = [lobe(DVec3::Y), lobe(DVec3::Y), lobe(DVec3::Y)];
        let sh_floor = sh::sh_irradiance(&sweep(&g, 4, None).cells[i][0], -DVec3::Y);
        assert!(sh_floor < -0.1, "two bands: {sh_floor}");
        let axes = sweep_axes(&g, 4, None);
        let own = axes.cells[i];
        // Zero up to the rounding of the lobe's alpha (1 - 1e-16 of a constant part).
        assert!(own[super::super::axis_slot(1, true)][0].abs() < 1e-12);
        assert!(own[super::super::axis_slot(1, false)][0] > 1.0);
        // Above it, a ceiling-facing surface gets the light; below, the floor side gets none.
        let above = axes.get(c + IVec3::Y).unwrap()[super::super::axis_slot(1, false)][0];
        let below = axes.get(c - IVec3::Y).unwrap()[super::super::axis_slot(1, true)][0];
        assert!(above > 0.1 && below.abs() < 1e-12, "{above} {below}");
    }

    #[test]
    fn the_square_s_share_is_the_area_on_the_line_s_side() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(5);
        let g = 400;
        for i in 0..300 {
            let (b, c) = (rng.random_range(-2.0..2.0), rng.random_range(-2.0..2.0));
            // Lines near the square, some nearly along an axis (the strip's rule).
            let c = if i % 5 == 0 { c * 1e-4 } else { c };
            let a = rng.random_range(-1.5..1.5) - 0.5 * (b + c);
            let mut inside = 0;
            for x in 0..g {
                for y in 0..g {
                    let (s, t) = ((x as f64 + 0.5) / g as f64, (y as f64 + 0.5) / g as f64);
                    inside += (a + b * s + c * t > 0.0) as usize;
                }
            }
            let want = inside as f64 / (g * g) as f64;
            let got = square_share(a, b, c);
            assert!((got - want).abs() < 2.0 / g as f64, "{a} + {b} s + {c} t: {got} against {want}");
            assert!((square_share(-a, -b, -c) + got - 1.0).abs() < 1e-12);
        }
        assert_eq!(square_share(0.5, 0.0, 0.0), 1.0);
        assert_eq!(square_share(-0.5, 0.0, 0.0), 0.0);
        assert_eq!(square_share(-1.0, 2.0, 0.0), 0.5);
        assert_eq!(square_share(-1.0, 1.0, 1.0), 0.5);
    }

    #[test]
    fn a_cell_s_own_light_passes_in_the_part_of_each_bin_it_faces() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(11);
        for k in [2, 4, 6] {
            let bins = sweep_bins(k);
            let (mut worst, mut step_worst, mut between, mut sum, mut count): (f64, f64, usize, f64, usize) =
                (0.0, 0.0, 0, 0.0, 0);
            for b in &bins {
                assert_eq!(unoccluded_share(b, k, b.direction), 1.0);
                assert_eq!(unoccluded_share(b, k, -b.direction), 0.0);
                assert_eq!(unoccluded_share(b, k, DVec3::ZERO), 0.5);
                // An axis-aligned surface's horizon runs along the bins' edges: all or nothing.
                for axis in [DVec3::X, DVec3::Y, DVec3::Z, DVec3::NEG_X, DVec3::NEG_Y, DVec3::NEG_Z] {
                    let share = unoccluded_share(b, k, axis);
                    let want = (b.direction.dot(axis) > 0.0) as u8 as f64;
                    assert!((share - want).abs() < 1e-12, "bin {:?}, normal {axis}: {share}", b.direction);
                }
                let side = b.direction.any_orthonormal_vector();
                for _ in 0..8 {
                    // Normals near the bin's horizon, where the share is between 0 and 1.
                    let tilt = rng.random_range(-0.4..0.4);
                    let n =
                        (side + tilt * b.direction).normalize().rotate_axis(b.direction, rng.random_range(0.0..TAU));
                    let ours = unoccluded_share(b, k, n);
                    let exact = share_by_quadrature(b, k, n);
                    // The other side gets the rest.
                    assert!((unoccluded_share(b, k, -n) + ours - 1.0).abs() < 1e-9);
                    worst = worst.max((ours - exact).abs());
                    sum += (ours - exact).abs();
                    count += 1;
                    step_worst = step_worst.max(((n.dot(b.direction) > 0.0) as u8 as f64 - exact).abs());
                    between += (ours > 0.05 && ours < 0.95) as usize;
                }
                // From the cell's SH, as the sweep calls it: the channels' band-1 parts summed.
                let n = DVec3::new(0.3, -0.8, 0.5).normalize();
                let cell = [[1.0, 0.2 * n.y, 0.2 * n.z, 0.2 * n.x], [0.5, 0.1 * n.y, 0.1 * n.z, 0.1 * n.x], [0.0; 4]];
                assert!((own_light_unoccluded_share(&cell, b, k) - unoccluded_share(b, k, n)).abs() < 1e-12);
            }
            let mean = sum / count as f64;
            println!("k = {k}: the share by area against the solid angle's (a 128^2 quadrature): largest difference {worst:.4}, mean {mean:.4}; a step at the mean direction: {step_worst:.3}");
            // Measured 0.152, 0.086, 0.060 at worst and 0.064, 0.014, 0.006 on average (the
            // area's density against the solid angle's, plus the quadrature's 1/128).
            let (most, on_average) = [(0.16, 0.07), (0.1, 0.02), (0.07, 0.008)][(k / 2 - 1) as usize];
            assert!(worst < most && mean < on_average, "k = {k}: {worst}, {mean}");
            assert!(step_worst > 0.4 && between > bins.len() * 2, "the normals test little: {step_worst}, {between}");
        }
        // Continuous: a normal turning through a bin's horizon moves the share in small steps.
        let bins = sweep_bins(4);
        let b = &bins[5];
        let side = b.direction.any_orthonormal_vector();
        let mut last = unoccluded_share(b, 4, side - 0.5 * b.direction);
        assert_eq!(last, 0.0);
        for i in 1..=1000 {
            let n = side + (-0.5 + i as f64 / 1000.0) * b.direction;
            let share = unoccluded_share(b, 4, n);
            assert!(share >= last && share - last < 0.01, "{last} -> {share}");
            last = share;
        }
        assert_eq!(last, 1.0);
    }

    #[test]
    fn a_surface_s_light_goes_nowhere_behind_it_and_keeps_its_flux() {
        let bins = sweep_bins(4);
        let mut rng = rand::rngs::StdRng::seed_from_u64(3);
        let mut worst: f64 = 0.0;
        for i in 0..200 {
            let n = if i < 6 {
                [DVec3::X, DVec3::NEG_X, DVec3::Y, DVec3::NEG_Y, DVec3::Z, DVec3::NEG_Z][i]
            } else {
                DVec3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0))
                    .normalize()
            };
            let l = lobe(n);
            let plain: f64 = bins.iter().map(|b| sh::sh_dot(&l, &b.basis)).sum();
            let ours: f64 = bins.iter().map(|b| emitted_into(&l, b)).sum();
            for b in &bins {
                let e = emitted_into(&l, b);
                assert!(e >= -1e-12, "negative emission {e} into {:?}", b.direction);
                // A bin well behind the surface gets nothing; the plain reconstruction sent the
                // bins straight behind it negative light.
                if b.direction.dot(n) < -0.5 {
                    assert!(e.abs() < 1e-12, "{e} behind the surface");
                }
                if b.direction.dot(n) < -0.9 {
                    assert!(sh::sh_dot(&l, &b.basis) < 0.0);
                }
            }
            // The flux: exact for the axes (the bins' edges lie on the lobe's horizon), and the
            // mean direction's rule within 3 % for any normal.
            let err = (ours / plain - 1.0).abs();
            if i < 6 {
                assert!(err < 1e-12, "axis {n}: {ours} against {plain}");
            }
            worst = worst.max(err);
        }
        println!("largest flux error over 200 normals: {worst:.4}");
        assert!(worst < 0.03, "{worst}");
        // Band 1 zero (light from every side): the two-band reconstruction as it was.
        let flat = [1.0, 0.0, 0.0, 0.0];
        for b in &bins {
            assert_eq!(emitted_into(&flat, b), sh::sh_dot(&flat, &b.basis));
        }
        // Half a lobe over a constant: half the lobe's share in every bin.
        let l = lobe(DVec3::Y);
        let half = [l[0], 0.5 * l[1], 0.5 * l[2], 0.5 * l[3]];
        for b in &bins {
            let want = 0.5 * emitted_into(&l, b) + 0.5 * l[0] * b.basis[0];
            assert!((emitted_into(&half, b) - want).abs() < 1e-12);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// Solid angle of the square `[0, u] x [0, v]` of a cube face at unit distance.
    fn corner_solid_angle(u: f64, v: f64) -> f64 {
        (u * v / (1.0 + u * u + v * v).sqrt()).atan()
    }

    #[test]
    fn bins_cover_the_sphere_with_their_closed_form_solid_angles() {
        for k in 1..=MAX_BINS_PER_SIDE {
            let bins = sweep_bins(k);
            assert_eq!(bins.len(), 6 * (k * k) as usize);
            let total: f64 = bins.iter().map(|b| b.solid_angle).sum();
            assert!((total - 4.0 * PI).abs() < 1e-11, "k {k}: {total}");
            for b in &bins {
                let edge = |i: u32| -1.0 + 2.0 * i as f64 / k as f64;
                let f = corner_solid_angle;
                let (u0, u1, v0, v1) = (edge(b.p), edge(b.p + 1), edge(b.q), edge(b.q + 1));
                let want = f(u1, v1) - f(u0, v1) - f(u1, v0) + f(u0, v0);
                assert!((b.solid_angle - want).abs() < 1e-12, "k {k}: {} vs {want}", b.solid_angle);
                assert!((b.basis[0] - sh::SH_C0 * b.solid_angle).abs() < 1e-12);
                assert!(b.shift.x.abs() <= 1.0 && b.shift.y.abs() <= 1.0);
            }
            // The bins' bases sum to the projection of a constant: radiance 1 everywhere is
            // SH (2 sqrt(pi), 0, 0, 0); and their projected solid angles per face to pi.
            let mut sum = [0.0; 4];
            for b in &bins {
                sh::sh_add_scaled(&mut sum, &b.basis, 1.0);
            }
            assert!((sum[0] - 2.0 * PI.sqrt()).abs() < 1e-11 && sum[1..].iter().all(|c| c.abs() < 1e-12));
            // Per face, the projected solid angle of the unit square at unit distance on each
            // quadrant: (1/2) (a / sqrt(1 + a^2) atan(b / sqrt(1 + a^2)) + the same with a, b
            // swapped), a = b = 1.
            let quadrant = 0.5f64.sqrt() * 0.5f64.sqrt().atan();
            let face: f64 = bins.iter().filter(|b| b.axis == 1 && b.sign < 0).map(|b| b.projected).sum();
            assert!((face - 4.0 * quadrant).abs() < 1e-11, "projected solid angle of a face {face}");
        }
    }

    #[test]
    fn minus_face_bins_mirror_the_plus_face_slots() {
        let k = 3;
        let bins = sweep_bins(k);
        for b in bins.iter().filter(|b| b.sign < 0) {
            let slot = transmittance_slot(b, k);
            let plus = bins.iter().find(|p| p.axis == b.axis && p.sign > 0 && p.p + k * p.q == slot).unwrap();
            assert!((plus.direction + b.direction).length() < 1e-12, "{b:?} vs {plus:?}");
        }
    }

    /// An isotropic source of radiance 1 in the centre cell of an empty volume.
    fn point_source(n: u32) -> ShGrid {
        let mut g = ShGrid::zeros(n);
        let c = (n / 2) as i32;
        let i = g.index(IVec3::splat(c)).unwrap();
        g.cells[i] = [[2.0 * PI.sqrt(), 0.0, 0.0, 0.0]; 3];
        g
    }

    #[test]
    fn a_point_source_gives_the_inverse_square_law_summed_over_a_square_of_cells() {
        // Cell by cell the sweep has ray effects (each bin's light a beam), but summed over a
        // square of cells facing the source it is the vacuum's (within 5 % from k = 4 on: the
        // bins of the other axes cross the square's slab at grazing angles, in one or two
        // slices by their phase; with k = 3 that is 11 %): per cell the two-band
        // irradiance of a beam from w, I / d^2 (1/4 + (1/2) w.x) on a surface facing -x (the
        // clamped cosine's bands 0 and 1), so what the square receives is the sum of that.
        // An isotropic source of radiance 1 over h^2 = 1: intensity 2 sqrt(pi) Y0,0 = 1.
        let n = 41;
        let src = point_source(n);
        let c = (n / 2) as i32;
        for k in [4, 5] {
            let swept = sweep(&src, k, None);
            for (r, half) in [(4, 8), (8, 16), (12, 16)] {
                let (mut got, mut want) = (0.0, 0.0);
                for j in -half..=half {
                    for i in -half..=half {
                        let cell = swept.get(IVec3::new(c + r, c + i, c + j)).unwrap();
                        got += sh::sh_irradiance(&cell[0], DVec3::X);
                        let d = DVec3::new(r as f64, i as f64, j as f64);
                        want += (0.25 + 0.5 * d.x / d.length()) / d.length_squared();
                    }
                }
                assert!((got / want - 1.0).abs() < 0.05, "k {k}, r {r}: {got} vs {want}");
            }
        }
    }

    /// `int_bin f(u, v) |w.e_a| dw` over `bin`'s square by 24-point Gauss-Legendre per axis.
    fn projected_integral(bin: &SweepBin, k: u32, f: impl Fn(f64, f64) -> f64) -> f64 {
        let (u0, u1, v0, v1) = bin_square(bin, k);
        let gl = gauss_legendre(24);
        let mut sum = 0.0;
        for &(x, wx) in &gl {
            for &(y, wy) in &gl {
                let u = 0.5 * (u0 + u1) + 0.5 * (u1 - u0) * x;
                let v = 0.5 * (v0 + v1) + 0.5 * (v1 - v0) * y;
                let r2 = 1.0 + u * u + v * v;
                sum += wx * wy * 0.25 * (u1 - u0) * (v1 - v0) / (r2 * r2) * f(u, v);
            }
        }
        sum
    }

    #[test]
    fn jittered_directions_follow_the_flux_each_direction_carries() {
        // QMC over the bin with jitter_shift against the quadrature of the density |w.a| dw:
        // the mean shift and the mean squared shift, on a centre, an edge and a corner bin.
        let k = 4;
        let bins = sweep_bins(k);
        for bin in
            bins.iter().filter(|b| b.axis == 2 && b.sign < 0 && b.q == 1 || b.axis == 0 && b.sign > 0 && b.q == 3)
        {
            let (u0, u1, v0, v1) = bin_square(bin, k);
            assert!((projected_integral(bin, k, |_, _| 1.0) - bin.projected).abs() < 1e-12);
            let m = 4096;
            let (mut mean, mut sq) = (DVec2::ZERO, DVec2::ZERO);
            for i in 0..m {
                let xi = [0, 1].map(|d| sobol_burley::sample(i, d, 3) as f64);
                let s = jitter_shift(bin, k, xi);
                assert!(s.x > u0 && s.x < u1 && s.y > v0 && s.y < v1, "{s} outside the bin {bin:?}");
                mean += s / m as f64;
                sq += s * s / m as f64;
            }
            let want = |f: &dyn Fn(f64, f64) -> f64| projected_integral(bin, k, f) / bin.projected;
            let (mu, mv) = (want(&|u, _| u), want(&|_, v| v));
            let (su, sv) = (want(&|u, _| u * u), want(&|_, v| v * v));
            assert!((mean - DVec2::new(mu, mv)).length() < 1e-4, "mean shift {mean} vs {mu}, {mv}");
            assert!((sq - DVec2::new(su, sv)).length() < 1e-4, "mean square {sq} vs {su}, {sv}");
            // The flux-weighted mean is not the square's centre on an off-centre bin: the test
            // would see a uniform sampling.
            let centre = DVec2::new(0.5 * (u0 + u1), 0.5 * (v0 + v1));
            if bin.p != 1 && bin.p != 2 {
                assert!((centre.x - mu).abs() > 5e-3, "{bin:?}: {centre} vs {mu}");
            }
        }
    }

    #[test]
    fn a_jitter_period_puts_one_direction_in_each_stratum_of_every_bin() {
        let k = 4;
        let s = JITTER_PERIOD.isqrt();
        let frames: Vec<Vec<SweepBin>> = (0..JITTER_PERIOD).map(|f| jittered_bins(k, f)).collect();
        for m in 0..frames[0].len() {
            let bin = frames[0][m];
            let (u0, u1, v0, v1) = bin_square(&bin, k);
            let mut seen = vec![false; JITTER_PERIOD as usize];
            for bins in &frames {
                let sh = bins[m].shift;
                assert!(sh.x > u0 && sh.x < u1 && sh.y > v0 && sh.y < v1);
                // Strata of the sampled distribution: the marginal CDF in v, then u's.
                let rect = |v: f64| {
                    projected_corner(u1, v) - projected_corner(u0, v) - projected_corner(u1, v0)
                        + projected_corner(u0, v0)
                };
                let along = |u: f64| projected_along_u(u, sh.y) - projected_along_u(u0, sh.y);
                let (xu, xv) = (along(sh.x) / along(u1), rect(sh.y) / rect(v1));
                let cell = ((xu * s as f64) as usize).min(s as usize - 1)
                    + s as usize * ((xv * s as f64) as usize).min(s as usize - 1);
                assert!(!seen[cell], "bin {m}: two frames in stratum {cell}");
                seen[cell] = true;
            }
            // The period repeats.
            assert_eq!(jittered_bins(k, JITTER_PERIOD + 3)[m].shift, frames[3][m].shift);
        }
        // Bins do not jitter in step: the first frame's points differ between bins.
        let xi = |b: &SweepBin| {
            let (u0, u1, ..) = bin_square(b, k);
            (b.shift.x - u0) / (u1 - u0)
        };
        assert!((xi(&frames[0][0]) - xi(&frames[0][5])).abs() > 1e-3);
    }

    #[test]
    fn a_jitter_period_fills_the_gaps_between_a_point_source_s_beams() {
        // Cells of a plane 9 cells from an isotropic source, within 45 degrees of it: one sweep
        // lights them as beams (ray effect), the mean of a jitter period far more evenly; the
        // inverse-square sum of a_point_source_gives_the_inverse_square_law... still holds.
        let n = 25;
        let (k, r, half) = (4, 9, 9);
        let src = point_source(n);
        let c = (n / 2) as i32;
        let irradiance = |g: &ShGrid| -> Vec<f64> {
            let mut out = Vec::new();
            for j in -half..=half {
                for i in -half..=half {
                    let cell = g.get(IVec3::new(c + r, c + i, c + j)).unwrap();
                    let d = DVec3::new(r as f64, i as f64, j as f64);
                    // Relative to the vacuum's two-band irradiance of the source.
                    out.push(
                        sh::sh_irradiance(&cell[0], DVec3::X) / ((0.25 + 0.5 * d.x / d.length()) / d.length_squared()),
                    );
                }
            }
            out
        };
        let spread = |v: &[f64]| {
            let mean = v.iter().sum::<f64>() / v.len() as f64;
            ((v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / v.len() as f64).sqrt() / mean, mean)
        };
        let (fixed, fixed_mean) = spread(&irradiance(&sweep(&src, k, None)));
        let mut sum = vec![0.0; ((2 * half + 1) * (2 * half + 1)) as usize];
        for f in 0..JITTER_PERIOD {
            for (s, v) in
                sum.iter_mut().zip(irradiance(&sweep_along(&src, &jittered_bins(k, f), Some(dither_phase(f)), None)))
            {
                *s += v / JITTER_PERIOD as f64;
            }
        }
        let (jittered, jittered_mean) = spread(&sum);
        // Measured: 0.380 and 0.086. Without the carry's dither the jittered mean piles light up
        // on the planes through the source (shifts near 0 and 1 cell make pencils): 0.402.
        assert!(
            jittered < 0.35 * fixed && jittered < 0.15,
            "relative spread over the plane: jittered {jittered:.3}, fixed {fixed:.3}"
        );
        assert!((jittered_mean / fixed_mean - 1.0).abs() < 0.06, "mean {jittered_mean} vs {fixed_mean}");
    }

    #[test]
    fn the_temporal_blend_reads_the_previous_volume_where_its_cells_moved() {
        let n = 5;
        let mut history = ShGrid::zeros(n);
        let mut current = ShGrid::zeros(n);
        for (i, (h, c)) in history.cells.iter_mut().zip(&mut current.cells).enumerate() {
            *h = [[i as f64, 1.0, 2.0, 3.0]; 3];
            *c = [[100.0, 0.0, 0.0, 0.0]; 3];
        }
        assert_eq!(temporal_blend(&history, &current, DVec3::ZERO, 1.0), current);
        // A whole cell along x: cell x reads history x + 1; the last column has none.
        let b = temporal_blend(&history, &current, DVec3::X, 0.25);
        for z in 0..n as i32 {
            for y in 0..n as i32 {
                for x in 0..n as i32 {
                    let got = b.get(IVec3::new(x, y, z)).unwrap()[1];
                    let want = if x + 1 < n as i32 {
                        let h = history.get(IVec3::new(x + 1, y, z)).unwrap()[1];
                        [0.75 * h[0] + 25.0, 0.75, 1.5, 2.25]
                    } else {
                        [100.0, 0.0, 0.0, 0.0]
                    };
                    for (g, w) in got.iter().zip(want) {
                        assert!((g - w).abs() < 1e-12, "{x} {y} {z}: {got:?} vs {want:?}");
                    }
                }
            }
        }
        // Half a cell: the mean of two history cells (history is linear in the index).
        let b = temporal_blend(&history, &current, DVec3::new(0.0, 0.5, 0.0), 0.0);
        let got = b.get(IVec3::new(2, 1, 3)).unwrap()[0][0];
        let want: f64 = 2.0 + 5.0 * 1.5 + 25.0 * 3.0;
        assert!((got - want).abs() < 1e-12, "{got} vs {want}");
    }

    #[test]
    fn the_sweep_is_symmetric_under_the_volume_s_mirror_images() {
        let n = 9;
        let mut g = ShGrid::zeros(n);
        let c = IVec3::new(2, 4, 6);
        let i = g.index(c).unwrap();
        g.cells[i] = [[1.0, 0.3, -0.2, 0.5]; 3];
        let swept = sweep(&g, 2, None);
        // Mirror in x: the source at n - 1 - x with band-1 x negated.
        let mut m = ShGrid::zeros(n);
        let mc = IVec3::new(n as i32 - 1 - c.x, c.y, c.z);
        let mi = m.index(mc).unwrap();
        m.cells[mi] = [[1.0, 0.3, -0.2, -0.5]; 3];
        let mswept = sweep(&m, 2, None);
        for z in 0..n as i32 {
            for y in 0..n as i32 {
                for x in 0..n as i32 {
                    let a = swept.get(IVec3::new(x, y, z)).unwrap()[0];
                    let b = mswept.get(IVec3::new(n as i32 - 1 - x, y, z)).unwrap()[0];
                    let b = [b[0], b[1], b[2], -b[3]];
                    for (p, q) in a.iter().zip(b) {
                        assert!((p - q).abs() < 1e-12, "{x} {y} {z}: {a:?} vs {b:?}");
                    }
                }
            }
        }
    }
}
