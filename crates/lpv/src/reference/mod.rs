//! CPU reference of every GPU pass, in f64 and plain Rust. The GPU passes are tested against
//! these functions on random inputs; the functions themselves are tested for the physical
//! properties they must have (flux conservation, symmetry, boundedness).
//!
//! Units: VPL flux in W; the volume's cells hold SH radiant intensity over the cell's
//! cross-section, `I / h^2` (W m^-2 sr^-1, the cell's radiance), see `docs/technique.md`.

pub mod cascade;
pub mod geometry;
pub mod lights;
pub mod sweep;

use crate::grid::GridPlacement;
use crate::sh::{self, Sh4};
use glam::{DVec3, IVec3};
use std::f64::consts::PI;

/// Solid angle of one face of a cube seen from the cube's centre: the six faces split the sphere.
pub const FACE_SOLID_ANGLE: f64 = 4.0 * PI / 6.0;

/// The six axial propagation directions, in the order the GPU uses.
pub const DIRECTIONS: [IVec3; 6] = [
    IVec3::new(1, 0, 0),
    IVec3::new(-1, 0, 0),
    IVec3::new(0, 1, 0),
    IVec3::new(0, -1, 0),
    IVec3::new(0, 0, 1),
    IVec3::new(0, 0, -1),
];

/// Rec. 709 luminance weights: how the brightest texel is chosen, and how merged VPLs are weighted.
pub const LUMINANCE: DVec3 = DVec3::new(0.2126, 0.7152, 0.0722);

/// A virtual point light, as injection consumes it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Vpl {
    /// The injection point (m): the surfel position already shifted along its normal.
    pub position: DVec3,
    /// The flux-weighted mean of the merged surfels' unit normals; length <= 1.
    pub normal: DVec3,
    /// Reflected flux per colour channel (W). Zero: no VPL.
    pub flux: DVec3,
}

impl Vpl {
    pub const NONE: Vpl = Vpl { position: DVec3::ZERO, normal: DVec3::ZERO, flux: DVec3::ZERO };
}

/// The volume's content: per cell, one SH vector per colour channel.
#[derive(Clone, Debug, PartialEq)]
pub struct ShGrid {
    pub resolution: u32,
    pub cells: Vec<[Sh4; 3]>,
}

impl ShGrid {
    pub fn zeros(resolution: u32) -> Self {
        Self { resolution, cells: vec![[[0.0; 4]; 3]; (resolution as usize).pow(3)] }
    }

    fn index(&self, c: IVec3) -> Option<usize> {
        let n = self.resolution as i32;
        if c.cmpge(IVec3::ZERO).all() && c.cmplt(IVec3::splat(n)).all() {
            Some(c.x as usize + self.resolution as usize * (c.y as usize + self.resolution as usize * c.z as usize))
        } else {
            None
        }
    }

    pub fn get(&self, c: IVec3) -> Option<&[Sh4; 3]> {
        self.index(c).map(|i| &self.cells[i])
    }

    /// The sphere integral of every cell's SH, summed: for a grid of intensities the flux it
    /// emits (W per channel); for the volume's cell radiance, that flux over `h^2`.
    pub fn total_flux(&self) -> DVec3 {
        let mut f = DVec3::ZERO;
        for cell in &self.cells {
            f += DVec3::new(sh::sh_integral(&cell[0]), sh::sh_integral(&cell[1]), sh::sh_integral(&cell[2]));
        }
        f
    }
}

/// The irradiance by axis of a volume's cells (the ambient cube, [`crate::LookupBasis::Axes`]):
/// per cell, per slot `+x, -x, +y, -y, +z, -z`, the irradiance (per channel, in the volume's
/// radiance units times sr) on a surface facing that way, `int L(w) max(0, -w.m) dw` over the
/// light `L` in the cell travelling in direction `w`.
#[derive(Clone, Debug, PartialEq)]
pub struct AxisGrid {
    pub resolution: u32,
    /// `[slot][channel]` per cell, in [`ShGrid`]'s cell order.
    pub cells: Vec<[[f64; 3]; 6]>,
}

/// The slot of [`AxisGrid`] of the normal along `axis` (0, 1, 2) with sign `positive`.
pub fn axis_slot(axis: usize, positive: bool) -> usize {
    2 * axis + (!positive) as usize
}

impl AxisGrid {
    pub fn zeros(resolution: u32) -> Self {
        Self { resolution, cells: vec![[[0.0; 3]; 6]; (resolution as usize).pow(3)] }
    }

    pub fn get(&self, c: IVec3) -> Option<&[[f64; 3]; 6]> {
        cell_index(self.resolution, c).map(|i| &self.cells[i])
    }

    /// The same numbers as two [`ShGrid`]s, slots `+x, -x, +y, -y` of each channel in the
    /// first and `+z, -z, 0, 0` in the second: every linear read of a volume ([`sample_in_front`],
    /// [`sample_trilinear_clamped`], [`sweep::temporal_blend`]) then reads them alike.
    pub fn split(&self) -> (ShGrid, ShGrid) {
        let mut a = ShGrid::zeros(self.resolution);
        let mut b = ShGrid::zeros(self.resolution);
        for ((cell, ca), cb) in self.cells.iter().zip(a.cells.iter_mut()).zip(b.cells.iter_mut()) {
            for (ch, (sa, sb)) in ca.iter_mut().zip(cb.iter_mut()).enumerate() {
                *sa = [cell[0][ch], cell[1][ch], cell[2][ch], cell[3][ch]];
                *sb = [cell[4][ch], cell[5][ch], 0.0, 0.0];
            }
        }
        (a, b)
    }

    /// [`AxisGrid::split`]'s inverse.
    pub fn join(a: &ShGrid, b: &ShGrid) -> Self {
        let mut out = Self::zeros(a.resolution);
        for ((cell, ca), cb) in out.cells.iter_mut().zip(&a.cells).zip(&b.cells) {
            for ch in 0..3 {
                let (sa, sb) = (ca[ch], cb[ch]);
                for (slot, v) in cell.iter_mut().zip([sa[0], sa[1], sa[2], sa[3], sb[0], sb[1]]) {
                    slot[ch] = v;
                }
            }
        }
        out
    }
}

fn cell_index(resolution: u32, c: IVec3) -> Option<usize> {
    let n = resolution as i32;
    (c.cmpge(IVec3::ZERO).all() && c.cmplt(IVec3::splat(n)).all())
        .then(|| c.x as usize + resolution as usize * (c.y as usize + resolution as usize * c.z as usize))
}

/// The irradiance on a surface with unit normal `n` from a cell's (or a read's) irradiance by
/// axis (docs/technique.md, "The irradiance by axis"): the blend of the slots on `n`'s side,
/// `sum_i n_i^2 E(s_i e_i)` (`s_i` the sign of `n_i`), plus what the blend misses of the
/// slots' first moment, `1/2 sum_i D_i n_i (1 - |n_i|)` with `D_i = E(+e_i) - E(-e_i)`. Exact on
/// the axis normals (the term vanishes there) for any light, and on every normal for radiance
/// linear in direction, `L(w) = a + b . w` (uniform light and any first moment: what two SH
/// bands hold), whose slots the blend alone reads `(2 pi / 3) sum_i b_i n_i (1 - |n_i|)` wrong.
/// Clamped at zero (light from behind a normal off the axes can read slightly negative).
pub fn axis_irradiance(cube: &[[f64; 3]; 6], n: DVec3) -> DVec3 {
    let slot = |axis: usize, positive: bool| DVec3::from_array(cube[axis_slot(axis, positive)]);
    let mut e = DVec3::ZERO;
    for axis in 0..3 {
        let d = slot(axis, true) - slot(axis, false);
        e += n[axis] * n[axis] * slot(axis, n[axis] >= 0.0) + 0.5 * n[axis] * (1.0 - n[axis].abs()) * d;
    }
    e.max(DVec3::ZERO)
}

/// Where a surfel's VPL is injected: moved off its surface so that it lands in a cell in front
/// of the surface rather than in the cell the surface cuts (N.5.3, N.6.2).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InjectionShift {
    /// Cells along the surfel's normal.
    pub normal_cells: f64,
    /// Cells towards the light that lit the surfel.
    pub light_cells: f64,
    /// The light, homogeneous: `(d, 0)` for a directional light with unit direction `d` towards
    /// it, `(p, 1)` for a light at `p`.
    pub light: glam::DVec4,
}

impl InjectionShift {
    /// The injection point of a surfel at `p` with unit normal `n`.
    pub fn apply(&self, p: DVec3, n: DVec3, cell_size: f64) -> DVec3 {
        let to_light = (self.light.truncate() - p * self.light.w).normalize_or_zero();
        p + (n * self.normal_cells + to_light * self.light_cells) * cell_size
    }
}

/// A VPL from one full-resolution RSM texel: surfel `position` (m), unit `normal`, `flux` (W),
/// injected at `shift` from the surfel.
pub fn vpl_from_surfel(
    position: DVec3,
    normal: DVec3,
    flux: DVec3,
    grid: &GridPlacement,
    shift: &InjectionShift,
) -> Vpl {
    if flux.max_element() <= 0.0 {
        return Vpl::NONE;
    }
    Vpl { position: shift.apply(position, normal, grid.cell_size as f64), normal, flux }
}

