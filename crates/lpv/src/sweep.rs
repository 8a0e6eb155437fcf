//! `lpv.propagate` with [`crate::Transport::Sweep`]: the injected volume's light carried along
//! `6 k^2` direction bins through the whole volume in `3 n` slice dispatches (sweep.wgsl; CPU
//! reference `reference::sweep::sweep`).

use crate::reference::sweep::{self as reference, MAX_BINS_PER_SIDE};
use crate::util;
use crate::GridUniform;

/// One bin of the table sweep.wgsl reads (WGSL `struct Bin`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct BinUniform {
    pub basis: [f32; 4],
    pub shift: [f32; 2],
    pub inv_projected: f32,
    pub slot: u32,
}

/// Where a bin's square lies (WGSL `struct BinShape`), for `reference::unoccluded_share`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct BinShape {
    /// The unit direction of the square's centre and the sine of the largest angle from it to a
    /// corner (rounded up by 1e-5): a plane with `n . centre >= sine` has the whole square on
    /// its side, so the share is 0 or 1 without the square's formula.
    pub cone: [f32; 4],
    /// The square on its cube face: `u0, u1, v0, v1` ([`reference::bin_square`]).
    pub square: [f32; 4],
}

const MAX_BINS: usize = 6 * (MAX_BINS_PER_SIDE * MAX_BINS_PER_SIDE) as usize;

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct SweepUniforms {
    pub grid: GridUniform,
    /// `x`: the frame's phase of the carry's dither ([`reference::dither`]).
    pub phase: [u32; 4],
    pub bins: [BinUniform; MAX_BINS],
    pub shapes: [BinShape; MAX_BINS],
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct StepUniform {
    axis: u32,
    t: u32,
    _pad: [u32; 2],
}

/// The GPU copy of the resolve's blend (WGSL `struct Temporal`).
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
struct TemporalUniform {
    offset: [f32; 3],
    alpha: f32,
}

/// The bin table of `k` bins per face side, from the f64 reference, in its order.
pub(crate) fn bin_table(k: u32) -> [BinUniform; MAX_BINS] {
    table_of(k, reference::sweep_bins(k))
}

/// The bin table of frame `frame` of the jitter ([`reference::jittered_bins`]).
pub(crate) fn jittered_table(k: u32, frame: u32) -> [BinUniform; MAX_BINS] {
    table_of(k, reference::jittered_bins(k, frame))
}

fn table_of(k: u32, bins: Vec<reference::SweepBin>) -> [BinUniform; MAX_BINS] {
    let mut out = [BinUniform::default(); MAX_BINS];
    for (o, b) in out.iter_mut().zip(bins) {
        *o = BinUniform {
            basis: b.basis.map(|c| c as f32),
            shift: [b.shift.x as f32, b.shift.y as f32],
            inv_projected: (1.0 / b.projected) as f32,
            slot: reference::transmittance_slot(&b, k),
        };
    }
    out
}

/// The squares of the `6 k^2` bins ([`BinShape`]), in [`bin_table`]'s order (the jitter moves
/// a bin's direction within its square, not the square).
pub(crate) fn shape_table(k: u32) -> [BinShape; MAX_BINS] {
    let mut out = [BinShape::default(); MAX_BINS];
    for (o, b) in out.iter_mut().zip(reference::sweep_bins(k)) {
        let (u0, u1, v0, v1) = reference::bin_square(&b, k);
        let corners =
            [(u0, v0), (u1, v0), (u1, v1), (u0, v1)].map(|(u, v)| reference::face_direction(b.axis, b.sign, u, v));
        let centre = reference::face_direction(b.axis, b.sign, 0.5 * (u0 + u1), 0.5 * (v0 + v1));
        let sine = corners.iter().map(|w| centre.cross(*w).length()).fold(0.0, f64::max);
        *o = BinShape {
            cone: [centre.x as f32, centre.y as f32, centre.z as f32, (sine * (1.0 + 1e-5)) as f32],
            square: [u0 as f32, u1 as f32, v0 as f32, v1 as f32],
        };
    }
    out
}

/// Groups of 4 bins per axis in [`bin_bases`]: `MAX_BINS_PER_SIDE^2 / 4`.
const BIN_GROUPS: usize = (MAX_BINS_PER_SIDE * MAX_BINS_PER_SIDE) as usize / 4;

/// Where `lpv.geometry_resolve` evaluates the bins' transmittance, the plus-face bins four at a
/// time (`k^2` is a multiple of 4 for even `k`): `[axis][group][7]` vec4, the six band 0 and 2
/// basis functions (`sh6_basis`) of the four bins' directions `w`, one vec4 each, then their
/// face scales `1 / (4 |w.a|)` (`reference::geometry::face_blocking`).
pub(crate) fn bin_bases(k: u32) -> [[f32; 4]; 3 * BIN_GROUPS * 7] {
    let mut out = [[0.0; 4]; 3 * BIN_GROUPS * 7];
    for b in reference::sweep_bins(k).iter().filter(|b| b.sign > 0) {
        let slot = (b.p + k * b.q) as usize;
        let g = (b.axis * BIN_GROUPS + slot / 4) * 7;
        let y = crate::sh::sh6_basis(b.direction);
        for (j, v) in y.iter().enumerate() {
            out[g + j][slot % 4] = *v as f32;
        }
        out[g + 6][slot % 4] = (0.25 / b.direction[b.axis].abs()) as f32;
    }
    out
}

/// Bytes of the bins' transmittance, `[face cell][axis][k^2]` unorm16 (two per u32, `k` even)
/// over `(n + 1)^3` cells.
pub(crate) fn transmittance_bytes(n: u32, k: u32) -> u64 {
    2 * 3 * (k * k) as u64 * (n as u64 + 1).pow(3)
}

/// Bytes of one bin's state in a cell: rgb f32 (sweep.wgsl `previous`, `next`).
pub(crate) const STATE_BYTES: u64 = 12;

/// Bytes of one ping-pong state buffer, `[sign][bin][(n + 2)^2]` rgb f32: each slice with a
/// border of one cell.
pub(crate) fn state_bytes(n: u32, k: u32) -> u64 {
    STATE_BYTES * 2 * (k * k) as u64 * (n as u64 + 2).pow(2)
}

/// The most frames the history counts as a cumulative mean of a still scene: past it, a still
/// scene's volume is a moving average of this many frames (16 jitter periods).
pub(crate) const MAX_HISTORY: u32 = 16 * reference::JITTER_PERIOD;

/// How many frames the blended volume holds, and how the next frame's sum enters it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct History {
    /// Frames in the history as a cumulative mean; 0: none (the next frame is taken alone).
    count: u32,
    /// Frames since the scene last changed.
    still: u32,
}

