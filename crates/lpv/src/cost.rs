//! What each compute pass of the technique must at least move and compute per frame, counted
//! from its sizes: with a measured [`crate::roofline::Roofline`] it gives the least time the
//! pass can take, and how far the kernel is from it.
//!
//! The counts are a floor, not a simulation: every buffer element and texel the pass needs is
//! read once and every one it produces written once (no cache misses, no re-reads of
//! neighbours), and the arithmetic is the shader's own ALU work (an FMA is 2 flops; texture
//! filtering, done by fixed-function units on GPUs, and integer index arithmetic are not
//! counted). Each pass has one function below whose doc comment says what it counts.
//!
//! The element sizes of the technique's own buffers are [`Elements`], in one place: when a pass
//! changes its storage, [`Elements::of`] changes with it.

use crate::{LookupBasis, PropagationScheme, Settings, Transport};

/// Bytes one pass moves and the floating-point operations it does, per frame (summed over
/// lights for the passes that run once per light).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PassCost {
    /// The pass's timing label (`lpv.propagate`).
    pub label: &'static str,
    pub bytes_read: u64,
    pub bytes_written: u64,
    pub flops: u64,
}

impl PassCost {
    /// Bytes read plus bytes written.
    pub fn bytes(&self) -> u64 {
        self.bytes_read + self.bytes_written
    }
}

/// Bytes of the elements of the technique's buffers and textures.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Elements {
    /// One SH vector (4 coefficients) of one colour channel in the injection buffer, which
    /// `lpv.inject` adds into with atomics and the first and last propagation steps read:
    /// `vec4<f32>`.
    pub injection_sh: u64,
    /// One SH vector of one colour channel in the propagation volumes the steps read and write
    /// (propagate.wgsl `src`, `dst`, `first_step`): four halves, or `vec4<f32>` without
    /// [`Settings::half_precision_propagation`].
    pub propagation_sh: u64,
    /// One SH vector of one colour channel of the sum the last step writes (`accum`): `vec4<f32>`.
    pub accumulation_sh: u64,
    /// One texel of the resolved volume textures ([`crate::VOLUME_FORMAT`]): R, G, B and, with
    /// the dampening, the luminance volume.
    pub volume_texel: u64,
    /// One texel of each of the three VPL images (position, normal, flux) of `lpv.downsample`.
    pub vpl_texel: u64,
    /// One texel of the indirect output ([`crate::INDIRECT_FORMAT`]).
    pub indirect_texel: u64,
    /// One blocking value of the geometry volume (6 per source and geometry cell) and one
    /// albedo-sum value (4 per geometry cell): 32-bit atomics.
    pub geometry_value: u64,
    /// One face transmittance (15 per cell) of `lpv.geometry_resolve`: f32.
    pub transmittance: u64,
    /// One face albedo (3 per cell) of `lpv.geometry_resolve`: rgba f32.
    pub face_albedo: u64,
    /// The six packed straight-through transmittances of one cell that six-direction occluded
    /// steps read (`faces6`): a `vec4<u32>`.
    pub packed_faces: u64,
}

impl Elements {
    /// The element sizes the passes use with `settings`.
    pub fn of(settings: &Settings) -> Elements {
        Elements {
            injection_sh: 16,
            propagation_sh: if settings.half_precision_propagation { 8 } else { 16 },
            accumulation_sh: 16,
            // Rgba16Float
            volume_texel: 8,
            // Rgba32Float (downsample::VPL_FORMAT)
            vpl_texel: 16,
            // Rgba32Float
            indirect_texel: 16,
            geometry_value: 4,
            transmittance: 4,
            face_albedo: 16,
            packed_faces: 16,
        }
    }
}

/// Bytes per texel of the renderer's inputs, as bound ([`crate::RsmInputs`],
/// [`crate::GBufferInputs`]): depth, normal and flux (or albedo).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct InputTexels {
    pub rsm: [u64; 3],
    pub gbuffer: [u64; 3],
}