/// One step of smart downsampling: merge up to four VPLs (one 2x2 block, row-major) into one.
///
/// Candidates whose cell lies outside the volume are dropped: their flux would not reach the
/// volume either way. Among the others, the brightest (first on ties) picks the cell; the output
/// flux is the sum over all kept candidates, so the flux that reaches the volume is unchanged;
/// the position is the luminance-weighted mean of the candidates in the picked cell (it stays in
/// that cell because a cell is convex); the normal is the luminance-weighted mean of all kept
/// candidates, which is exactly the axis of the sum of their SH lobes.
pub fn merge_vpls(candidates: &[Vpl], grid: &GridPlacement) -> Vpl {
    let inside = |v: &Vpl| v.flux.max_element() > 0.0 && grid.contains_cell(grid.cell_of(v.position));
    let mut brightest: Option<&Vpl> = None;
    for v in candidates.iter().filter(|v| inside(v)) {
        if brightest.is_none_or(|b| v.flux.dot(LUMINANCE) > b.flux.dot(LUMINANCE)) {
            brightest = Some(v);
        }
    }
    let Some(b) = brightest else { return Vpl::NONE };
    let cell = grid.cell_of(b.position);
    let (mut flux, mut normal, mut pos, mut w_all, mut w_cell) = (DVec3::ZERO, DVec3::ZERO, DVec3::ZERO, 0.0, 0.0);
    for v in candidates.iter().filter(|v| inside(v)) {
        let w = v.flux.dot(LUMINANCE);
        flux += v.flux;
        normal += v.normal * w;
        w_all += w;
        if grid.cell_of(v.position) == cell {
            pos += v.position * w;
            w_cell += w;
        }
    }
    Vpl { position: pos / w_cell, normal: normal / w_all, flux }
}

/// Downsample a `width x height` VPL image (row-major) by 2 in each direction.
pub fn downsample(vpls: &[Vpl], width: u32, height: u32, grid: &GridPlacement) -> Vec<Vpl> {
    let (w2, h2) = (width / 2, height / 2);
    let mut out = Vec::with_capacity((w2 * h2) as usize);
    for y in 0..h2 {
        for x in 0..w2 {
            let at = |dx: u32, dy: u32| vpls[((2 * y + dy) * width + 2 * x + dx) as usize];
            out.push(merge_vpls(&[at(0, 0), at(1, 0), at(0, 1), at(1, 1)], grid));
        }
    }
    out
}

/// The SH intensity vectors (per channel) of a VPL: a Lambertian emitter of flux `Phi` has
/// intensity `Phi / pi * max(0, n.w)`.
pub fn vpl_intensity(v: &Vpl) -> [Sh4; 3] {
    let lobe = sh::sh_project_cosine_lobe(v.normal);
    let f = v.flux / PI;
    [lobe.map(|c| c * f.x), lobe.map(|c| c * f.y), lobe.map(|c| c * f.z)]
}

/// Injection: every VPL adds its intensity over the cell's cross-section, `I / h^2`, to the
/// cell that contains its injection point.
pub fn inject(vpls: &[Vpl], grid: &GridPlacement) -> ShGrid {
    let mut out = ShGrid::zeros(grid.resolution);
    let inv_area = 1.0 / (grid.cell_size as f64).powi(2);
    for v in vpls.iter().filter(|v| v.flux.max_element() > 0.0) {
        let c = grid.cell_of(v.position);
        if let Some(i) = out.index(c) {
            for (acc, add) in out.cells[i].iter_mut().zip(vpl_intensity(v)) {
                sh::sh_add_scaled(acc, &add, inv_area);
            }
        }
    }
    out
}

/// Solid angle of the destination cell's far face seen from the source cell's centre: a unit
/// square at distance 1.5, `4 asin(1 / 10)` (Kaplanyan and Dachsbacher 2010).
pub const FAR_FACE_SOLID_ANGLE: f64 = 0.400_669_684_646_239_2;
/// Solid angle of one of the destination cell's four side faces seen from the source centre
/// (Van Oosterom-Strackee on its two triangles). Every ray through the shared face leaves
/// through the far face or a side face, so `far + 4 side = 4 pi / 6`. (The often copied
/// 0.4234413544 is a typo.)
pub const SIDE_FACE_SOLID_ANGLE: f64 = 0.423_431_354_436_739_07;

/// How flux moves from a cell to its neighbours in one propagation step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum PropagationScheme {
    /// The 2009 paper: the flux through the face two cells share, `Omega_face I(d)` with
    /// `Omega_face = 4 pi / 6`, re-emitted as a cosine lobe along `d`.
    #[default]
    SixDirection,
    /// Kaplanyan and Dachsbacher 2010: each neighbour sends, through the five faces of the
    /// destination cell it sees (far face and four side faces), `Omega_f I(w_f)` towards each
    /// face's centre, re-emitted as a cosine lobe along that face's outward normal.
    FiveFace,
}

/// One face of a propagation step: direction from the source centre to the face centre, its
/// solid angle, and the axis of the re-emitted lobe.
pub type PropagationFace = (DVec3, f64, DVec3);

/// The faces through which the neighbour at `c - d` sends flux into `c`.
pub fn propagation_faces(d: IVec3, scheme: PropagationScheme) -> Vec<PropagationFace> {
    let dir = d.as_dvec3();
    match scheme {
        PropagationScheme::SixDirection => vec![(dir, FACE_SOLID_ANGLE, dir)],
        PropagationScheme::FiveFace => {
            let mut faces = vec![(dir, FAR_FACE_SOLID_ANGLE, dir)];
            for e in DIRECTIONS.iter().map(|e| e.as_dvec3()).filter(|e| e.dot(dir) == 0.0) {
                faces.push(((dir + 0.5 * e).normalize(), SIDE_FACE_SOLID_ANGLE, e));
            }
            faces
        }
    }
}

/// One propagation step of the six-direction scheme (see [`propagate_step_with`]).
pub fn propagate_step(src: &ShGrid) -> ShGrid {
    propagate_step_with(src, PropagationScheme::SixDirection)
}

/// One propagation step: every cell gathers from its six neighbours the flux `Omega I(w)` that
/// each sends through the faces of `scheme` and re-emits it as cosine lobes
/// (`Phi / pi * max(0, axis.w)`).
pub fn propagate_step_with(src: &ShGrid, scheme: PropagationScheme) -> ShGrid {
    geometry::propagate_step_occluded(src, scheme, None)
}

/// `iterations` six-direction steps; returns the sum of the injected grid and every step's result.
pub fn propagate(injected: &ShGrid, iterations: u32) -> ShGrid {
    propagate_with(injected, iterations, PropagationScheme::SixDirection)
}

/// [`propagate`] with either scheme.
pub fn propagate_with(injected: &ShGrid, iterations: u32, scheme: PropagationScheme) -> ShGrid {
    geometry::propagate_occluded(injected, iterations, scheme, None)
}

/// Trilinear lookup as the hardware does it (texel centres at cell centres, clamp to edge);
/// zero outside the volume.
pub fn sample_trilinear(g: &ShGrid, grid: &GridPlacement, p: DVec3) -> [Sh4; 3] {
    let gc = grid.grid_from_world(p);
    let n = g.resolution as f64;
    if gc.min_element() < 0.0 || gc.max_element() > n {
        return [[0.0; 4]; 3];
    }
    sample_trilinear_clamped(g, grid, p)
}

/// The eight cells of the trilinear read at `q` (texel centres at cell centres, clamped to the
/// volume's edge) and their weights; with `front = Some((p, n))` only the cells whose centres lie
/// in front of the plane through `p` of normal `n`, `(c - p).n > 0`, their weights renormalised.
/// The test is of the cells read, after the clamp to the edge: a surface on the volume's face
/// that faces out of it has no cell in front and gets nothing (all weights zero), not the edge
/// cells' light, which lies behind it. Where cells lie in front but none of them has a weight (a
/// lookup at the surface itself through a plane of cell centres), all eight, as without. What
/// [`sample_trilinear_clamped`] and [`sample_in_front`] read, of SH or of irradiance by axis
/// alike.
fn read_taps(resolution: u32, grid: &GridPlacement, q: DVec3, front: Option<(DVec3, DVec3)>) -> [(usize, f64); 8] {
    read_taps_seen(resolution, grid, q, front, None)
}

/// [`read_taps`] with, in front of the surface, each cell's weight times the transmittance of
/// the `surfaces` between `q` and the cell's centre ([`geometry::CellSurfaces::between`]), then
/// renormalised; where every cell in front is hidden so, the weights without it.
fn read_taps_seen(
    resolution: u32,
    grid: &GridPlacement,
    q: DVec3,
    front: Option<(DVec3, DVec3)>,
    surfaces: Option<&geometry::CellSurfaces>,
) -> [(usize, f64); 8] {
    let gc = grid.grid_from_world(q).clamp(DVec3::ZERO, DVec3::splat(resolution as f64));
    let t = gc - DVec3::splat(0.5);
    let i0 = t.floor();
    let f = t - i0;
    let top = IVec3::splat(resolution as i32 - 1);
    let home = IVec3::new(gc.x.floor() as i32, gc.y.floor() as i32, gc.z.floor() as i32).clamp(IVec3::ZERO, top);
    let mut taps = [(0, 0.0); 8];
    let mut unseen = [0.0; 8];
    let (mut total, mut total_unseen, mut any_in_front) = (0.0, 0.0, false);
    for (corner, tap) in taps.iter_mut().enumerate() {
        let o = IVec3::new(corner as i32 & 1, (corner as i32 >> 1) & 1, (corner as i32 >> 2) & 1);
        let w = (if o.x == 1 { f.x } else { 1.0 - f.x })
            * (if o.y == 1 { f.y } else { 1.0 - f.y })
            * (if o.z == 1 { f.z } else { 1.0 - f.z });
        let c = (IVec3::new(i0.x as i32, i0.y as i32, i0.z as i32) + o).clamp(IVec3::ZERO, top);
        let kept = front.is_none_or(|(p, n)| (c.as_dvec3() + DVec3::splat(0.5) - grid.grid_from_world(p)).dot(n) > 0.0);
        any_in_front |= kept;
        let w = match front {
            _ if !kept => 0.0,
            Some((p, n)) => w * clear_of_plane((c.as_dvec3() + DVec3::splat(0.5) - grid.grid_from_world(p)).dot(n), n),
            None => w,
        };
        unseen[corner] = w;
        total_unseen += w;
        let w = match (front, surfaces) {
            (Some(_), Some(s)) if w > 0.0 => w * s.between(home, c, gc),
            _ => w,
        };
        *tap = (cell_index(resolution, c).expect("clamped into the volume"), w);
        total += w;
    }
    if front.is_some() {
        if !any_in_front {
            return taps;
        }
        if total <= 0.0 && total_unseen > 0.0 {
            taps.iter_mut().zip(unseen).for_each(|(t, w)| t.1 = w);
            total = total_unseen;
        }
        if total <= 0.0 {
            return read_taps(resolution, grid, q, None);
        }
        taps.iter_mut().for_each(|t| t.1 /= total);
    }
    taps
}