impl Default for History {
    /// No history, and nothing to forget: the next frames are averaged.
    fn default() -> Self {
        Self { count: 0, still: u32::MAX }
    }
}

impl History {
    /// Frames after a change during which the blend keeps the weight `1 / window`: until the
    /// light of before the change weighs at most 1 %, `(1 - 1 / window)^f <= 0.01`.
    pub fn settle_frames(window: u32) -> u32 {
        if window <= 1 {
            return 0;
        }
        (0.01f64.ln() / (1.0 - 1.0 / window as f64).ln()).ceil() as u32
    }

    /// The weight of this frame's sum (`alpha`: the blend adds `alpha` of its difference to the
    /// history) and the state after it. While the scene changes, and for
    /// [`History::settle_frames`] after, the weight is `1 / window` (an exponential moving
    /// average of time constant `window` frames, which follows a change); once the scene has
    /// been still that long the history becomes a cumulative mean, so that a still scene
    /// converges to the mean over every jitter direction. After a reset the first frame is taken
    /// alone and the next ones are averaged.
    pub fn next(self, window: u32, changed: bool) -> (f32, Self) {
        // With nothing in the history there is nothing to forget.
        let still = if changed && self.count > 0 { 0 } else { self.still.saturating_add(1) };
        let count = if still < Self::settle_frames(window) { self.count.min(window.max(1) - 1) } else { self.count };
        let alpha = 1.0 / (count + 1) as f32;
        (alpha, Self { count: (count + 1).min(MAX_HISTORY), still })
    }
}

