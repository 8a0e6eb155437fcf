//! Nested cascades (N.6.4): [`Settings::cascades`] volumes of the same resolution, each with
//! twice the cell size of the one inside it, combined so that every VPL reaches every pixel once
//! (`reference::cascade`, docs/technique.md section 6b).
//!
//! ```text
//! let cascades = Cascades::new(&device, &settings, rsm_size, width, height)?;
//! // One RSM set per cascade, each covering its cascade's volume:
//! let bindings = cascades.bind(&device, &[rsms_0, rsms_1, ..], &gbuffer)?;
//! let placements = cascade::place(&PlaceInputs { .. });
//! cascades.prepare(&queue, &bindings, &CascadeFrame { placements: &placements, rsms: &frames, world_from_clip })?;
//! cascades.encode(&mut encoder, &bindings, timer.as_mut());
//! // cascades.indirect(): radiance to add to the lit image.
//! ```

use crate::apply::CascadeRole;
use crate::timing::GpuTimer;
use crate::{FrameParams, GBufferInputs, GridPlacement, Lpv, LpvBindings, LpvError, RsmFrame, RsmInputs, Settings};
use glam::{Mat4, Vec3};

/// The most cascades: the apply pass's uniform holds this many boxes.
pub const MAX_CASCADES: usize = 8;

/// What [`place`] places the cascades around.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlaceInputs {
    pub eye: Vec3,
    /// The view direction (any length but zero).
    pub forward: Vec3,
    /// The scene's bounds, `(min, max)`.
    pub scene: (Vec3, Vec3),
    /// Cells per axis of every cascade.
    pub resolution: u32,
    /// Cascades, 1 to [`MAX_CASCADES`].
    pub count: u32,
    /// Cell size of the outermost cascade (m); each finer one halves it.
    pub outer_cell: f32,
    /// Each cascade's centre sits this fraction of its half extent ahead of the eye along
    /// `forward` (0: centred on the eye), before it is kept inside the scene.
    pub view_shift: f32,
    /// Cells (of its own size) that an inner cascade may reach past the scene's bounds: its
    /// border and blend band ([`crate::reference::cascade::BORDER_CELLS`] plus
    /// [`Settings::cascade_blend_cells`]), so that surfaces on the scene's bounds (a floor, the
    /// end walls) lie in its core of full weight. The outermost, which has full weight up to its
    /// faces, stays inside the scene.
    pub inner_margin_cells: f32,
    /// Snap each cascade to whole cells of its own size (stabilization, N.6.1): the outermost
    /// to its own lattice, each finer one to whole cells inside the next coarser one.
    pub snap: bool,
}