/// The weight (0 to 1) the in-front read gives a cell whose centre lies `d` cells in front of a
/// surface with unit normal `n`, on top of its trilinear one (docs/technique.md 5, "The cells a
/// turned surface cuts"): `min(1, d / r)` with `r = |n_x| + |n_y| + |n_z| - max_i |n_i|`, the
/// rise along `n`, over the one cell by which the geometry volume's faces reach across (the
/// four geometry cells around a face), of a surface turned from its main axis. A cell nearer
/// than that has faces its own surface blocks though its centre is in front, so its light
/// depends on where the surface cuts it; the weight falls to 0 as its centre nears the plane,
/// where the rule drops it, so the read no longer jumps as a centre crosses the plane. 1 on
/// axis normals (`r = 0`), whose faces the rule already keeps clear.
pub fn clear_of_plane(d: f64, n: DVec3) -> f64 {
    let a = n.abs();
    let r = a.x + a.y + a.z - a.max_element();
    if r > CLEAR_OF_PLANE_MIN_RISE {
        (d / r).clamp(0.0, 1.0)
    } else {
        1.0
    }
}

/// Below this rise (cells) a normal counts as an axis in [`clear_of_plane`] (the GPU's f32
/// normals of axis-aligned surfaces are off by about 1e-7).
pub const CLEAR_OF_PLANE_MIN_RISE: f64 = 1e-4;

/// An SH volume read with `taps`.
fn read_sh(g: &ShGrid, taps: &[(usize, f64); 8]) -> [Sh4; 3] {
    let mut out = [[0.0; 4]; 3];
    for &(i, w) in taps {
        for (acc, cell) in out.iter_mut().zip(&g.cells[i]) {
            sh::sh_add_scaled(acc, cell, w);
        }
    }
    out
}

/// Trilinear lookup with the sampler's clamp to edge everywhere, also outside the volume.
pub fn sample_trilinear_clamped(g: &ShGrid, grid: &GridPlacement, p: DVec3) -> [Sh4; 3] {
    read_sh(g, &read_taps(g.resolution, grid, p, None))
}

/// The lookup of a surface at `p` with unit normal `n` at the point `q` in front of it: the
/// trilinear read of [`sample_trilinear_clamped`] over only the cells whose centres lie in front
/// of the surface's plane, `(c - p).n > 0`, their weights renormalised ([`read_taps`]: nothing
/// for a surface facing out of the volume on its face; all eight where the cells in front have
/// no weight, a lookup at the surface itself through a cell centre). The cells behind a surface hold what
/// its blocking stopped and what came from behind it: a surface through the middle of a cell is
/// blocked by that cell's far face (the geometry volume rounds a surface to the nearest face),
/// so a plain trilinear read half a cell in front blends the dark cell behind it half in. An
/// axis-aligned surface lies in front of exactly the cells on its open side, so the test agrees
/// with the geometry volume's rounding.
pub fn sample_in_front(g: &ShGrid, grid: &GridPlacement, q: DVec3, p: DVec3, n: DVec3) -> [Sh4; 3] {
    read_sh(g, &read_taps(g.resolution, grid, q, Some((p, n))))
}

/// How a surface reads the volume ([`crate::Settings::lookup_offset_cells`],
/// [`crate::Settings::lookup_in_front`], [`crate::Settings::dampening`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LookupRule {
    /// Cells in front of the surface, along its normal.
    pub offset_cells: f64,
    /// [`sample_in_front`] instead of the plain trilinear read.
    pub in_front: bool,
    /// [`dampening_factor`].
    pub dampening: bool,
}

impl LookupRule {
    /// The 2009 paper's: at the surface, plain trilinear, no dampening.
    pub const PAPER: LookupRule = LookupRule { offset_cells: 0.0, in_front: false, dampening: false };
}

/// Irradiance (W/m^2 per channel) on a surface with unit normal `n` from a cell's radiance
/// (its intensity over its cross-section, what the volume stores); light that reaches the
/// surface travels against `n`. Clamped at zero (two-band SH rings negative) by
/// [`clamp_keeping_hue`].
pub fn irradiance(radiance: &[Sh4; 3], n: DVec3) -> DVec3 {
    let e = |ch: usize| sh::sh_irradiance(&radiance[ch], -n);
    clamp_keeping_hue(DVec3::new(e(0), e(1), e(2)))
}

/// An irradiance some of whose channels two-band ringing made negative, clamped at zero
/// without tinting: its luminance `Y` is kept (zero where it is negative itself) and the colour
/// is moved towards the grey of that luminance, `Y + s (e - Y)`, with the largest `s` that
/// leaves no channel negative, `Y / (Y - min e)`. Clamping each channel at zero instead adds
/// light to the negative channel alone: cyan or yellow fringes beside strongly coloured light.
pub fn clamp_keeping_hue(e: DVec3) -> DVec3 {
    let y = e.dot(LUMINANCE);
    if y <= 0.0 {
        return DVec3::ZERO;
    }
    let lowest = e.min_element();
    if lowest >= 0.0 {
        return e;
    }
    // max: the lowest channel lands on zero up to rounding.
    (DVec3::splat(y) + (y / (y - lowest)) * (e - DVec3::splat(y))).max(DVec3::ZERO)
}

/// Where the volume is read for a surface at `p` with unit normal `n`: `offset_cells` cells in
/// front of it (`Settings::lookup_offset_cells`). The lookups below take this point.
pub fn lookup_point(p: DVec3, n: DVec3, cell_size: f64, offset_cells: f64) -> DVec3 {
    p + n * (offset_cells * cell_size)
}

/// How far (cells) a surface may lie outside the volume and still be lit by it, as if on its
/// bounds. The volume is fitted to the scene's bounds, so a scene's outer walls lie on its
/// faces; their positions, reconstructed from the depth buffer in f32, stray across the face by
/// rounding (about 1e-6 of the view distance), and without it one pixel in a few hundred of such
/// a wall got no light (the held-out roof room's back wall: 42 black dots at 320x180, 3 with
/// it). A hundredth of a cell is far above that rounding and far below any distance over which
/// the volume's light changes; the read clamps to the edge cells there as it does inside.
pub const EDGE_TOLERANCE_CELLS: f64 = 0.01;

/// Where `rule` reads the volume of `resolution` cells for a surface at `p` with normal `n`
/// ([`lookup_point`]); `None` for a surface outside the volume (by more than
/// [`EDGE_TOLERANCE_CELLS`]), which gets no light.
fn rule_lookup_point(grid: &GridPlacement, resolution: u32, p: DVec3, n: DVec3, rule: LookupRule) -> Option<DVec3> {
    let gc = grid.grid_from_world(p);
    let tol = EDGE_TOLERANCE_CELLS;
    if gc.min_element() < -tol || gc.max_element() > resolution as f64 + tol {
        return None;
    }
    Some(lookup_point(p, n, grid.cell_size as f64, rule.offset_cells))
}

/// [`rule_lookup_point`] and the cells `rule` reads there ([`read_taps`]).
fn rule_taps(
    grid: &GridPlacement,
    resolution: u32,
    p: DVec3,
    n: DVec3,
    rule: LookupRule,
    surfaces: Option<&geometry::CellSurfaces>,
) -> Option<(DVec3, [(usize, f64); 8])> {
    let q = rule_lookup_point(grid, resolution, p, n, rule)?;
    Some((q, read_taps_seen(resolution, grid, q, rule.in_front.then_some((p, n)), surfaces)))
}

/// Indirect radiance (W m^-2 sr^-1) leaving a Lambertian surface at `p` with normal `n`.
pub fn indirect_radiance(g: &ShGrid, grid: &GridPlacement, p: DVec3, n: DVec3, albedo: DVec3) -> DVec3 {
    indirect_radiance_with(g, grid, p, n, albedo, LookupRule::PAPER)
}

/// The directional-derivative dampening of the lookup (N.6.3): light that reaches a surface
/// from the volume arrives from in front of it, so the irradiance the volume gives the surface
/// should not grow behind it. With `E_f` and `E_b` the irradiance (luminance, same normal)
/// half a cell in front of and behind `p`, the central difference `dE/dn = (E_f - E_b) / s`;
/// where it is negative the part of `E(p)` that its first-order extrapolation from in front
/// does not explain, `(E_b - E_f) / 2`, came through the surface and is removed:
/// `factor = clamp(1 - (E_b - E_f) / (2 E(p)), 0, 1)`, 1 where `dE/dn >= 0`.
pub fn dampening_factor(g: &ShGrid, grid: &GridPlacement, p: DVec3, n: DVec3) -> f64 {
    let s = grid.cell_size as f64;
    // The luminance of the volume's SH (what the GPU keeps in its luminance volume), then the
    // irradiance, clamped at zero.
    let lum = |x: DVec3| {
        let c = sample_trilinear_clamped(g, grid, x);
        let l: Sh4 = std::array::from_fn(|k| LUMINANCE.x * c[0][k] + LUMINANCE.y * c[1][k] + LUMINANCE.z * c[2][k]);
        sh::sh_irradiance(&l, -n).max(0.0)
    };
    let (e0, ef, eb) = (lum(p), lum(p + 0.5 * s * n), lum(p - 0.5 * s * n));
    if eb > ef && e0 > 0.0 {
        (1.0 - (eb - ef) / (2.0 * e0)).clamp(0.0, 1.0)
    } else {
        1.0
    }
}