/// The jitter and the history of one sweep, advanced by [`Sweep::prepare`].
#[derive(Debug, Default)]
struct TemporalState {
    frame: u32,
    history: History,
    /// The previous frame's placement (origin, cell size), to read its cells where they moved.
    previous: Option<([f32; 3], f32)>,
    /// Which history buffer the next resolve reads.
    parity: usize,
}

pub(crate) struct Sweep {
    slice: wgpu::ComputePipeline,
    resolve: wgpu::ComputePipeline,
    /// Reading state `[x, y]` and writing the other.
    groups: [wgpu::BindGroup; 2],
    /// The resolve's: reading history `[x, y]` and writing the other.
    resolve_groups: [wgpu::BindGroup; 2],
    /// The irradiance by axis into its texture (`volume[4]`), with the same history parity.
    resolve_cube: wgpu::ComputePipeline,
    cube_groups: [wgpu::BindGroup; 2],
    params: wgpu::Buffer,
    steps: wgpu::Buffer,
    step_stride: u64,
    state: [wgpu::Buffer; 2],
    temporal: wgpu::Buffer,
    history: [wgpu::Buffer; 2],
    /// [`crate::Settings::temporal_window`]; 0: no jitter, no history.
    window: u32,
    /// The bin tables of a jitter period (empty without the jitter).
    tables: Vec<[BinUniform; MAX_BINS]>,
    temporal_state: std::sync::Mutex<TemporalState>,
    resolution: u32,
}