impl InputTexels {
    /// The texel sizes of the bound views' formats (the first RSM's: they share one format).
    pub(crate) fn of(rsms: &[crate::RsmInputs], gbuffer: &crate::GBufferInputs) -> Self {
        let bytes = |v: &wgpu::TextureView| texel_bytes(v.texture().format());
        let rsm = rsms.first().map_or([0; 3], |r| [bytes(r.depth), bytes(r.normal), bytes(r.flux)]);
        Self { rsm, gbuffer: [bytes(gbuffer.depth), bytes(gbuffer.normal), bytes(gbuffer.albedo)] }
    }
}

/// Bytes of one texel of `format` (the depth aspect of a depth format).
pub fn texel_bytes(format: wgpu::TextureFormat) -> u64 {
    format
        .block_copy_size(None)
        .or_else(|| format.block_copy_size(Some(wgpu::TextureAspect::DepthOnly)))
        .map_or(4, u64::from)
}

/// Everything the counts depend on.
#[derive(Clone, Debug, PartialEq)]
pub struct CostInputs {
    pub settings: Settings,
    pub elements: Elements,
    /// RSM texels per side, and RSMs (lights) injected per frame.
    pub rsm_size: u32,
    pub rsm_count: u32,
    /// Output (G-buffer) size in pixels.
    pub width: u32,
    pub height: u32,
    pub texels: InputTexels,
    /// The propagation steps run in flux form (six directions' fluxes per cell between steps
    /// instead of SH vectors; propagate.wgsl `propagate_flux`).
    pub flux_steps: bool,
}

// Flops of the building blocks, as the shaders write them.
/// `m * vec4(p, 1)`: 12 FMA and 4 multiplies (the `1` saves none of the adds).
const MAT4_VEC4: u64 = 12 * 2 + 4;
/// `world_from_ndc`: the product, then 3 divides by `w`.
const UNPROJECT: u64 = MAT4_VEC4 + 3;
/// `dot` of vec3: 1 multiply and 2 FMA; of vec4: 1 multiply and 3 FMA.
const DOT3: u64 = 1 + 2 * 2;
const DOT4: u64 = 1 + 3 * 2;
/// `normalize` of vec3: a dot, an inverse square root, 3 multiplies.
const NORMALIZE3: u64 = DOT3 + 1 + 3;
/// `grid_cell_of`: 3 subtracts and 3 divides (floor not counted).
const CELL_OF: u64 = 6;
/// `texel_ndc`: 2 adds, 2 divides, 2 FMA.
const TEXEL_NDC: u64 = 2 + 2 + 2 * 2;

/// The costs of the passes these inputs run, in [`crate::Lpv::PASSES`] order.
pub fn passes(c: &CostInputs) -> Vec<PassCost> {
    let mut v = vec![downsample(c), inject(c)];
    if c.settings.geometry_volume {
        v.push(geometry_inject(c));
        v.push(geometry_resolve(c));
    }
    v.push(propagate(c));
    v.push(apply(c));
    v
}

fn cells(c: &CostInputs) -> u64 {
    (c.settings.grid_resolution as u64).pow(3)
}

/// `lpv.downsample`, per RSM: level 0 reads every RSM texel's depth, normal and flux once and
/// writes the three VPL images at half the RSM size (or the RSM size when it is the injection
/// resolution); each further level reads the previous level's three images and writes three
/// at half its size, down to the injection resolution. Arithmetic: per RSM texel the surfel
/// (unprojection, normal and light-direction normalization, the shifts: 3 FMA x 2 and 3
/// multiplies + 3 adds), per candidate of a merge its luminance twice, its cell twice and the
/// weighted sums of flux (3 adds), normal and position (3 FMA each).
pub fn downsample(c: &CostInputs) -> PassCost {
    let e = &c.elements;
    let rsm = c.rsm_size as u64;
    let inj = c.settings.injection_resolution as u64;
    let level0 = if rsm == inj { rsm } else { rsm / 2 };
    let [d, n, f] = c.texels.rsm;
    let mut read = rsm * rsm * (d + n + f);
    let mut written = level0 * level0 * 3 * e.vpl_texel;
    let surfel = TEXEL_NDC + UNPROJECT + 2 * NORMALIZE3 + 3 + 3 * 2 * 2 + 3 + 3 + 3;
    let merge_per_candidate = 2 * DOT3 + 2 * CELL_OF + 3 + 2 * 3 * 2;
    let mut flops = rsm * rsm * (surfel + merge_per_candidate);
    let mut size = level0;
    while size > inj {
        read += size * size * 3 * e.vpl_texel;
        size /= 2;
        written += size * size * 3 * e.vpl_texel;
        flops += 4 * size * size * merge_per_candidate;
    }
    let k = c.rsm_count as u64;
    PassCost { label: "lpv.downsample", bytes_read: k * read, bytes_written: k * written, flops: k * flops }
}