/// [`indirect_radiance`] read by `rule`: at the [`lookup_point`] `rule.offset_cells` in front of
/// `p` (clamped to the volume's edge; a surface outside the volume gets nothing), over the cells
/// in front of the surface ([`sample_in_front`]) or all eight, with or without
/// [`dampening_factor`] (whose two reads stay plain trilinear).
pub fn indirect_radiance_with(
    g: &ShGrid,
    grid: &GridPlacement,
    p: DVec3,
    n: DVec3,
    albedo: DVec3,
    rule: LookupRule,
) -> DVec3 {
    indirect_radiance_seen(g, grid, p, n, albedo, rule, None)
}

/// [`indirect_radiance_with`] with the cells in front weighed by the `surfaces` between the
/// lookup point and them ([`crate::Settings::lookup_surfaces`]; only where `rule.in_front`).
pub fn indirect_radiance_seen(
    g: &ShGrid,
    grid: &GridPlacement,
    p: DVec3,
    n: DVec3,
    albedo: DVec3,
    rule: LookupRule,
    surfaces: Option<&geometry::CellSurfaces>,
) -> DVec3 {
    let Some((q, taps)) = rule_taps(grid, g.resolution, p, n, rule, surfaces) else {
        return DVec3::ZERO;
    };
    let e = irradiance(&read_sh(g, &taps), n);
    let factor = if rule.dampening && e.max_element() > 0.0 { dampening_factor(g, grid, q, n) } else { 1.0 };
    albedo * e * factor / PI
}

/// [`indirect_radiance_with`] from the irradiance by axis ([`crate::LookupBasis::Axes`]): the
/// same point and cells of `rule`, the read's [`axis_irradiance`] (clamped at zero against
/// rounding: a sum of non-negative slots is not negative); the dampening, where `rule` has it,
/// from the SH volume `g` as before.
pub fn indirect_radiance_by_axis(
    g: &ShGrid,
    axes: &AxisGrid,
    grid: &GridPlacement,
    p: DVec3,
    n: DVec3,
    albedo: DVec3,
    rule: LookupRule,
) -> DVec3 {
    indirect_radiance_by_axis_seen(g, axes, grid, p, n, albedo, rule, None)
}

/// [`indirect_radiance_by_axis`] with the cells in front weighed by the `surfaces` between the
/// lookup point and them, as [`indirect_radiance_seen`].
#[allow(clippy::too_many_arguments)]
pub fn indirect_radiance_by_axis_seen(
    g: &ShGrid,
    axes: &AxisGrid,
    grid: &GridPlacement,
    p: DVec3,
    n: DVec3,
    albedo: DVec3,
    rule: LookupRule,
    surfaces: Option<&geometry::CellSurfaces>,
) -> DVec3 {
    let Some((q, taps)) = rule_taps(grid, axes.resolution, p, n, rule, surfaces) else {
        return DVec3::ZERO;
    };
    let mut cube = [[0.0; 3]; 6];
    for &(i, w) in &taps {
        for (slot, v) in cube.iter_mut().zip(&axes.cells[i]) {
            for ch in 0..3 {
                slot[ch] += w * v[ch];
            }
        }
    }
    let e = axis_irradiance(&cube, n).max(DVec3::ZERO);
    let factor = if rule.dampening && e.max_element() > 0.0 { dampening_factor(g, grid, q, n) } else { 1.0 };
    albedo * e * factor / PI
}

#[cfg(test)]
mod axis_tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// The irradiance by axis of light from one direction `w` (radiance times solid angle `c`):
    /// `c max(0, -w.m)` in each slot.
    fn beam(w: DVec3, c: f64) -> [[f64; 3]; 6] {
        std::array::from_fn(|s| {
            let m = DVec3::AXES[s / 2] * if s % 2 == 0 { 1.0 } else { -1.0 };
            [c * (-w.dot(m)).max(0.0); 3]
        })
    }

    /// A direction uniform on the sphere (rejection from the cube).
    fn random_unit(rng: &mut impl Rng) -> DVec3 {
        loop {
            let v = DVec3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
            if v.length_squared() > 1e-6 && v.length_squared() <= 1.0 {
                return v.normalize();
            }
        }
    }

    #[test]
    fn the_axis_lookup_is_exact_on_the_axes_and_for_uniform_light() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(3);
        for _ in 0..200 {
            let w = DVec3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0))
                .normalize();
            let cube = beam(w, 2.0);
            for m in [DVec3::X, DVec3::Y, DVec3::Z, DVec3::NEG_X, DVec3::NEG_Y, DVec3::NEG_Z] {
                let e = axis_irradiance(&cube, m);
                assert!((e.x - 2.0 * (-w.dot(m)).max(0.0)).abs() < 1e-12, "{w} on {m}: {e}");
            }
            // Uniform radiance L: pi L on every slot, and on every normal.
            let n = DVec3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0))
                .normalize();
            let uniform = [[PI * 0.7; 3]; 6];
            assert!((axis_irradiance(&uniform, n).y - PI * 0.7).abs() < 1e-12);
            // Light leaving a surface (travelling along its normal) adds nothing to it.
            assert_eq!(axis_irradiance(&beam(n, 1.0), n), DVec3::ZERO);
        }
    }

    /// Radiance linear in direction, `L(w) = a + b . w` (`|b| <= a`): a surface facing `m`
    /// receives `pi a - (2 pi / 3) b . m` (`int w max(0, -w . m) dw = -(2 pi / 3) m`), so its
    /// slots are that on the axes, and the lookup gives it on every normal. The blend alone
    /// (without the first moment's term) misses it off the axes.
    #[test]
    fn the_axis_lookup_is_exact_for_radiance_linear_in_direction() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(5);
        let mut unit = || random_unit(&mut rng);
        let mut worst_blend: f64 = 0.0;
        for i in 0..500 {
            let a = 1.0 + (i % 7) as f64 * 0.3;
            let b = unit() * a * ((i % 5) as f64 / 4.0);
            let n = unit();
            let e = |m: DVec3| PI * a - 2.0 * PI / 3.0 * b.dot(m);
            let cube: [[f64; 3]; 6] = std::array::from_fn(|s| {
                let m = DVec3::AXES[s / 2] * if s % 2 == 0 { 1.0 } else { -1.0 };
                [e(m), 0.5 * e(m), 0.0]
            });
            let got = axis_irradiance(&cube, n);
            assert!(
                (got.x - e(n)).abs() < 1e-9 * e(n) && (got.y - 0.5 * e(n)).abs() < 1e-9 * e(n),
                "{n}: {got} against {}",
                e(n)
            );
            assert_eq!(got.z, 0.0);
            let blend: f64 = (0..3).map(|k| n[k] * n[k] * e(DVec3::AXES[k] * n[k].signum())).sum();
            worst_blend = worst_blend.max((blend - e(n)).abs() / e(n));
        }
        assert!(worst_blend > 0.05, "the blend alone is off by {worst_blend}");
    }

    /// A wall on the volume's face is lit whichever side of it rounding puts a pixel, within
    /// EDGE_TOLERANCE_CELLS; farther out, nothing.
    #[test]
    fn a_surface_on_the_volume_s_bounds_is_inside_it() {
        let grid = GridPlacement { origin: glam::Vec3::ZERO, cell_size: 0.5, resolution: 4 };
        let mut g = ShGrid::zeros(4);
        for c in &mut g.cells {
            *c = [[1.0, 0.0, 0.0, 0.0]; 3];
        }
        let rule = LookupRule { offset_cells: 0.5, in_front: true, dampening: false };
        let at = |x: f64| indirect_radiance_with(&g, &grid, DVec3::new(x, 1.0, 1.0), DVec3::X, DVec3::ONE, rule);
        let lit = at(0.25).x;
        assert!(lit > 0.0);
        for x in [0.0, -0.004, -0.5 * 0.0099] {
            assert!((at(x).x - lit).abs() < 1e-12, "{x}: {} against {lit}", at(x).x);
        }
        assert_eq!(at(-0.5 * 0.011), DVec3::ZERO);
        assert_eq!(at(2.0 + 0.5 * 0.011), DVec3::ZERO);
    }

    /// A surface on the volume's face that faces out of it (the front edge of a slab whose room
    /// the volume is fitted to) has no cell in front of it and gets nothing, not the edge cells'
    /// light; facing in, on the same face, and beside the face, along it, it is lit. The
    /// plain read, without the rule, reads the edge cells.
    #[test]
    fn a_surface_facing_out_of_the_volume_on_its_face_gets_nothing() {
        let grid = GridPlacement { origin: glam::Vec3::ZERO, cell_size: 0.5, resolution: 4 };
        let mut g = ShGrid::zeros(4);
        for c in &mut g.cells {
            *c = [[1.0, 0.3, -0.2, 0.4]; 3];
        }
        let rule = LookupRule { offset_cells: 0.5, in_front: true, dampening: false };
        let at = |p: DVec3, n: DVec3| indirect_radiance_with(&g, &grid, p, n, DVec3::ONE, rule).x;
        for (p, out) in [
            (DVec3::new(2.0, 1.1, 0.7), DVec3::X),
            (DVec3::new(0.0, 1.1, 0.7), DVec3::NEG_X),
            (DVec3::new(0.3, 2.0, 1.9), DVec3::Y),
            (DVec3::new(1.3, 0.6, 0.0), DVec3::NEG_Z),
        ] {
            assert_eq!(at(p, out), 0.0, "{p} facing {out}");
            assert!(at(p, -out) > 0.0, "{p} facing {}", -out);
            let plain = LookupRule { in_front: false, ..rule };
            assert!(indirect_radiance_with(&g, &grid, p, out, DVec3::ONE, plain).x > 0.0);
        }
        // On the bottom face, facing up, beside the side face: the read clamps along x and is lit.
        assert!(at(DVec3::new(1.99, 0.0, 1.0), DVec3::Y) > 0.0);
        // Tilted out of the face by a little: still no cell in front.
        assert_eq!(at(DVec3::new(2.0, 1.0, 1.0), DVec3::new(1.0, 0.1, 0.0).normalize()), 0.0);
    }

    /// The figures docs/technique.md 5 gives for normals off the axes, over 200 000 random
    /// (normal, beam) pairs: the mean absolute error over the mean exact irradiance by axis
    /// (0.295; 0.436 from the blend alone, without the first moment's term), for the clamped and
    /// unclamped two-band read (0.38, 0.50), and the mean a beam from behind gives (0.049 by
    /// axis, 0.062 from the blend alone, 0.0007 from two bands); a beam along a normal 45 degrees
    /// from two axes reads `(2 + sqrt 2) / 4 = 0.854` of itself (the blend alone 0.707).
    #[test]
    fn the_axis_lookup_off_the_axes_against_two_bands() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(1);
        let mut unit = || random_unit(&mut rng);
        let (mut exact, mut axes, mut blend, mut sh, mut clamped) = (0.0, 0.0, 0.0, 0.0, 0.0);
        let (mut behind, mut behind_axes, mut behind_blend, mut behind_sh) = (0usize, 0.0, 0.0, 0.0);
        let count = 200_000;
        for _ in 0..count {
            let (n, w) = (unit(), unit());
            let e = (-w.dot(n)).max(0.0);
            let cube = std::array::from_fn(|s| {
                let m = DVec3::AXES[s / 2] * if s % 2 == 0 { 1.0 } else { -1.0 };
                [(-w.dot(m)).max(0.0); 3]
            });
            let a = axis_irradiance(&cube, n).x;
            let b: f64 = (0..3).map(|k| n[k] * n[k] * cube[axis_slot(k, n[k] >= 0.0)][0]).sum();
            let two = 0.25 - 0.5 * w.dot(n);
            exact += e;
            axes += (a - e).abs();
            blend += (b - e).abs();
            sh += (two - e).abs();
            clamped += (two.max(0.0) - e).abs();
            if e == 0.0 {
                behind += 1;
                behind_axes += a;
                behind_blend += b;
                behind_sh += two;
            }
        }
        let (axes, blend, sh, clamped) = (axes / exact, blend / exact, sh / exact, clamped / exact);
        let behind = behind as f64;
        let (behind_axes, behind_blend, behind_sh) = (behind_axes / behind, behind_blend / behind, behind_sh / behind);
        println!(
            "error by axis {axes:.3} (blend alone {blend:.3}), two bands {sh:.3} ({clamped:.3} clamped); \
             from behind {behind_axes:.4} ({behind_blend:.4}) and {behind_sh:.4}"
        );
        assert!((axes - 0.295).abs() < 0.01 && (blend - 0.436).abs() < 0.01);
        assert!((clamped - 0.377).abs() < 0.01 && (sh - 0.502).abs() < 0.01);
        assert!(
            (behind_axes - 0.049).abs() < 0.003 && (behind_blend - 0.0624).abs() < 0.003 && behind_sh.abs() < 0.003
        );
        let n = DVec3::new(1.0, 1.0, 0.0).normalize();
        let along = std::array::from_fn(|s| {
            let m = DVec3::AXES[s / 2] * if s % 2 == 0 { 1.0 } else { -1.0 };
            [(n.dot(m)).max(0.0); 3]
        });
        assert!((axis_irradiance(&along, n).x - (2.0 + 2f64.sqrt()) / 4.0).abs() < 1e-12);
    }

    /// The in-front read is continuous in where a turned surface lies: moving the surface across
    /// the plane through a cell's centre changes the read by as little as moving it elsewhere
    /// (the weight falls to 0 there, `clear_of_plane`); on axis normals the weight is 1.
    #[test]
    fn the_read_in_front_of_a_turned_surface_does_not_jump() {
        let grid = GridPlacement { origin: glam::Vec3::ZERO, cell_size: 1.0, resolution: 6 };
        let mut rng = rand::rngs::StdRng::seed_from_u64(9);
        let mut g = ShGrid::zeros(6);
        for c in &mut g.cells {
            c[0][0] = rng.random_range(0.0..1.0);
        }
        assert_eq!(clear_of_plane(0.01, DVec3::X), 1.0);
        assert!((clear_of_plane(0.01, DVec3::new(0.0, -0.6, 0.8)) - 0.01 / 0.6).abs() < 1e-12);
        let n = DVec3::new(0.3, 0.9, 0.2).normalize();
        let read = |p: DVec3| sample_in_front(&g, &grid, lookup_point(p, n, 1.0, 0.5), p, n)[0][0];
        // A surface point whose plane passes through the centre of cell (3, 3, 3), then moved by
        // +-1e-6 cells along the normal: the cell goes from in front to behind.
        let p = DVec3::splat(3.5) + DVec3::new(0.1, 0.0, -0.4).cross(n).normalize() * 0.2;
        assert!((p - DVec3::splat(3.5)).dot(n).abs() < 1e-12);
        let (a, b) = (read(p - n * 1e-6), read(p + n * 1e-6));
        assert!((a - b).abs() < 1e-4, "the read jumps from {a} to {b}");
        // Without the weight (all kept cells at their trilinear weight) it would jump.
        let q = lookup_point(p, n, 1.0, 0.5);
        let taps = read_taps(6, &grid, q, None);
        let centre = cell_index(6, IVec3::splat(3)).unwrap();
        assert!(taps.iter().any(|&(i, w)| i == centre && w > 0.1), "the test's cell is one the read weighs");
    }

    #[test]
    fn split_and_join_keep_every_slot() {
        let mut g = AxisGrid::zeros(3);
        for (i, c) in g.cells.iter_mut().enumerate() {
            for (s, slot) in c.iter_mut().enumerate() {
                *slot = [i as f64, s as f64, (i * s) as f64];
            }
        }
        let (a, b) = g.split();
        assert_eq!(AxisGrid::join(&a, &b), g);
        assert_eq!(axis_slot(1, false), 3);
    }
}