impl Sweep {
    /// `injected` (f32 SH, `[channel][cell]`) is what the sweep carries; `accum` receives the
    /// sum; `volume` are the resolved textures (R, G, B, luminance); `transmittance` is the
    /// bins' ([`transmittance_bytes`]) and `faces` the propagation faces' (slot 0 is read for
    /// the faces a beam crosses sideways), both read when `occlusion`. `window`:
    /// [`crate::Settings::temporal_window`].
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        device: &wgpu::Device,
        resolution: u32,
        k: u32,
        window: u32,
        occlusion: bool,
        luminance: bool,
        injected: &wgpu::Buffer,
        accum: &wgpu::Buffer,
        volume: &[wgpu::TextureView; 5],
        transmittance: &wgpu::Buffer,
        faces: &wgpu::Buffer,
    ) -> Self {
        let module = util::shader(device, "lpv.sweep", include_str!("sweep.wgsl"));
        let d3 = wgpu::TextureViewDimension::D3;
        let step_entry = wgpu::BindGroupLayoutEntry {
            binding: 1,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Storage { read_only: true },
                has_dynamic_offset: true,
                min_binding_size: wgpu::BufferSize::new(std::mem::size_of::<StepUniform>() as u64),
            },
            count: None,
        };
        let layout = util::layout(
            device,
            "lpv.sweep",
            &[
                util::params(0),
                step_entry,
                util::storage(2, true),
                util::storage(3, false),
                util::storage(4, true),
                util::storage(5, false),
                util::storage(6, true),
                util::storage_texture(7, crate::VOLUME_FORMAT, d3),
                util::storage_texture(8, crate::VOLUME_FORMAT, d3),
                util::storage_texture(9, crate::VOLUME_FORMAT, d3),
                util::storage_texture(10, crate::VOLUME_FORMAT, d3),
                util::storage(11, true),
                // The bin table again, as a uniform buffer (sweep.wgsl `table`).
                util::uniform(16),
            ],
        );
        let resolve_layout = util::layout(
            device,
            "lpv.sweep.resolve",
            &[
                util::params(0),
                util::storage(3, false),
                util::storage_texture(7, crate::VOLUME_FORMAT, d3),
                util::storage_texture(8, crate::VOLUME_FORMAT, d3),
                util::storage_texture(9, crate::VOLUME_FORMAT, d3),
                util::storage_texture(10, crate::VOLUME_FORMAT, d3),
                util::params(12),
                util::storage(13, true),
                util::storage(14, false),
            ],
        );
        let constants = [
            ("K", k as f64),
            ("OCCLUSION", occlusion as u32 as f64),
            ("LUMINANCE_VOLUME", luminance as u32 as f64),
            ("TEMPORAL", (window > 0) as u32 as f64),
        ];
        let slice = util::compute_pipeline_with(device, "lpv.sweep.slice", &module, "sweep_slice", &layout, &constants);
        let resolve =
            util::compute_pipeline_with(device, "lpv.sweep.resolve", &module, "resolve", &resolve_layout, &constants);
        let cube_layout = util::layout(
            device,
            "lpv.sweep.resolve_cube",
            &[
                util::params(0),
                util::storage(3, false),
                util::params(12),
                util::storage(13, true),
                util::storage(14, false),
                util::storage_texture(15, crate::VOLUME_FORMAT, d3),
            ],
        );
        let resolve_cube = util::compute_pipeline_with(
            device,
            "lpv.sweep.resolve_cube",
            &module,
            "resolve_cube",
            &cube_layout,
            &constants,
        );
        let params = {
            use wgpu::util::DeviceExt;
            let grid: GridUniform = bytemuck::Zeroable::zeroed();
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("lpv.sweep.params"),
                contents: bytemuck::bytes_of(&SweepUniforms {
                    grid,
                    phase: [0; 4],
                    bins: bin_table(k),
                    shapes: shape_table(k),
                }),
                usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            })
        };
        // One step uniform per dispatch, at the adapter's dynamic-offset alignment.
        let step_stride =
            (device.limits().min_storage_buffer_offset_alignment as u64).max(std::mem::size_of::<StepUniform>() as u64);
        let steps = {
            use wgpu::util::DeviceExt;
            let mut bytes = vec![0u8; (step_stride * 3 * resolution as u64) as usize];
            for axis in 0..3u32 {
                for t in 0..resolution {
                    let at = (step_stride * (axis * resolution + t) as u64) as usize;
                    let u = StepUniform { axis, t, _pad: [0; 2] };
                    bytes[at..at + std::mem::size_of::<StepUniform>()].copy_from_slice(bytemuck::bytes_of(&u));
                }
            }
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("lpv.sweep.steps"),
                contents: &bytes,
                usage: wgpu::BufferUsages::STORAGE,
            })
        };
        let state = ["lpv.sweep.state.x", "lpv.sweep.state.y"].map(|label| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: state_bytes(resolution, k),
                usage: wgpu::BufferUsages::STORAGE,
                mapped_at_creation: false,
            })
        });
        let group = |label: &str, src: &wgpu::Buffer, dst: &wgpu::Buffer| {
            util::bind_group(
                device,
                label,
                &layout,
                &[
                    (0, params.as_entire_binding()),
                    (
                        1,
                        wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                            buffer: &steps,
                            offset: 0,
                            size: wgpu::BufferSize::new(std::mem::size_of::<StepUniform>() as u64),
                        }),
                    ),
                    (2, injected.as_entire_binding()),
                    (3, accum.as_entire_binding()),
                    (4, src.as_entire_binding()),
                    (5, dst.as_entire_binding()),
                    (6, transmittance.as_entire_binding()),
                    (16, params.as_entire_binding()),
                    (7, wgpu::BindingResource::TextureView(&volume[0])),
                    (8, wgpu::BindingResource::TextureView(&volume[1])),
                    (9, wgpu::BindingResource::TextureView(&volume[2])),
                    (10, wgpu::BindingResource::TextureView(&volume[3])),
                    (11, faces.as_entire_binding()),
                ],
            )
        };
        let groups = [group("lpv.sweep.x_to_y", &state[0], &state[1]), group("lpv.sweep.y_to_x", &state[1], &state[0])];
        let temporal = util::params_buffer(device, "lpv.sweep.temporal", std::mem::size_of::<TemporalUniform>() as u64);
        let history = ["lpv.sweep.history.x", "lpv.sweep.history.y"].map(|label| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: history_bytes(resolution, window),
                usage: wgpu::BufferUsages::STORAGE,
                mapped_at_creation: false,
            })
        });
        let resolve_group = |label: &str, src: &wgpu::Buffer, dst: &wgpu::Buffer| {
            util::bind_group(
                device,
                label,
                &resolve_layout,
                &[
                    (0, params.as_entire_binding()),
                    (3, accum.as_entire_binding()),
                    (7, wgpu::BindingResource::TextureView(&volume[0])),
                    (8, wgpu::BindingResource::TextureView(&volume[1])),
                    (9, wgpu::BindingResource::TextureView(&volume[2])),
                    (10, wgpu::BindingResource::TextureView(&volume[3])),
                    (12, temporal.as_entire_binding()),
                    (13, src.as_entire_binding()),
                    (14, dst.as_entire_binding()),
                ],
            )
        };
        let resolve_groups = [
            resolve_group("lpv.sweep.resolve.x_to_y", &history[0], &history[1]),
            resolve_group("lpv.sweep.resolve.y_to_x", &history[1], &history[0]),
        ];
        let cube_group = |label: &str, src: &wgpu::Buffer, dst: &wgpu::Buffer| {
            util::bind_group(
                device,
                label,
                &cube_layout,
                &[
                    (0, params.as_entire_binding()),
                    (3, accum.as_entire_binding()),
                    (12, temporal.as_entire_binding()),
                    (13, src.as_entire_binding()),
                    (14, dst.as_entire_binding()),
                    (15, wgpu::BindingResource::TextureView(&volume[4])),
                ],
            )
        };
        let cube_groups = [
            cube_group("lpv.sweep.resolve_cube.x_to_y", &history[0], &history[1]),
            cube_group("lpv.sweep.resolve_cube.y_to_x", &history[1], &history[0]),
        ];
        let tables =
            if window > 0 { (0..reference::JITTER_PERIOD).map(|f| jittered_table(k, f)).collect() } else { Vec::new() };
        Self {
            slice,
            resolve,
            groups,
            resolve_groups,
            resolve_cube,
            cube_groups,
            params,
            steps,
            step_stride,
            state,
            temporal,
            history,
            window,
            tables,
            temporal_state: Default::default(),
            resolution,
        }
    }

    /// This frame's placement and, with the history, this frame's jitter and blend: `changed`
    /// says the light in the volume may differ from the last frame's (a light, the camera's
    /// surfels or the placement moved), `reset` that the history is to be dropped.
    pub fn prepare(&self, queue: &wgpu::Queue, grid: GridUniform, changed: bool, reset: bool) {
        if self.window == 0 {
            queue.write_buffer(
                &self.params,
                std::mem::offset_of!(SweepUniforms, grid) as u64,
                bytemuck::bytes_of(&grid),
            );
            return;
        }
        let mut t = self
            .temporal_state
            .lock()
            .expect("the sweep's temporal state is never poisoned: nothing panics holding it");
        let bins = self.tables[(t.frame % reference::JITTER_PERIOD) as usize];
        let phase = [reference::dither_phase(t.frame), 0, 0, 0];
        // The bins' shapes do not move with the jitter: written once, in new.
        queue.write_buffer(&self.params, std::mem::offset_of!(SweepUniforms, grid) as u64, bytemuck::bytes_of(&grid));
        queue.write_buffer(&self.params, std::mem::offset_of!(SweepUniforms, phase) as u64, bytemuck::bytes_of(&phase));
        queue.write_buffer(&self.params, std::mem::offset_of!(SweepUniforms, bins) as u64, bytemuck::bytes_of(&bins));
        // Where this volume's cells lie in the previous one's; another cell size, or a first
        // frame, has no history to read.
        let offset = match t.previous {
            Some((origin, cell)) if cell == grid.cell_size && !reset => {
                let d = glam::Vec3::from(grid.origin) - glam::Vec3::from(origin);
                let cells = d / grid.cell_size;
                // Snapped placements move in whole cells up to the origins' rounding.
                let rounded = cells.round();
                Some(if (cells - rounded).abs().max_element() < 1e-3 { rounded } else { cells })
            }
            _ => None,
        };
        let history = if offset.is_some() { t.history } else { History::default() };
        // A whole-cell move reads the same light from the previous cells (only cells entering
        // the volume start afresh): no change. A fractional one resamples the history and moves
        // the cells' bounds through the geometry: a change.
        let moved = offset.is_some_and(|o| o != o.round());
        let (alpha, history) = history.next(self.window, changed || moved);
        let u = TemporalUniform { offset: offset.unwrap_or_default().to_array(), alpha };
        queue.write_buffer(&self.temporal, 0, bytemuck::bytes_of(&u));
        t.history = history;
        t.previous = Some((grid.origin, grid.cell_size));
        t.frame = t.frame.wrapping_add(1);
        t.parity ^= 1;
    }

    /// Frames the last prepared frame's light averages: 1 after a reset, up to the window while
    /// the scene changes and settles, more once it has been still (a cumulative mean); 0 without
    /// the temporal jitter.
    pub fn history_frames(&self) -> u32 {
        if self.window == 0 {
            return 0;
        }
        self.temporal_state.lock().map_or(0, |t| t.history.count)
    }

    /// The `3 n` slices, then the resolve into the textures.
    pub fn dispatch(&self, pass: &mut wgpu::ComputePass) {
        let n = self.resolution;
        // A thread per cell of a slice and its border.
        let g = util::workgroups((n + 2) * (n + 2), 64);
        pass.set_pipeline(&self.slice);
        for axis in 0..3 {
            for t in 0..n {
                let offset = (self.step_stride * (axis * n + t) as u64) as u32;
                // Slice t reads what slice t - 1 wrote (t = 0 reads nothing).
                pass.set_bind_group(0, &self.groups[(t % 2) as usize], &[offset]);
                pass.dispatch_workgroups(g, 1, 1);
            }
        }
        self.dispatch_resolve(pass);
    }

    fn dispatch_resolve(&self, pass: &mut wgpu::ComputePass) {
        let n = self.resolution;
        pass.set_pipeline(&self.resolve);
        // prepare flipped the parity: this frame reads the history the last one wrote.
        let parity = self.temporal_state.lock().map_or(0, |t| t.parity);
        pass.set_bind_group(0, &self.resolve_groups[parity], &[]);
        pass.dispatch_workgroups(util::workgroups(n, 8), util::workgroups(n, 4), util::workgroups(n, 2));
        self.dispatch_resolve_cube(pass, parity);
    }

    fn dispatch_resolve_cube(&self, pass: &mut wgpu::ComputePass, parity: usize) {
        let n = self.resolution;
        pass.set_pipeline(&self.resolve_cube);
        pass.set_bind_group(0, &self.cube_groups[parity], &[]);
        pass.dispatch_workgroups(util::workgroups(n, 8), util::workgroups(n, 4), util::workgroups(n, 2));
    }

    /// The resolves again after the cached lights added to the sum (see
    /// `TransportPass::resolve_history`): both when they blend with a history; otherwise the
    /// lights' own resolve wrote the SH textures, and only the irradiance by axis is left.
    pub fn dispatch_resolve_after_lights(&self, pass: &mut wgpu::ComputePass) {
        if self.window > 0 {
            self.dispatch_resolve(pass);
        } else {
            self.dispatch_resolve_cube(pass, 0);
        }
    }

    pub fn gpu_bytes(&self) -> u64 {
        [&self.params, &self.steps, &self.state[0], &self.state[1], &self.temporal, &self.history[0], &self.history[1]]
            .iter()
            .map(|b| b.size())
            .sum()
    }
}

