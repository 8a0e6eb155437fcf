//! CPU reference of the geometry volume (fuzzy occlusion, Kaplanyan and Dachsbacher 2010):
//! surfels from depth buffers, their blocking potential in a volume offset by half a cell, the
//! transmittance of every face between two cells, and propagation through it.
//!
//! Units: a surfel's area in m^2; the geometry volume holds blocking as a fraction of a cell's
//! cross-section (`area / cell_size^2`) times the two-sided `|n.w|`, in SH bands 0 and 2.

use super::{propagation_faces, PropagationScheme, ShGrid, DIRECTIONS};
use crate::grid::GridPlacement;
use crate::sh::{self, Sh6};
use glam::{DMat4, DVec3, DVec4, IVec3};

/// A piece of opaque surface: position (m), unit normal, area (m^2), and its diffuse albedo
/// where the source knows it (the G-buffer always; an RSM only where the light reaches).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Surfel {
    pub position: DVec3,
    pub normal: DVec3,
    pub area: f64,
    pub albedo: Option<DVec3>,
}

fn unproject(world_from_clip: &DMat4, ndc: DVec3) -> DVec3 {
    let w = *world_from_clip * DVec4::new(ndc.x, ndc.y, ndc.z, 1.0);
    w.truncate() / w.w
}

/// The surfel that texel `xy` of a `size` depth buffer stands for, or `None` where nothing was
/// drawn (depth 1) or the normal is zero: [`surfel_from_block`] of a one-texel block.
pub fn surfel_from_texel(
    world_from_clip: &DMat4,
    xy: (u32, u32),
    size: (u32, u32),
    depth: f64,
    normal: DVec3,
    albedo: Option<DVec3>,
    cell_size: f64,
) -> Option<Surfel> {
    surfel_from_block(world_from_clip, xy, (1, 1), size, depth, normal, albedo, cell_size)
}

/// The surfels of a depth buffer seen `downsample` texels by `downsample` texels at a time:
/// how many there are along each axis (the last row and column of blocks may be cut short).
pub fn surfel_grid(size: (u32, u32), downsample: u32) -> (u32, u32) {
    (size.0.div_ceil(downsample), size.1.div_ceil(downsample))
}

/// Block `b` of a `size` depth buffer read `downsample` texels at a time: the texel that stands
/// for it (the one at the block's centre, rounded down and right where the block is even:
/// `b * downsample + extent / 2`) and the block's extent in texels (`downsample`, less at the
/// buffer's right and bottom edges).
pub fn surfel_block(b: (u32, u32), size: (u32, u32), downsample: u32) -> ((u32, u32), (u32, u32)) {
    let extent = (downsample.min(size.0 - b.0 * downsample), downsample.min(size.1 - b.1 * downsample));
    ((b.0 * downsample + extent.0 / 2, b.1 * downsample + extent.1 / 2), extent)
}

/// The surfel that a block of `extent` texels around texel `xy` of a `size` depth buffer
/// stands for, from that texel's depth, normal and albedo; `None` where nothing was drawn
/// (depth 1) or the normal is zero.
///
/// Its area is the block's footprint on the surface: the block's cross-section perpendicular
/// to its ray, `a = |(dp/dx x dp/dy) . v|` (exact for any projection, `dp/dx` the world step of
/// the block's width at constant clip depth), over `|n.v|`. At grazing angles the footprint
/// grows without bound while the surface within one cell does not: each of the block's `m`
/// texels adds a strip at most one texel wide (`sqrt(a / m)`) and one cell diagonal (`sqrt 3`
/// cells) long, which caps the area at `sqrt(m a) sqrt(3) h`, the sum of what its texels would
/// add one by one.
#[allow(clippy::too_many_arguments)]
pub fn surfel_from_block(
    world_from_clip: &DMat4,
    xy: (u32, u32),
    extent: (u32, u32),
    size: (u32, u32),
    depth: f64,
    normal: DVec3,
    albedo: Option<DVec3>,
    cell_size: f64,
) -> Option<Surfel> {
    // NaN depth counts as nothing drawn.
    if depth.is_nan() || depth >= 1.0 || normal.length_squared() == 0.0 {
        return None;
    }
    let n = normal.normalize();
    let (w, h) = (size.0 as f64, size.1 as f64);
    let ndc = DVec3::new((xy.0 as f64 + 0.5) / w * 2.0 - 1.0, 1.0 - (xy.1 as f64 + 0.5) / h * 2.0, depth);
    let p = unproject(world_from_clip, ndc);
    let px = unproject(world_from_clip, ndc + DVec3::new(2.0 * extent.0 as f64 / w, 0.0, 0.0));
    let py = unproject(world_from_clip, ndc + DVec3::new(0.0, 2.0 * extent.1 as f64 / h, 0.0));
    let ray = (unproject(world_from_clip, DVec3::new(ndc.x, ndc.y, 0.5))
        - unproject(world_from_clip, DVec3::new(ndc.x, ndc.y, 0.0)))
    .normalize();
    let cross_section = (px - p).cross(py - p).dot(ray).abs();
    let texels = (extent.0 * extent.1) as f64;
    let cap = (cross_section * texels).sqrt() * 3f64.sqrt() * cell_size;
    let cos = n.dot(ray).abs();
    let area = if cos * cap > cross_section { cross_section / cos } else { cap };
    Some(Surfel { position: p, normal: n, area, albedo })
}

/// The largest blocking weight (`area / cell_size^2`) one surfel adds to its cell: a cell
/// holding weight `W` blocks at least `3/16 W` in every direction (the projection of `|n.w|`
/// is at least 3/16), and a face whose four geometry cells' mean blocking over `|w.axis| <= 1`
/// reaches 1 is opaque; so from `W = 4 / (3/16) = 64/3` on, one cell alone makes every face
/// around it opaque in every direction, and more weight changes no transmittance. The clamp
/// bounds the fixed-point sums ([`fixed_point_unit`]) for surfels larger than a cell.
pub const SATURATING_WEIGHT: f64 = 64.0 / 3.0;

/// The largest blocking weight one cell can collect from a source of `texels` texels however
/// they are grouped into surfels (docs/technique.md, "Fixed point"). Surfels up to a cell wide
/// (`a <= h^2`): their ray tubes are disjoint and pass through the cell's bounding ball widened
/// by half a surfel diagonal, radius `r = (sqrt(3) / 2 + 1 / sqrt(2)) h`, so their
/// cross-sections sum to at most `16 pi r^2` (solid angle at most `4 pi`, distance at most
/// `2 r`); with the cap `w <= sqrt(3 m a) / h` of an `m`-texel surfel and Cauchy-Schwarz,
/// `sum w <= sqrt(3 (sum m) 16 pi r^2) / h`, `sum m <= texels`. Larger surfels: at most four
/// such tubes meet a ball of diameter `sqrt(3) h`, each at [`SATURATING_WEIGHT`].
pub fn max_cell_weight(texels: u64) -> f64 {
    let r = 3f64.sqrt() / 2.0 + std::f64::consts::FRAC_1_SQRT_2;
    (3.0 * texels as f64 * 16.0 * std::f64::consts::PI * r * r).sqrt() + 4.0 * SATURATING_WEIGHT
}