#[cfg(test)]
mod clamp_tests {
    use super::*;

    #[test]
    fn the_clamp_keeps_luminance_and_leaves_no_channel_negative_or_tinted() {
        // Positive colours pass unchanged; a negative luminance gives black.
        let e = DVec3::new(0.3, 0.2, 0.1);
        assert_eq!(clamp_keeping_hue(e), e);
        assert_eq!(clamp_keeping_hue(DVec3::new(-1.0, 0.1, 0.1)), DVec3::ZERO);
        for e in [DVec3::new(1.0, -0.05, 0.02), DVec3::new(-0.2, 0.8, 0.4), DVec3::new(0.5, 0.5, -3.0)] {
            let c = clamp_keeping_hue(e);
            let y = e.dot(LUMINANCE);
            assert!((c.dot(LUMINANCE) - y).abs() < 1e-12, "{e} -> {c}: luminance {y}");
            assert!(c.min_element().abs() < 1e-12 && c.min_element() >= -1e-12, "{e} -> {c}");
            // The same hue: c - Y is a positive multiple of e - Y.
            let (a, b) = (c - DVec3::splat(y), e - DVec3::splat(y));
            assert!(a.cross(b).length() < 1e-12 && a.dot(b) > 0.0, "{e} -> {c}");
            // The per-channel clamp would have added light (its luminance is higher).
            assert!(e.max(DVec3::ZERO).dot(LUMINANCE) > y);
        }
    }
}

#[cfg(test)]
mod in_front_tests {
    use super::*;
    use glam::Vec3;
    use rand::{Rng, SeedableRng};

    /// A volume whose cell `(x, y, z)` holds the band-0 value `z` (green channel: `100 + x`).
    fn ramp(n: u32) -> ShGrid {
        let mut g = ShGrid::zeros(n);
        for z in 0..n {
            for y in 0..n {
                for x in 0..n {
                    let i = x as usize + n as usize * (y as usize + n as usize * z as usize);
                    g.cells[i][0][0] = z as f64;
                    g.cells[i][1][0] = 100.0 + x as f64;
                }
            }
        }
        g
    }

    #[test]
    fn a_floor_through_the_back_half_of_a_cell_reads_only_the_cells_above_it() {
        // Cell size 1: a floor at z = 3.5 + d (d in [0, 0.5)) is blocked by the face z = 4 (the
        // geometry volume rounds it there), so the cells z <= 3 are behind it; half a cell above
        // it the plain read blends cell 3 in by 1/2 - d, the lookup in front reads cell 4 alone.
        let grid = GridPlacement { origin: Vec3::ZERO, cell_size: 1.0, resolution: 8 };
        let g = ramp(8);
        for d in [0.0, 0.1, 0.3, 0.49] {
            let p = DVec3::new(2.7, 5.2, 3.5 + d);
            let q = lookup_point(p, DVec3::Z, 1.0, 0.5);
            let plain = sample_trilinear_clamped(&g, &grid, q)[0][0];
            let front = sample_in_front(&g, &grid, q, p, DVec3::Z)[0][0];
            assert!((plain - (3.5 + d)).abs() < 1e-12 && (front - 4.0).abs() < 1e-12, "d {d}: {plain} {front}");
            // Along the floor nothing is dropped: x still interpolates.
            let green = sample_in_front(&g, &grid, q, p, DVec3::Z)[1][0];
            assert!((green - (100.0 + 2.2)).abs() < 1e-12, "{green}");
        }
        // A floor in the front half: every cell of the read is above it, as the plain read.
        let p = DVec3::new(2.7, 5.2, 4.2);
        let q = lookup_point(p, DVec3::Z, 1.0, 0.5);
        assert_eq!(sample_in_front(&g, &grid, q, p, DVec3::Z), sample_trilinear_clamped(&g, &grid, q));
    }