/// `lpv.inject`, per RSM: every VPL's position, normal and flux texel read once; the SH vectors
/// of the cells they land in read and written once (3 channels; at most one cell per VPL and
/// at most every cell). Arithmetic per VPL: its cell, the cosine lobe (3 multiplies, times
/// 1/pi: 4), the lobe times each channel's flux (12 multiplies) and the 12 atomic adds.
pub fn inject(c: &CostInputs) -> PassCost {
    let e = &c.elements;
    let vpls = (c.settings.injection_resolution as u64).pow(2);
    let touched = vpls.min(cells(c)) * 3 * e.propagation_sh;
    let flops = vpls * (CELL_OF + 3 + 4 + 12 + 12);
    let k = c.rsm_count as u64;
    PassCost {
        label: "lpv.inject",
        bytes_read: k * (vpls * 3 * e.vpl_texel + touched),
        bytes_written: k * touched,
        flops: k * flops,
    }
}

/// `lpv.geometry_inject`: every texel of every RSM and one texel per camera block of the
/// G-buffer read once
/// (depth, normal, albedo or flux); each source's geometry cells that its texels land in (at
/// most one per texel, at most `(n + 1)^3`) read and written once, 6 blocking values, and as
/// many albedo cells, 4 values. Arithmetic per texel: five unprojections (the point, two
/// neighbours, the view ray's two ends), the footprint (two differences, a cross product, its
/// dot with the ray, the cap: 3 multiplies and a square root), the ray's normalization, the
/// surface normal's, the cosine, the cell (9), the weight (2), the band-0/2 projection of
/// |n.w| (15 for the basis, 6 multiplies), blocking and albedo times the weight (6 + 6), the
/// run sums (10 adds) and the atomic adds (10).
pub fn geometry_inject(c: &CostInputs) -> PassCost {
    let e = &c.elements;
    let geometry_cells = (c.settings.grid_resolution as u64 + 1).pow(3);
    let rsm_texels = (c.rsm_size as u64).pow(2);
    // One camera surfel per block of Settings::geometry_camera_downsample^2 pixels, read at
    // the block's centre texel.
    let block = c.settings.geometry_camera_downsample.max(1);
    let gbuffer_texels = c.width.div_ceil(block) as u64 * c.height.div_ceil(block) as u64;
    let [rd, rn, rf] = c.texels.rsm;
    let [gd, gn, ga] = c.texels.gbuffer;
    let k = c.rsm_count as u64;
    let read_texels = k * rsm_texels * (rd + rn + rf) + gbuffer_texels * (gd + gn + ga);
    let touched =
        (k * rsm_texels.min(geometry_cells) + gbuffer_texels.min(geometry_cells)) * (6 + 4) * e.geometry_value;
    let per_texel = TEXEL_NDC
        + 5 * UNPROJECT
        + 2 * 3
        + 9
        + DOT3
        + 3
        + 1
        + 2 * NORMALIZE3
        + 3
        + DOT3
        + 9
        + 2
        + 15
        + 6
        + 12
        + 10
        + 10;
    let texels = k * rsm_texels + gbuffer_texels;
    PassCost {
        label: "lpv.geometry_inject",
        bytes_read: read_texels + touched,
        bytes_written: touched,
        flops: texels * per_texel,
    }
}