/// The fixed-point unit of the geometry volume, as a fraction of a cell's cross-section, for
/// sources of `source_texels` texels each: the finest power of two `2^-k` at which the largest
/// sums a cell can hold still fit an i32: per source `sqrt(pi)` (the largest `|n.w|`
/// coefficient, band 0) times [`max_cell_weight`], and for the albedo volume, which adds all
/// sources, albedo in `[0, 1]` times the sum of their [`max_cell_weight`].
pub fn fixed_point_unit(source_texels: &[u64]) -> f64 {
    let weights = source_texels.iter().map(|&n| max_cell_weight(n));
    let blocking = weights.clone().fold(0.0, f64::max) * std::f64::consts::PI.sqrt();
    let albedo = weights.sum::<f64>();
    let range = i32::MAX as f64 / blocking.max(albedo);
    // Past 2^-24 the f32 sums of a thread's surfels round more coarsely than the unit.
    0.5f64.powi((range.log2().floor() as i32).min(24))
}

/// How a surfel's blocking depends on the direction `w` of the light crossing it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum OcclusionModel {
    /// Kaplanyan and Dachsbacher 2010: the cells sum `A |n.w|` projected onto bands 0 and 2,
    /// `1/2 + (5/8) P2(n.w)`: 9/8 along the normal and 3/16 in the surface's own plane, so a
    /// floor or a wall blocks 3/16 of the light that travels along it.
    #[default]
    AbsCosine,
    /// The cells sum `A (n.w)^2`, which bands 0 and 2 hold exactly, and the blocking of a face
    /// is `sqrt(A_sum Q(w))` over its four cells' sums, `A_sum` their area (band 0 over
    /// [`sh::SQUARED_COSINE_C0`]) and `Q(w)` the sum evaluated: exact for a single plane (its
    /// `A |n.w|`, nothing in its own plane), and by Cauchy-Schwarz never less than
    /// `sum A |n.w|` for several (at most `sqrt(k)` times it for `k` planes).
    SquaredCosine,
}

impl OcclusionModel {
    /// The bands 0 and 2 one surfel of unit normal `n` adds, per unit weight.
    pub fn project(self, n: DVec3) -> Sh6 {
        match self {
            OcclusionModel::AbsCosine => sh::sh6_project_abs_cosine(n),
            OcclusionModel::SquaredCosine => sh::sh6_project_squared_cosine(n),
        }
    }

    /// The projected blocking area in direction `w` of a sum `c` of [`OcclusionModel::project`]
    /// weighted by areas (units of the weights).
    pub fn blocking(self, c: &Sh6, w: DVec3) -> f64 {
        match self {
            OcclusionModel::AbsCosine => sh::sh6_eval(c, w),
            OcclusionModel::SquaredCosine => (c[0] / sh::SQUARED_COSINE_C0 * sh::sh6_eval(c, w)).max(0.0).sqrt(),
        }
    }
}

/// The geometry volume: `(n + 1)^3` cells whose centres are the corners of the light volume's
/// cells (geometry cell `k` spans `[k - 1/2, k + 1/2)` in light-volume grid coordinates), so that
/// the faces light crosses lie between geometry-cell centres. One set of cells per surfel
/// source (each RSM, the G-buffer).
#[derive(Clone, Debug, PartialEq)]
pub struct GeometryVolume {
    /// Cells per axis, the light volume's resolution plus one.
    pub resolution: u32,
    pub sources: Vec<Vec<Sh6>>,
    /// What the cells hold: `A |n.w|` or `A (n.w)^2`, in bands 0 and 2.
    pub model: OcclusionModel,
    /// Per cell, over all sources: `(sum albedo A, sum A)` of the surfels whose albedo is known.
    /// A weighted mean, so a surface seen by several sources does not bias it.
    pub albedo: Vec<[f64; 4]>,
}

impl GeometryVolume {
    pub fn index(&self, k: IVec3) -> Option<usize> {
        let n = self.resolution as i32;
        (k.cmpge(IVec3::ZERO).all() && k.cmplt(IVec3::splat(n)).all())
            .then(|| k.x as usize + self.resolution as usize * (k.y as usize + self.resolution as usize * k.z as usize))
    }
}

/// The geometry cell holding `p`: the light-volume cell corner nearest to it.
pub fn geometry_cell_of(grid: &GridPlacement, p: DVec3) -> IVec3 {
    let g = (grid.grid_from_world(p) + DVec3::splat(0.5)).floor();
    IVec3::new(g.x as i32, g.y as i32, g.z as i32)
}

/// Every surfel adds `min(area / cell_size^2, SATURATING_WEIGHT)` times its `model`'s
/// projection (`|n.w|` or `(n.w)^2`, bands 0 and 2) to its geometry cell, and its albedo clamped to `[0, 1]` to the albedo sums. Within one source,
/// texels tile the surfaces without overlap, so their blocking adds up. Exact sums: the GPU's
/// fixed-point volume differs by at most half a [`fixed_point_unit`] per surfel.
pub fn inject_geometry(sources: &[Vec<Surfel>], grid: &GridPlacement, model: OcclusionModel) -> GeometryVolume {
    let res = grid.resolution + 1;
    let cells = (res as usize).pow(3);
    let mut gv = GeometryVolume {
        resolution: res,
        model,
        sources: vec![vec![[0.0; 6]; cells]; sources.len()],
        albedo: vec![[0.0; 4]; cells],
    };
    let inv_area = 1.0 / (grid.cell_size as f64).powi(2);
    for (s, surfels) in sources.iter().enumerate() {
        for surfel in surfels {
            let Some(i) = gv.index(geometry_cell_of(grid, surfel.position)) else { continue };
            let b = model.project(surfel.normal);
            let w = (surfel.area * inv_area).min(SATURATING_WEIGHT);
            for (acc, v) in gv.sources[s][i].iter_mut().zip(b) {
                *acc += v * w;
            }
            if let Some(a) = surfel.albedo {
                let a = a.clamp(DVec3::ZERO, DVec3::ONE);
                let acc = &mut gv.albedo[i];
                for (c, v) in acc.iter_mut().zip([a.x * w, a.y * w, a.z * w, w]) {
                    *c += v;
                }
            }
        }
    }
    gv
}

/// The surfaces in each light-volume cell, as the lookup sees them (docs/technique.md 5, "The
/// surfaces between a point and the cells it reads"; [`crate::Settings::lookup_surfaces`]): per
/// cell and axis `a`, the plane normal to `a` at the mean position of the surfels facing along
/// it, and how much of the cell's cross-section it covers.
#[derive(Clone, Debug, PartialEq)]
pub struct CellSurfaces {
    /// Cells per axis (the light volume's resolution).
    pub resolution: u32,
    /// Per cell (x fastest) and axis: the plane's position within the cell along the axis, in
    /// `[0, 1]` of a cell, and its coverage in `[0, 1]` (0: no surface faces along the axis).
    pub cells: Vec<[[f64; 2]; 3]>,
}

impl CellSurfaces {
    /// No surface anywhere: the lookup reads as without them.
    pub fn empty(resolution: u32) -> Self {
        Self { resolution, cells: vec![[[0.0; 2]; 3]; (resolution as usize).pow(3)] }
    }

    /// The cell at `c`, which must lie in the volume.
    pub fn at(&self, c: IVec3) -> &[[f64; 2]; 3] {
        let n = self.resolution as usize;
        &self.cells[c.x as usize + n * (c.y as usize + n * c.z as usize)]
    }

