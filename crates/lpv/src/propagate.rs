//! `lpv.propagate`: iterative propagation (N.5.4, Appendix C), one dispatch per step, and the
//! resolve of the accumulated result into three filterable 3D textures (fused into the last
//! step).

use crate::reference::{self, PropagationScheme};
use crate::sh;
use crate::util;
use crate::GridUniform;
use wgpu::TextureFormat;

/// One face of the table `lpv.propagate` reads (WGSL `struct Face`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct FaceUniform {
    /// `sh_basis(w) * Omega`: projects a neighbour's SH vector to the flux through the face.
    pub basis: [f32; 4],
    /// `sh_project_cosine_lobe(axis) / pi`: the re-emitted lobe per watt.
    pub lobe: [f32; 4],
    /// Transmittance slot of the face ([`reference::geometry::transmittance_slot`]).
    pub slot: u32,
    pub _pad: [u32; 3],
}

/// Faces per direction in the table: the most any scheme uses (five faces).
pub(crate) const MAX_FACES: usize = 5;

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct PropagateUniforms {
    pub grid: GridUniform,
    pub faces: [FaceUniform; 6 * MAX_FACES],
    pub back: [[f32; 4]; 6],
}

/// The face table of `scheme`, from the f64 reference: what a neighbour in direction
/// `reference::DIRECTIONS[k]` sends through each face, in the order of
/// [`reference::propagation_faces`]; and per direction the lobe pointing back (multiple bounces).
pub(crate) fn face_table(scheme: PropagationScheme) -> ([FaceUniform; 6 * MAX_FACES], [[f32; 4]; 6]) {
    let mut faces = [FaceUniform::default(); 6 * MAX_FACES];
    let mut back = [[0.0; 4]; 6];
    let f32s = |v: sh::Sh4| v.map(|c| c as f32);
    for (k, &d) in reference::DIRECTIONS.iter().enumerate() {
        for (f, (w, omega, axis)) in reference::propagation_faces(d, scheme).into_iter().enumerate() {
            let (_, _, slot) = reference::geometry::transmittance_slot(glam::IVec3::ZERO, d, axis);
            faces[k * MAX_FACES + f] = FaceUniform {
                basis: f32s(sh::sh_basis(w).map(|c| c * omega)),
                lobe: f32s(sh::sh_project_cosine_lobe(axis).map(|c| c / std::f64::consts::PI)),
                slot: slot as u32,
                _pad: [0; 3],
            };
        }
        back[k] = f32s(sh::sh_project_cosine_lobe(-d.as_dvec3()).map(|c| c / std::f64::consts::PI));
    }
    (faces, back)
}

/// Storage of the resolved volume: filterable everywhere, half the bytes of f32.
pub const VOLUME_FORMAT: TextureFormat = TextureFormat::Rgba16Float;

/// How the steps are specialised: fixed for the life of the volume.
#[derive(Clone, Copy, Debug)]
pub(crate) struct PropagateConfig {
    pub scheme: PropagationScheme,
    pub occlusion: bool,
    pub bounces: bool,
    pub half: bool,
    /// Write the luminance volume too (for the dampening).
    pub luminance: bool,
    /// Gather from workgroup tiles ([`crate::PropagationKernel::Tiled`]).
    pub tiled: bool,
}

impl PropagateConfig {
    /// Whether the steps run in flux form (propagate.wgsl, `propagate_flux`): six directions,
    /// no bounces, the plain gather.
    pub fn flux(&self) -> bool {
        self.scheme == PropagationScheme::SixDirection && !self.bounces && !self.tiled
    }

    /// Whether the steps read the six straight-through transmittances packed per cell
    /// (`faces6`, written by `pack_faces`): six directions with occlusion.
    pub fn packs_faces(&self) -> bool {
        self.occlusion && self.scheme == PropagationScheme::SixDirection
    }
}

impl PropagateConfig {
    /// Bytes of one SH vector in the ping-pong volumes.
    pub fn vector_bytes(&self) -> u64 {
        if self.half {
            8
        } else {
            16
        }
    }
}