    /// The irradiance over `pi L` that the swept volume gives a floor at `x` = 2, 3 and 4 m from
    /// a wall of radiance `L` (6 m high; 16 cells of 1 m, k = 4, the fuzzy occlusion of both),
    /// with the floor and the wall at the fraction `d` of a cell, read plainly or in front.
    fn wall_light_on_the_floor(d: f64, in_front: bool) -> [f64; 3] {
        use super::geometry::{face_transmittance, inject_geometry, OcclusionModel, Surfel};
        use super::sweep::{bin_transmittance, sweep, SweepOcclusion};
        let grid = GridPlacement { origin: Vec3::ZERO, cell_size: 1.0, resolution: 16 };
        let (x0, z0) = (2.0 + d, 2.0 + d);
        let shift = InjectionShift { normal_cells: 0.5, light_cells: 0.0, light: glam::DVec4::Z };
        let (mut surfels, mut vpls) = (Vec::new(), Vec::new());
        for i in 0..56 {
            for j in 0..56 {
                let (a, b) = ((i as f64 + 0.5) / 4.0, (j as f64 + 0.5) / 4.0);
                let floor = DVec3::new(x0 + a * (15.0 - x0) / 14.0, 1.0 + b, z0);
                surfels.push(Surfel { position: floor, normal: DVec3::Z, area: 0.0625, albedo: None });
                if b < 6.0 {
                    let wall = DVec3::new(x0, 1.0 + a, z0 + b);
                    surfels.push(Surfel { position: wall, normal: DVec3::X, area: 0.0625, albedo: None });
                    vpls.push(vpl_from_surfel(wall, DVec3::X, DVec3::splat(PI * 0.0625), &grid, &shift));
                }
            }
        }
        let gv = inject_geometry(&[surfels], &grid, OcclusionModel::AbsCosine);
        let (faces, bins) = (face_transmittance(&gv, 16), bin_transmittance(&gv, 16, 4));
        let volume = sweep(&inject(&vpls, &grid), 4, Some(SweepOcclusion { bins: &bins, faces: &faces }));
        [2.0, 3.0, 4.0].map(|x| {
            let p = DVec3::new(x0 + x, 8.0, z0);
            let q = lookup_point(p, DVec3::Z, 1.0, 0.5);
            let l = if in_front {
                sample_in_front(&volume, &grid, q, p, DVec3::Z)
            } else {
                sample_trilinear(&volume, &grid, q)
            };
            sh::sh_irradiance(&l[1], -DVec3::Z) / PI
        })
    }

    /// A sunlit roof (16 x 16 cells of 1 m, the whole volume's width, at `z = 8 + d`) swept with
    /// the fuzzy occlusion of its surfels: the band-0 light of the cells wholly below it, and of
    /// those wholly above it. Its VPLs shifted half a cell along its normal and half a cell
    /// towards the sun, as the defaults do.
    fn roof_light_below_and_above(d: f64) -> (f64, f64) {
        use super::geometry::{face_transmittance, inject_geometry, OcclusionModel, Surfel};
        use super::sweep::{bin_transmittance, sweep, SweepOcclusion};
        let grid = GridPlacement { origin: Vec3::ZERO, cell_size: 1.0, resolution: 16 };
        let roof = 8.0 + d;
        let sun = DVec3::new(0.5, 0.18, 0.85).normalize();
        let shift = InjectionShift { normal_cells: 0.5, light_cells: 0.5, light: sun.extend(0.0) };
        let (mut surfels, mut vpls) = (Vec::new(), Vec::new());
        for i in 0..64 {
            for j in 0..64 {
                let p = DVec3::new((i as f64 + 0.5) / 4.0, (j as f64 + 0.5) / 4.0, roof);
                surfels.push(Surfel { position: p, normal: DVec3::Z, area: 0.0625, albedo: None });
                vpls.push(vpl_from_surfel(p, DVec3::Z, DVec3::splat(PI * 0.0625), &grid, &shift));
            }
        }
        let gv = inject_geometry(&[surfels], &grid, OcclusionModel::AbsCosine);
        let (faces, bins) = (face_transmittance(&gv, 16), bin_transmittance(&gv, 16, 4));
        let volume = sweep(&inject(&vpls, &grid), 4, Some(SweepOcclusion { bins: &bins, faces: &faces }));
        let (mut below, mut above) = (0.0, 0.0);
        for z in 0..16 {
            for y in 0..16 {
                for x in 0..16 {
                    let c0 = volume.cells[volume.index(glam::IVec3::new(x, y, z)).unwrap()][0][0];
                    if (z + 1) as f64 <= roof {
                        below += c0;
                    } else if z as f64 >= roof {
                        above += c0;
                    }
                }
            }
        }
        (below, above)
    }

    #[test]
    fn a_sunlit_roof_s_light_does_not_cross_the_roof_wherever_it_lies_in_its_cell() {
        // The two-band lobe of the roof's VPLs stays positive to 120 degrees from the normal
        // and is negative behind; the light a cell emits crossed its first face unoccluded in
        // every bin, so where the VPLs landed in the cell just above the face the roof blocks
        // (d = 0, 0.5 and 0.75 here: the shifts add 0.9 cells up), the lobe's light crossed
        // the roof into the room, negative light the most: measured before the fix, below /
        // above = -0.101, -0.003, -0.103, -0.103 for d = 0, 0.25, 0.5, 0.75, and -0.005,
        // -0.003, -0.005, -0.005 after (the negative light made the walls black in a held-out
        // room lit through its roof, docs/results.md).
        for d in [0.0, 0.25, 0.5, 0.75] {
            let (below, above) = roof_light_below_and_above(d);
            println!("roof at 8 + {d}: below {below:.4}, above {above:.4}, ratio {:.5}", below / above);
            assert!(above > 0.0 && (below / above).abs() < 0.01, "d {d}: below {below}, above {above}");
        }
    }

    #[test]
    fn a_wall_s_light_on_the_floor_does_not_depend_on_where_the_floor_lies_in_its_cell() {
        // The floor through the back half of its cell (d >= 1/2) is blocked by the cell's top
        // face: the plain read half a cell above it blends that dark cell in. Measured with the
        // fixed bins: 1.765 plain, 1.240 in front (the rest is the bins' ray effect; over a
        // jitter period, `cargo run --example nearfield`, in front is within 1.20 at 2 m, 1.12 at 3 m).
        let spread = |in_front: bool| {
            let rows: Vec<[f64; 3]> =
                [0.0, 0.25, 0.5, 0.75].iter().map(|&d| wall_light_on_the_floor(d, in_front)).collect();
            (0..3)
                .map(|i| {
                    let v: Vec<f64> = rows.iter().map(|r| r[i]).collect();
                    v.iter().cloned().fold(f64::MIN, f64::max) / v.iter().cloned().fold(f64::MAX, f64::min)
                })
                .fold(0.0, f64::max)
        };
        let (plain, front) = (spread(false), spread(true));
        println!("largest max/min over the floor's place in its cell: plain {plain:.3}, in front {front:.3}");
        assert!(plain > 1.6, "plain {plain}");
        assert!(front < 1.3, "in front {front}");
    }

    #[test]
    fn a_floor_beside_a_wall_reads_only_the_cells_on_its_side_of_the_wall() {
        // A wall normal to x at 2.3 cells (in cell 2, covering it), the cells at x < 2 holding
        // 1 and those at x >= 2 holding 5 (band 0, red). A floor (normal +y) half a cell in
        // front of which the read's corners straddle x = 2: on the wall's open side (x = 2.4)
        // it reads 5 alone, behind it (x = 2.2) 1 alone; without the surfaces both blend.
        let grid = GridPlacement { origin: Vec3::ZERO, cell_size: 1.0, resolution: 6 };
        let mut g = ShGrid::zeros(6);
        let mut surfaces = geometry::CellSurfaces::empty(6);
        for z in 0..6 {
            for y in 0..6 {
                for x in 0..6 {
                    let i = cell_index(6, IVec3::new(x, y, z)).unwrap();
                    g.cells[i][0][0] = if x < 2 { 1.0 } else { 5.0 };
                    if x == 2 {
                        surfaces.cells[i][0] = [0.3, 1.0];
                    }
                }
            }
        }
        let read = |x: f64, s: Option<&geometry::CellSurfaces>| {
            let p = DVec3::new(x, 2.3, 2.6);
            let q = lookup_point(p, DVec3::Y, 1.0, 0.5);
            read_sh(&g, &read_taps_seen(6, &grid, q, Some((p, DVec3::Y)), s))[0][0]
        };
        assert!((read(2.4, Some(&surfaces)) - 5.0).abs() < 1e-12);
        assert!((read(2.2, Some(&surfaces)) - 1.0).abs() < 1e-12);
        for x in [2.2, 2.4] {
            let v = read(x, None);
            assert!(v > 1.2 && v < 4.8, "{x}: {v}");
        }
        // No surfaces: the read of the cells in front.
        assert_eq!(read(2.4, Some(&geometry::CellSurfaces::empty(6))), read(2.4, None));
    }

