//! `lpv.geometry_inject` and `lpv.geometry_resolve`: the geometry volume (fuzzy occlusion,
//! Kaplanyan and Dachsbacher 2010) from the RSMs' and the G-buffer's surfels, and the
//! transmittance of every face that propagation reads.

use crate::util;
use crate::GridUniform;
use glam::Mat4;

/// i32 (fixed point) per geometry cell and source: `|n.w|` blocking in SH bands 0 and 2.
const COEFFICIENTS: u64 = 6;
/// f32 per light-volume cell in the transmittance buffer: 3 faces x 5 directions.
pub(crate) const TRANSMITTANCE_PER_CELL: u64 = 15;
/// Surfels per thread along each axis in `lpv.geometry_inject` (`BLOCK` in geometry.wgsl).
const INJECT_BLOCK: u32 = 4;
/// f32 per light-volume cell in the face-albedo buffer: 3 faces x rgb(a).
pub(crate) const FACE_ALBEDO_PER_CELL: u64 = 12;
/// i32 per source and light-volume cell of the surface sums (`W_a`, `M_a` for three axes).
const SURFACE_SUMS: u64 = 6;
/// u32 per light-volume cell in the surfaces buffer: per axis pack2x16unorm(plane, coverage).
pub(crate) const SURFACES_PER_CELL: u64 = 3;

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct GeometryInjectUniforms {
    pub grid: GridUniform,
    pub world_from_clip: [[f32; 4]; 4],
    pub source_offset: u32,
    pub albedo_mode: u32,
    pub albedo_offset: u32,
    pub downsample: u32,
    pub albedo_scale: [f32; 4],
    pub units_per_cell_area: f32,
    pub surfaces_offset: u32,
    pub _pad2: u32,
    pub _pad3: u32,
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct GeometryResolveUniforms {
    pub grid: GridUniform,
    pub source_count: u32,
    pub albedo_offset: u32,
    pub cell_areas_per_unit: f32,
    pub surfaces_offset: u32,
}

/// A depth buffer whose texels become blocking surfels.
pub(crate) struct SurfelSource {
    group: wgpu::BindGroup,
    params: wgpu::Buffer,
    /// Surfels along each axis.
    surfels: (u32, u32),
    downsample: u32,
}

/// A depth buffer and what it tells about albedo, as bound.
pub(crate) struct SourceInputs<'a> {
    pub depth: &'a wgpu::TextureView,
    pub normal: &'a wgpu::TextureView,
    /// The G-buffer's albedo, or an RSM's flux (albedo times the light's irradiance).
    pub albedo: &'a wgpu::TextureView,
    pub size: (u32, u32),
    /// Texels per surfel along each axis: the surfel of each `downsample^2` block is its centre
    /// texel with the block's footprint (`reference::geometry::surfel_block`).
    pub downsample: u32,
}

/// How a source's albedo texels become albedo, per frame.
#[derive(Clone, Copy, Debug)]
pub(crate) enum AlbedoFrom {
    /// The texel is the albedo (a G-buffer).
    Texel,
    /// The texel is albedo times this irradiance where the light reaches, zero elsewhere (an RSM).
    LitTexel(glam::Vec3),
    /// No albedo is needed (nothing reads it without multiple bounces): the texel is not read.
    Unused,
}

/// The geometry volume of one set of sources (the bound RSMs and the G-buffer).
pub(crate) struct GeometryBinding {
    sources: Vec<SurfelSource>,
    /// The sources' blocking, then the albedo volume.
    volume: wgpu::Buffer,
    resolve_group: wgpu::BindGroup,
    resolve_params: wgpu::Buffer,
    /// The fixed-point unit in cell cross-sections (`reference::geometry::fixed_point_unit`).
    unit: f64,
}

impl GeometryBinding {
    pub fn gpu_bytes(&self) -> u64 {
        self.volume.size() + self.resolve_params.size() + self.sources.iter().map(|s| s.params.size()).sum::<u64>()
    }

    pub fn volume(&self) -> &wgpu::Buffer {
        &self.volume
    }

    /// What one unit of [`GeometryBinding::volume`] is, in cell cross-sections: `2^-k`.
    pub fn unit(&self) -> f64 {
        self.unit
    }
}