/// The cascades' placements, finest first.
///
/// The outermost is placed first: its centre sits ahead of the eye (by `view_shift`), and is
/// then kept inside the scene, axis by axis: where the scene is no longer than the cascade on an
/// axis, the cascade is centred on the scene there (and does not move); elsewhere the centre is
/// clamped so that the cascade does not reach past the scene's bounds. So a camera outside a
/// large building still gets a volume around the building's near part, and a camera in a small
/// scene gets the volume fitted to it. Each finer cascade is placed the same way and then kept
/// inside the next coarser one, in whole cells of its own size when snapping, so that the boxes
/// nest (what the ring volumes assume) and their lattices align.
pub fn place(p: &PlaceInputs) -> Vec<GridPlacement> {
    let n = p.resolution;
    let count = p.count.clamp(1, MAX_CASCADES as u32);
    let forward = p.forward.normalize_or_zero();
    let (lo, hi) = p.scene;
    // Whether the scene (grown by `margin`) fits the cascade on axis `a` (with slack for the
    // rounding of a cell size fitted to the scene, `extent / n * n`).
    let fits = |a: usize, extent: f32, margin: f32| hi[a] - lo[a] + 2.0 * margin <= extent * (1.0 + 1e-5);
    let target = |extent: f32, margin: f32| {
        let want = p.eye + forward * (p.view_shift * 0.5 * extent);
        let half = 0.5 * extent;
        Vec3::from_array(std::array::from_fn(|a| {
            if fits(a, extent, margin) {
                0.5 * (lo[a] + hi[a])
            } else {
                want[a].max(lo[a] - margin + half).min(hi[a] + margin - half)
            }
        }))
    };
    let mut out = Vec::with_capacity(count as usize);
    let cell = p.outer_cell;
    let extent = cell * n as f32;
    let centre = target(extent, 0.0);
    let mut origin = centre - Vec3::splat(0.5 * extent);
    if p.snap {
        // Snap only the axes on which the cascade follows the eye: the others are fixed.
        origin = Vec3::from_array(std::array::from_fn(|a| {
            if fits(a, extent, 0.0) {
                origin[a]
            } else {
                (origin[a] / cell).round() * cell
            }
        }));
    }
    out.push(GridPlacement { origin, cell_size: cell, resolution: n });
    for k in 1..count {
        let outer = out[k as usize - 1];
        let cell = p.outer_cell / (1u32 << k) as f32;
        let extent = cell * n as f32;
        let margin = p.inner_margin_cells.max(0.0) * cell;
        let want = (target(extent, margin) - Vec3::splat(0.5 * extent) - outer.origin) / cell;
        let want = if p.snap { want.round() } else { want };
        // The outer box is 2n of these cells: the inner origin lies 0 to n cells into it, or up
        // to the margin past a face where the outer one ends at the scene's bounds (what lies
        // out there is no surface, only VPLs shifted off the scene's outer faces, which the
        // finer cascade may then hold alone without losing any light inside the scene).
        let m = if p.snap { p.inner_margin_cells.max(0.0).ceil() } else { p.inner_margin_cells.max(0.0) };
        let slack = 1e-4 * outer.extent();
        let low = Vec3::from_array(std::array::from_fn(|a| if outer.origin[a] >= lo[a] - slack { -m } else { 0.0 }));
        let high =
            Vec3::from_array(std::array::from_fn(|a| n as f32 + if outer.max()[a] <= hi[a] + slack { m } else { 0.0 }));
        let rel = want.clamp(low, high);
        out.push(GridPlacement { origin: outer.origin + rel * cell, cell_size: cell, resolution: n });
    }
    out.reverse();
    out
}

/// Colours of `--debug cascades`, finest first: the region weights of the first three are red,
/// green and blue.
pub const DEBUG_PALETTE: [[f32; 3]; MAX_CASCADES] = [
    [1.0, 0.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, 0.0, 1.0],
    [1.0, 1.0, 0.0],
    [0.0, 1.0, 1.0],
    [1.0, 0.0, 1.0],
    [1.0, 1.0, 1.0],
    [0.5, 0.5, 0.5],
];

/// [`Settings::cascades`] volumes and their combination. The finest cascade's apply writes its
/// weighted light; each coarser one adds its own to what the finer ones wrote, so the coarsest
/// one's output is the indirect light.
pub struct Cascades {
    settings: Settings,
    levels: Vec<Lpv>,
}

/// One [`LpvBindings`] per cascade, finest first.
pub struct CascadeBindings {
    levels: Vec<LpvBindings>,
}

impl CascadeBindings {
    pub fn levels(&self) -> &[LpvBindings] {
        &self.levels
    }

    pub fn gpu_bytes(&self) -> u64 {
        self.levels.iter().map(LpvBindings::gpu_bytes).sum()
    }
}

/// What changes from frame to frame, per cascade (finest first).
#[derive(Clone, Copy, Debug)]
pub struct CascadeFrame<'a> {
    /// One per cascade, nested (each inside the next), as [`place`] gives them.
    pub placements: &'a [GridPlacement],
    /// Per cascade, one frame per RSM bound for it.
    pub rsms: &'a [Vec<RsmFrame>],
    /// Inverse of the camera's view-projection (clip depth 0..1).
    pub world_from_clip: Mat4,
    /// Write each pixel's cascade weights in [`DEBUG_PALETTE`]'s colours instead of light.
    pub debug: bool,
}

