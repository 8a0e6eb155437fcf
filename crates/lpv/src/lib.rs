//! Light Propagation Volumes (Kaplanyan 2009) for wgpu.
//!
//! The technique as a library: it reads a renderer's reflective shadow map and G-buffer and
//! writes an indirect-light texture. One frame is `lpv.downsample -> lpv.inject ->
//! [lpv.geometry_inject -> lpv.geometry_resolve] -> lpv.propagate -> lpv.apply`, each a compute
//! pass (the geometry volume's two when [`Settings::geometry_volume`] is on):
//!
//! ```text
//! let lpv = Lpv::new(&device, &Settings::default(), rsm_size, width, height)?;
//! let bindings = lpv.bind(&device, &[RsmInputs { .. }], &GBufferInputs { .. })?;
//! // every frame:
//! lpv.prepare(&queue, &bindings, &FrameParams { placement, rsms: &[rsm], world_from_clip })?;
//! lpv.encode(&mut encoder, &bindings, timer.as_mut());
//! // lpv.outputs().indirect: radiance to add to the lit image.
//! ```
//!
//! Units, conventions and the derivation of every constant: `docs/technique.md`.

mod apply;
pub mod cascade;
pub mod context;
pub mod cost;
mod downsample;
pub mod finite;
mod geometry;
pub mod grid;
mod inject;
pub mod lights;
mod propagate;
pub mod reference;
pub mod roofline;
pub mod sh;
mod sweep;
pub mod timing;
pub mod util;

pub use apply::{GBufferInputs, INDIRECT_FORMAT};
pub use cascade::{CascadeBindings, CascadeFrame, Cascades};
pub use downsample::{RsmBinding, RsmFrame, RsmInputs};
pub use grid::{GridPlacement, GridUniform};
pub use lights::CachedLight;
pub use propagate::VOLUME_FORMAT;
pub use reference::geometry::OcclusionModel;
pub use reference::PropagationScheme;

use glam::Mat4;

/// Starting points for [`Settings`]; change any field afterwards for a custom configuration.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Preset {
    /// The combination that measured best (docs/results.md): what [`Settings::default`] gives.
    #[default]
    Default,
    /// The 2009 paper's scheme alone: six-direction propagation, no geometry volume, no
    /// dampening, the half-cell normal shift only; for measuring every improvement against it.
    Paper,
}

/// The technique's settings. [`Settings::default`] is [`Preset::Default`], the combination that
/// measured best; [`Preset::Paper`] is the 2009 paper's. Both share the grid (the paper's
/// 32^3) and the iterations (one per cell along an axis: see [`Settings::iterations`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    /// Cells along each axis of the volume. Higher: finer indirect light and less leaking
    /// across thin walls, but memory grows with the cube and light travels fewer metres per
    /// iteration. Default 32, the paper's.
    pub grid_resolution: u32,
    /// Propagation steps; light travels one cell per step. Higher: light reaches farther, cost
    /// grows linearly. Default 32, the default grid's cells per axis, so that light can cross
    /// the volume once; set it with `grid_resolution` (the CLI's `--iterations` defaults to
    /// `--grid`). The paper's 8 suits a volume much larger than the details it lights, one
    /// that follows the camera through a larger world; in a volume fitted to a room it lights
    /// only the 8 cells around each lit surface.
    pub iterations: u32,
    /// VPLs per side after downsampling the RSM (a power-of-two fraction of the RSM size).
    /// Higher: fewer merged surfels and less flicker, more injection work. Default 128.
    pub injection_resolution: u32,
    /// Shift of each VPL along its surfel normal before injection, in cells (N.5.3): moves
    /// the VPL off the wall it lies on so that it does not light itself. Default 0.5.
    pub normal_shift_cells: f32,
    /// Shift of each VPL towards the light that lit it, in cells (N.6.2): a lit surface faces
    /// the light, so this too moves the VPL to the lit side of a thin wall, and further for
    /// surfaces seen at grazing angles, whose normal shift alone leaves the VPL close to the
    /// wall. Higher: less light behind thin walls, VPLs further from their surfaces, and the
    /// light of two lit surfaces moved out of the cells of the corner where they meet. Default
    /// 0: a VPL stands only the normal shift off its surface, and
    /// [`Settings::lookup_surfaces`] keeps a surface from reading the light behind a wall, which
    /// the shift did before; 0.5 was the default until then, and 0 draws the picture better on
    /// seven of eight scenes (docs/results.md, "The surfaces in the cells" and "No light
    /// shift").
    pub light_shift_cells: f32,
    /// How flux moves between cells: the paper's six directions (default: measured better on
    /// every figure of docs/results.md) or the five faces of Kaplanyan and Dachsbacher 2010
    /// (five times the work per neighbour, more flux along surfaces: more self-lighting).
    pub propagation: PropagationScheme,
    /// Fuzzy occlusion (Kaplanyan and Dachsbacher 2010): the surfels of every RSM and of the
    /// G-buffer block the flux that crosses the faces they lie on, from the second propagation
    /// step on. On (default): a fifth of the light through walls, two more passes and a
    /// geometry volume of `(n + 1)^3` cells per source; off: the 2009 paper.
    pub geometry_volume: bool,
    /// How the geometry volume's surfels block light by direction ([`OcclusionModel`]):
    /// [`OcclusionModel::AbsCosine`] (default; Kaplanyan and Dachsbacher 2010: a surface
    /// blocks 3/16 of the light in its own plane, up to 9 % per cell along floors) or
    /// [`OcclusionModel::SquaredCosine`] (exact for a single plane, so light runs along floors
    /// unblocked; measured, docs/results.md "Reach": it lets 1.8x as much light through the
    /// thin wall and carries little more across the Cornell box, so it is not the default).
    pub occlusion_model: OcclusionModel,
    /// Camera texels per geometry-volume surfel along each axis (1 to 16): the G-buffer is read
    /// as one surfel per `n x n` block (its centre texel with the block's footprint); the RSMs
    /// keep one surfel per texel. Higher: `lpv.geometry_inject` reads `n^2` times fewer
    /// texels, the camera's blocking is sampled more coarsely. Default 1: 2 cuts the pass to a
    /// quarter but changes cornell_sun's indirect light by 1.8 % relative MAE against one
    /// surfel per texel (docs/technique.md), more than the 1 % a speed change may; 4 moves its
    /// energy by 2.4 points.
    pub geometry_camera_downsample: u32,
    /// The directional-derivative dampening of the lookup (N.6.3): where the volume's light
    /// grows behind a surface, the part that its gradient says came through the surface is
    /// removed. Off (default; the 2009 paper's plain lookup): with the sweep transport, which
    /// blocks light crossing walls sideways, the thin-wall leak is 0.0034 without it and 0.0012
    /// with it, and with the temporal jitter its half-cell central difference turns the
    /// volume's cell-scale structure into dark blotches (cornell_sun's back wall; the atrium's
    /// indirect MAE 39.8 % off against 42.6 % on, docs/results.md "The picture"). On: the leak
    /// of the propagation transport halves, two more lookups per pixel.
    pub dampening: bool,
    /// Multiple bounces (needs the geometry volume): the flux a face blocks is reflected back
    /// with the albedo of the surfaces on it (from the G-buffer, and from the RSMs where the
    /// light reaches). Off (default): one bounce, what the paper computes and the path-traced
    /// references hold; on: more light in corners and behind occluders, one more gather per
    /// cell and step.
    pub multiple_bounces: bool,
    /// Half-precision storage of the volumes that propagation steps read and write (the
    /// injected volume and the running sum stay f32). On (default): half the bytes per step;
    /// each step's result is rounded to 11 significant bits (relative error at most 2^-11 per
    /// step, docs/technique.md); off: f32 throughout.
    pub half_precision_propagation: bool,
    /// How a propagation step reads its neighbours. [`PropagationKernel::Auto`] (default):
    /// workgroup tiles on GPUs, the plain gather on CPU adapters (lavapipe), where it measured
    /// twice as fast.
    pub propagation_kernel: PropagationKernel,
    /// Where `lpv.apply` reads the volume: this many cells in front of the surface along its
    /// normal (0 to 2). With occlusion the cells whose centres lie behind a surface hold the
    /// light its own blocking stopped, and a lookup at the surface blends them in by where the
    /// surface lies in its cell; half a cell in front (default, the same distance as the VPLs'
    /// normal shift) reads the light on the surface's side (measured in docs/results.md,
    /// "Reach": 0 loses a quarter of the bounce light, 1 reads the lit surfaces' own VPLs).
    /// The paper's 0 in [`Preset::Paper`].
    pub lookup_offset_cells: f32,
    /// Whether `lpv.apply` reads only the cells whose centres lie in front of the surface's plane
    /// (their trilinear weights renormalised; `reference::sample_in_front`). A surface through
    /// the back half of a cell is blocked by that cell's far face, so the cell is dark behind
    /// it and a plain trilinear read half a cell in front blends it half in: how much light a
    /// surface got depended on where it lay in its cell (a wall's light on the floor beside it
    /// fell to 0.55x to 0.7x where the floor crossed the middle of its cells, docs/technique.md
    /// section 5). The cells a turned surface cuts are weighed down as their centres near its
    /// plane (`reference::clear_of_plane`), so the read does not step along the surface. On by
    /// default; off in [`Preset::Paper`] (the paper's plain trilinear lookup).
    pub lookup_in_front: bool,
    /// With [`Settings::lookup_in_front`] and the geometry volume: each cell the lookup reads is
    /// weighed by the transmittance of the surfaces between the lookup point and the cell's
    /// centre, as the geometry volume's surfels place them within their cells (per cell and
    /// axis a plane at their mean position and its coverage; docs/technique.md 5, "The
    /// surfaces between a point and the cells it reads"). A floor within half a cell of a wall
    /// otherwise reads the cells behind the wall, which hold none of the wall's light or the
    /// light of the other side (the foot of a lit wall read 0.02 to 0.32 of `pi L` by where the
    /// corner lay in its cell, 0.32 to 0.38 with it; exact 0.50). On by default; off in
    /// [`Preset::Paper`].
    pub lookup_surfaces: bool,
    /// What `lpv.apply` reads a surface's irradiance from ([`LookupBasis`]). Default
    /// [`LookupBasis::Axes`] with the sweep; [`LookupBasis::Sh`] in [`Preset::Paper`] (the only
    /// one the propagation has).
    pub lookup_basis: LookupBasis,
    /// How light moves through the volume ([`Transport`]). Default [`Transport::Sweep`]
    /// (docs/results.md, "Reach": the only transport that carries the bounce light across a
    /// room; the paper preset keeps the papers' propagation).
    pub transport: Transport,
    /// Bins per cube-face side of [`Transport::Sweep`]: 2, 4 or 6 (`6 k^2` directions). Higher:
    /// finer beams (a single VPL's light reaches cells as `6 k^2` beams; the ray effect shrinks
    /// with `k`), cost grows with `k^2`. Default 4 (96 directions): even, so that no bin runs
    /// exactly along an axis, where its beams would never spread (the bilinear carry of a
    /// zero shift is the identity); measured in docs/results.md, "Reach", against 2 to 6.
    pub sweep_bins: u32,
    /// Temporal jitter of [`Transport::Sweep`] (docs/technique.md, section 4e): each frame
    /// carries every bin's light along one direction sampled within the bin (16 frames cover
    /// each bin's 4 x 4 strata) and the volume the lookup reads is the blend of the frames, so
    /// the beams of the bins' directions (the ray effect) fill in. This is the blend's time
    /// constant in frames while the scene changes: a light, the camera or the volume that moves
    /// reaches 90 % of its new light within `ln 0.1 / ln(1 - 1 / window)` frames (22 at the
    /// default 10); a still scene then averages every frame (up to 256). Higher: less flicker
    /// while things move, slower to follow them. 0: no jitter and no history (each frame
    /// alone, with its ray effect: what CPU references of one frame compare against).
    pub temporal_window: u32,
    /// Nested cascades (N.6.4), 1 to [`MAX_CASCADES`]: volumes of `grid_resolution^3` cells,
    /// each with twice the cell size of the one inside it, placed by the caller
    /// ([`cascade::place`] gives the renderer's rule) and combined by [`Cascades`]. Higher:
    /// finer light near the camera and a larger reach, each cascade costs about one volume
    /// (its coarser ones a second transport: docs/technique.md, section 6b). Default 1.
    pub cascades: u32,
    /// Width (in the cascade's own cells) of the band inside each inner cascade's border over
    /// which the next coarser cascade takes over (a smoothstep), beginning
    /// [`cascade::BORDER_CELLS`] inside the border. Higher: smoother seams, less of each inner
    /// cascade used at its full weight. Default 2.
    pub cascade_blend_cells: f32,
    /// The radius-to-cell rule of the many-light cache (N.5.6.1): a point light whose range is
    /// at most this many cells of the finest volume is cached in the volume
    /// ([`Lpv::set_cached_lights`]; no shadow, no RSM, its light projected to SH in the cells it
    /// reaches), the others are lit as deferred lights. 0 to [`lights::MAX_RANGE_CELLS`].
    /// Higher: more lights cost nothing per pixel, and their light is blurred over more cells
    /// of the two-band volume. Default 2, the most the cache holds (measured, docs/results.md
    /// "Many lights": two-cell lights keep their light on the mean over where they lie in their
    /// cells, lights of a cell or less 0.45 to 1.14 of it by place, so caching only smaller ones
    /// gains nothing).
    pub light_cache_cells: f32,
}