    /// The transmittance of cell `c`'s plane normal to `axis` between the grid points `from`
    /// and `to` (light-volume cell units): `1 - coverage` where it lies between them (or `to`
    /// lies on it: a tie counts as beyond, as the lookup's cells in front count a centre on the
    /// surface as behind), else 1.
    pub fn plane_between(&self, c: IVec3, axis: usize, from: DVec3, to: DVec3) -> f64 {
        let [offset, coverage] = self.at(c)[axis];
        if coverage <= 0.0 {
            return 1.0;
        }
        let x = c[axis] as f64 + offset;
        let (a, b) = (from[axis] - x, to[axis] - x);
        if a == 0.0 || a * b > 0.0 {
            1.0
        } else {
            1.0 - coverage
        }
    }

    /// The transmittance of the surfaces between the grid point `from`, in cell `home`, and the
    /// centre of cell `c` (a cell of the same 2 x 2 x 2 block): along each axis the plane of
    /// `home`, and where `c` lies in the next layer along it, `c`'s too. Where `c` shares
    /// `home`'s layer along an axis, a plane there is taken to be the surface `home`'s holds
    /// (a wall through both cells counts once). The planes of the cells a diagonal segment
    /// passes between are not tested, nor is where within its cell a plane is crossed.
    pub fn between(&self, home: IVec3, c: IVec3, from: DVec3) -> f64 {
        let to = c.as_dvec3() + DVec3::splat(0.5);
        let mut t = 1.0;
        for axis in 0..3 {
            t *= self.plane_between(home, axis, from, to);
            if c[axis] != home[axis] {
                t *= self.plane_between(c, axis, from, to);
            }
        }
        t
    }
}

/// Per source, light-volume cell (x fastest) and axis `a`: `[W_a, M_a]`, `W_a = sum w n_a^2` and
/// `M_a = sum w n_a^2 f_a` over the source's surfels in the cell (`w` the surfel's blocking
/// weight, [`SATURATING_WEIGHT`] at most; `f_a` its position within the cell along `a`, in
/// `[0, 1)`): what `lpv.geometry_inject` sums after the albedo volume.
pub fn cell_surface_sums(sources: &[Vec<Surfel>], grid: &GridPlacement) -> Vec<Vec<[[f64; 2]; 3]>> {
    let n = grid.resolution as usize;
    let inv_area = 1.0 / (grid.cell_size as f64).powi(2);
    sources
        .iter()
        .map(|surfels| {
            let mut sums = vec![[[0.0f64; 2]; 3]; n.pow(3)];
            for s in surfels {
                let g = grid.grid_from_world(s.position);
                let c = g.floor();
                if c.min_element() < 0.0 || c.max_element() >= n as f64 {
                    continue;
                }
                let i = c.x as usize + n * (c.y as usize + n * c.z as usize);
                let w = (s.area * inv_area).min(SATURATING_WEIGHT);
                for axis in 0..3 {
                    let wa = w * s.normal[axis] * s.normal[axis];
                    sums[i][axis][0] += wa;
                    sums[i][axis][1] += wa * (g[axis] - c[axis]);
                }
            }
            sums
        })
        .collect()
}

/// The surfaces of [`cell_surface_sums`]: per cell and axis the source with the largest `W_a`
/// (the sources see the same surfaces: the largest, as the faces' blocking), whose plane lies at
/// `M_a / W_a` and covers `min(W_a, 1)` of the cell's cross-section (a surface that fills the
/// cross-section facing along `a` has `W_a = 1`). What `lpv.geometry_resolve` writes.
pub fn resolve_cell_surfaces(sums: &[Vec<[[f64; 2]; 3]>], resolution: u32) -> CellSurfaces {
    let mut out = CellSurfaces::empty(resolution);
    for (i, cell) in out.cells.iter_mut().enumerate() {
        for (axis, slot) in cell.iter_mut().enumerate() {
            let mut best = 0.0;
            for src in sums {
                let [w, m] = src[i][axis];
                if w > best {
                    best = w;
                    *slot = [(m / w).clamp(0.0, 1.0), w.min(1.0)];
                }
            }
        }
    }
    out
}

/// [`resolve_cell_surfaces`] of [`cell_surface_sums`].
pub fn cell_surfaces(sources: &[Vec<Surfel>], grid: &GridPlacement) -> CellSurfaces {
    resolve_cell_surfaces(&cell_surface_sums(sources, grid), grid.resolution)
}

/// Directions through the face normal to `axis` for which the transmittance is kept: `0` the
/// axis itself, `1..=4` tilted half a cell towards `+e1, -e1, +e2, -e2` with
/// `e1 = e[(axis + 1) % 3]`, `e2 = e[(axis + 2) % 3]`: the directions of the five-face scheme
/// (blocking is even, so each also stands for its opposite).
pub fn blocking_directions(axis: usize) -> [DVec3; 5] {
    let e = |i: usize| DVec3::AXES[i % 3];
    let (a, e1, e2) = (e(axis), e(axis + 1), e(axis + 2));
    [a, (a + 0.5 * e1).normalize(), (a - 0.5 * e1).normalize(), (a + 0.5 * e2).normalize(), (a - 0.5 * e2).normalize()]
}

/// Per light-volume cell `c`, the transmittance of the three faces on its minus sides (the face
/// between `c - e_axis` and `c`), for the five [`blocking_directions`]. Over `(n + 1)^3` cells
/// (index `x + (n + 1) (y + (n + 1) z)`): a cell at `n` along an axis holds the face normal to
/// that axis on the volume's plus boundary (its other faces stay fully transmissive).
#[derive(Clone, Debug, PartialEq)]
pub struct FaceTransmittance {
    pub resolution: u32,
    pub cells: Vec<[[f64; 5]; 3]>,
}

/// Blocking of a face in direction `w`: the occluders' area projected along `w` over the face's
/// area projected along `w`. The four geometry cells around the face centre (the face's flux
/// tube crosses a quarter of each) give, by [`OcclusionModel::blocking`] of their sum, their
/// occluders' projected area in units of a cell's cross-section; the face itself projects to
/// `s^2 |w.axis|`. So per source: a quarter of that over `|w.axis|` (a wall lying in the face
/// blocks every direction fully). Over the sources the largest counts (they sample the same surfaces,
/// so adding them would count a surface once per source); clamped to `[0, 1]`; transmittance is
/// one minus that.
impl FaceTransmittance {
    /// The transmittances of the three minus faces of cell `c` (0 to `n` per axis).
    pub fn at(&self, c: IVec3) -> [[f64; 5]; 3] {
        self.cells[face_cell(self.resolution as i32, c)]
    }
}

/// The blocking (0 to 1) of the face on the minus side of cell `c` along `axis`, for light in
/// direction `w` (either sign): as described above [`FaceTransmittance`].
pub fn face_blocking(gv: &GeometryVolume, c: IVec3, axis: usize, w: DVec3) -> f64 {
    let (e1, e2) = (unit(axis + 1), unit(axis + 2));
    let corners = [c, c + e1, c + e2, c + e1 + e2].map(|k| gv.index(k).expect("k <= n"));
    let mut b: f64 = 0.0;
    for src in &gv.sources {
        let mut sum = [0.0; 6];
        for &k in &corners {
            for (s, v) in sum.iter_mut().zip(&src[k]) {
                *s += v;
            }
        }
        b = b.max(axis_share(gv.model, &sum, axis) * gv.model.blocking(&sum, w) / (4.0 * w[axis].abs()));
    }
    b.clamp(0.0, 1.0)
}