    #[test]
    fn the_lookup_in_front_is_a_weighted_mean_of_the_cells_in_front() {
        // Any surface and normal: a constant volume reads the constant, and the result lies
        // between the smallest and the largest of the cells read (after the clamp to the edge)
        // in front; where none is, which half a cell in front happens only beside the volume's
        // faces (a surface facing out of it there), nothing.
        let grid = GridPlacement { origin: Vec3::new(-1.0, 0.5, 2.0), cell_size: 0.25, resolution: 8 };
        let mut rng = rand::rngs::StdRng::seed_from_u64(5);
        let mut g = ShGrid::zeros(8);
        for c in &mut g.cells {
            c[0][0] = rng.random_range(-1.0..1.0);
        }
        let mut constant = ShGrid::zeros(8);
        for c in &mut constant.cells {
            c[2][1] = 0.75;
        }
        let mut none_in_front = 0;
        for _ in 0..2000 {
            let p = grid.origin.as_dvec3() + DVec3::new(rng.random(), rng.random(), rng.random()) * 2.0;
            let n = DVec3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0))
                .normalize();
            let q = lookup_point(p, n, 0.25, 0.5);
            let gq = grid.grid_from_world(q).clamp(DVec3::ZERO, DVec3::splat(8.0)) - DVec3::splat(0.5);
            let i0 = gq.floor();
            let gp = grid.grid_from_world(p);
            let (mut lo, mut hi) = (f64::MAX, f64::MIN);
            for c in 0..8 {
                let o = DVec3::new((c & 1) as f64, ((c >> 1) & 1) as f64, ((c >> 2) & 1) as f64);
                let cell = (i0 + o).clamp(DVec3::ZERO, DVec3::splat(7.0));
                if (cell + DVec3::splat(0.5) - gp).dot(n) > 0.0 {
                    let v = g.get(IVec3::new(cell.x as i32, cell.y as i32, cell.z as i32)).unwrap()[0][0];
                    lo = lo.min(v);
                    hi = hi.max(v);
                }
            }
            let v = sample_in_front(&g, &grid, q, p, n)[0][0];
            if lo > hi {
                // Only beside the volume's faces, where the read's corners reach past them.
                assert!(i0.min_element() < 0.0 || i0.max_element() + 1.0 > 7.0, "no cell in front at {p} {n}");
                assert_eq!(v, 0.0);
                assert_eq!(sample_in_front(&constant, &grid, q, p, n)[2][1], 0.0);
                none_in_front += 1;
                continue;
            }
            assert!((sample_in_front(&constant, &grid, q, p, n)[2][1] - 0.75).abs() < 1e-12);
            assert!(v >= lo - 1e-12 && v <= hi + 1e-12, "{v} outside [{lo}, {hi}]");
        }
        assert!((1..200).contains(&none_in_front), "{none_in_front} of 2000 reads with no cell in front");
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    fn grid(n: u32) -> GridPlacement {
        GridPlacement { origin: Vec3::ZERO, cell_size: 0.5, resolution: n }
    }

    fn point_source(n: u32, c: IVec3, lobe: Option<DVec3>, flux: f64) -> ShGrid {
        let g = grid(n);
        let mut s = ShGrid::zeros(n);
        let i = g.cell_index(c);
        let sh = match lobe {
            Some(axis) => sh::sh_project_cosine_lobe(axis).map(|v| v * flux / PI),
            None => [flux / (2.0 * PI.sqrt()), 0.0, 0.0, 0.0],
        };
        s.cells[i] = [sh, sh.map(|v| v * 0.5), sh.map(|v| v * 0.25)];
        s
    }

    #[test]
    fn propagation_conserves_flux_in_empty_space() {
        // A source far from the border: each step moves its flux one cell, nothing leaves.
        for lobe in [None, Some(DVec3::X), Some(DVec3::new(0.3, -0.8, 0.5).normalize())] {
            let src = point_source(15, IVec3::splat(7), lobe, 3.0);
            let mut cur = src.clone();
            for step in 1..=6 {
                cur = propagate_step(&cur);
                let f = cur.total_flux();
                let want = src.total_flux();
                assert!(
                    (f - want).abs().max_element() < 1e-12 * want.max_element(),
                    "lobe {lobe:?} step {step}: flux {f} want {want}"
                );
            }
        }
    }

    #[test]
    fn rotating_the_input_by_90_degrees_rotates_the_result() {
        // Rotation about +Y by 90 degrees: (x, y, z) -> (z, y, -x) on directions and on cells
        // (about the grid centre). Band 1 in [y, z, x] order transforms the same way.
        let n = 9;
        let g = grid(n);
        let rot_cell = |c: IVec3| IVec3::new(c.z, c.y, n as i32 - 1 - c.x);
        let rot_dir = |d: DVec3| DVec3::new(d.z, d.y, -d.x);
        let rot_sh = |s: &Sh4| {
            let d = rot_dir(DVec3::new(s[3], s[1], s[2]));
            [s[0], d.y, d.z, d.x]
        };
        let mut src = ShGrid::zeros(n);
        let mut rsrc = ShGrid::zeros(n);
        let cells =
            [(IVec3::new(2, 4, 3), DVec3::new(0.6, 0.0, 0.8)), (IVec3::new(5, 1, 6), DVec3::new(-0.2, 0.9, 0.1))];
        for (c, a) in cells {
            let s = sh::sh_project_cosine_lobe(a.normalize());
            src.cells[g.cell_index(c)] = [s, s, s];
            let r = rot_sh(&s);
            rsrc.cells[g.cell_index(rot_cell(c))] = [r, r, r];
        }
        let out = propagate(&src, 5);
        let rout = propagate(&rsrc, 5);
        for z in 0..n as i32 {
            for y in 0..n as i32 {
                for x in 0..n as i32 {
                    let c = IVec3::new(x, y, z);
                    let want = rot_sh(&out.get(c).unwrap()[0]);
                    let got = rout.get(rot_cell(c)).unwrap()[0];
                    for i in 0..4 {
                        assert!((want[i] - got[i]).abs() < 1e-12, "cell {c} coeff {i}: {} vs {}", want[i], got[i]);
                    }
                }
            }
        }
    }

    #[test]
    fn thousand_iterations_stay_finite_and_bounded() {
        // An open volume loses flux through its border; nothing may grow without bound.
        let n = 8;
        let mut s = point_source(n, IVec3::new(3, 4, 2), Some(DVec3::new(1.0, 1.0, 0.0).normalize()), 1.0);
        s.cells[grid(n).cell_index(IVec3::new(6, 1, 5))] = point_source(n, IVec3::ZERO, None, 2.0).cells[0];
        let total = s.total_flux().x;
        let mut cur = s.clone();
        let mut peak = 0.0f64;
        for _ in 0..1000 {
            cur = propagate_step(&cur);
            for cell in &cur.cells {
                for ch in cell {
                    for v in ch {
                        assert!(v.is_finite());
                        peak = peak.max(v.abs());
                    }
                }
            }
        }
        let max_coeff = s.cells.iter().flat_map(|c| c.iter().flatten()).fold(0.0f64, |a, v| a.max(v.abs()));
        assert!(peak <= 2.0 * max_coeff, "peak coefficient {peak} grew beyond the input's {max_coeff}");
        let left = cur.total_flux().x;
        assert!(left.abs() < 1e-6 * total, "after 1000 steps {left} W of {total} W is still in an open 8^3 volume");
    }

    #[test]
    fn injection_conserves_flux_of_vpls_inside() {
        let g = grid(4);
        let vpls = [
            Vpl { position: DVec3::new(0.3, 0.3, 0.3), normal: DVec3::Y, flux: DVec3::new(1.0, 2.0, 3.0) },
            Vpl { position: DVec3::new(1.9, 0.1, 1.2), normal: DVec3::new(0.0, 0.6, 0.8), flux: DVec3::splat(0.5) },
            Vpl { position: DVec3::new(-0.1, 0.3, 0.3), normal: DVec3::Y, flux: DVec3::splat(100.0) },
        ];
        let f = inject(&vpls, &g).total_flux() * (g.cell_size as f64).powi(2);
        assert!((f - DVec3::new(1.5, 2.5, 3.5)).abs().max_element() < 1e-12, "{f}");
    }

    #[test]
    fn downsampling_keeps_the_flux_that_reaches_the_volume() {
        let g = grid(4);
        let v =
            |x: f64, y: f64, f: f64| Vpl { position: DVec3::new(x, y, 0.6), normal: DVec3::Z, flux: DVec3::splat(f) };
        // Two in one cell, one in the next cell, one outside the volume.
        let merged = merge_vpls(&[v(0.1, 0.1, 1.0), v(0.2, 0.1, 3.0), v(0.7, 0.1, 2.0), v(-0.3, 0.1, 9.0)], &g);
        assert_eq!(merged.flux, DVec3::splat(6.0));
        assert_eq!(g.cell_of(merged.position), IVec3::new(0, 0, 1), "the brightest inside picks the cell");
        assert!((merged.position.x - 0.175).abs() < 1e-12, "luminance-weighted position {}", merged.position);
        // Whole images: the sum over the half-resolution image equals the inside flux.
        let mut img = Vec::new();
        for i in 0..64 {
            let t = i as f64;
            img.push(Vpl {
                position: DVec3::new((t * 0.37) % 2.4 - 0.2, (t * 0.11) % 2.0, (t * 0.73) % 2.0),
                normal: DVec3::X,
                flux: DVec3::new(t % 3.0, 1.0, (t * 0.5) % 2.0),
            });
        }
        let inside: DVec3 = img.iter().filter(|v| g.contains_cell(g.cell_of(v.position))).map(|v| v.flux).sum();
        let half = downsample(&img, 8, 8, &g);
        let quarter = downsample(&half, 4, 4, &g);
        for level in [&half, &quarter] {
            let sum: DVec3 = level.iter().map(|v| v.flux).sum();
            assert!((sum - inside).abs().max_element() < 1e-9, "{sum} vs {inside}");
        }
        // And the SH that reaches the grid keeps its flux too.
        let f = inject(&quarter, &g).total_flux() * (g.cell_size as f64).powi(2);
        assert!((f - inside).abs().max_element() < 1e-9);
    }

    #[test]
    fn non_negative_input_gives_non_negative_irradiance() {
        let g = grid(6);
        let mut vpls = Vec::new();
        for i in 0..40 {
            let t = i as f64 * 0.618;
            let nrm = DVec3::new(t.sin(), (2.0 * t).cos(), (3.0 * t).sin()).normalize();
            vpls.push(Vpl {
                position: DVec3::new(t % 3.0, (t * 1.7) % 3.0, (t * 2.3) % 3.0),
                normal: nrm,
                flux: DVec3::splat(1.0 + t % 1.0),
            });
        }
        let acc = propagate(&inject(&vpls, &g), 8);
        for i in 0..200 {
            let t = i as f64 * 0.377;
            let p = DVec3::new(t % 3.0, (t * 1.3) % 3.0, (t * 0.7) % 3.0);
            let n = DVec3::new(t.cos(), t.sin(), (t * 0.5).cos()).normalize();
            let e = irradiance(&sample_trilinear(&acc, &g, p), n);
            assert!(e.min_element() >= 0.0, "{e}");
        }
    }

    #[test]
    fn dampening_removes_light_that_grows_behind_the_surface_only() {
        // Light travelling in -x (onto a surface facing +x) whose strength grows along x (from
        // in front): kept. The same light growing along -x (from behind the surface): damped.
        let n = 8;
        let g = grid(n);
        let field = |grows_towards: f64| {
            let mut s = ShGrid::zeros(n);
            for (i, cell) in s.cells.iter_mut().enumerate() {
                let x = (i % n as usize) as f64;
                let strength = 1.0 + 0.2 * if grows_towards > 0.0 { x } else { n as f64 - x };
                let lobe = sh::sh_project_cosine_lobe(DVec3::NEG_X).map(|v| v * strength);
                *cell = [lobe; 3];
            }
            s
        };
        let p = g.cell_centre(IVec3::new(4, 4, 4));
        assert_eq!(dampening_factor(&field(1.0), &g, p, DVec3::X), 1.0);
        let f = dampening_factor(&field(-1.0), &g, p, DVec3::X);
        // E grows by 0.2 per cell towards -x and is 1 + 0.2 (8 - 4) at cell 4:
        // (E_b - E_f) / (2 E) = 0.2 / (2 * 1.8).
        let want = 1.0 - 0.2 / (2.0 * 1.8);
        assert!((f - want).abs() < 1e-9, "factor {f}, want {want}");
        // A uniform field is never damped.
        let uniform = ShGrid { resolution: n, cells: vec![[[1.0, 0.0, 0.0, 0.0]; 3]; (n as usize).pow(3)] };
        assert_eq!(dampening_factor(&uniform, &g, p, DVec3::new(0.3, 0.4, -0.5).normalize()), 1.0);
    }

    #[test]
    fn uniform_radiance_field_gives_pi_l_irradiance() {
        // Cell radiance L in every direction -> E = pi L.
        let g = grid(3);
        let l = 2.0;
        let mut s = ShGrid::zeros(3);
        for c in &mut s.cells {
            *c = [[l / sh::SH_C0, 0.0, 0.0, 0.0]; 3];
        }
        let e = irradiance(&sample_trilinear(&s, &g, DVec3::splat(0.75)), DVec3::Y);
        assert!((e.x - PI * l).abs() < 1e-12, "{e}");
    }

    #[test]
    fn emitting_plane_gives_its_exitance_nearby() {
        // A Lambertian plane of exitance M lights a parallel plane facing it with E = M at any
        // distance. One VPL of 1 W per cell (h = 0.5 m, M = 4 W/m^2) over a whole layer; the
        // column at the centre stays clear of the open borders for 16 steps. The normalisation
        // (Omega, the lobe, I / h^2) puts the first cells within 15 % of M; farther cells get
        // less, because the transport is diffusive and light has not arrived yet.
        let n = 33;
        let g = grid(n);
        let mut s = ShGrid::zeros(n);
        // 1 W per cell: intensity lobe / pi over the cross-section h^2.
        let lobe = sh::sh_project_cosine_lobe(DVec3::Y).map(|c| c / (PI * 0.5 * 0.5));
        for z in 0..n as i32 {
            for x in 0..n as i32 {
                s.cells[g.cell_index(IVec3::new(x, 2, z))] = [lobe; 3];
            }
        }
        let exitance = 1.0 / (0.5 * 0.5);
        let e_at = |acc: &ShGrid, y: i32| irradiance(acc.get(IVec3::new(16, y, 16)).unwrap(), DVec3::NEG_Y).x;
        let ratios: Vec<f64> = [8, 16, 32].iter().map(|&k| e_at(&propagate(&s, k), 3) / exitance).collect();
        println!("E / M one cell above the plane after 8, 16, 32 iterations: {ratios:.3?}");
        assert!((ratios[1] - 1.0).abs() < 0.15, "after 16 iterations E / M = {}", ratios[1]);
        assert!(
            ratios[0] < ratios[1] && ratios[1] < ratios[2],
            "accumulated irradiance grows with iterations: {ratios:?}"
        );
        let acc = propagate(&s, 16);
        assert!(e_at(&acc, 10) < e_at(&acc, 3), "irradiance should fall off with distance in 16 steps");
    }

    /// Solid angle of a planar quad seen from the origin (Van Oosterom-Strackee, two triangles).
    fn quad_solid_angle(q: [DVec3; 4]) -> f64 {
        let tri = |a: DVec3, b: DVec3, c: DVec3| {
            let num = a.dot(b.cross(c)).abs();
            let den = a.length() * b.length() * c.length()
                + a.dot(b) * c.length()
                + a.dot(c) * b.length()
                + b.dot(c) * a.length();
            2.0 * num.atan2(den)
        };
        tri(q[0], q[1], q[2]) + tri(q[0], q[2], q[3])
    }

    #[test]
    fn face_solid_angles_are_exact_and_partition_the_shared_face() {
        let v = |x, y, z| DVec3::new(x, y, z);
        let far = quad_solid_angle([v(-0.5, -0.5, 1.5), v(0.5, -0.5, 1.5), v(0.5, 0.5, 1.5), v(-0.5, 0.5, 1.5)]);
        let side = quad_solid_angle([v(0.5, -0.5, 0.5), v(0.5, 0.5, 0.5), v(0.5, 0.5, 1.5), v(0.5, -0.5, 1.5)]);
        let shared = quad_solid_angle([v(-0.5, -0.5, 0.5), v(0.5, -0.5, 0.5), v(0.5, 0.5, 0.5), v(-0.5, 0.5, 0.5)]);
        assert!((far - FAR_FACE_SOLID_ANGLE).abs() < 1e-14 && (far - 4.0 * 0.1f64.asin()).abs() < 1e-14, "far {far}");
        assert!((side - SIDE_FACE_SOLID_ANGLE).abs() < 1e-14, "side {side}");
        assert!((side - 0.4234413544).abs() > 5e-6, "the typo must not be used");
        assert!((shared - FACE_SOLID_ANGLE).abs() < 1e-14, "shared {shared}");
        assert!((FAR_FACE_SOLID_ANGLE + 4.0 * SIDE_FACE_SOLID_ANGLE - 2.0 * PI / 3.0).abs() < 1e-14);
    }

    #[test]
    fn five_face_propagation_conserves_flux_and_stays_bounded() {
        for lobe in [None, Some(DVec3::Y), Some(DVec3::new(0.3, -0.8, 0.5).normalize())] {
            let src = point_source(15, IVec3::splat(7), lobe, 3.0);
            let mut cur = src.clone();
            for step in 1..=6 {
                cur = propagate_step_with(&cur, PropagationScheme::FiveFace);
                let (f, want) = (cur.total_flux(), src.total_flux());
                assert!(
                    (f - want).abs().max_element() < 1e-12 * want.max_element(),
                    "lobe {lobe:?} step {step}: {f} vs {want}"
                );
            }
        }
        let n = 8;
        let mut cur = point_source(n, IVec3::new(3, 4, 2), Some(DVec3::new(1.0, 1.0, 0.0).normalize()), 1.0);
        let max_in = cur.cells.iter().flat_map(|c| c.iter().flatten()).fold(0.0f64, |a, v| a.max(v.abs()));
        let mut peak = 0.0f64;
        for _ in 0..1000 {
            cur = propagate_step_with(&cur, PropagationScheme::FiveFace);
            peak = cur.cells.iter().flat_map(|c| c.iter().flatten()).fold(peak, |a, v| a.max(v.abs()));
        }
        assert!(peak.is_finite() && peak <= 2.0 * max_in, "peak {peak} vs input {max_in}");
        assert!(cur.total_flux().x.abs() < 1e-6, "flux left after 1000 steps: {}", cur.total_flux().x);
    }

    #[test]
    fn five_face_propagation_commutes_with_a_90_degree_rotation() {
        let n = 7;
        let g = grid(n);
        let rot_cell = |c: IVec3| IVec3::new(c.z, c.y, n as i32 - 1 - c.x);
        let rot_sh = |s: &Sh4| {
            let d = DVec3::new(s[3], s[1], s[2]);
            let r = DVec3::new(d.z, d.y, -d.x);
            [s[0], r.y, r.z, r.x]
        };
        let (mut a, mut b) = (ShGrid::zeros(n), ShGrid::zeros(n));
        let s0 = sh::sh_project_cosine_lobe(DVec3::new(0.6, 0.3, 0.74).normalize());
        a.cells[g.cell_index(IVec3::new(2, 3, 4))] = [s0; 3];
        b.cells[g.cell_index(rot_cell(IVec3::new(2, 3, 4)))] = [rot_sh(&s0); 3];
        let (pa, pb) =
            (propagate_with(&a, 4, PropagationScheme::FiveFace), propagate_with(&b, 4, PropagationScheme::FiveFace));
        for z in 0..n as i32 {
            for y in 0..n as i32 {
                for x in 0..n as i32 {
                    let c = IVec3::new(x, y, z);
                    let (want, got) = (rot_sh(&pa.get(c).unwrap()[0]), pb.get(rot_cell(c)).unwrap()[0]);
                    for k in 0..4 {
                        assert!((want[k] - got[k]).abs() < 1e-12, "cell {c} coeff {k}");
                    }
                }
            }
        }
    }
}