/// The longest [`Settings::temporal_window`]: frames.
pub const MAX_TEMPORAL_WINDOW: u32 = 256;

/// The most nested cascades [`Settings::cascades`] allows.
pub const MAX_CASCADES: u32 = cascade::MAX_CASCADES as u32;

/// What `lpv.apply` reads a surface's irradiance from (docs/technique.md, "The irradiance by
/// axis").
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum LookupBasis {
    /// The volume's two SH bands, convolved with the clamped cosine (the papers' lookup). In
    /// two bands the cosine's ringing makes light that leaves a surface read as negative
    /// irradiance on it: a lit surface's own VPLs darken it.
    #[default]
    Sh,
    /// The irradiance on the six axis normals, summed by [`Transport::Sweep`] from its bins'
    /// radiance with the exact clamped cosine (the ambient cube), blended by the squares of the
    /// normal's components with the term of its first moment (`reference::axis_irradiance`).
    /// Exact on axis normals for the bins' light and on every normal for radiance linear in
    /// direction, never negative; light leaving a surface adds nothing to it. The sweep's only.
    Axes,
}

/// How light moves through the volume from the injected cells (docs/technique.md).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Transport {
    /// The papers' iterative propagation: [`Settings::iterations`] steps of
    /// [`Settings::propagation`], every step re-emitting what crossed a face as a cosine lobe.
    /// In two SH bands that is a diffusion (docs/results.md, "Reach"): light piles up near its
    /// sources and fades within a few cells.
    #[default]
    Propagation,
    /// A sweep along `6 k^2` direction bins ([`Settings::sweep_bins`]): each bin's radiance
    /// is carried slice by slice through the whole volume along its direction, as rays are, and
    /// occluded by the geometry volume in that direction. No iteration count (light crosses the
    /// volume in one sweep of `3 n` slices); no multiple bounces.
    Sweep,
}

/// How `lpv.propagate` reads a cell's six neighbours; the results are the same.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum PropagationKernel {
    /// [`PropagationKernel::Gather`] on adapters of `wgpu::DeviceType::Cpu`, else
    /// [`PropagationKernel::Tiled`].
    #[default]
    Auto,
    /// A workgroup loads its cells and a one-cell halo into workgroup memory once and every
    /// thread gathers from there: each source vector leaves memory once per workgroup instead of
    /// up to seven times.
    Tiled,
    /// Every thread reads its neighbours from the storage buffer (and the caches).
    Gather,
}

impl Default for Settings {
    fn default() -> Self {
        Self::preset(Preset::Default)
    }
}

impl Settings {
    pub fn preset(preset: Preset) -> Self {
        let paper = Self {
            grid_resolution: 32,
            iterations: 32,
            injection_resolution: 128,
            normal_shift_cells: 0.5,
            light_shift_cells: 0.0,
            propagation: PropagationScheme::SixDirection,
            geometry_volume: false,
            occlusion_model: OcclusionModel::AbsCosine,
            geometry_camera_downsample: 1,
            dampening: false,
            multiple_bounces: false,
            half_precision_propagation: true,
            propagation_kernel: PropagationKernel::Auto,
            transport: Transport::Propagation,
            sweep_bins: 4,
            temporal_window: 0,
            lookup_offset_cells: 0.0,
            lookup_in_front: false,
            lookup_surfaces: false,
            lookup_basis: LookupBasis::Sh,
            cascades: 1,
            cascade_blend_cells: 2.0,
            light_cache_cells: 2.0,
        };
        match preset {
            Preset::Paper => paper,
            Preset::Default => Self {
                geometry_volume: true,
                transport: Transport::Sweep,
                sweep_bins: 4,
                temporal_window: 10,
                lookup_offset_cells: 0.5,
                lookup_in_front: true,
                lookup_surfaces: true,
                lookup_basis: LookupBasis::Axes,
                ..paper
            },
        }
    }
}

impl Settings {
    /// Whether `lpv.apply` reads the surfaces in the cells ([`Settings::lookup_surfaces`]): only
    /// the lookup in front weighs its cells by them, and only the geometry volume places them.
    /// `lpv.geometry_inject` sums them and `lpv.geometry_resolve` writes them only then.
    pub fn reads_surfaces(&self) -> bool {
        self.lookup_surfaces && self.lookup_in_front && self.geometry_volume
    }

    /// How `lpv.apply` reads the volume, for the CPU reference
    /// (`reference::indirect_radiance_with`).
    pub fn lookup_rule(&self) -> reference::LookupRule {
        reference::LookupRule {
            offset_cells: self.lookup_offset_cells as f64,
            in_front: self.lookup_in_front,
            dampening: self.dampening,
        }
    }