/// The share of a sum `c` of surfels' blocking that the faces normal to `axis` take: the
/// surfels' `sum A n_a^2` over the largest of the three axes' (0 to 1; 1 where `c` is empty).
/// A surface blocks the light that crosses it, and light crosses a plane of normal `n` only
/// through faces of the axes along which `n` has a part: a floor lies on the faces normal to
/// `y` and crosses no face normal to `x` or `z` (it touches them along their edges), so it
/// blocks those not at all, which the plain sum made it do by `Q(w) / (4 |w.a|)`: a floor
/// blocked the side faces of the cells just above it by `tan / 2` for light coming down onto it,
/// light it should receive (the receiver's own blocking, docs/results.md "The picture"). A
/// surface at 45 degrees between two axes keeps its whole blocking on both.
///
/// Bands 0 and 2 hold `sum A n_a^2`: `AbsCosine` sums evaluate along an axis to
/// `Q_a = sum A (1/2 + (5/8) P2(n_a))`, whose three values add to `(3/2) sum A`, so
/// `sum A n_a^2` is proportional to `8 Q_a - (Q_x + Q_y + Q_z)`; `SquaredCosine` sums evaluate to
/// `sum A n_a^2` itself.
pub fn axis_share(model: OcclusionModel, c: &Sh6, axis: usize) -> f64 {
    let q = DVec3::AXES.map(|e| sh::sh6_eval(c, e));
    let f = match model {
        OcclusionModel::AbsCosine => q.map(|qa| (8.0 * qa - (q[0] + q[1] + q[2])).max(0.0)),
        OcclusionModel::SquaredCosine => q.map(|qa| qa.max(0.0)),
    };
    let top = f[0].max(f[1]).max(f[2]);
    if top > 0.0 {
        (f[axis] / top).clamp(0.0, 1.0)
    } else {
        1.0
    }
}

pub fn face_transmittance(gv: &GeometryVolume, resolution: u32) -> FaceTransmittance {
    let n = resolution as i32;
    let mut out = FaceTransmittance { resolution, cells: vec![[[1.0; 5]; 3]; (resolution as usize + 1).pow(3)] };
    for z in 0..=n {
        for y in 0..=n {
            for x in 0..=n {
                let c = IVec3::new(x, y, z);
                let i = face_cell(n, c);
                for axis in boundary_axes(n, c) {
                    for (d, w) in blocking_directions(axis).into_iter().enumerate() {
                        out.cells[i][axis][d] = 1.0 - face_blocking(gv, c, axis, w);
                    }
                }
            }
        }
    }
    out
}

/// Per light-volume cell, the albedo of the surfaces on the three faces on its minus sides:
/// the area-weighted mean over the four geometry cells around each face centre (zero where
/// no surfel with a known albedo lies). Over `(n + 1)^3` cells, as [`FaceTransmittance`].
#[derive(Clone, Debug, PartialEq)]
pub struct FaceAlbedo {
    pub resolution: u32,
    pub cells: Vec<[DVec3; 3]>,
}

pub fn face_albedo(gv: &GeometryVolume, resolution: u32) -> FaceAlbedo {
    let n = resolution as i32;
    let mut out = FaceAlbedo { resolution, cells: vec![[DVec3::ZERO; 3]; (resolution as usize + 1).pow(3)] };
    for z in 0..=n {
        for y in 0..=n {
            for x in 0..=n {
                let c = IVec3::new(x, y, z);
                for axis in boundary_axes(n, c) {
                    let (e1, e2) = (unit(axis + 1), unit(axis + 2));
                    let mut sum = [0.0; 4];
                    for k in [c, c + e1, c + e2, c + e1 + e2] {
                        let a = gv.albedo[gv.index(k).expect("k <= n")];
                        for (s, v) in sum.iter_mut().zip(a) {
                            *s += v;
                        }
                    }
                    if sum[3] > 0.0 {
                        out.cells[face_cell(n, c)][axis] = DVec3::new(sum[0], sum[1], sum[2]) / sum[3];
                    }
                }
            }
        }
    }
    out
}

/// Index of cell `c` (0 to `n` per axis) in the face arrays of `(n + 1)^3` cells.
fn face_cell(n: i32, c: IVec3) -> usize {
    (c.x + (n + 1) * (c.y + (n + 1) * c.z)) as usize
}

/// The axes whose minus face cell `c` (0 to `n` per axis) holds: those along which the other
/// two coordinates lie inside the volume (a face of the volume's interior or boundary).
fn boundary_axes(n: i32, c: IVec3) -> impl Iterator<Item = usize> {
    (0..3).filter(move |&a| c[(a + 1) % 3] < n && c[(a + 2) % 3] < n)
}

fn unit(axis: usize) -> IVec3 {
    [IVec3::X, IVec3::Y, IVec3::Z][axis % 3]
}

/// Where the transmittance of a propagation face is kept: light from `c - d` into `c`, through
/// the face whose re-emission axis is `lobe_axis` (`d` itself for the straight/far face, the
/// side `e` for a side face). Returns the cell that owns the shared face, the axis, and the
/// direction index of [`blocking_directions`].
pub fn transmittance_slot(c: IVec3, d: IVec3, lobe_axis: DVec3) -> (IVec3, usize, usize) {
    let axis = (0..3).find(|&a| d[a] != 0).expect("d is axial");
    let sign = d[axis] as f64;
    let owner = if sign > 0.0 { c } else { c - d };
    let e = lobe_axis;
    if (e - d.as_dvec3()).length_squared() < 1e-12 {
        return (owner, axis, 0);
    }
    let j = if e[(axis + 1) % 3] != 0.0 { 0 } else { 1 };
    let t = e[(axis + 1 + j) % 3] * sign;
    (owner, axis, 1 + 2 * j + if t > 0.0 { 0 } else { 1 })
}

/// What the geometry volume does to one propagation step.
#[derive(Clone, Copy, Debug)]
pub struct Occlusion<'a> {
    pub transmittance: &'a FaceTransmittance,
    /// Multiple bounces: the flux a face blocks is reflected back into the cell it came from,
    /// times the face's albedo, as a cosine lobe pointing back (`None`: blocked flux is lost).
    pub albedo: Option<&'a FaceAlbedo>,
}

fn slot_value<T: Copy>(cells: &[[T; 3]], n: i32, owner: IVec3, axis: usize) -> T {
    cells[face_cell(n, owner)][axis]
}

/// One propagation step ([`super::propagate_step_with`]) with every face's flux multiplied by
/// its transmittance, and with multiple bounces the blocked flux reflected (`None`: no
/// occlusion).
pub fn propagate_step_occluded(src: &ShGrid, scheme: PropagationScheme, occlusion: Option<Occlusion>) -> ShGrid {
    let n = src.resolution as i32;
    let mut dst = ShGrid::zeros(src.resolution);
    let faces: Vec<_> = DIRECTIONS.iter().map(|&d| (d, propagation_faces(d, scheme))).collect();
    for z in 0..n {
        for y in 0..n {
            for x in 0..n {
                let c = IVec3::new(x, y, z);
                let mut acc = [[0.0; 4]; 3];
                for (d, fs) in &faces {
                    let Some(nb) = src.get(c - *d) else { continue };
                    for &(w, omega, axis) in fs {
                        let t = occlusion.map_or(1.0, |o| {
                            let (owner, a, k) = transmittance_slot(c, *d, axis);
                            slot_value(&o.transmittance.cells, n, owner, a)[k]
                        });
                        let lobe = sh::sh_project_cosine_lobe(axis);
                        for ch in 0..3 {
                            let flux = omega * sh::sh_eval(&nb[ch], w) * t;
                            sh::sh_add_scaled(&mut acc[ch], &lobe, flux / std::f64::consts::PI);
                        }
                    }
                }
                // Reflection: what this cell sends through each face that the face blocks comes
                // back into it, times the face's albedo, as a lobe pointing back along -d.
                if let Some(Occlusion { transmittance, albedo: Some(albedo) }) = occlusion {
                    let here = src.get(c).expect("c is inside by construction");
                    // Faces on the volume's boundary too: a wall there is where light leaves.
                    for (d, fs) in &faces {
                        let mut blocked = DVec3::ZERO;
                        for &(w, omega, axis) in fs {
                            let (owner, a, k) = transmittance_slot(c + *d, *d, axis);
                            let t = slot_value(&transmittance.cells, n, owner, a)[k];
                            blocked += (1.0 - t)
                                * omega
                                * DVec3::new(
                                    sh::sh_eval(&here[0], w),
                                    sh::sh_eval(&here[1], w),
                                    sh::sh_eval(&here[2], w),
                                );
                        }
                        let (owner, a, _) = transmittance_slot(c + *d, *d, d.as_dvec3());
                        let reflected = blocked * slot_value(&albedo.cells, n, owner, a) / std::f64::consts::PI;
                        let lobe = sh::sh_project_cosine_lobe(-d.as_dvec3());
                        for ch in 0..3 {
                            sh::sh_add_scaled(&mut acc[ch], &lobe, reflected[ch]);
                        }
                    }
                }
                dst.cells[(x + n * (y + n * z)) as usize] = acc;
            }
        }
    }
    dst
}