/// `lpv.geometry_resolve`: every source's geometry volume (6 values per geometry cell) and the
/// albedo volume (4) read once; per cell of the `(n + 1)^3` face buffers the 15 face
/// transmittances and 3 face albedos written once. Arithmetic per face of the volume, for each
/// of 5 directions: the direction (a
/// normalization and 3 FMA), its band-0/2 basis (15), per source four 6-term blocking dot
/// products (1 multiply, 5 FMA: 11 each), their sum and its scaling (3 adds, a dot, a divide,
/// a max); per axis the albedo sum (12 adds) and its normalization (3 divides); and the
/// transmittance 1 - b (1).
pub fn geometry_resolve(c: &CostInputs) -> PassCost {
    let e = &c.elements;
    let geometry_cells = (c.settings.grid_resolution as u64 + 1).pow(3);
    let sources = c.rsm_count as u64 + 1;
    let read = geometry_cells * (sources * 6 + 4) * e.geometry_value;
    // The face buffers cover (n + 1)^3 cells, all written; the faces of the volume, 3 n^2 (n + 1),
    // computed (the others are set to fully transmissive).
    let n = c.settings.grid_resolution as u64;
    let written = geometry_cells * (15 * e.transmittance + 3 * e.face_albedo);
    let per_direction = NORMALIZE3 + 3 * 2 + 15 + sources * (4 * 11 + 3 + DOT3 + 1 + 1) + 1;
    let mut flops = 3 * n * n * (n + 1) * (5 * per_direction + 12 + 3);
    // With the sweep and its occlusion, the second dispatch: per face the two corner sums
    // again (read once more) and per bin, from bases on the CPU, a blocking per source (6 FMA)
    // and the max, scale, clamp and 1 - b (4); the k^2 unorm16 values written for all faces.
    let bins = (c.settings.occluded_sweep_bins() as u64).pow(2);
    let (mut read, mut written) = (read, written);
    if bins > 0 {
        read += geometry_cells * sources * 6 * e.geometry_value;
        written += geometry_cells * 3 * bins * 2;
        flops += 3 * n * n * (n + 1) * (sources * 4 * 6 + bins * (sources * 6 + 4));
    }
    PassCost { label: "lpv.geometry_resolve", bytes_read: read, bytes_written: written, flops }
}

/// `lpv.propagate`, as propagate.wgsl evaluates the sum (Horner-style, `y = P1 x`,
/// `t(j+1) = y + P t(j)`, sum `x + t(I)`): the first step reads the injected volume `x`
/// (3 channels x one SH vector per cell) and writes `y`; every later step reads its source
/// and `y` and writes its result, except the last, which instead reads `x` and writes the f32
/// sum and the volume textures (and the luminance volume with the dampening). Occluded steps
/// (all but the first with the geometry volume) read each cell's transmittances once: the six
/// packed ones (six directions; packed once per frame from 3 of the 15 per cell) or all 15
/// (five faces); with multiple bounces also the 3 face albedos. Arithmetic per step and pair of
/// a cell and a neighbour inside the grid (`6 n^2 (n - 1)` pairs), for each face it sends
/// through (1, or 5 with [`PropagationScheme::FiveFace`]): three dot products with the face's
/// basis and three lobe FMAs (3 x 7 + 3 x 4 x 2), plus 4 multiplies with occlusion; with
/// bounces the same pairs again: three dot products, the blocked fraction (1 + 4), and per pair
/// the reflected flux (3 multiplies) and its lobe (3 channels x 4 FMA); per cell the 12 adds of
/// `y` (steps after the first) and of `x` (the last). In flux form ([`CostInputs::flux_steps`])
/// a step hands the next six rgb fluxes per cell instead of three SH vectors; the arithmetic is
/// the same, split between the sender (the dot products) and the receiver (the lobes).
pub fn propagate(c: &CostInputs) -> PassCost {
    if c.settings.transport == crate::Transport::Sweep {
        return sweep(c);
    }
    let e = &c.elements;
    let s = &c.settings;
    let cells = cells(c);
    let n = s.grid_resolution as u64;
    let pairs = 6 * n * n * (n - 1);
    let (faces, transmittance_per_cell) = match s.propagation {
        PropagationScheme::SixDirection => (1, e.packed_faces),
        PropagationScheme::FiveFace => (5, 15 * e.transmittance),
    };
    let iterations = s.iterations as u64;
    let occluded = if s.geometry_volume { iterations.saturating_sub(1) } else { 0 };
    let bounces = if s.multiple_bounces && s.geometry_volume { occluded } else { 0 };
    let volume = cells * 3;
    // What a step hands the next: three SH vectors per cell, or in flux form six directions'
    // rgb fluxes (one record each).
    let between = if c.flux_steps { cells * 6 } else { volume };
    let textures = if s.dampening { 4 } else { 3 };
    let (mut read, mut written) = (0, 0);
    if iterations > 0 {
        // First step: x in, y out (and in flux form y's fluxes) unless it is also the last.
        read += volume * e.injection_sh;
        if iterations > 1 {
            written += volume * e.propagation_sh;
            if c.flux_steps {
                written += between * e.propagation_sh;
            }
        }
        // Later steps: source and y in, result out (the last writes the sum instead).
        read += iterations.saturating_sub(1) * (between + volume) * e.propagation_sh;
        written += iterations.saturating_sub(2) * between * e.propagation_sh;
        if iterations > 1 {
            read += volume * e.injection_sh;
        }
    } else {
        read += volume * e.injection_sh;
    }
    read += occluded * cells * transmittance_per_cell + bounces * cells * 3 * e.face_albedo;
    if occluded > 0 && s.propagation == PropagationScheme::SixDirection {
        read += cells * 3 * e.transmittance;
        written += cells * e.packed_faces;
    }
    written += volume * e.accumulation_sh + cells * textures * e.volume_texel;
    let per_face = 3 * DOT4 + 3 * 4 * 2;
    let bounce = pairs * (faces * (3 * DOT4 + 1 + 4) + 3 + 3 * 4 * 2);
    let flops = iterations * pairs * faces * per_face
        + occluded * pairs * faces * 4
        + bounces * bounce
        + iterations.saturating_sub(1) * cells * 12
        + iterations.min(1) * cells * 12;
    PassCost { label: "lpv.propagate", bytes_read: read, bytes_written: written, flops }
}