    /// Checks every setting against its allowed range, without a GPU (what [`Lpv::new`] does
    /// first; the adapter's limits come after, in [`Lpv::check_limits`]). Each error names the
    /// setting and its range.
    pub fn validate(&self) -> Result<(), LpvError> {
        if !(2..=256).contains(&self.grid_resolution) {
            return Err(LpvError::GridResolution(self.grid_resolution));
        }
        if self.iterations > 4096 {
            return Err(LpvError::Iterations { iterations: self.iterations });
        }
        if self.multiple_bounces && !self.geometry_volume {
            return Err(LpvError::BouncesNeedGeometry);
        }
        if !(2..=reference::sweep::MAX_BINS_PER_SIDE).contains(&self.sweep_bins) || !self.sweep_bins.is_multiple_of(2) {
            return Err(LpvError::SweepBins(self.sweep_bins));
        }
        if self.multiple_bounces && self.transport == Transport::Sweep {
            return Err(LpvError::SweepBounces);
        }
        if self.lookup_basis == LookupBasis::Axes && self.transport != Transport::Sweep {
            return Err(LpvError::AxesNeedSweep);
        }
        if self.temporal_window > MAX_TEMPORAL_WINDOW {
            return Err(LpvError::TemporalWindow(self.temporal_window));
        }
        if !(1..=16).contains(&self.geometry_camera_downsample) {
            return Err(LpvError::CameraDownsample(self.geometry_camera_downsample));
        }
        let inj = self.injection_resolution;
        if !(1..=4096).contains(&inj) || !inj.is_power_of_two() {
            return Err(LpvError::InjectionResolution(inj));
        }
        if !(1..=MAX_CASCADES).contains(&self.cascades) {
            return Err(LpvError::Cascades(self.cascades));
        }
        // The band and the border inside it must leave an inner cascade a core of full weight;
        // a quarter of the grid leaves at least half of it (checked only where cascades nest).
        let most_band = (self.grid_resolution as f32 / 4.0).max(0.5);
        let band = self.cascade_blend_cells;
        if !(band >= 0.5 && (band <= most_band || self.cascades == 1) && band.is_finite()) {
            return Err(LpvError::CascadeBlend { cells: band, max: most_band });
        }
        if !(0.0..=2.0).contains(&self.lookup_offset_cells) {
            return Err(LpvError::LookupOffset(self.lookup_offset_cells));
        }
        if !(0.0..=lights::MAX_RANGE_CELLS).contains(&self.light_cache_cells) {
            return Err(LpvError::LightCacheCells(self.light_cache_cells));
        }
        for (what, value) in [("normal shift", self.normal_shift_cells), ("light shift", self.light_shift_cells)] {
            if !value.is_finite() {
                return Err(LpvError::Shift { what, value });
            }
        }
        Ok(())
    }

    /// Bins per face side whose transmittance `lpv.geometry_resolve` writes: the sweep's with the
    /// geometry volume, else 0 (nothing reads them).
    pub(crate) fn occluded_sweep_bins(&self) -> u32 {
        if self.transport == Transport::Sweep && self.geometry_volume {
            self.sweep_bins
        } else {
            0
        }
    }

    /// How the propagation steps are specialised on an adapter of `device_type`.
    fn propagate_config(&self, device_type: wgpu::DeviceType) -> propagate::PropagateConfig {
        propagate::PropagateConfig {
            scheme: self.propagation,
            occlusion: self.geometry_volume,
            bounces: self.multiple_bounces,
            half: self.half_precision_propagation,
            luminance: self.dampening,
            tiled: match self.propagation_kernel {
                PropagationKernel::Auto => device_type != wgpu::DeviceType::Cpu,
                PropagationKernel::Tiled => true,
                PropagationKernel::Gather => false,
            },
        }
    }
}

/// One GPU resource the technique allocates, with the size the adapter's limits bound.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Allocation {
    /// A buffer bound whole as storage: at most `max_storage_buffer_binding_size` and
    /// `max_buffer_size`.
    Buffer { label: &'static str, bytes: u64 },
    /// A 2D texture: each side at most `max_texture_dimension_2d`.
    Texture2d { label: &'static str, width: u32, height: u32 },
    /// A 3D texture of `side^3` texels: at most `max_texture_dimension_3d`.
    Texture3d { label: &'static str, side: u32 },
}

/// Bytes of one f32 SH volume of three channels (`lpv.volume.a` and the accumulation).
fn sh_volume_bytes(n: u32) -> u64 {
    3 * 16 * (n as u64).pow(3)
}

/// Bytes of the sweep's sum: the SH volume, then its irradiance by axis (six rgb(a) f32 slots
/// per cell, sweep.wgsl `CUBE_SLOTS`). The propagation's sum is the SH volume alone.
fn accum_bytes(n: u32) -> u64 {
    sh_volume_bytes(n) + 6 * 16 * (n as u64).pow(3)
}

/// Bytes of a per-cell f32 buffer of `per_cell` values (transmittance, face albedo) over
/// `(n + 1)^3` cells: the last layer along each axis holds the volume's plus boundary faces.
fn face_buffer_bytes(n: u32, per_cell: u64) -> u64 {
    4 * per_cell * (n as u64 + 1).pow(3)
}

#[derive(Debug, thiserror::Error)]
pub enum LpvError {
    #[error("grid resolution {0} is out of range (2 to 256)")]
    GridResolution(u32),
    #[error("{iterations} propagation iterations is out of range (0 to 4096)")]
    Iterations { iterations: u32 },
    #[error("RSM size {rsm} is not the injection resolution {injection} times a power of two")]
    RsmSize { rsm: u32, injection: u32 },
    #[error("RSM size {rsm} is out of range (at most the adapter's {max} texels per side)")]
    RsmTooLarge { rsm: u32, max: u32 },
    #[error(
        "grid resolution {n} needs {bytes} bytes in one storage buffer ({label}), more than the adapter's {max}; {}",
        match largest { Some(m) => format!("the largest grid resolution these settings fit is {m}"), None => "no grid fits".into() }
    )]
    BufferTooLarge { n: u32, label: &'static str, bytes: u64, max: u64, largest: Option<u32> },
    #[error("grid resolution {n} exceeds the adapter's 3D texture limit of {max} texels per side")]
    Texture3d { n: u32, max: u32 },
    #[error("output size {width}x{height} is out of range (1 to {max})")]
    OutputSize { width: u32, height: u32, max: u32 },
    #[error("placement resolution {got} does not match the volume's {want}")]
    PlacementResolution { got: u32, want: u32 },
    #[error("placement is not finite or has a non-positive cell size ({0:?})")]
    Placement(GridPlacement),
    #[error("{frames} RSM frames given for {bound} bound RSMs")]
    RsmCount { frames: usize, bound: usize },
    #[error("{what} {value} cells is out of range (a finite number of cells)")]
    Shift { what: &'static str, value: f32 },
    #[error("multiple bounces need the geometry volume (it is what reflects the light)")]
    BouncesNeedGeometry,
    #[error("lookup offset {0} cells is out of range (0 to 2)")]
    LookupOffset(f32),
    #[error("sweep bins {0} per cube-face side is out of range (2, 4 or 6: an odd count has a bin along each axis, whose beams never spread)")]
    SweepBins(u32),
    #[error("multiple bounces need the propagation transport (the sweep carries one bounce)")]
    SweepBounces,
    #[error("lookup basis axes needs the sweep transport (the irradiance by axis is summed from its bins; the propagation has the SH lookup only)")]
    AxesNeedSweep,
    #[error("temporal window {0} frames is out of range (0 to 256; 0 turns the sweep's jitter off)")]
    TemporalWindow(u32),
    #[error("{0} cascades is out of range (1 to {MAX_CASCADES})")]
    Cascades(u32),
    #[error("cascade blend band {cells} cells is out of range (0.5 to {max}, a quarter of the grid)")]
    CascadeBlend { cells: f32, max: f32 },
    #[error("Lpv::new makes one volume; {0} cascades need lpv::Cascades")]
    UseCascades(u32),
    #[error("{got} cascade placements or RSM frame sets given for {want} cascades")]
    CascadeCount { got: usize, want: usize },
    #[error("geometry camera downsample {0} is out of range (1 to 16)")]
    CameraDownsample(u32),
    #[error("injection resolution {0} is out of range (a power of two from 1 to 4096)")]
    InjectionResolution(u32),
    #[error("RSM {index} is {side} texels per side; RSMs must be square, the largest RSM size {largest} over a power of two, and at least {smallest} (one VPL)")]
    RsmSide { index: usize, side: u32, largest: u32, smallest: u32 },
    #[error("light cache rule {0} cells is out of range (0 to {max})", max = lights::MAX_RANGE_CELLS)]
    LightCacheCells(f32),
    #[error("cached light {index} is unusable: the volume caches point lights with a finite position, a finite non-negative intensity and a finite positive range (spot lights and lights without a range are drawn as deferred lights)")]
    CachedLight { index: usize },
    #[error("{count} cached lights need {bytes} bytes in one storage buffer, more than the adapter's {max}")]
    TooManyCachedLights { count: usize, bytes: u64, max: u64 },
    #[error("a cached light's range {range} m is more than {max_cells} cells of {cell} m: its light would not fit the cells it is injected into; light it as a deferred light")]
    CachedLightRange { range: f32, cell: f32, max_cells: f32 },
}

/// What changes from frame to frame.
#[derive(Clone, Copy, Debug)]
pub struct FrameParams<'a> {
    pub placement: GridPlacement,
    /// One per RSM bound in [`LpvBindings`], in the same order.
    pub rsms: &'a [RsmFrame],
    /// Inverse of the camera's view-projection (clip depth 0..1) for the G-buffer.
    pub world_from_clip: Mat4,
}

impl FrameParams<'_> {
    /// Every value of the frame that the volume's light depends on but its placement: the
    /// lights (direction or position, irradiance, texel area) and the camera (whose surfels
    /// block light). Not the RSMs' windows, which follow the placement: on a snapped lattice
    /// they hold the same surfels where they overlap.
    fn key(&self) -> Vec<f32> {
        let mut key: Vec<f32> = self.world_from_clip.to_cols_array().to_vec();
        for r in self.rsms {
            key.extend(r.light.to_array());
            key.extend(r.irradiance.to_array());
            key.push(r.flux_scale);
        }
        key
    }
}