/// Bytes of one history buffer: `[channel][cell]` f32 SH with the history, a placeholder
/// without.
pub(crate) fn history_bytes(n: u32, window: u32) -> u64 {
    if window > 0 {
        crate::accum_bytes(n)
    } else {
        16
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::mem::offset_of;

    #[test]
    fn uniforms_match_wgsl_layout() {
        let source = format!("{}\n{}", util::SH_WGSL, include_str!("sweep.wgsl"));
        util::assert_wgsl_layout(
            &source,
            "Bin",
            std::mem::size_of::<BinUniform>(),
            &[
                ("basis", offset_of!(BinUniform, basis)),
                ("shift", offset_of!(BinUniform, shift)),
                ("inv_projected", offset_of!(BinUniform, inv_projected)),
                ("slot", offset_of!(BinUniform, slot)),
            ],
        );
        util::assert_wgsl_layout(
            &source,
            "BinShape",
            std::mem::size_of::<BinShape>(),
            &[("cone", offset_of!(BinShape, cone)), ("square", offset_of!(BinShape, square))],
        );
        util::assert_wgsl_layout(
            &source,
            "SweepParams",
            std::mem::size_of::<SweepUniforms>(),
            &[
                ("grid", offset_of!(SweepUniforms, grid)),
                ("phase", offset_of!(SweepUniforms, phase)),
                ("bins", offset_of!(SweepUniforms, bins)),
                ("shapes", offset_of!(SweepUniforms, shapes)),
            ],
        );
        assert!(source.contains(&format!("bins: array<Bin, {MAX_BINS}>")));
        util::assert_wgsl_layout(
            &source,
            "Temporal",
            std::mem::size_of::<TemporalUniform>(),
            &[("offset", offset_of!(TemporalUniform, offset)), ("alpha", offset_of!(TemporalUniform, alpha))],
        );
    }

    /// The weight of the old light after `frames` more frames of a still scene, starting from
    /// `h` on the frame of a change.
    fn old_weight(window: u32, mut h: History, frames: u32) -> f64 {
        let mut old = 1.0f64;
        for f in 0..frames {
            let (alpha, next) = h.next(window, f == 0);
            old *= 1.0 - alpha as f64;
            h = next;
        }
        old
    }

    #[test]
    fn a_change_reaches_ninety_percent_within_the_stated_frames() {
        for window in [2, 4, 8, 16] {
            // A converged history (a long still scene), then one change.
            let converged = History { count: MAX_HISTORY, still: u32::MAX };
            let stated = (0.1f64.ln() / (1.0 - 1.0 / window as f64).ln()).ceil() as u32;
            assert!(old_weight(window, converged, stated) <= 0.1, "window {window}");
            assert!(old_weight(window, converged, stated - 1) > 0.1, "window {window}: faster than stated");
            // And it keeps falling: a cumulative mean after the settling frames.
            let settle = History::settle_frames(window);
            assert!(old_weight(window, converged, settle) <= 0.01 + 1e-9);
            assert!(old_weight(window, converged, 4 * settle) < 0.5 * old_weight(window, converged, settle));
        }
    }

    #[test]
    fn a_still_scene_averages_every_frame_since_a_reset() {
        // After a reset, frame j enters with weight 1 / (j + 1): the plain mean of all frames.
        let mut h = History::default();
        for j in 0..MAX_HISTORY {
            let (alpha, next) = h.next(8, false);
            assert!((alpha as f64 - 1.0 / (j + 1) as f64).abs() < 1e-7, "frame {j}: {alpha}");
            h = next;
        }
        // Past MAX_HISTORY, a moving mean of that many frames.
        assert_eq!(h.next(8, false).0, 1.0 / (MAX_HISTORY + 1) as f32);
        // A scene that keeps changing: the weight stays 1 / window.
        let mut h = History::default();
        let mut last = 0.0;
        for _ in 0..50 {
            let (alpha, next) = h.next(8, true);
            last = alpha;
            h = next;
        }
        assert_eq!(last, 1.0 / 8.0);
    }
}