/// `lpv.propagate` with [`crate::Transport::Sweep`] (sweep.wgsl): the sum starts as the injected
/// volume (written by each cell's first visit); every cell is visited once per
/// face of the cube map (six times) with the face's `k^2` bins: it reads its injected SH (3 vectors) and
/// adds to its f32 sum (read and written), and per bin reads the previous slice's state of the
/// bin (12 bytes; the bilinear's four reads are neighbours, counted once) and with the geometry
/// volume the face's unorm16 transmittance (and per visit the four straight-through
/// transmittances of its sideways faces), and writes its own state. Arithmetic per cell and
/// bin: the bilinear (3 channels x 3 lerps x 2), the SH accumulation (3 x 4 FMA x 2), the
/// emission (3 dot products and 3 x 2). Each slice's border of one cell carries every bin's
/// state too (read and written, the bilinear's arithmetic; nothing else). The resolve reads the
/// sum and writes the textures; with the temporal jitter (`Settings::temporal_window`) it also
/// reads the history (its eight trilinear taps neighbours, counted once) and writes it, 3 x 4
/// FMA per tap and 3 x 4 x 2 for the blend, and the sideways transmittances are eight per visit
/// (two faces on each side along each axis).
pub fn sweep(c: &CostInputs) -> PassCost {
    let e = &c.elements;
    let s = &c.settings;
    let cells = cells(c);
    let n = s.grid_resolution as u64;
    let bins = (s.sweep_bins as u64).pow(2);
    let volume = cells * 3;
    let visits = 6 * cells;
    let border_visits = 6 * n * ((n + 2).pow(2) - n * n);
    let textures = if s.dampening { 4 } else { 3 };
    let temporal = s.temporal_window > 0;
    let faces_per_visit = if temporal { 8 } else { 4 };
    let (transmittance, sideways) = if s.geometry_volume { (2, faces_per_visit * e.transmittance) } else { (0, 0) };
    let history = if temporal { volume * e.accumulation_sh } else { 0 };
    let read = visits * (3 * (e.injection_sh + e.accumulation_sh) + sideways)
        + visits * bins * (crate::sweep::STATE_BYTES + transmittance)
        + border_visits * bins * crate::sweep::STATE_BYTES
        + volume * e.accumulation_sh
        + history;
    let written = visits * 3 * e.accumulation_sh
        + (visits + border_visits) * bins * crate::sweep::STATE_BYTES
        + cells * textures * e.volume_texel
        + history;
    let blend = if temporal { cells * (8 * 3 * 4 * 2 + 3 * 4 * 2) } else { 0 };
    let flops = visits * bins * (3 * 3 * 2 + 3 * 4 * 2 + 3 * DOT4 + 3 * 2) + border_visits * bins * 3 * 3 * 2 + blend;
    PassCost { label: "lpv.propagate", bytes_read: read, bytes_written: written, flops }
}