/// Bind groups that tie the volume to one set of renderer textures; remake after a resize.
pub struct LpvBindings {
    /// Per RSM, its chain's index and its binding.
    rsms: Vec<(usize, RsmBinding)>,
    apply: wgpu::BindGroup,
    /// Sources: the RSMs in order, then the G-buffer.
    geometry: Option<geometry::GeometryBinding>,
    /// The bound textures' texel sizes, for [`Lpv::pass_costs`].
    texels: cost::InputTexels,
}

impl LpvBindings {
    /// Bytes of GPU memory held by the bindings (the geometry volume and its uniforms).
    pub fn gpu_bytes(&self) -> u64 {
        self.geometry.as_ref().map_or(0, |g| g.gpu_bytes())
    }

    /// The geometry volume, `[source][cell][6]` i32 (sources: the RSMs, then the G-buffer;
    /// `(n + 1)^3` cells each) followed by the albedo volume, `[cell][4]` i32
    /// (`sum albedo A, sum A` over all sources; zero without [`Settings::multiple_bounces`], which alone reads it), when [`Settings::geometry_volume`] is on. Fixed
    /// point in units of [`LpvBindings::geometry_volume_unit`] cell cross-sections.
    pub fn geometry_volume(&self) -> Option<&wgpu::Buffer> {
        self.geometry.as_ref().map(|g| g.volume())
    }

    /// One unit of [`LpvBindings::geometry_volume`] in cell cross-sections, `2^-k`, the finest
    /// at which no cell can overflow (`reference::geometry::fixed_point_unit`).
    pub fn geometry_volume_unit(&self) -> Option<f64> {
        self.geometry.as_ref().map(|g| g.unit())
    }
}

/// What the technique writes each frame.
pub struct LpvOutputs<'a> {
    /// `INDIRECT_FORMAT`, the output size: indirect radiance to add to the lit image.
    pub indirect: &'a wgpu::TextureView,
    /// The accumulated volume, R, G and B: `VOLUME_FORMAT` 3D textures of `grid_resolution^3`
    /// texels holding each cell's SH intensity over its cross-section `h^2` (its radiance,
    /// W m^-2 sr^-1, which stays in half precision's range at any cell size),
    /// `[Y0,0, Y1,-1, Y1,0, Y1,1]` in `xyzw`.
    pub volume: [&'a wgpu::TextureView; 3],
    /// The Rec. 709 luminance of `volume`, same layout, when [`Settings::dampening`] is on
    /// (a single texel otherwise).
    pub luminance: &'a wgpu::TextureView,
}

/// One light propagation volume and the passes that fill and apply it.
pub struct Lpv {
    settings: Settings,
    /// The largest RSM side bound RSMs may have (`Lpv::new`'s `rsm_size`).
    rsm_size: u32,
    /// Per RSM side `rsm_size >> k`, its downsampling chain and injections, made when an RSM
    /// of that side is first bound (`k = 0` at once).
    chains: Vec<std::sync::OnceLock<Chain>>,
    transport: TransportPass,
    geometry: geometry::Geometry,
    /// `[cell][axis][k^2]` unorm16 over `(n + 1)^3` cells: the sweep bins' transmittance, written by
    /// `lpv.geometry_resolve` (one texel without the sweep).
    bin_transmittance: wgpu::Buffer,
    /// `[cell][axis][5]` f32 over `(n + 1)^3` cells, written by `lpv.geometry_resolve`, read
    /// by `lpv.propagate`.
    transmittance: wgpu::Buffer,
    /// `[cell][axis]` rgba f32 over `(n + 1)^3` cells, written by `lpv.geometry_resolve`, read
    /// by `lpv.propagate`.
    face_albedo: wgpu::Buffer,
    /// `[cell][axis]` pack2x16unorm(plane, coverage) over `n^3` cells: the surfaces in the
    /// cells, written by `lpv.geometry_resolve`, read by `lpv.apply` with
    /// [`Settings::lookup_surfaces`] (zero without the geometry volume).
    surfaces: wgpu::Buffer,
    apply: apply::Apply,
    /// Ping-pong propagation buffers (`a` also receives injection) and the accumulation.
    a: wgpu::Buffer,
    accum: wgpu::Buffer,
    buffer_bytes: u64,
    /// R, G, B and the luminance volume.
    volume: [wgpu::Texture; 5],
    volume_views: [wgpu::TextureView; 5],
    /// A coarser cascade's second volume (`reference::cascade`).
    ring: Option<Ring>,
    /// Small point lights cached in the volume ([`Lpv::set_cached_lights`]); built on first use.
    lights: Option<CachedLights>,
    /// The list the cached lights hold ([`Lpv::set_cached_lights`]); `None` after a refused
    /// one, which may have left the old lights in place.
    cached_list: Option<Vec<lights::CachedLight>>,
    /// What the last frame's light depended on ([`FrameParams::key`]), to tell the sweep's
    /// history whether the scene changed.
    last_frame: std::sync::Mutex<Option<Vec<f32>>>,
    /// [`Lpv::reset_history`] was called: the next frame starts a new history.
    reset: std::sync::atomic::AtomicBool,
    /// [`Lpv::note_change`] was called: the next frame's light differs from the last's.
    noted_change: std::sync::atomic::AtomicBool,
}

/// The cached lights of one volume: their buffer and the pass over the main and ring volumes.
struct CachedLights {
    buffer: wgpu::Buffer,
    count: u32,
    /// The largest range (m), checked against the cell size in every [`Lpv::prepare`].
    max_range: f32,
    main: lights::LightPass,
    ring: Option<lights::LightPass>,
}

/// The buffers and textures of one transported volume: the injected SH (`a`), the sum
/// (`accum`) and the resolved R, G, B and luminance textures.
struct VolumeSet {
    a: wgpu::Buffer,
    accum: wgpu::Buffer,
    volume: [wgpu::Texture; 5],
    views: [wgpu::TextureView; 5],
}

impl VolumeSet {
    /// Labels `{prefix}.a`, `{prefix}.accum`, `{prefix}.r` and so on.
    fn new(device: &wgpu::Device, settings: &Settings, prefix: &str) -> Self {
        let n = settings.grid_resolution;
        let buffer = |name: &str| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(&format!("{prefix}.{name}")),
                size: if name == "accum" && settings.transport == Transport::Sweep {
                    accum_bytes(n)
                } else {
                    sh_volume_bytes(n)
                },
                usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::COPY_SRC,
                mapped_at_creation: false,
            })
        };
        let (a, accum) = (buffer("a"), buffer("accum"));
        let luminance_size = if settings.dampening { n } else { 1 };
        // The sweep's irradiance by axis: six slabs of n cells along z (a texel without it).
        let cube = if settings.transport == Transport::Sweep { n } else { 1 };
        let volume = ["r", "g", "b", "luminance", "cube"].map(|c| {
            let size = match c {
                "luminance" => (luminance_size, luminance_size, luminance_size),
                "cube" => (cube, cube, 6 * cube),
                _ => (n, n, n),
            };
            let dim = wgpu::TextureDimension::D3;
            util::storage_texture_target_dim(device, &format!("{prefix}.{c}"), size, VOLUME_FORMAT, dim)
        });
        let views = [0, 1, 2, 3, 4].map(|i| volume[i].create_view(&Default::default()));
        Self { a, accum, volume, views }
    }

    fn gpu_bytes(&self) -> u64 {
        self.a.size() + self.accum.size() + self.volume.iter().map(util::texture_bytes).sum::<u64>()
    }
}

/// A coarser cascade's ring volume `D_c`: the VPLs outside the next finer cascade, injected and
/// carried like the main volume through the same occluders.
struct Ring {
    set: VolumeSet,
    transport: TransportPass,
}

/// The downsampling of the RSMs of one side and the injections that read its VPL images (into
/// the main volume and the ring's): RSMs of one side share it, one after another.
struct Chain {
    downsample: downsample::Downsample,
    inject: inject::Inject,
    ring_inject: Option<inject::Inject>,
}

/// What `lpv.propagate` runs ([`Settings::transport`]).
enum TransportPass {
    Propagate(propagate::Propagate),
    Sweep(sweep::Sweep),
}

/// The face buffers `lpv.geometry_resolve` writes and the transports read.
struct Faces<'a> {
    bins: &'a wgpu::Buffer,
    transmittance: &'a wgpu::Buffer,
    albedo: &'a wgpu::Buffer,
}