impl Cascades {
    pub fn new(
        device: &wgpu::Device,
        settings: &Settings,
        rsm_size: u32,
        width: u32,
        height: u32,
    ) -> Result<Self, LpvError> {
        settings.validate()?;
        let levels = (0..settings.cascades)
            .map(|c| Lpv::level(device, settings, rsm_size, width, height, c > 0))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Self { settings: settings.clone(), levels })
    }

    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    /// The cascades, finest first.
    pub fn levels(&self) -> &[Lpv] {
        &self.levels
    }

    /// Ties each cascade to its RSMs (`rsms[c]`, each RSM covering cascade `c`'s volume) and
    /// to the one G-buffer.
    pub fn bind(
        &self,
        device: &wgpu::Device,
        rsms: &[Vec<RsmInputs>],
        gbuffer: &GBufferInputs,
    ) -> Result<CascadeBindings, LpvError> {
        if rsms.len() != self.levels.len() {
            return Err(LpvError::CascadeCount { got: rsms.len(), want: self.levels.len() });
        }
        let mut levels = Vec::with_capacity(self.levels.len());
        for (c, (lpv, rsms)) in self.levels.iter().zip(rsms).enumerate() {
            let finer = c.checked_sub(1).map(|f| self.levels[f].outputs_view());
            levels.push(lpv.bind_level(device, rsms, gbuffer, finer)?);
        }
        Ok(CascadeBindings { levels })
    }

    pub fn prepare(
        &self,
        queue: &wgpu::Queue,
        bindings: &CascadeBindings,
        frame: &CascadeFrame,
    ) -> Result<(), LpvError> {
        let count = self.levels.len();
        if frame.placements.len() != count || frame.rsms.len() != count || bindings.levels.len() != count {
            return Err(LpvError::CascadeCount {
                got: frame.placements.len().min(frame.rsms.len()).min(bindings.levels.len()),
                want: count,
            });
        }
        for (c, colour) in DEBUG_PALETTE.iter().enumerate().take(count) {
            let role = CascadeRole {
                boxes: &frame.placements[..=c],
                count,
                band: self.settings.cascade_blend_cells,
                debug: frame.debug.then_some(*colour),
            };
            let params = FrameParams {
                placement: frame.placements[c],
                rsms: &frame.rsms[c],
                world_from_clip: frame.world_from_clip,
            };
            let hole = c.checked_sub(1).map(|f| &frame.placements[f]);
            self.levels[c].prepare_level(queue, &bindings.levels[c], &params, &role, hole)?;
        }
        Ok(())
    }

    /// Every cascade's passes, finest first (so each apply finds the finer ones' output).
    pub fn encode(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        bindings: &CascadeBindings,
        mut timer: Option<&mut GpuTimer>,
    ) {
        for (lpv, b) in self.levels.iter().zip(&bindings.levels) {
            lpv.encode(encoder, b, timer.as_deref_mut());
        }
    }

    /// The combined indirect light: the coarsest cascade's output.
    pub fn indirect(&self) -> &wgpu::TextureView {
        self.coarsest().outputs_view()
    }

    /// The texture behind [`Cascades::indirect`], for readback.
    pub fn indirect_texture(&self) -> &wgpu::Texture {
        self.coarsest().indirect_texture()
    }

    fn coarsest(&self) -> &Lpv {
        self.levels.last().expect("at least one cascade")
    }

    /// [`Lpv::reset_history`] of every cascade.
    pub fn reset_history(&self) {
        self.levels.iter().for_each(Lpv::reset_history);
    }

    /// [`Lpv::note_change`] of every cascade.
    pub fn note_change(&self) {
        self.levels.iter().for_each(Lpv::note_change);
    }

    /// [`Lpv::set_cached_lights`] of every cascade: each holds the lights as it holds VPLs,
    /// the finest cascade (whose cells bound the lights' range) those in its box.
    pub fn set_cached_lights(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        lights: &[crate::CachedLight],
    ) -> Result<(), LpvError> {
        for lpv in &mut self.levels {
            lpv.set_cached_lights(device, queue, lights)?;
        }
        Ok(())
    }

    /// Timing labels of the passes (each runs once per cascade).
    pub fn passes(&self) -> Vec<&'static str> {
        self.levels[0].passes()
    }

    /// Each pass's least traffic and arithmetic per frame, summed over the cascades.
    pub fn pass_costs(&self, bindings: &CascadeBindings) -> Vec<crate::cost::PassCost> {
        let mut out: Vec<crate::cost::PassCost> = Vec::new();
        for (lpv, b) in self.levels.iter().zip(&bindings.levels) {
            for c in lpv.pass_costs(b) {
                match out.iter_mut().find(|o| o.label == c.label) {
                    Some(o) => {
                        o.bytes_read += c.bytes_read;
                        o.bytes_written += c.bytes_written;
                        o.flops += c.flops;
                    }
                    None => out.push(c),
                }
            }
        }
        out
    }

    /// Bytes of GPU memory held by the cascades.
    pub fn gpu_bytes(&self) -> u64 {
        self.levels.iter().map(Lpv::gpu_bytes).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn inputs(count: u32) -> PlaceInputs {
        PlaceInputs {
            eye: Vec3::new(3.3, 1.7, -2.1),
            forward: Vec3::new(1.0, -0.3, 0.4),
            scene: (Vec3::splat(-200.0), Vec3::splat(200.0)),
            resolution: 32,
            count,
            outer_cell: 4.0,
            view_shift: 0.3,
            inner_margin_cells: 3.0,
            snap: true,
        }
    }

    fn inside(inner: &GridPlacement, outer: &GridPlacement) -> bool {
        inner.origin.cmpge(outer.origin - 1e-4).all() && inner.max().cmple(outer.max() + 1e-4).all()
    }

    #[test]
    fn cascades_nest_with_doubling_cells_on_aligned_lattices() {
        for count in 1..=MAX_CASCADES as u32 {
            let levels = place(&inputs(count));
            assert_eq!(levels.len(), count as usize);
            assert_eq!(levels.last().unwrap().cell_size, 4.0);
            for w in levels.windows(2) {
                assert_eq!(w[1].cell_size, 2.0 * w[0].cell_size);
                assert!(inside(&w[0], &w[1]), "{:?} sticks out of {:?}", w[0], w[1]);
                let k = (w[0].origin - w[1].origin) / w[0].cell_size;
                assert!((k - k.round()).abs().max_element() < 1e-3, "lattices misaligned: {k}");
            }
        }
    }

    #[test]
    fn snapped_cascades_stay_put_for_sub_cell_moves() {
        let a = place(&inputs(4));
        let b = place(&PlaceInputs { eye: inputs(4).eye + Vec3::new(0.05, -0.04, 0.03), ..inputs(4) });
        assert_eq!(a, b, "a move of a fraction of the finest cell moved a cascade");
    }

    #[test]
    fn the_finest_cascade_holds_the_eye_and_looks_ahead() {
        let p = inputs(3);
        let levels = place(&p);
        let fine = levels[0];
        let g = fine.grid_from_world(p.eye.as_dvec3());
        assert!(g.min_element() > 1.0 && g.max_element() < 31.0, "eye at {g} cells");
        let ahead = (fine.centre() - p.eye).dot(p.forward.normalize());
        assert!(ahead > 0.0, "the shifted cascade's centre is behind the eye");
    }

    /// A 40 m building seen from 60 m outside it: every cascade, the single one included, holds
    /// the building (the camera-centred volume of a fixed size did not).
    #[test]
    fn an_exterior_view_gets_volumes_over_the_scene() {
        let scene = (Vec3::new(-20.0, 0.0, -20.0), Vec3::new(20.0, 30.0, 20.0));
        for count in [1, 2, 3] {
            let levels = place(&PlaceInputs {
                eye: Vec3::new(80.0, 2.0, 0.0),
                forward: Vec3::new(-1.0, 0.0, 0.0),
                scene,
                resolution: 32,
                count,
                outer_cell: 1.0,
                view_shift: 0.0,
                inner_margin_cells: 3.0,
                snap: true,
            });
            for g in &levels {
                let lo = g.origin.max(scene.0);
                let hi = g.max().min(scene.1);
                assert!((hi - lo).min_element() > 0.5 * g.extent().min(30.0), "cascade {g:?} misses the building");
            }
            // The near wall (x = 20) is in the finest cascade.
            assert!(levels[0].max().x >= 20.0 - 1e-3);
        }
    }

    #[test]
    fn a_cascade_larger_than_the_scene_is_fitted_to_it() {
        let scene = (Vec3::new(-1.0, 0.0, -2.0), Vec3::new(1.0, 2.0, 2.0));
        let one = place(&PlaceInputs {
            eye: Vec3::new(0.3, 1.0, 5.0),
            forward: Vec3::new(0.0, 0.0, -1.0),
            scene,
            resolution: 32,
            count: 1,
            outer_cell: 4.0 / 32.0,
            view_shift: 0.5,
            inner_margin_cells: 3.0,
            snap: true,
        });
        let fitted = GridPlacement::fit_bounds(scene.0, scene.1, 32, 0.0);
        assert!((one[0].origin - fitted.origin).abs().max_element() < 1e-5, "{:?} against {fitted:?}", one[0]);
    }
}