pub(crate) struct Geometry {
    inject: wgpu::ComputePipeline,
    resolve: wgpu::ComputePipeline,
    /// With the sweep transport: the bins' transmittance, a second dispatch of the resolve.
    resolve_bins: Option<wgpu::ComputePipeline>,
    inject_layout: wgpu::BindGroupLayout,
    resolve_layout: wgpu::BindGroupLayout,
    resolution: u32,
    /// The sweep bins' band 0 and 2 bases and face scales (`crate::sweep::bin_bases`).
    bin_bases: wgpu::Buffer,
}

impl Geometry {
    /// `sweep_bins`: the sweep transport's bins per face side (0 without it), whose
    /// transmittance the resolve writes too; `surfaces`: whether the inject sums and the resolve
    /// writes the surfaces in the cells (only `lpv.apply` with `Settings::lookup_surfaces` reads
    /// them).
    pub fn new(
        device: &wgpu::Device,
        resolution: u32,
        model: crate::OcclusionModel,
        sweep_bins: u32,
        surfaces: bool,
    ) -> Self {
        let module = util::shader(device, "lpv.geometry", include_str!("geometry.wgsl"));
        let inject_layout = util::layout(
            device,
            "lpv.geometry_inject",
            &[
                util::params(0),
                util::depth_texture(1),
                util::float_texture(2, false),
                util::storage(3, false),
                util::float_texture(7, false),
                util::uniform(14),
            ],
        );
        let resolve_layout = util::layout(
            device,
            "lpv.geometry_resolve",
            &[
                util::params(4),
                util::storage(5, true),
                util::storage(6, false),
                util::storage(10, false),
                util::uniform(11),
                util::storage(12, false),
                util::storage(13, false),
                util::uniform(15),
            ],
        );
        let constants = [
            ("SQUARED_COSINE", (model == crate::OcclusionModel::SquaredCosine) as u32 as f64),
            ("BINS", (sweep_bins * sweep_bins) as f64),
            ("SURFACES", surfaces as u32 as f64),
        ];
        let inject =
            util::compute_pipeline_with(device, "lpv.geometry_inject", &module, "inject", &inject_layout, &constants);
        let resolve = util::compute_pipeline_with(
            device,
            "lpv.geometry_resolve",
            &module,
            "resolve",
            &resolve_layout,
            &constants,
        );
        let bin_bases = {
            use wgpu::util::DeviceExt;
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("lpv.geometry_resolve.bin_bases"),
                contents: bytemuck::cast_slice(&crate::sweep::bin_bases(sweep_bins.max(1))),
                usage: wgpu::BufferUsages::UNIFORM,
            })
        };
        let resolve_bins = (sweep_bins > 0).then(|| {
            util::compute_pipeline_with(
                device,
                "lpv.geometry_resolve.sweep_bins",
                &module,
                "resolve_sweep_bins",
                &resolve_layout,
                &constants,
            )
        });
        Self { inject, resolve, resolve_bins, inject_layout, resolve_layout, resolution, bin_bases }
    }

    /// i32 of the blocking of `sources` depth buffers, where the albedo volume starts.
    fn albedo_offset(resolution: u32, sources: usize) -> u64 {
        COEFFICIENTS * (resolution as u64 + 1).pow(3) * sources as u64
    }

    /// i32 before the first source's surface sums: the blocking and the albedo volume.
    fn surfaces_offset(resolution: u32, sources: usize) -> u64 {
        Self::albedo_offset(resolution, sources) + 4 * (resolution as u64 + 1).pow(3)
    }

    /// Bytes of the geometry volume for `sources` depth buffers: their blocking, the albedo
    /// volume, their surface sums.
    pub fn volume_bytes(resolution: u32, sources: usize) -> u64 {
        4 * (Self::surfaces_offset(resolution, sources) + SURFACE_SUMS * (resolution as u64).pow(3) * sources as u64)
    }

    /// Bytes of the surfaces buffer the resolve writes (`SURFACES_PER_CELL` u32 per cell).
    pub fn surfaces_bytes(resolution: u32) -> u64 {
        4 * SURFACES_PER_CELL * (resolution as u64).pow(3)
    }

    /// `sources`, in the order of their frames in [`Geometry::prepare`]. The resolve writes
    /// `transmittance`, `face_albedo`, `bin_transmittance` (the sweep bins') and `surfaces`.
    pub fn bind(
        &self,
        device: &wgpu::Device,
        sources: &[SourceInputs],
        transmittance: &wgpu::Buffer,
        face_albedo: &wgpu::Buffer,
        bin_transmittance: &wgpu::Buffer,
        surfaces: &wgpu::Buffer,
    ) -> GeometryBinding {
        let volume = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("lpv.geometry.volume"),
            size: Self::volume_bytes(self.resolution, sources.len()),
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let sizes: Vec<(u32, u32)> = sources.iter().map(|s| s.size).collect();
        let sources: Vec<SurfelSource> = sources
            .iter()
            .enumerate()
            .map(|(i, src)| {
                let params = util::params_buffer(
                    device,
                    &format!("lpv.geometry_inject.params.{i}"),
                    std::mem::size_of::<GeometryInjectUniforms>() as u64,
                );
                let group = util::bind_group(
                    device,
                    &format!("lpv.geometry_inject.{i}"),
                    &self.inject_layout,
                    &[
                        (0, params.as_entire_binding()),
                        (14, params.as_entire_binding()),
                        (1, wgpu::BindingResource::TextureView(src.depth)),
                        (2, wgpu::BindingResource::TextureView(src.normal)),
                        (3, volume.as_entire_binding()),
                        (7, wgpu::BindingResource::TextureView(src.albedo)),
                    ],
                );
                let surfels = crate::reference::geometry::surfel_grid(src.size, src.downsample);
                SurfelSource { group, params, surfels, downsample: src.downsample }
            })
            .collect();
        let resolve_params = util::params_buffer(
            device,
            "lpv.geometry_resolve.params",
            std::mem::size_of::<GeometryResolveUniforms>() as u64,
        );
        let resolve_group = util::bind_group(
            device,
            "lpv.geometry_resolve",
            &self.resolve_layout,
            &[
                (4, resolve_params.as_entire_binding()),
                (15, resolve_params.as_entire_binding()),
                (5, volume.as_entire_binding()),
                (6, transmittance.as_entire_binding()),
                (10, face_albedo.as_entire_binding()),
                (11, self.bin_bases.as_entire_binding()),
                (12, bin_transmittance.as_entire_binding()),
                (13, surfaces.as_entire_binding()),
            ],
        );
        let texels: Vec<u64> = sizes.iter().map(|&(w, h)| w as u64 * h as u64).collect();
        let unit = crate::reference::geometry::fixed_point_unit(&texels);
        GeometryBinding { sources, volume, resolve_group, resolve_params, unit }
    }

    /// `world_from_clip` and albedo of each source, in the order they were bound.
    pub fn prepare(
        &self,
        queue: &wgpu::Queue,
        binding: &GeometryBinding,
        grid: GridUniform,
        frames: &[(Mat4, AlbedoFrom)],
    ) {
        let per_source = (self.resolution + 1).pow(3);
        let albedo_offset = Self::albedo_offset(self.resolution, binding.sources.len()) as u32;
        let surfaces_offset = Self::surfaces_offset(self.resolution, binding.sources.len()) as u32;
        let sums_per_source = (SURFACE_SUMS * (self.resolution as u64).pow(3)) as u32;
        for (i, (src, (m, albedo))) in binding.sources.iter().zip(frames).enumerate() {
            let (albedo_mode, albedo_scale) = match *albedo {
                AlbedoFrom::Texel => (1, [1.0; 4]),
                AlbedoFrom::LitTexel(e) if e.min_element() > 0.0 => (2, (1.0 / e).extend(0.0).to_array()),
                AlbedoFrom::LitTexel(_) | AlbedoFrom::Unused => (0, [0.0; 4]),
            };
            let u = GeometryInjectUniforms {
                grid,
                world_from_clip: m.to_cols_array_2d(),
                source_offset: i as u32 * per_source,
                albedo_mode,
                albedo_offset,
                downsample: src.downsample,
                albedo_scale,
                units_per_cell_area: (1.0 / binding.unit) as f32,
                surfaces_offset: surfaces_offset + i as u32 * sums_per_source,
                _pad2: 0,
                _pad3: 0,
            };
            queue.write_buffer(&src.params, 0, bytemuck::bytes_of(&u));
        }
        let u = GeometryResolveUniforms {
            grid,
            source_count: binding.sources.len() as u32,
            albedo_offset,
            cell_areas_per_unit: binding.unit as f32,
            surfaces_offset,
        };
        queue.write_buffer(&binding.resolve_params, 0, bytemuck::bytes_of(&u));
    }

    pub fn clear(&self, encoder: &mut wgpu::CommandEncoder, binding: &GeometryBinding) {
        encoder.clear_buffer(&binding.volume, 0, None);
    }

    pub fn dispatch_inject(&self, pass: &mut wgpu::ComputePass, binding: &GeometryBinding) {
        pass.set_pipeline(&self.inject);
        for src in &binding.sources {
            pass.set_bind_group(0, &src.group, &[]);
            // One thread per BLOCK x BLOCK surfels (geometry.wgsl), 8 x 8 threads per group.
            let per_group = 8 * INJECT_BLOCK;
            let (x, y) = src.surfels;
            pass.dispatch_workgroups(util::workgroups(x, per_group), util::workgroups(y, per_group), 1);
        }
    }

    pub fn dispatch_resolve(&self, pass: &mut wgpu::ComputePass, binding: &GeometryBinding) {
        pass.set_pipeline(&self.resolve);
        pass.set_bind_group(0, &binding.resolve_group, &[]);
        // Cells 0 to n: the last layer holds the faces on the volume's plus boundary.
        let g = util::workgroups(self.resolution + 1, 4);
        pass.dispatch_workgroups(g, g, g);
        if let Some(bins) = &self.resolve_bins {
            pass.set_pipeline(bins);
            pass.dispatch_workgroups(g, g, g);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::mem::offset_of;

    fn source() -> String {
        format!("{}\n{}", util::SH_WGSL, include_str!("geometry.wgsl"))
    }

    #[test]
    fn uniforms_match_wgsl_layout() {
        util::assert_wgsl_layout(
            &source(),
            "GeometryInjectParams",
            std::mem::size_of::<GeometryInjectUniforms>(),
            &[
                ("grid", offset_of!(GeometryInjectUniforms, grid)),
                ("world_from_clip", offset_of!(GeometryInjectUniforms, world_from_clip)),
                ("source_offset", offset_of!(GeometryInjectUniforms, source_offset)),
                ("albedo_mode", offset_of!(GeometryInjectUniforms, albedo_mode)),
                ("albedo_offset", offset_of!(GeometryInjectUniforms, albedo_offset)),
                ("downsample", offset_of!(GeometryInjectUniforms, downsample)),
                ("albedo_scale", offset_of!(GeometryInjectUniforms, albedo_scale)),
                ("units_per_cell_area", offset_of!(GeometryInjectUniforms, units_per_cell_area)),
                ("surfaces_offset", offset_of!(GeometryInjectUniforms, surfaces_offset)),
                ("_pad2", offset_of!(GeometryInjectUniforms, _pad2)),
                ("_pad3", offset_of!(GeometryInjectUniforms, _pad3)),
            ],
        );
        util::assert_wgsl_layout(
            &source(),
            "GeometryResolveParams",
            std::mem::size_of::<GeometryResolveUniforms>(),
            &[
                ("grid", offset_of!(GeometryResolveUniforms, grid)),
                ("source_count", offset_of!(GeometryResolveUniforms, source_count)),
                ("albedo_offset", offset_of!(GeometryResolveUniforms, albedo_offset)),
                ("cell_areas_per_unit", offset_of!(GeometryResolveUniforms, cell_areas_per_unit)),
                ("surfaces_offset", offset_of!(GeometryResolveUniforms, surfaces_offset)),
            ],
        );
    }

    #[test]
    fn saturating_weight_matches_reference() {
        let want = crate::reference::geometry::SATURATING_WEIGHT;
        assert!(source().contains(&format!("const SATURATING_WEIGHT: f32 = {want:?};")), "{want:?}");
    }

    #[test]
    fn inject_block_matches_wgsl() {
        assert!(source().contains(&format!("const BLOCK: u32 = {INJECT_BLOCK}u;")));
    }

    #[test]
    fn band_two_constants_match_reference() {
        let wgsl = util::SH_WGSL;
        for (name, want) in
            [("SH_C2", crate::sh::SH_C2), ("SH_C2_0", crate::sh::SH_C2_0), ("SH_C2_2", crate::sh::SH_C2_2)]
        {
            let prefix = format!("const {name}:");
            let line = wgsl.lines().find(|l| l.starts_with(&prefix)).unwrap_or_else(|| panic!("{name} missing"));
            let v: f64 = line.split('=').nth(1).unwrap().split(';').next().unwrap().trim().parse().unwrap();
            assert!((v - want).abs() < 1e-12, "{name}: WGSL {v}, reference {want}");
        }
    }
}