impl TransportPass {
    /// The transport of `settings` from `volume.0` (injected) into `volume.1` (the sum) and
    /// `volume.2` (the resolved textures).
    fn new(
        device: &wgpu::Device,
        settings: &Settings,
        volume: (&wgpu::Buffer, &wgpu::Buffer, &[wgpu::TextureView; 5]),
        faces: &Faces,
    ) -> Self {
        let (a, accum, views) = volume;
        let n = settings.grid_resolution;
        match settings.transport {
            Transport::Propagation => Self::Propagate(propagate::Propagate::new(
                device,
                n,
                settings.propagate_config(device.adapter_info().device_type),
                a,
                accum,
                views,
                faces.transmittance,
                faces.albedo,
            )),
            Transport::Sweep => Self::Sweep(sweep::Sweep::new(
                device,
                n,
                settings.sweep_bins,
                settings.temporal_window,
                settings.geometry_volume,
                settings.dampening,
                a,
                accum,
                views,
                faces.bins,
                faces.transmittance,
            )),
        }
    }

    /// `changed`, `reset`: see [`sweep::Sweep::prepare`] (the propagation keeps no history).
    fn prepare(&self, queue: &wgpu::Queue, grid: GridUniform, changed: bool, reset: bool) {
        match self {
            Self::Propagate(p) => p.prepare(queue, grid),
            Self::Sweep(s) => s.prepare(queue, grid, changed, reset),
        }
    }

    /// [`sweep::Sweep::history_frames`]; 0 for the propagation.
    fn history_frames(&self) -> u32 {
        match self {
            Self::Propagate(_) => 0,
            Self::Sweep(s) => s.history_frames(),
        }
    }

    fn dispatch(&self, pass: &mut wgpu::ComputePass, iterations: u32) {
        match self {
            Self::Propagate(p) => p.dispatch(pass, iterations),
            Self::Sweep(s) => s.dispatch(pass),
        }
    }

    /// The sweep's resolves once more after the cached lights added to the sum: the SH's when
    /// it blends with a history (it reads the history the last frame wrote, so running it twice
    /// writes the same), the irradiance by axis's always (the lights' resolve writes the SH
    /// textures only).
    fn resolve_history(&self, pass: &mut wgpu::ComputePass) {
        if let Self::Sweep(s) = self {
            s.dispatch_resolve_after_lights(pass);
        }
    }

    fn gpu_bytes(&self) -> u64 {
        match self {
            Self::Propagate(p) => p.gpu_bytes(),
            Self::Sweep(s) => s.gpu_bytes(),
        }
    }
}

/// Bytes of the sweep bins' transmittance (a placeholder texel when nothing reads it).
fn bin_transmittance_bytes(s: &Settings) -> u64 {
    match s.occluded_sweep_bins() {
        0 => 4,
        k => sweep::transmittance_bytes(s.grid_resolution, k),
    }
}