/// `iterations` steps summed with the injected grid, occluded from the second step on: the
/// first step carries the injected VPLs out of the cells of the surfaces they were reflected by,
/// which would otherwise block their own light.
pub fn propagate_occluded(
    injected: &ShGrid,
    iterations: u32,
    scheme: PropagationScheme,
    occlusion: Option<Occlusion>,
) -> ShGrid {
    let mut accum = injected.clone();
    let mut cur = injected.clone();
    for i in 0..iterations {
        cur = propagate_step_occluded(&cur, scheme, if i == 0 { None } else { occlusion });
        for (a, c) in accum.cells.iter_mut().zip(&cur.cells) {
            for ch in 0..3 {
                sh::sh_add_scaled(&mut a[ch], &c[ch], 1.0);
            }
        }
    }
    accum
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    fn grid(n: u32) -> GridPlacement {
        GridPlacement { origin: Vec3::ZERO, cell_size: 0.5, resolution: n }
    }

    /// A wall (normal +x) at `x` m tiling the square `[y0, y0 + side] x [z0, z0 + side]` with
    /// surfels 1/8 of a cell wide.
    fn wall_surfels(x: f64, y0: f64, z0: f64, side: f64, h: f64) -> Vec<Surfel> {
        let k = (side / h * 8.0).round() as usize;
        let d = side / k as f64;
        let mut out = Vec::new();
        for j in 0..k {
            for i in 0..k {
                let position = DVec3::new(x, y0 + (i as f64 + 0.5) * d, z0 + (j as f64 + 0.5) * d);
                out.push(Surfel { position, normal: DVec3::X, area: d * d, albedo: None });
            }
        }
        out
    }

    #[test]
    fn a_wall_is_a_plane_at_its_place_in_the_cell_covering_what_it_fills() {
        let g = grid(4);
        // At 0.3 of cell 1 along x; filling cells (1, 0..2, 0..2) wholly, (1, 2, *) by half.
        let wall = wall_surfels(0.65, 0.0, 0.0, 1.25, 0.5);
        let s = cell_surfaces(std::slice::from_ref(&wall), &g);
        let full = s.at(IVec3::new(1, 1, 1));
        assert!((full[0][0] - 0.3).abs() < 1e-9 && (full[0][1] - 1.0).abs() < 1e-9, "{full:?}");
        assert_eq!((full[1][1], full[2][1]), (0.0, 0.0), "nothing faces along y or z");
        let half = s.at(IVec3::new(1, 2, 1))[0];
        assert!((half[0] - 0.3).abs() < 1e-9 && (half[1] - 0.5).abs() < 1e-9, "{half:?}");
        assert_eq!(s.at(IVec3::new(0, 1, 1))[0][1], 0.0);
        // Two sources: per axis the one that sees more of the surface.
        let part = wall_surfels(0.7, 0.5, 0.5, 0.25, 0.5);
        let both = cell_surfaces(&[part, wall], &g);
        assert_eq!(both.at(IVec3::new(1, 1, 1)), full);
    }

    #[test]
    fn a_plane_hides_what_lies_beyond_it() {
        let mut s = CellSurfaces::empty(4);
        let n = 4;
        let at = |c: IVec3| c.x as usize + n * (c.y as usize + n * c.z as usize);
        // Cell (1, 1, 1): a plane normal to x at 0.3 of the cell covering it all; cell (2, 1, 1)
        // a plane normal to x at its middle covering 0.4, cell (1, 2, 1) one normal to x at
        // 0.3 covering 1 (the first wall continued).
        s.cells[at(IVec3::new(1, 1, 1))][0] = [0.3, 1.0];
        s.cells[at(IVec3::new(2, 1, 1))][0] = [0.5, 0.4];
        s.cells[at(IVec3::new(1, 2, 1))][0] = [0.3, 1.0];
        let home = IVec3::new(1, 1, 1);
        // From beyond the first wall (x = 1.6) to the cells behind it: hidden, the one above
        // behind it too, through the wall counted once.
        let from = DVec3::new(1.6, 1.7, 1.5);
        assert_eq!(s.between(home, IVec3::new(0, 1, 1), from), 0.0);
        assert_eq!(s.between(home, IVec3::new(0, 2, 1), from), 0.0);
        // Along the wall, or to the cells on the point's side of it: seen.
        assert_eq!(s.between(home, IVec3::new(1, 2, 1), from), 1.0);
        assert_eq!(s.between(home, IVec3::new(1, 1, 2), from), 1.0);
        // To (2, 1, 1), whose centre lies on its plane: 1 - 0.4.
        assert!((s.between(home, IVec3::new(2, 1, 1), from) - 0.6).abs() < 1e-12);
        // The wall's own cell's centre (x = 1.5) lies on the side of x = 1.6: seen; from the
        // other side (x = 1.2) hidden; from the plane itself, seen.
        assert_eq!(s.between(home, home, from), 1.0);
        assert_eq!(s.between(home, home, DVec3::new(1.2, 1.4, 1.5)), 0.0);
        assert_eq!(s.between(home, IVec3::new(0, 1, 1), DVec3::new(1.3, 1.4, 1.5)), 1.0, "from the plane: seen");
    }

    /// A wall of surfels filling the plane `x = x0` across the whole geometry volume (half a
    /// cell beyond the light volume), `per_cell^2` surfels per cell face.
    fn wall(g: &GridPlacement, x0: f64, normal: DVec3, per_cell: u32) -> Vec<Surfel> {
        let s = g.cell_size as f64;
        let m = (g.resolution + 1) * per_cell;
        let step = s / per_cell as f64;
        let mut out = Vec::new();
        for j in 0..m {
            for k in 0..m {
                out.push(Surfel {
                    position: DVec3::new(x0, (j as f64 + 0.5) * step - 0.5 * s, (k as f64 + 0.5) * step - 0.5 * s),
                    normal,
                    area: step * step,
                    albedo: Some(DVec3::new(0.8, 0.5, 0.2)),
                });
            }
        }
        out
    }

    #[test]
    fn orthographic_texel_area_is_footprint_over_cosine() {
        let g = grid(8);
        let view = DMat4::look_to_rh(DVec3::new(2.0, 5.0, 2.0), DVec3::NEG_Y, DVec3::Z);
        let proj = DMat4::orthographic_rh(-2.0, 2.0, -2.0, 2.0, 0.1, 10.0);
        let world_from_clip = (proj * view).inverse();
        let texel = 4.0 / 64.0;
        for (n, want) in [
            (DVec3::Y, texel * texel),
            (DVec3::new(0.0, 1.0, 1.0).normalize(), texel * texel * 2f64.sqrt()),
            (DVec3::X, texel * 3f64.sqrt() * 0.5),
        ] {
            let s = surfel_from_texel(&world_from_clip, (10, 20), (64, 64), 0.4, n, None, g.cell_size as f64).unwrap();
            assert!((s.area - want).abs() < 1e-9, "normal {n}: area {} want {want}", s.area);
        }
        assert!(surfel_from_texel(&world_from_clip, (1, 1), (64, 64), 1.0, DVec3::Y, None, 0.5).is_none());
    }

    #[test]
    fn grazing_blocks_are_capped_like_their_texels() {
        let view = DMat4::look_to_rh(DVec3::new(2.0, 5.0, 2.0), DVec3::NEG_Y, DVec3::Z);
        let world_from_clip = (DMat4::orthographic_rh(-2.0, 2.0, -2.0, 2.0, 0.1, 10.0) * view).inverse();
        let texel = surfel_from_texel(&world_from_clip, (10, 20), (64, 64), 0.4, DVec3::X, None, 0.5).unwrap();
        let block = surfel_from_block(&world_from_clip, (10, 20), (3, 2), (64, 64), 0.4, DVec3::X, None, 0.5).unwrap();
        assert!((block.area - 6.0 * texel.area).abs() < 1e-12, "block {} texel {}", block.area, texel.area);
        // Edge blocks are cut short; the centre rounds down and right.
        assert_eq!(surfel_block((2, 2), (8, 7), 3), ((7, 6), (2, 1)));
        assert_eq!(surfel_block((1, 0), (8, 7), 2), ((3, 1), (2, 2)));
        assert_eq!(surfel_grid((8, 7), 3), (3, 3));
    }

    #[test]
    fn a_cell_filling_the_view_stays_within_the_fixed_point_range() {
        // The eye at a cell's corner, every texel's surfel at the far corner's distance seen at
        // grazing angle (the cap): about the most weight one cell can collect from one source.
        let h = 0.5;
        let g = GridPlacement { origin: Vec3::ZERO, cell_size: h as f32, resolution: 4 };
        let centre = DVec3::splat(2.0 * h);
        let eye = centre - DVec3::splat(0.499 * h);
        for (size, downsample) in [(64u32, 1u32), (256, 1), (256, 4)] {
            let proj = DMat4::perspective_rh(90f64.to_radians(), 1.0, 0.01, 10.0);
            let clip_from_world = proj * DMat4::look_at_rh(eye, centre, DVec3::Z);
            let world_from_clip = clip_from_world.inverse();
            let blocks = surfel_grid((size, size), downsample);
            let mut weight = 0.0;
            for by in 0..blocks.1 {
                for bx in 0..blocks.0 {
                    let (xy, extent) = surfel_block((bx, by), (size, size), downsample);
                    let ndc = |z: f64| {
                        let u = (xy.0 as f64 + 0.5) / size as f64 * 2.0 - 1.0;
                        unproject(&world_from_clip, DVec3::new(u, 1.0 - (xy.1 as f64 + 0.5) / size as f64 * 2.0, z))
                    };
                    let dir = (ndc(0.5) - eye).normalize();
                    // As far along the ray as the cell reaches (slab exit), just inside.
                    let (lo, hi) = (centre - 0.5 * h, centre + 0.5 * h);
                    let t = ((lo - eye) / dir).max((hi - eye) / dir).min_element() * 0.999;
                    let p = eye + dir * t;
                    let c = clip_from_world * p.extend(1.0);
                    let normal = dir.any_orthonormal_vector();
                    let s = surfel_from_block(&world_from_clip, xy, extent, (size, size), c.z / c.w, normal, None, h)
                        .unwrap();
                    if geometry_cell_of(&g, s.position) == IVec3::splat(2) {
                        weight += (s.area / (h * h)).min(SATURATING_WEIGHT);
                    }
                }
            }
            let bound = max_cell_weight(size as u64 * size as u64);
            // The bound is loose by about ten (every ray at the cell's far side, all at grazing).
            assert!(
                weight > 0.05 * bound && weight <= bound,
                "{size}^2 / {downsample}: weight {weight}, bound {bound}"
            );
        }
    }

    #[test]
    fn fixed_point_unit_leaves_room_for_the_largest_sums() {
        for texels in [vec![1u64], vec![65536, 921600], vec![16384 * 16384; 4]] {
            let unit = fixed_point_unit(&texels);
            let blocking = texels.iter().map(|&n| max_cell_weight(n)).fold(0.0, f64::max);
            let albedo = texels.iter().map(|&n| max_cell_weight(n)).sum::<f64>();
            let top = (blocking * std::f64::consts::PI.sqrt()).max(albedo) / unit;
            assert!(
                top <= i32::MAX as f64 && top > i32::MAX as f64 / 2.0 || unit == 0.5f64.powi(24),
                "{texels:?}: {top}"
            );
        }
        assert_eq!(fixed_point_unit(&[65536, 1280 * 720]), 0.5f64.powi(15));
    }

    #[test]
    fn perspective_texels_tile_a_plane() {
        // The surfels of every pixel that sees the plane z = 0 add up to the plane's visible area.
        let (w, h) = (96u32, 64u32);
        let eye = DVec3::new(0.3, 0.2, 3.0);
        let view = DMat4::look_at_rh(eye, DVec3::new(0.1, 0.0, 0.0), DVec3::Y);
        let proj = DMat4::perspective_rh(40f64.to_radians(), w as f64 / h as f64, 0.5, 20.0);
        let clip_from_world = proj * view;
        let world_from_clip = clip_from_world.inverse();
        let (mut area, mut lo, mut hi) = (0.0, DVec3::splat(f64::MAX), DVec3::splat(f64::MIN));
        for y in 0..h {
            for x in 0..w {
                let ndc = |z: f64| {
                    DVec3::new((x as f64 + 0.5) / w as f64 * 2.0 - 1.0, 1.0 - (y as f64 + 0.5) / h as f64 * 2.0, z)
                };
                let dir = (unproject(&world_from_clip, ndc(0.5)) - eye).normalize();
                let p = eye + dir * (-eye.z / dir.z);
                let c = clip_from_world * p.extend(1.0);
                let s = surfel_from_texel(&world_from_clip, (x, y), (w, h), c.z / c.w, DVec3::Z, None, 10.0).unwrap();
                area += s.area;
                lo = lo.min(p);
                hi = hi.max(p);
            }
        }
        // The frustum's footprint on the plane is a trapezoid-free rectangle here only nearly;
        // compare against the polygon through the four corner rays.
        let corner = |u: f64, v: f64| {
            let dir = (unproject(&world_from_clip, DVec3::new(u, v, 0.5)) - eye).normalize();
            eye + dir * (-eye.z / dir.z)
        };
        let q = [corner(-1.0, -1.0), corner(1.0, -1.0), corner(1.0, 1.0), corner(-1.0, 1.0)];
        let poly = 0.5 * ((q[2] - q[0]).cross(q[3] - q[1])).length();
        assert!((area - poly).abs() < 2e-3 * poly, "surfels {area} m^2, visible plane {poly} m^2 ({lo}..{hi})");
    }

    #[test]
    fn abs_cosine_blocks_both_sides_alike() {
        let g = grid(4);
        let front = inject_geometry(&[wall(&g, 1.0, DVec3::X, 2)], &g, OcclusionModel::AbsCosine);
        let back = inject_geometry(&[wall(&g, 1.0, DVec3::NEG_X, 2)], &g, OcclusionModel::AbsCosine);
        assert_eq!(front, back);
    }

    #[test]
    fn a_surface_s_blocking_goes_to_the_faces_it_crosses() {
        for model in [OcclusionModel::AbsCosine, OcclusionModel::SquaredCosine] {
            let sum = |normals: &[DVec3]| {
                let mut c = [0.0; 6];
                for n in normals {
                    for (a, v) in c.iter_mut().zip(model.project(*n)) {
                        *a += v;
                    }
                }
                c
            };
            // A floor crosses only the faces normal to y.
            let floor = sum(&[DVec3::Y]);
            let share = |c: &Sh6| [0, 1, 2].map(|a| axis_share(model, c, a));
            let [x, y, z] = share(&floor);
            assert!(x.abs() < 1e-12 && (y - 1.0).abs() < 1e-12 && z.abs() < 1e-12, "{model:?} floor {x} {y} {z}");
            // At 45 degrees between x and y: all of it on both, none on z.
            let [x, y, z] = share(&sum(&[DVec3::new(1.0, 1.0, 0.0).normalize()]));
            assert!((x - 1.0).abs() < 1e-12 && (y - 1.0).abs() < 1e-12 && z.abs() < 1e-12, "{model:?} 45: {x} {y} {z}");
            // A corner (a floor and a wall of equal area): both axes whole.
            let [x, y, z] = share(&sum(&[DVec3::Y, DVec3::X]));
            assert!((x - 1.0).abs() < 1e-12 && (y - 1.0).abs() < 1e-12 && z.abs() < 1e-12, "{model:?} corner");
            // Nothing there: 1 (no blocking to share anyway).
            assert_eq!(share(&[0.0; 6]), [1.0; 3]);
            // Sign and rotation about the axis do not matter.
            let tilted = DVec3::new(0.3, -0.9, 0.2).normalize();
            let (a, b) = (share(&sum(&[tilted])), share(&sum(&[-tilted])));
            assert!(a.iter().zip(b).all(|(p, q)| (p - q).abs() < 1e-12));
            assert!((a[1] - 1.0).abs() < 1e-12 && a[0] > 0.0 && a[0] < 0.2, "{model:?} {a:?}");
        }
    }

    #[test]
    fn a_wall_filling_a_face_stops_straight_light_and_slows_grazing_light() {
        let g = grid(6);
        // x = 1.5 m is the face between cells 2 and 3 (cell 0.5 m).
        let gv = inject_geometry(&[wall(&g, 1.5, DVec3::X, 4)], &g, OcclusionModel::AbsCosine);
        let t = face_transmittance(&gv, g.resolution);
        let at = |c: IVec3, axis: usize, k: usize| t.at(c)[axis][k];
        // Straight through: blocking 9/8, clamped to 1; tilted half a cell, (1/2 + 5/8 P2(c)) / c
        // with c = 2 / sqrt 5: above 1 too.
        for k in 0..5 {
            assert_eq!(at(IVec3::new(3, 2, 2), 0, k), 0.0, "direction {k}");
        }
        // A quarter covered: 9/32 straight, (1/2 + 5/8 P2(c)) / (4 c) tilted.
        let sparse: Vec<Surfel> =
            wall(&g, 1.5, DVec3::X, 4).into_iter().map(|s| Surfel { area: 0.25 * s.area, ..s }).collect();
        let t4 = face_transmittance(&inject_geometry(&[sparse], &g, OcclusionModel::AbsCosine), g.resolution);
        let c: f64 = 2.0 / 5f64.sqrt();
        let tilted = (0.5 + 0.625 * 0.5 * (3.0 * c * c - 1.0)) / (4.0 * c);
        let got = t4.at(IVec3::new(3, 2, 2))[0];
        assert!((got[0] - (1.0 - 9.0 / 32.0)).abs() < 1e-12, "{got:?}");
        for (k, t) in got.iter().enumerate().skip(1) {
            assert!((t - (1.0 - tilted)).abs() < 1e-12, "direction {k}: {t} want {}", 1.0 - tilted);
        }
        // The y and z faces of the cells on either side touch the wall only along an edge: light
        // crossing them does not cross the wall, and they take none of its blocking
        // (axis_share; they took half its in-plane 3/16 before: the receiver's own blocking).
        for axis in [1, 2] {
            for k in 0..5 {
                assert_eq!(at(IVec3::new(3, 2, 2), axis, k), 1.0, "axis {axis} direction {k}");
            }
        }
        // Far from the wall nothing blocks.
        assert_eq!(at(IVec3::new(0, 2, 2), 0, 0), 1.0);
    }

    #[test]
    fn squared_cosine_blocks_a_wall_exactly_and_nothing_along_it() {
        let g = grid(6);
        let gv = inject_geometry(&[wall(&g, 1.5, DVec3::X, 4)], &g, OcclusionModel::SquaredCosine);
        let t = face_transmittance(&gv, g.resolution);
        // The wall fills the face: A |n.w| over |w.axis| is 1 for every direction through it.
        for k in 0..5 {
            assert!(t.at(IVec3::new(3, 2, 2))[0][k].abs() < 1e-12, "direction {k}: {:?}", t.at(IVec3::new(3, 2, 2)));
        }
        // The faces normal to y and z, which the wall touches only along their edges, take none
        // of its blocking in any direction (axis_share).
        for axis in [1, 2] {
            for k in 0..5 {
                let along = t.at(IVec3::new(3, 2, 2))[axis][k];
                assert!((along - 1.0).abs() < 1e-12, "axis {axis} direction {k}: {along}");
            }
        }
        assert!((t.at(IVec3::new(3, 2, 2))[1][0] - 1.0).abs() < 1e-12, "straight along the wall is unblocked");
        // A quarter covered: a quarter blocked in every direction, straight or tilted.
        let sparse: Vec<Surfel> =
            wall(&g, 1.5, DVec3::X, 4).into_iter().map(|s| Surfel { area: 0.25 * s.area, ..s }).collect();
        let t4 = face_transmittance(&inject_geometry(&[sparse], &g, OcclusionModel::SquaredCosine), g.resolution);
        for (k, v) in t4.at(IVec3::new(3, 2, 2))[0].iter().enumerate() {
            assert!((v - 0.75).abs() < 1e-12, "direction {k}: {v}");
        }
    }

    #[test]
    fn sources_combine_by_maximum_not_sum() {
        let g = grid(4);
        let half: Vec<Surfel> =
            wall(&g, 1.0, DVec3::X, 2).into_iter().map(|s| Surfel { area: 0.25 * s.area, ..s }).collect();
        let one = face_transmittance(&inject_geometry(std::slice::from_ref(&half), &g, OcclusionModel::AbsCosine), 4);
        let two = face_transmittance(&inject_geometry(&[half.clone(), half], &g, OcclusionModel::AbsCosine), 4);
        assert_eq!(one, two, "a surface seen by two sources blocks as much as seen by one");
    }

    #[test]
    fn slots_are_shared_by_both_directions_through_a_face() {
        for scheme in [PropagationScheme::SixDirection, PropagationScheme::FiveFace] {
            for &d in &DIRECTIONS {
                let c = IVec3::splat(3);
                for (w, _, axis) in propagation_faces(d, scheme) {
                    let (owner, a, k) = transmittance_slot(c, d, axis);
                    // The slot's direction is w or -w.
                    let dir = blocking_directions(a)[k];
                    assert!((dir.dot(w).abs() - 1.0).abs() < 1e-12, "d {d} w {w}: slot direction {dir}");
                    // The owner is the cell on the plus side of the shared face.
                    assert_eq!(owner, if d[a] > 0 { c } else { c - d });
                    // Light crossing the same face the other way uses the same slot.
                    let back = propagation_faces(-d, scheme)
                        .into_iter()
                        .find(|(w2, _, _)| (w2.dot(w) + 1.0).abs() < 1e-12)
                        .expect("every face direction has its opposite");
                    assert_eq!(transmittance_slot(c - d, -d, back.2), (owner, a, k));
                }
            }
        }
    }

    #[test]
    fn an_opaque_wall_stops_light_after_the_first_step() {
        let g = grid(12);
        let mut src = ShGrid::zeros(12);
        let i = g.cell_index(IVec3::new(2, 6, 6));
        let lobe = sh::sh_project_cosine_lobe(DVec3::X).map(|v| v / std::f64::consts::PI);
        src.cells[i] = [lobe; 3];
        // A wall at x = 3 m (face between cells 5 and 6), 4 surfels per cell edge.
        let gv = inject_geometry(&[wall(&g, 3.0, DVec3::NEG_X, 4)], &g, OcclusionModel::AbsCosine);
        let t = face_transmittance(&gv, 12);
        for scheme in [PropagationScheme::SixDirection, PropagationScheme::FiveFace] {
            let open = propagate_occluded(&src, 12, scheme, None);
            let shut = propagate_occluded(&src, 12, scheme, Some(Occlusion { transmittance: &t, albedo: None }));
            let behind = |g: &ShGrid| {
                g.cells
                    .iter()
                    .enumerate()
                    .filter(|(k, _)| k % 12 >= 6)
                    .map(|(_, c)| sh::sh_integral(&c[0]).abs())
                    .sum::<f64>()
            };
            assert!(behind(&open) > 0.1, "{scheme:?}: without occlusion light passes ({})", behind(&open));
            assert!(behind(&shut) < 1e-12, "{scheme:?}: {} W behind an opaque wall", behind(&shut));
        }
    }

    /// A box of cells `[2, 6)^3` in a 9^3 volume whose walls block everything and reflect
    /// `albedo` of it; a source inside.
    fn closed_box(albedo: f64) -> (ShGrid, FaceTransmittance, FaceAlbedo) {
        walled_box(9, 2, 6, albedo)
    }

    /// A box of cells `[lo, hi)^3` in an `n^3` volume whose walls block everything and reflect
    /// `albedo` of it; a source inside, next to the wall at `x = lo`.
    fn walled_box(n: u32, lo: i32, hi: i32, albedo: f64) -> (ShGrid, FaceTransmittance, FaceAlbedo) {
        let inside = |c: IVec3| c.cmpge(IVec3::splat(lo)).all() && c.cmplt(IVec3::splat(hi)).all();
        let m = n as i32 + 1;
        let len = (m * m * m) as usize;
        let mut t = FaceTransmittance { resolution: n, cells: vec![[[1.0; 5]; 3]; len] };
        let mut a = FaceAlbedo { resolution: n, cells: vec![[DVec3::ZERO; 3]; len] };
        for i in 0..m * m * m {
            let c = IVec3::new(i % m, (i / m) % m, i / (m * m));
            for axis in 0..3 {
                if inside(c) != inside(c - unit(axis)) {
                    t.cells[i as usize][axis] = [0.0; 5];
                    a.cells[i as usize][axis] = DVec3::splat(albedo);
                }
            }
        }
        let mut src = ShGrid::zeros(n);
        let lobe = sh::sh_project_cosine_lobe(DVec3::new(0.3, -0.5, 0.8).normalize());
        // Next to the wall at x = lo, so that the first step already meets it.
        let at = IVec3::new(lo, (lo + hi) / 2, (lo + hi - 1) / 2);
        src.cells[grid(n).cell_index(at)] = [lobe, lobe.map(|v| 0.5 * v), lobe.map(|v| 0.2 * v)];
        (src, t, a)
    }

    #[test]
    fn white_walls_on_the_volume_boundary_keep_all_the_flux() {
        // The walls are the volume's own faces (a room the volume is fitted to): light that
        // reaches them must come back, not leave the volume.
        for scheme in [PropagationScheme::SixDirection, PropagationScheme::FiveFace] {
            let (src, t, a) = walled_box(4, 0, 4, 1.0);
            let occlusion = Occlusion { transmittance: &t, albedo: Some(&a) };
            let mut cur = src.clone();
            for step in 0..6 {
                cur = propagate_step_occluded(&cur, scheme, Some(occlusion));
                let (got, want) = (cur.total_flux(), src.total_flux());
                assert!((got - want).abs().max_element() < 1e-12, "{scheme:?} step {step}: flux {got}, want {want}");
            }
        }
    }

    #[test]
    fn white_walls_keep_all_the_flux_in_a_closed_box() {
        for scheme in [PropagationScheme::SixDirection, PropagationScheme::FiveFace] {
            let (src, t, a) = closed_box(1.0);
            let occlusion = Occlusion { transmittance: &t, albedo: Some(&a) };
            let mut cur = src.clone();
            for step in 0..8 {
                cur = propagate_step_occluded(&cur, scheme, Some(occlusion));
                let (got, want) = (cur.total_flux(), src.total_flux());
                assert!((got - want).abs().max_element() < 1e-12, "{scheme:?} step {step}: flux {got}, want {want}");
            }
            // Grey walls absorb: the flux falls by at least the absorbed share of the blocked part.
            let (src, t, a) = closed_box(0.5);
            let once = propagate_step_occluded(&src, scheme, Some(Occlusion { transmittance: &t, albedo: Some(&a) }));
            let lost = propagate_step_occluded(&src, scheme, Some(Occlusion { transmittance: &t, albedo: None }));
            let (f0, f1, f2) = (src.total_flux().x, once.total_flux().x, lost.total_flux().x);
            assert!(f0 - f2 > 0.05 * f0, "{scheme:?}: the wall blocked only {} of {f0}", f0 - f2);
            assert!(
                (f1 - (f2 + 0.5 * (f0 - f2))).abs() < 1e-12,
                "{scheme:?}: {f1} is not half way between {f2} and {f0}"
            );
        }
    }

    #[test]
    fn first_step_is_never_occluded() {
        let g = grid(6);
        let mut src = ShGrid::zeros(6);
        src.cells[g.cell_index(IVec3::new(2, 3, 3))] = [sh::sh_project_cosine_lobe(DVec3::X); 3];
        let gv = inject_geometry(&[wall(&g, 1.5, DVec3::X, 4)], &g, OcclusionModel::AbsCosine);
        let t = face_transmittance(&gv, 6);
        let albedo = face_albedo(&gv, 6);
        let occlusion = Occlusion { transmittance: &t, albedo: Some(&albedo) };
        let once = propagate_occluded(&src, 1, PropagationScheme::SixDirection, Some(occlusion));
        assert_eq!(once, propagate_occluded(&src, 1, PropagationScheme::SixDirection, None));
    }
}