/// The storage buffers of the steps for a `resolution^3` volume, `[b, c, first step, faces6]`
/// with their labels and bytes. The ping-pong volumes have a border of one zero cell on every
/// side (propagate.wgsl, padded_index), never written, and hold three SH vectors per cell, or in
/// flux form six directions' rgb fluxes between steps; `faces6` is one texel unless the steps
/// read packed six-direction transmittance.
pub(crate) fn buffer_bytes(resolution: u32, config: PropagateConfig) -> [(&'static str, u64); 4] {
    let per_cell = config.vector_bytes() * (resolution as u64 + 2).pow(3);
    let between_steps = if config.flux() { 6 } else { 3 };
    [
        ("lpv.volume.b", between_steps * per_cell),
        ("lpv.volume.c", between_steps * per_cell),
        ("lpv.volume.first_step", 3 * per_cell),
        ("lpv.propagate.faces6", 16 * if config.packs_faces() { (resolution as u64).pow(3) } else { 1 }),
    ]
}

pub(crate) struct Propagate {
    /// `[first, middle, last, first and last]` steps.
    steps: [wgpu::ComputePipeline; 4],
    resolve: wgpu::ComputePipeline,
    /// Six directions with occlusion: packs the transmittance the steps read into `faces6`.
    pack_faces: Option<wgpu::ComputePipeline>,
    /// SH form `[a -> y, y -> b, b -> c, c -> b]`: the first step reads the injected volume `a`
    /// and writes its result `y`, which every later step reads too (propagate.wgsl); flux form
    /// `[a -> b, b -> c, c -> b]`, the first step writing `y` besides.
    groups: Vec<wgpu::BindGroup>,
    params: wgpu::Buffer,
    b: wgpu::Buffer,
    c: wgpu::Buffer,
    y: wgpu::Buffer,
    faces6: wgpu::Buffer,
    placeholder: wgpu::Buffer,
    /// The steps run in flux form ([`PropagateConfig::flux`]).
    flux: bool,
    resolution: u32,
}

/// Threads per workgroup along x, y, z (`@workgroup_size` and `TX`, `TY`, `TZ` in propagate.wgsl;
/// 8 x 4 x 2 measured best of 8 x 4 x 2, 16 x 2 x 2, 8 x 8 x 1 and 4 x 4 x 4 on lavapipe).
const WORKGROUP: [u32; 3] = [8, 4, 2];

impl Propagate {
    /// `a` holds the injected intensities (f32, `[channel][cell][4]`) and is the first source;
    /// `accum` receives the sum. `volume` are the resolved textures (R, G, B, luminance).
    /// `transmittance` and `face_albedo` are what `lpv.geometry_resolve` writes.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        device: &wgpu::Device,
        resolution: u32,
        config: PropagateConfig,
        a: &wgpu::Buffer,
        accum: &wgpu::Buffer,
        volume: &[wgpu::TextureView; 5],
        transmittance: &wgpu::Buffer,
        face_albedo: &wgpu::Buffer,
    ) -> Self {
        let module = util::shader(device, "lpv.propagate", include_str!("propagate.wgsl"));
        let d3 = wgpu::TextureViewDimension::D3;
        let layout = util::layout(
            device,
            "lpv.propagate",
            &[
                util::params(0),
                util::storage(1, true),
                util::storage(2, false),
                util::storage(3, false),
                util::storage_texture(4, VOLUME_FORMAT, d3),
                util::storage_texture(5, VOLUME_FORMAT, d3),
                util::storage_texture(6, VOLUME_FORMAT, d3),
                util::storage(7, true),
                util::storage(8, true),
                util::storage(9, false),
                util::storage_texture(10, VOLUME_FORMAT, d3),
                util::storage(11, true),
                util::storage(12, true),
                util::storage(13, false),
            ],
        );
        let faces = match config.scheme {
            PropagationScheme::SixDirection => 1.0,
            PropagationScheme::FiveFace => MAX_FACES as f64,
        };
        let pipeline = |label: &str, entry: &str, first: bool, last: bool| {
            // The first step carries the VPLs out of their surfaces' cells: never occluded.
            let occlusion = config.occlusion && !first;
            let constants = [
                ("FACES", faces),
                ("OCCLUSION", occlusion as u32 as f64),
                ("BOUNCES", (occlusion && config.bounces) as u32 as f64),
                ("FIRST", first as u32 as f64),
                ("LAST", last as u32 as f64),
                ("HALF", config.half as u32 as f64),
                ("LUMINANCE_VOLUME", config.luminance as u32 as f64),
                ("TILED", config.tiled as u32 as f64),
            ];
            util::compute_pipeline_with(device, label, &module, entry, &layout, &constants)
        };
        let flux = config.flux();
        let step = if flux { "propagate_flux" } else { "propagate" };
        let steps = [
            pipeline("lpv.propagate.first", step, true, false),
            pipeline("lpv.propagate.step", step, false, false),
            pipeline("lpv.propagate.last", step, false, true),
            pipeline("lpv.propagate.only", step, true, true),
        ];
        let resolve = pipeline("lpv.propagate.resolve", "resolve", true, true);
        let pack_faces = config.packs_faces().then(|| pipeline("lpv.propagate.pack_faces", "pack_faces", false, false));
        // The face table depends on the scheme alone: written once; `prepare` writes the grid.
        let params = {
            use wgpu::util::DeviceExt;
            let (faces, back) = face_table(config.scheme);
            let grid: GridUniform = bytemuck::Zeroable::zeroed();
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("lpv.propagate.params"),
                contents: bytemuck::bytes_of(&PropagateUniforms { grid, faces, back }),
                usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
            })
        };
        let [b, c, y, faces6] = buffer_bytes(resolution, config).map(|(label, size)| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size,
                usage: wgpu::BufferUsages::STORAGE,
                mapped_at_creation: false,
            })
        });
        let placeholder = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("lpv.propagate.placeholder"),
            size: 16,
            usage: wgpu::BufferUsages::STORAGE,
            mapped_at_creation: false,
        });
        // The first step's result is bound for reading in every group but the one that writes
        // it (a buffer may not be bound read-only and writable in one dispatch): that group
        // binds the other ping-pong volume there, which the first step does not read.
        let group = |label: &str, src: &wgpu::Buffer, dst: &wgpu::Buffer, first: &wgpu::Buffer, first_out| {
            util::bind_group(
                device,
                label,
                &layout,
                &[
                    (0, params.as_entire_binding()),
                    (1, src.as_entire_binding()),
                    (2, dst.as_entire_binding()),
                    (3, accum.as_entire_binding()),
                    (4, wgpu::BindingResource::TextureView(&volume[0])),
                    (5, wgpu::BindingResource::TextureView(&volume[1])),
                    (6, wgpu::BindingResource::TextureView(&volume[2])),
                    (7, transmittance.as_entire_binding()),
                    (8, face_albedo.as_entire_binding()),
                    (9, faces6.as_entire_binding()),
                    (10, wgpu::BindingResource::TextureView(&volume[3])),
                    (11, a.as_entire_binding()),
                    (12, first.as_entire_binding()),
                    (13, wgpu::Buffer::as_entire_binding(first_out)),
                ],
            )
        };
        let p = &placeholder;
        let groups = if flux {
            // The first step writes y and y's fluxes (into b); the others ping-pong fluxes.
            vec![
                group("lpv.propagate.a_to_b", a, &b, &c, &y),
                group("lpv.propagate.b_to_c", &b, &c, &y, p),
                group("lpv.propagate.c_to_b", &c, &b, &y, p),
            ]
        } else {
            vec![
                group("lpv.propagate.a_to_y", a, &y, &c, p),
                group("lpv.propagate.y_to_b", &y, &b, &y, p),
                group("lpv.propagate.b_to_c", &b, &c, &y, p),
                group("lpv.propagate.c_to_b", &c, &b, &y, p),
            ]
        };
        Self { steps, resolve, pack_faces, groups, params, b, c, y, faces6, placeholder, flux, resolution }
    }

    /// Whether the steps run in flux form ([`PropagateConfig::flux`]).
    pub fn flux(&self) -> bool {
        self.flux
    }

    /// This frame's placement (the face table was written at creation).
    pub fn prepare(&self, queue: &wgpu::Queue, grid: GridUniform) {
        queue.write_buffer(
            &self.params,
            std::mem::offset_of!(PropagateUniforms, grid) as u64,
            bytemuck::bytes_of(&grid),
        );
    }

    /// `iterations` steps, the last resolving into the textures (with none, the injected volume
    /// alone is resolved).
    pub fn dispatch(&self, pass: &mut wgpu::ComputePass, iterations: u32) {
        let n = self.resolution;
        let g = WORKGROUP.map(|w| util::workgroups(n, w));
        if let Some(pack) = self.pack_faces.as_ref().filter(|_| iterations > 1) {
            pass.set_pipeline(pack);
            pass.set_bind_group(0, &self.groups[0], &[]);
            pass.dispatch_workgroups(g[0], g[1], g[2]);
        }
        if iterations == 0 {
            pass.set_pipeline(&self.resolve);
            pass.set_bind_group(0, &self.groups[0], &[]);
            pass.dispatch_workgroups(g[0], g[1], g[2]);
            return;
        }
        for i in 0..iterations {
            let (first, last) = (i == 0, i + 1 == iterations);
            let pipeline = match (first, last) {
                (true, false) => &self.steps[0],
                (false, false) => &self.steps[1],
                (false, true) => &self.steps[2],
                (true, true) => &self.steps[3],
            };
            // SH form: a -> y, y -> b, then b and c alternate; flux form: a -> b (and y), then
            // b and c alternate.
            let group = match (i, self.flux) {
                (0, _) => 0,
                (_, true) => 1 + (i as usize - 1) % 2,
                (1, false) => 1,
                (_, false) => 2 + (i as usize - 2) % 2,
            };
            pass.set_pipeline(pipeline);
            pass.set_bind_group(0, &self.groups[group], &[]);
            pass.dispatch_workgroups(g[0], g[1], g[2]);
        }
    }

    pub fn gpu_bytes(&self) -> u64 {
        [&self.params, &self.b, &self.c, &self.y, &self.faces6, &self.placeholder].iter().map(|b| b.size()).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniforms_match_wgsl_layout() {
        let src = format!("{}\n{}", util::SH_WGSL, include_str!("propagate.wgsl"));
        util::assert_wgsl_layout(
            &src,
            "PropagateParams",
            std::mem::size_of::<PropagateUniforms>(),
            &[
                ("grid", std::mem::offset_of!(PropagateUniforms, grid)),
                ("faces", std::mem::offset_of!(PropagateUniforms, faces)),
                ("back", std::mem::offset_of!(PropagateUniforms, back)),
            ],
        );
        util::assert_wgsl_layout(
            &src,
            "Face",
            std::mem::size_of::<FaceUniform>(),
            &[
                ("basis", std::mem::offset_of!(FaceUniform, basis)),
                ("lobe", std::mem::offset_of!(FaceUniform, lobe)),
                ("slot", std::mem::offset_of!(FaceUniform, slot)),
                ("_pad0", std::mem::offset_of!(FaceUniform, _pad)),
                ("_pad1", std::mem::offset_of!(FaceUniform, _pad) + 4),
                ("_pad2", std::mem::offset_of!(FaceUniform, _pad) + 8),
            ],
        );
    }

    #[test]
    fn workgroup_size_matches_wgsl() {
        let wgsl = include_str!("propagate.wgsl");
        let [x, y, z] = WORKGROUP;
        assert_eq!(wgsl.matches(&format!("@workgroup_size({x}, {y}, {z})")).count(), 4);
        for (name, v) in [("TX", x), ("TY", y), ("TZ", z)] {
            assert!(wgsl.contains(&format!("const {name}: u32 = {v}u;")), "{name} is not {v}");
        }
    }

    #[test]
    fn face_tables_conserve_the_flux_a_cell_sends() {
        // A cell of constant intensity I0 Y0,0 (an isotropic emitter) sends I0 C0 Omega through
        // each face; the faces of one direction cover 4 pi / 6, so every direction sends
        // I0 C0 4 pi / 6 in both schemes, and the lobe over pi re-emits exactly that flux
        // (its integral, LOBE_C0 / (pi C0)... over the sphere, is 1).
        for scheme in [PropagationScheme::SixDirection, PropagationScheme::FiveFace] {
            let (faces, back) = face_table(scheme);
            for k in 0..6 {
                let omega: f64 = faces[k * MAX_FACES..(k + 1) * MAX_FACES].iter().map(|f| f.basis[0] as f64).sum();
                let want = sh::SH_C0 * reference::FACE_SOLID_ANGLE;
                assert!((omega - want).abs() < 1e-6, "{scheme:?} direction {k}: {omega} vs {want}");
                for f in &faces[k * MAX_FACES..(k + 1) * MAX_FACES] {
                    if f.basis[0] != 0.0 {
                        let emitted = f.lobe[0] as f64 * 4.0 * std::f64::consts::PI * sh::SH_C0;
                        assert!((emitted - 1.0).abs() < 1e-6, "{scheme:?}: the lobe emits {emitted} per watt");
                    }
                }
                assert!((back[k][0] as f64 - sh::LOBE_C0 / std::f64::consts::PI).abs() < 1e-7);
            }
        }
    }
}