impl Lpv {
    /// Timing labels of the passes, in the order they run.
    pub const PASSES: [&'static str; 6] =
        ["lpv.downsample", "lpv.inject", "lpv.geometry_inject", "lpv.geometry_resolve", "lpv.propagate", "lpv.apply"];

    /// One volume ([`Settings::cascades`] must be 1: nested cascades are [`Cascades`]).
    pub fn new(
        device: &wgpu::Device,
        settings: &Settings,
        rsm_size: u32,
        width: u32,
        height: u32,
    ) -> Result<Self, LpvError> {
        settings.validate()?;
        if settings.cascades != 1 {
            return Err(LpvError::UseCascades(settings.cascades));
        }
        Self::level(device, settings, rsm_size, width, height, false)
    }

    /// One cascade of [`Cascades`]; `ring`: it also carries a ring volume (every cascade but the
    /// finest).
    pub(crate) fn level(
        device: &wgpu::Device,
        settings: &Settings,
        rsm_size: u32,
        width: u32,
        height: u32,
        ring: bool,
    ) -> Result<Self, LpvError> {
        settings.validate()?;
        Self::check_limits(device, settings, rsm_size, width, height, 1)?;
        let n = settings.grid_resolution;
        let bytes = sh_volume_bytes(n);
        let VolumeSet { a, accum, volume, views: volume_views } = VolumeSet::new(device, settings, "lpv.volume");
        let face_buffer = |label: &str, per_cell: u64| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: face_buffer_bytes(n, per_cell),
                usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            })
        };
        let transmittance = face_buffer("lpv.geometry.transmittance", geometry::TRANSMITTANCE_PER_CELL);
        let face_albedo = face_buffer("lpv.geometry.face_albedo", geometry::FACE_ALBEDO_PER_CELL);
        let bin_transmittance = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("lpv.geometry.bin_transmittance"),
            size: bin_transmittance_bytes(settings),
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let surfaces = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("lpv.geometry.surfaces"),
            size: geometry::Geometry::surfaces_bytes(n),
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let faces = Faces { bins: &bin_transmittance, transmittance: &transmittance, albedo: &face_albedo };
        let transport = TransportPass::new(device, settings, (&a, &accum, &volume_views), &faces);
        let ring = ring.then(|| {
            let set = VolumeSet::new(device, settings, "lpv.ring");
            let transport = TransportPass::new(device, settings, (&set.a, &set.accum, &set.views), &faces);
            Ring { set, transport }
        });
        let geometry = geometry::Geometry::new(
            device,
            n,
            settings.occlusion_model,
            settings.occluded_sweep_bins(),
            settings.reads_surfaces(),
        );
        let apply = apply::Apply::new(
            device,
            width,
            height,
            apply::ApplyRule {
                dampening: settings.dampening,
                lookup_offset: settings.lookup_offset_cells,
                in_front: settings.lookup_in_front,
                cascaded: settings.cascades > 1,
                axes: settings.lookup_basis == LookupBasis::Axes,
                surfaces: settings.reads_surfaces(),
            },
        );
        // Sides rsm_size >> k down to one VPL: injection_resolution >> k >= 1.
        let levels = settings.injection_resolution.trailing_zeros() as usize + 1;
        let lpv = Self {
            settings: settings.clone(),
            rsm_size,
            chains: (0..levels).map(|_| std::sync::OnceLock::new()).collect(),
            transport,
            geometry,
            bin_transmittance,
            transmittance,
            face_albedo,
            surfaces,
            apply,
            a,
            accum,
            buffer_bytes: 2 * bytes,
            volume,
            volume_views,
            ring,
            lights: None,
            last_frame: std::sync::Mutex::new(None),
            reset: std::sync::atomic::AtomicBool::new(false),
            noted_change: std::sync::atomic::AtomicBool::new(false),
            cached_list: Some(Vec::new()),
        };
        let first = lpv.make_chain(device, 0);
        let _ = lpv.chains[0].set(first);
        Ok(lpv)
    }

    /// The chain of RSM side `rsm_size >> k`.
    fn make_chain(&self, device: &wgpu::Device, k: usize) -> Chain {
        let side = self.rsm_size >> k;
        let downsample = downsample::Downsample::new(device, side, self.settings.injection_resolution >> k);
        let inject = inject::Inject::new(device, downsample.output(), &self.a);
        let ring_inject = self.ring.as_ref().map(|r| inject::Inject::new(device, downsample.output(), &r.set.a));
        Chain { downsample, inject, ring_inject }
    }

    /// The chain index of an RSM of `side` texels: `rsm_size` over a power of two, at least
    /// the downsampling factor (one VPL).
    fn chain_index(&self, index: usize, side: u32) -> Result<usize, LpvError> {
        let factor = self.rsm_size / self.settings.injection_resolution;
        let ok = side <= self.rsm_size
            && side >= factor
            && self.rsm_size.is_multiple_of(side)
            && (self.rsm_size / side).is_power_of_two();
        if !ok {
            return Err(LpvError::RsmSide { index, side, largest: self.rsm_size, smallest: factor });
        }
        Ok((self.rsm_size / side).trailing_zeros() as usize)
    }

    /// The chains made so far.
    fn chains(&self) -> impl Iterator<Item = &Chain> {
        self.chains.iter().filter_map(|c| c.get())
    }

    /// Every buffer and texture that [`Lpv::new`] and [`Lpv::bind`] allocate for `settings` on
    /// an adapter of `device_type`, with `rsm_count` RSMs bound: the list that
    /// [`Lpv::check_limits`] checks. Sizes come from the same functions the allocations use.
    pub fn allocations(
        settings: &Settings,
        device_type: wgpu::DeviceType,
        rsm_size: u32,
        width: u32,
        height: u32,
        rsm_count: usize,
    ) -> Vec<Allocation> {
        let n = settings.grid_resolution;
        let config = settings.propagate_config(device_type);
        let mut list = vec![
            Allocation::Buffer { label: "lpv.volume.a", bytes: sh_volume_bytes(n) },
            Allocation::Buffer { label: "lpv.volume.accum", bytes: sh_volume_bytes(n) },
            Allocation::Buffer {
                label: "lpv.geometry.transmittance",
                bytes: face_buffer_bytes(n, geometry::TRANSMITTANCE_PER_CELL),
            },
            Allocation::Buffer {
                label: "lpv.geometry.face_albedo",
                bytes: face_buffer_bytes(n, geometry::FACE_ALBEDO_PER_CELL),
            },
            Allocation::Buffer { label: "lpv.geometry.surfaces", bytes: geometry::Geometry::surfaces_bytes(n) },
            Allocation::Texture3d { label: "lpv.volume.r/g/b/luminance", side: n },
            Allocation::Texture2d { label: "lpv.indirect", width, height },
            Allocation::Texture2d { label: "lpv.vpl", width: rsm_size, height: rsm_size },
        ];
        match settings.transport {
            Transport::Propagation => list.extend(
                propagate::buffer_bytes(n, config)
                    .into_iter()
                    .map(|(label, bytes)| Allocation::Buffer { label, bytes }),
            ),
            Transport::Sweep => {
                let state = sweep::state_bytes(n, settings.sweep_bins);
                list.push(Allocation::Buffer { label: "lpv.sweep.state.x/y", bytes: state });
                let history = sweep::history_bytes(n, settings.temporal_window);
                list.push(Allocation::Buffer { label: "lpv.sweep.history.x/y", bytes: history });
            }
        }
        list.push(Allocation::Buffer {
            label: "lpv.geometry.bin_transmittance",
            bytes: bin_transmittance_bytes(settings),
        });
        if settings.geometry_volume {
            list.push(Allocation::Buffer {
                label: "lpv.geometry.volume",
                bytes: geometry::Geometry::volume_bytes(n, rsm_count + 1),
            });
        }
        list
    }

    /// Checks [`Lpv::allocations`] against `device`'s limits, so that settings the adapter
    /// cannot hold give an [`LpvError`] before anything is allocated, never a validation error.
    pub fn check_limits(
        device: &wgpu::Device,
        settings: &Settings,
        rsm_size: u32,
        width: u32,
        height: u32,
        rsm_count: usize,
    ) -> Result<(), LpvError> {
        let inj = settings.injection_resolution;
        if inj == 0 || rsm_size < inj || !rsm_size.is_multiple_of(inj) || !(rsm_size / inj).is_power_of_two() {
            return Err(LpvError::RsmSize { rsm: rsm_size, injection: inj });
        }
        let limits = device.limits();
        let kind = device.adapter_info().device_type;
        let n = settings.grid_resolution;
        let max_buffer = limits.max_storage_buffer_binding_size.min(limits.max_buffer_size);
        let too_large = |s: &Settings| {
            Self::allocations(s, kind, rsm_size, width, height, rsm_count).into_iter().find_map(|a| match a {
                Allocation::Buffer { label, bytes } if bytes > max_buffer => Some((label, bytes)),
                _ => None,
            })
        };
        if let Some((label, bytes)) = too_large(settings) {
            let largest =
                (2..n).rev().find(|&m| too_large(&Settings { grid_resolution: m, ..settings.clone() }).is_none());
            return Err(LpvError::BufferTooLarge { n, label, bytes, max: max_buffer, largest });
        }
        for a in Self::allocations(settings, kind, rsm_size, width, height, rsm_count) {
            match a {
                Allocation::Texture3d { side, .. } if side > limits.max_texture_dimension_3d => {
                    return Err(LpvError::Texture3d { n, max: limits.max_texture_dimension_3d });
                }
                Allocation::Texture2d { label: "lpv.indirect", width, height }
                    if width == 0 || height == 0 || width.max(height) > limits.max_texture_dimension_2d =>
                {
                    return Err(LpvError::OutputSize { width, height, max: limits.max_texture_dimension_2d });
                }
                Allocation::Texture2d { width: side, .. } if side > limits.max_texture_dimension_2d => {
                    return Err(LpvError::RsmTooLarge { rsm: rsm_size, max: limits.max_texture_dimension_2d });
                }
                _ => {}
            }
        }
        Ok(())
    }

    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    /// The timing labels of the passes these settings run, in order.
    pub fn passes(&self) -> Vec<&'static str> {
        let mut passes: Vec<&'static str> = Self::PASSES
            .into_iter()
            .filter(|p| self.settings.geometry_volume || !p.starts_with("lpv.geometry"))
            .collect();
        if self.cached_light_count() > 0 {
            let apply = passes.len() - 1;
            passes.insert(apply, Self::LIGHTS_PASS);
        }
        passes
    }

    /// Timing label of the cached lights' pass, which runs after `lpv.propagate` while
    /// [`Lpv::set_cached_lights`] holds any.
    pub const LIGHTS_PASS: &'static str = "lpv.lights";

    /// How many lights [`Lpv::set_cached_lights`] last gave.
    pub fn cached_light_count(&self) -> u32 {
        self.lights.as_ref().map_or(0, |l| l.count)
    }

    /// How many frames the light of the last prepared frame averages, in the sweep's history
    /// of its jittered bins ([`Settings::temporal_window`]): 1 after a reset, at most the window
    /// while the scene changes and for a while after, more once it has been still. 0 without the
    /// jitter or with the propagation. A viewer can show it; a test can tell a change from none.
    pub fn history_frames(&self) -> u32 {
        self.transport.history_frames()
    }

    /// Drop the history of the sweep's jitter ([`Settings::temporal_window`]): the next frame
    /// is taken alone and the ones after it averaged. For a cut: a new scene or a camera that
    /// jumps, where nothing of the last frames' light holds.
    pub fn reset_history(&self) {
        self.reset.store(true, std::sync::atomic::Ordering::Relaxed);
    }

    /// Tell the sweep's history that the light of the next frame differs from the last's in a
    /// way [`FrameParams`] does not show (geometry or a light's intensity changed without a
    /// light view moving), so that it follows within its window. Moves of the lights' views,
    /// the camera and the placement are seen by themselves.
    pub fn note_change(&self) {
        self.noted_change.store(true, std::sync::atomic::Ordering::Relaxed);
    }

    /// Small point lights to add to the volume every frame from now on (N.5.6.1), replacing the
    /// last list; an empty list removes them. Each light's radiance, projected to SH and
    /// averaged over each cell it reaches, is added to the propagated light after the transport
    /// (`reference::lights`), so that `lpv.apply` lights every pixel with all of them at once;
    /// they cast no shadow and are not carried further. With cascades, each cascade holds them
    /// as it holds VPLs (its ring those outside the next finer cascade). A light's range may be
    /// at most [`lights::MAX_RANGE_CELLS`] cells of the volume it is injected into
    /// ([`Lpv::prepare`] refuses a frame where it is not).
    pub fn set_cached_lights(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        list: &[lights::CachedLight],
    ) -> Result<(), LpvError> {
        if let Some(index) = list.iter().position(|l| !l.is_cacheable()) {
            return Err(LpvError::CachedLight { index });
        }
        // The same list again is no change: the renderer gives it again whenever the volume
        // moves, and noting a change there put a still scene's history back to its window on
        // every whole-cell move of a snapped volume (docs/results.md, "No light shift, and the
        // history through a snapped volume's moves").
        if self.cached_list.as_deref() == Some(list) {
            return Ok(());
        }
        self.note_change();
        self.cached_list = None;
        if list.is_empty() {
            if let Some(l) = &mut self.lights {
                l.count = 0;
            }
            self.cached_list = Some(Vec::new());
            return Ok(());
        }
        let each = std::mem::size_of::<lights::CachedLight>() as u64;
        let bytes = (list.len() as u64).next_power_of_two() * each;
        let limits = device.limits();
        let max = (limits.max_storage_buffer_binding_size).min(limits.max_buffer_size);
        if bytes > max {
            return Err(LpvError::TooManyCachedLights { count: list.len(), bytes, max });
        }
        if self.lights.as_ref().is_none_or(|l| l.buffer.size() < list.len() as u64 * each) {
            let buffer = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("lpv.lights"),
                size: bytes,
                usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            let (n, lum) = (self.settings.grid_resolution, self.settings.dampening);
            let axes = self.settings.transport == Transport::Sweep;
            let (mut main, mut ring) = match self.lights.take() {
                Some(old) => (old.main, old.ring),
                None => (
                    lights::LightPass::new(device, n, lum, axes),
                    self.ring.is_some().then(|| lights::LightPass::new(device, n, lum, axes)),
                ),
            };
            main.bind(device, &buffer, &self.accum, &self.volume_views);
            if let (Some(pass), Some(r)) = (&mut ring, &self.ring) {
                pass.bind(device, &buffer, &r.set.accum, &r.set.views);
            }
            self.lights = Some(CachedLights { buffer, count: 0, max_range: 0.0, main, ring });
        }
        let l = self.lights.as_mut().expect("made above");
        queue.write_buffer(&l.buffer, 0, bytemuck::cast_slice(list));
        l.count = list.len() as u32;
        l.max_range = list.iter().map(|l| l.range).fold(0.0, f32::max);
        self.cached_list = Some(list.to_vec());
        Ok(())
    }

    /// Ties the volume to the renderer's RSMs (one per light; their VPLs all go into the one
    /// volume) and G-buffer. Remake after a resize. The geometry volume holds one layer per
    /// RSM and one for the G-buffer: too many RSMs for the adapter's buffer limit is an error.
    pub fn bind(
        &self,
        device: &wgpu::Device,
        rsms: &[RsmInputs],
        gbuffer: &GBufferInputs,
    ) -> Result<LpvBindings, LpvError> {
        self.bind_level(device, rsms, gbuffer, None)
    }

    /// [`Lpv::bind`] of one cascade, whose apply adds to `finer` (the next finer cascade's
    /// output; `None` for the finest).
    pub(crate) fn bind_level(
        &self,
        device: &wgpu::Device,
        rsms: &[RsmInputs],
        gbuffer: &GBufferInputs,
        finer: Option<&wgpu::TextureView>,
    ) -> Result<LpvBindings, LpvError> {
        let out = self.apply.output.size();
        Self::check_limits(device, &self.settings, self.rsm_size, out.width, out.height, rsms.len())?;
        let sides: Vec<u32> = rsms.iter().map(|r| r.depth.texture().width()).collect();
        let mut indices = Vec::with_capacity(rsms.len());
        for (i, r) in rsms.iter().enumerate() {
            let side = sides[i];
            if r.depth.texture().height() != side {
                return Err(LpvError::RsmSide { index: i, side, largest: self.rsm_size, smallest: 0 });
            }
            let k = self.chain_index(i, side)?;
            self.chains[k].get_or_init(|| self.make_chain(device, k));
            indices.push(k);
        }
        let geometry = self.settings.geometry_volume.then(|| {
            let out = self.apply.output.size();
            let sources: Vec<_> = rsms
                .iter()
                .zip(&sides)
                .map(|(r, &side)| geometry::SourceInputs {
                    depth: r.depth,
                    normal: r.normal,
                    albedo: r.flux,
                    size: (side, side),
                    downsample: 1,
                })
                .chain(std::iter::once(geometry::SourceInputs {
                    depth: gbuffer.depth,
                    normal: gbuffer.normal,
                    albedo: gbuffer.albedo,
                    size: (out.width, out.height),
                    downsample: self.settings.geometry_camera_downsample,
                }))
                .collect();
            self.geometry.bind(
                device,
                &sources,
                &self.transmittance,
                &self.face_albedo,
                &self.bin_transmittance,
                &self.surfaces,
            )
        });
        Ok(LpvBindings {
            rsms: rsms
                .iter()
                .zip(&indices)
                .map(|(r, &k)| (k, self.chains[k].get().expect("made above").downsample.bind(device, r)))
                .collect(),
            apply: self.apply.bind(
                device,
                gbuffer,
                &self.volume_views,
                self.ring.as_ref().map(|r| &r.set.views),
                finer,
                &self.surfaces,
            ),
            geometry,
            texels: cost::InputTexels::of(rsms, gbuffer),
        })
    }

    /// Upload this frame's placement and matrices.
    pub fn prepare(&self, queue: &wgpu::Queue, bindings: &LpvBindings, frame: &FrameParams) -> Result<(), LpvError> {
        let role = apply::CascadeRole {
            boxes: &[frame.placement],
            count: 1,
            band: self.settings.cascade_blend_cells,
            debug: None,
        };
        self.prepare_level(queue, bindings, frame, &role, None)
    }

    /// [`Lpv::prepare`] of one cascade: `role` says how its apply weighs it, `hole` is the next
    /// finer cascade's placement, whose VPLs its ring volume leaves out.
    pub(crate) fn prepare_level(
        &self,
        queue: &wgpu::Queue,
        bindings: &LpvBindings,
        frame: &FrameParams,
        role: &apply::CascadeRole,
        hole: Option<&GridPlacement>,
    ) -> Result<(), LpvError> {
        if frame.rsms.len() != bindings.rsms.len() {
            return Err(LpvError::RsmCount { frames: frame.rsms.len(), bound: bindings.rsms.len() });
        }
        let p = frame.placement;
        if p.resolution != self.settings.grid_resolution {
            return Err(LpvError::PlacementResolution { got: p.resolution, want: self.settings.grid_resolution });
        }
        if !(p.origin.is_finite() && p.cell_size.is_finite() && p.cell_size > 0.0) {
            return Err(LpvError::Placement(p));
        }
        let grid = GridUniform::new(&p);
        let shift = downsample::Shift {
            normal_cells: self.settings.normal_shift_cells,
            light_cells: self.settings.light_shift_cells,
        };
        for c in self.chains() {
            c.downsample.prepare(queue, grid, shift);
            c.inject.prepare(queue, grid, None);
            if let Some(ring) = &c.ring_inject {
                ring.prepare(queue, grid, hole);
            }
        }
        for ((k, b), f) in bindings.rsms.iter().zip(frame.rsms) {
            self.chains[*k].get().expect("bound").downsample.prepare_rsm(queue, b, grid, f, shift);
        }
        // The light changes with the lights' views and the camera's surfels (the geometry
        // volume); the placement's moves the sweep's history follows by itself.
        let key = frame.key();
        let changed = {
            let mut last = self.last_frame.lock().expect("never poisoned: nothing panics holding it");
            let changed = last.as_ref().is_some_and(|k| *k != key);
            *last = Some(key);
            changed | self.noted_change.swap(false, std::sync::atomic::Ordering::Relaxed)
        };
        let reset = self.reset.swap(false, std::sync::atomic::Ordering::Relaxed);
        self.transport.prepare(queue, grid, changed, reset);
        if let Some(r) = &self.ring {
            r.transport.prepare(queue, grid, changed, reset);
        }
        if let Some(l) = self.lights.as_ref().filter(|l| l.count > 0) {
            let max_cells = lights::MAX_RANGE_CELLS;
            if l.max_range > max_cells * p.cell_size * (1.0 + 1e-6) {
                return Err(LpvError::CachedLightRange { range: l.max_range, cell: p.cell_size, max_cells });
            }
            // The irradiance by axis is read about this far in front of a surface: the lights
            // store it there (docs/technique.md 1c).
            let rule = self.settings.lookup_rule();
            let shift = reference::lights::read_centroid_cells(rule.offset_cells, rule.in_front) as f32;
            l.main.prepare(queue, grid, None, l.count, shift);
            if let Some(r) = &l.ring {
                r.prepare(queue, grid, hole, l.count, shift);
            }
        }
        if let Some(g) = &bindings.geometry {
            // Only multiple bounces read the albedo volume: without them no source reads albedo.
            let bounces = self.settings.multiple_bounces;
            let albedo = |a| if bounces { a } else { geometry::AlbedoFrom::Unused };
            let frames: Vec<(Mat4, geometry::AlbedoFrom)> = frame
                .rsms
                .iter()
                .map(|r| (r.world_from_light_clip, albedo(geometry::AlbedoFrom::LitTexel(r.irradiance))))
                .chain([(frame.world_from_clip, albedo(geometry::AlbedoFrom::Texel))])
                .collect();
            self.geometry.prepare(queue, g, grid, &frames);
        }
        self.apply.prepare(queue, grid, frame.world_from_clip, role);
        Ok(())
    }

    /// Record the whole technique for one frame: the compute passes of [`Lpv::passes`], timed
    /// when `timer` is given.
    pub fn encode(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        bindings: &LpvBindings,
        mut timer: Option<&mut timing::GpuTimer>,
    ) {
        self.encode_injection(encoder, bindings, timer.as_deref_mut());
        self.encode_geometry(encoder, bindings, timer.as_deref_mut());
        self.encode_propagation(encoder, timer.as_deref_mut());
        self.encode_apply(encoder, bindings, timer);
    }

    /// `lpv.downsample` and `lpv.inject`: the RSM into [`Lpv::injection_buffer`].
    pub fn encode_injection(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        bindings: &LpvBindings,
        mut timer: Option<&mut timing::GpuTimer>,
    ) {
        let [l_down, l_inject, ..] = Self::PASSES;
        encoder.clear_buffer(&self.a, 0, None);
        if let Some(r) = &self.ring {
            encoder.clear_buffer(&r.set.a, 0, None);
        }
        // The RSMs share the VPL images, so each is downsampled and injected in turn; every
        // light adds to the same volume. One span per pass and light.
        for (k, rsm) in &bindings.rsms {
            let chain = self.chains[*k].get().expect("bound");
            {
                let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some(l_down),
                    timestamp_writes: timer.as_deref_mut().and_then(|t| t.compute(l_down)),
                });
                chain.downsample.dispatch(&mut pass, rsm);
            }
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some(l_inject),
                timestamp_writes: timer.as_deref_mut().and_then(|t| t.compute(l_inject)),
            });
            chain.inject.dispatch(&mut pass);
            if let Some(ring) = &chain.ring_inject {
                ring.dispatch(&mut pass);
            }
        }
    }

    /// `lpv.geometry_inject` and `lpv.geometry_resolve` (when [`Settings::geometry_volume`] is
    /// on): the surfels of every RSM and of the G-buffer into the geometry volume, then the
    /// transmittance of every face. Reads the G-buffer, so the renderer records it after that.
    pub fn encode_geometry(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        bindings: &LpvBindings,
        mut timer: Option<&mut timing::GpuTimer>,
    ) {
        let Some(g) = &bindings.geometry else { return };
        let [_, _, l_inject, l_resolve, ..] = Self::PASSES;
        self.geometry.clear(encoder, g);
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some(l_inject),
                timestamp_writes: timer.as_deref_mut().and_then(|t| t.compute(l_inject)),
            });
            self.geometry.dispatch_inject(&mut pass, g);
        }
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some(l_resolve),
            timestamp_writes: timer.and_then(|t| t.compute(l_resolve)),
        });
        self.geometry.dispatch_resolve(&mut pass, g);
    }

    /// `lpv.propagate`: whatever [`Lpv::injection_buffer`] holds, propagated and accumulated
    /// into [`Lpv::accumulation_buffer`] and resolved into the volume textures; occluded by
    /// the last [`Lpv::encode_geometry`] when the geometry volume is on.
    pub fn encode_propagation(&self, encoder: &mut wgpu::CommandEncoder, mut timer: Option<&mut timing::GpuTimer>) {
        let label = Self::PASSES[4];
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some(label),
            timestamp_writes: timer.as_deref_mut().and_then(|t| t.compute(label)),
        });
        self.transport.dispatch(&mut pass, self.settings.iterations);
        if let Some(r) = &self.ring {
            r.transport.dispatch(&mut pass, self.settings.iterations);
        }
        drop(pass);
        self.encode_lights(encoder, timer);
    }

    /// `lpv.lights`: the cached lights into the propagated sum, resolved into the textures again.
    fn encode_lights(&self, encoder: &mut wgpu::CommandEncoder, timer: Option<&mut timing::GpuTimer>) {
        let Some(l) = self.lights.as_ref().filter(|l| l.count > 0) else { return };
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some(Self::LIGHTS_PASS),
            timestamp_writes: timer.and_then(|t| t.compute(Self::LIGHTS_PASS)),
        });
        l.main.dispatch(&mut pass, l.count);
        if let Some(r) = &l.ring {
            r.dispatch(&mut pass, l.count);
        }
        // The lights' resolve wrote this frame's sum alone: blend it with the history again.
        self.transport.resolve_history(&mut pass);
        if let Some(r) = &self.ring {
            r.transport.resolve_history(&mut pass);
        }
    }

    /// `lpv.apply`: the volume textures onto the G-buffer, into [`LpvOutputs::indirect`].
    pub fn encode_apply(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        bindings: &LpvBindings,
        timer: Option<&mut timing::GpuTimer>,
    ) {
        let label = Self::PASSES[5];
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some(label),
            timestamp_writes: timer.and_then(|t| t.compute(label)),
        });
        self.apply.dispatch(&mut pass, &bindings.apply);
    }

    pub fn outputs(&self) -> LpvOutputs<'_> {
        LpvOutputs {
            indirect: &self.apply.output_view,
            volume: [&self.volume_views[0], &self.volume_views[1], &self.volume_views[2]],
            luminance: &self.volume_views[3],
        }
    }

    /// Where injection writes, `[channel][cell][4]` f32 SH intensity; also the first
    /// propagation source, which no step overwrites. Writable (`COPY_DST`) so that a caller can
    /// propagate its own volume.
    pub fn injection_buffer(&self) -> &wgpu::Buffer {
        &self.a
    }

    /// The accumulated volume before the resolve, same layout, f32; with the sweep followed by
    /// its irradiance by axis, `[slot][cell]` rgb(a) f32 (see [`Lpv::axis_irradiance_texture`]).
    pub fn accumulation_buffer(&self) -> &wgpu::Buffer {
        &self.accum
    }

    /// The surfaces in the cells that `lpv.geometry_resolve` writes and `lpv.apply` reads with
    /// [`Settings::lookup_surfaces`]: `[cell][axis]` u32, `pack2x16unorm(plane, coverage)`
    /// ([`reference::geometry::resolve_cell_surfaces`]). Writable (`COPY_DST`) so that a caller
    /// can light a G-buffer through its own.
    pub fn surfaces_buffer(&self) -> &wgpu::Buffer {
        &self.surfaces
    }

    /// The face transmittance `lpv.geometry_resolve` writes: `[cell][axis][5]` f32, the face on
    /// the cell's minus side along `axis`, for the directions of
    /// [`reference::geometry::blocking_directions`]. Writable (`COPY_DST`) so that a caller can
    /// propagate through its own occluders.
    pub fn transmittance_buffer(&self) -> &wgpu::Buffer {
        &self.transmittance
    }

    /// The sweep bins' transmittance `lpv.geometry_resolve` writes with [`Transport::Sweep`] and
    /// the geometry volume: `[cell][axis][k^2]` unorm16, two per u32 (the lower half first), over
    /// `(n + 1)^3` cells, the face on the
    /// cell's minus side along `axis`, in the plus face's bin directions of
    /// [`reference::sweep::sweep_bins`]. Writable like the transmittance.
    pub fn bin_transmittance_buffer(&self) -> &wgpu::Buffer {
        &self.bin_transmittance
    }

    /// The face albedo `lpv.geometry_resolve` writes: `[cell][axis]` rgba f32 (a unused), the
    /// face on the cell's minus side along `axis`. Writable (`COPY_DST`) like the transmittance.
    pub fn face_albedo_buffer(&self) -> &wgpu::Buffer {
        &self.face_albedo
    }

    /// [`LpvOutputs::indirect`].
    pub(crate) fn outputs_view(&self) -> &wgpu::TextureView {
        &self.apply.output_view
    }

    /// The texture behind [`LpvOutputs::indirect`], for readback.
    pub fn indirect_texture(&self) -> &wgpu::Texture {
        &self.apply.output
    }

    /// The textures behind [`LpvOutputs::volume`], for readback.
    pub fn volume_textures(&self) -> [&wgpu::Texture; 3] {
        [&self.volume[0], &self.volume[1], &self.volume[2]]
    }

    /// The sweep's irradiance by axis as `lpv.apply` reads it ([`LookupBasis::Axes`]):
    /// `Rgba16Float`, `n x n x 6n`, slab `s` (slots `+x, -x, +y, -y, +z, -z`) at `z + s n`, rgb
    /// (`reference::AxisGrid`); a texel of 1 x 1 x 6 without the sweep.
    pub fn axis_irradiance_texture(&self) -> &wgpu::Texture {
        &self.volume[4]
    }

    /// The downsampled VPL images that injection reads: position, normal, flux (`Rgba32Float`).
    pub fn debug_vpls(&self) -> [&wgpu::Texture; 3] {
        let t = &self.chains[0].get().expect("made in new").downsample.output().textures;
        [&t[0], &t[1], &t[2]]
    }

    /// The least traffic and arithmetic of each pass of [`Lpv::passes`] per frame, with these
    /// settings and bindings (see [`cost`]).
    pub fn pass_costs(&self, bindings: &LpvBindings) -> Vec<cost::PassCost> {
        let out = self.apply.output.size();
        // RSMs of side `rsm_size >> k` (chain k) downsample to `injection_resolution >> k`.
        let inputs = |k: usize, count: u32| cost::CostInputs {
            flux_steps: matches!(&self.transport, TransportPass::Propagate(p) if p.flux()),
            settings: Settings {
                injection_resolution: self.settings.injection_resolution >> k,
                ..self.settings.clone()
            },
            elements: cost::Elements::of(&self.settings),
            rsm_size: self.rsm_size >> k,
            rsm_count: count,
            width: out.width,
            height: out.height,
            texels: bindings.texels,
        };
        let count = |k: usize| bindings.rsms.iter().filter(|(c, _)| *c == k).count() as u32;
        let mut costs = cost::passes(&inputs(0, count(0)));
        for k in 1..self.chains.len() {
            if count(k) == 0 {
                continue;
            }
            // What this chain's RSMs add: the passes with them less the passes without.
            let without = cost::passes(&inputs(k, 0));
            for (with, none) in cost::passes(&inputs(k, count(k))).into_iter().zip(without) {
                if let Some(c) = costs.iter_mut().find(|c| c.label == with.label) {
                    c.bytes_read += with.bytes_read - none.bytes_read;
                    c.bytes_written += with.bytes_written - none.bytes_written;
                    c.flops += with.flops - none.flops;
                }
            }
        }
        costs
            .into_iter()
            .map(|mut c| {
                // A ring volume injects the same VPLs and carries a second volume.
                if self.ring.is_some() && (c.label == "lpv.inject" || c.label == "lpv.propagate") {
                    c.bytes_read *= 2;
                    c.bytes_written *= 2;
                    c.flops *= 2;
                }
                c
            })
            .collect()
    }

    /// The ring volume's textures (R, G, B) of a coarser cascade, for readback.
    pub fn ring_volume_textures(&self) -> Option<[&wgpu::Texture; 3]> {
        self.ring.as_ref().map(|r| [&r.set.volume[0], &r.set.volume[1], &r.set.volume[2]])
    }

    /// Where a coarser cascade's ring injection writes ([`Lpv::injection_buffer`]'s layout).
    pub fn ring_injection_buffer(&self) -> Option<&wgpu::Buffer> {
        self.ring.as_ref().map(|r| &r.set.a)
    }

    /// Bytes of GPU memory held by the technique.
    pub fn gpu_bytes(&self) -> u64 {
        self.buffer_bytes
            + self.transmittance.size()
            + self.face_albedo.size()
            + self.volume.iter().map(util::texture_bytes).sum::<u64>()
            + self
                .chains()
                .map(|c| {
                    c.downsample.gpu_bytes()
                        + c.inject.gpu_bytes()
                        + c.ring_inject.as_ref().map_or(0, |i| i.gpu_bytes())
                })
                .sum::<u64>()
            + self.bin_transmittance.size()
            + self.transport.gpu_bytes()
            + self.ring.as_ref().map_or(0, |r| r.set.gpu_bytes() + r.transport.gpu_bytes())
            + self.apply.gpu_bytes()
            + self.lights.as_ref().map_or(0, |l| {
                l.buffer.size() + l.main.gpu_bytes() + l.ring.as_ref().map_or(0, lights::LightPass::gpu_bytes)
            })
    }
}