/// `lpv.apply`: every pixel's depth, normal and albedo read once and its radiance written
/// once; the three volume textures read once (and the luminance volume with the dampening), or
/// with [`LookupBasis::Axes`] the irradiance by axis's six slabs instead of the three (the
/// opposite three only for normals off the axes). Arithmetic
/// per pixel: its position (texel_ndc, unprojection), the volume coordinate (3 subtracts, 3
/// divides), the normal's normalization, one irradiance lookup (the coordinate again; three
/// cosine lobes and dot products, 3 x 10, or by axis the first moment's three coefficients, 9,
/// and per channel the blend and the first moment's term over the six slabs, 15; the clamps,
/// 3), the luminance, the albedo product (6); with dampening two luminance lookups with their
/// offset points (3 FMA each; one lobe and dot, 10) and the factor (4).
pub fn apply(c: &CostInputs) -> PassCost {
    let e = &c.elements;
    let pixels = c.width as u64 * c.height as u64;
    let [d, n, a] = c.texels.gbuffer;
    let axes = c.settings.lookup_basis == LookupBasis::Axes && c.settings.transport == Transport::Sweep;
    let textures = if axes { 6 } else { 3 } + c.settings.dampening as u64;
    let read = pixels * (d + n + a) + textures * cells(c) * e.volume_texel;
    let written = pixels * e.indirect_texel;
    let lookup = if axes { 6 + 9 + 3 * 15 + 3 } else { 6 + 3 * (3 + DOT4) + 3 };
    let mut per_pixel = TEXEL_NDC + UNPROJECT + 6 + NORMALIZE3 + lookup + DOT3 + 6;
    if c.settings.dampening {
        per_pixel += 2 * (6 + 3 * 2 + 3 + DOT4) + 4;
    }
    PassCost { label: "lpv.apply", bytes_read: read, bytes_written: written, flops: pixels * per_pixel }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn inputs(settings: Settings) -> CostInputs {
        CostInputs {
            elements: Elements::of(&settings),
            settings,
            rsm_size: 256,
            rsm_count: 1,
            width: 320,
            height: 180,
            texels: InputTexels { rsm: [4, 8, 8], gbuffer: [4, 8, 8] },
            flux_steps: false,
        }
    }

    fn find(costs: &[PassCost], label: &str) -> PassCost {
        *costs.iter().find(|c| c.label == label).unwrap_or_else(|| panic!("{label} missing from {costs:?}"))
    }

    #[test]
    fn propagate_grows_linearly_with_iterations() {
        let propagation = Settings {
            transport: crate::Transport::Propagation,
            lookup_basis: crate::LookupBasis::Sh,
            dampening: true,
            ..Settings::default()
        };
        let at = |iterations| propagate(&inputs(Settings { iterations, ..propagation.clone() }));
        let (c8, c16, c24) = (at(8), at(16), at(24));
        assert_eq!(c16.bytes() - c8.bytes(), c24.bytes() - c16.bytes(), "{c8:?} {c16:?} {c24:?}");
        assert_eq!(c16.flops - c8.flops, c24.flops - c16.flops, "{c8:?} {c16:?} {c24:?}");
        assert!(c16.bytes() > c8.bytes() && c16.flops > c8.flops);
        // An unoccluded middle step reads its source and the first step's result and writes its
        // own: 3 x 3 channels x 8 B (half precision) per cell.
        let paper = |iterations| propagate(&inputs(Settings { iterations, ..Settings::preset(crate::Preset::Paper) }));
        let n3 = 32u64.pow(3);
        assert_eq!(paper(3).bytes() - paper(2).bytes(), n3 * 3 * 3 * 8);
    }

    #[test]
    fn the_sweep_costs_the_same_at_any_iteration_count_and_grows_with_its_bins() {
        let sweep = |k, iterations| propagate(&inputs(Settings { sweep_bins: k, iterations, ..Settings::default() }));
        assert_eq!(sweep(5, 8), sweep(5, 64));
        let (k2, k4) = (sweep(2, 32), sweep(4, 32));
        // Per cell and bin update (six faces of k^2 bins): the state read and written, 12 B each,
        // and the transmittance (unorm16); per border cell of a slice the state alone.
        let (n, n3) = (32u64, 32u64.pow(3));
        let border = 6 * n * ((n + 2).pow(2) - n * n);
        assert_eq!(k4.bytes() - k2.bytes(), 6 * n3 * (16 - 4) * (12 + 12 + 2) + border * (16 - 4) * (12 + 12));
        assert!(k4.flops > 3 * k2.flops);
    }

    #[test]
    fn propagation_element_size_scales_the_traffic() {
        let full = Settings { half_precision_propagation: false, ..Settings::preset(crate::Preset::Paper) };
        let f32_cost = propagate(&inputs(full));
        let f16_cost = propagate(&inputs(Settings::preset(crate::Preset::Paper)));
        assert!(f16_cost.bytes() < f32_cost.bytes() && 2 * f16_cost.bytes() > f32_cost.bytes());
        assert_eq!(f16_cost.flops, f32_cost.flops);
    }

    #[test]
    fn apply_grows_with_the_pixel_count() {
        let small = apply(&inputs(Settings::default()));
        let big = apply(&CostInputs { width: 640, height: 360, ..inputs(Settings::default()) });
        let per_pixel_bytes = 4 + 8 + 8 + 16;
        assert_eq!(big.bytes() - small.bytes(), 3 * 320 * 180 * per_pixel_bytes);
        assert_eq!(big.flops, 4 * small.flops);
    }

    #[test]
    fn disabled_settings_have_no_passes_or_work() {
        let paper = passes(&inputs(Settings::preset(crate::Preset::Paper)));
        let labels: Vec<&str> = paper.iter().map(|c| c.label).collect();
        assert_eq!(labels, ["lpv.downsample", "lpv.inject", "lpv.propagate", "lpv.apply"]);
        let all = passes(&inputs(Settings::default()));
        let labels: Vec<&str> = all.iter().map(|c| c.label).collect();
        assert_eq!(labels, crate::Lpv::PASSES);
        // No iterations: only the resolve is left (the sum and four textures with the dampening).
        let propagation = Settings {
            transport: crate::Transport::Propagation,
            lookup_basis: crate::LookupBasis::Sh,
            dampening: true,
            ..Settings::default()
        };
        let none = propagate(&inputs(Settings { iterations: 0, ..propagation }));
        let n3 = 32u64.pow(3);
        assert_eq!(none.bytes_read, 3 * n3 * 16);
        assert_eq!(none.bytes_written, 3 * n3 * 16 + 4 * n3 * 8);
        assert_eq!(none.flops, 0);
        // No dampening (the default): fewer lookups.
        // The irradiance by axis (the default with the sweep) reads six slabs, two SH bands three
        // textures.
        let sh = apply(&inputs(Settings { lookup_basis: LookupBasis::Sh, ..Settings::default() }));
        let by_axis = apply(&inputs(Settings {
            lookup_basis: LookupBasis::Axes,
            transport: Transport::Sweep,
            ..Settings::default()
        }));
        assert!(by_axis.bytes_read > sh.bytes_read && by_axis.flops > sh.flops);
        let plain = apply(&inputs(Settings::default()));
        assert!(plain.flops < apply(&inputs(Settings { dampening: true, ..Settings::default() })).flops);
        // No temporal jitter: no history read and written.
        let single = propagate(&inputs(Settings { temporal_window: 0, ..Settings::default() }));
        assert!(single.bytes() < find(&all, "lpv.propagate").bytes());
        // Every light counts.
        let two = passes(&CostInputs { rsm_count: 2, ..inputs(Settings::default()) });
        for label in ["lpv.downsample", "lpv.inject"] {
            assert_eq!(find(&two, label).bytes(), 2 * find(&all, label).bytes());
        }
    }
}
