//! `lpv.apply`: indirect radiance of every G-buffer pixel from the volume (N.5.5).

use crate::util;
use crate::GridUniform;
use glam::Mat4;
use wgpu::TextureFormat;

/// The renderer's G-buffer, as `lpv.apply` reads it. All the same size as the output.
#[derive(Clone, Copy)]
pub struct GBufferInputs<'a> {
    /// Camera depth (`texture_depth_2d`, wgpu clip depth 0..1; 1.0 = nothing drawn).
    pub depth: &'a wgpu::TextureView,
    /// xyz = world-space unit normal, facing the camera; any float format.
    pub normal: &'a wgpu::TextureView,
    /// rgb = linear diffuse albedo; any float or unorm format.
    pub albedo: &'a wgpu::TextureView,
}

/// The indirect-light output: linear radiance (W m^-2 sr^-1), rgb, alpha 1.
pub const INDIRECT_FORMAT: TextureFormat = TextureFormat::Rgba32Float;

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct ApplyUniforms {
    pub grid: GridUniform,
    pub world_from_clip: [[f32; 4]; 4],
    pub boxes: [[f32; 4]; crate::cascade::MAX_CASCADES],
    pub index: u32,
    pub count: u32,
    pub band: f32,
    pub debug: u32,
    pub palette: [f32; 4],
}

/// This cascade's part in the combination of [`crate::Cascades`].
#[derive(Clone, Copy, Debug)]
pub(crate) struct CascadeRole<'a> {
    /// This cascade's and the finer ones' placements, finest first (`index + 1` of them).
    pub boxes: &'a [crate::GridPlacement],
    pub count: usize,
    pub band: f32,
    /// `Some(colour)`: write the region weight times the colour instead of light.
    pub debug: Option<[f32; 3]>,
}

pub(crate) struct Apply {
    pipeline: wgpu::ComputePipeline,
    layout: wgpu::BindGroupLayout,
    params: wgpu::Buffer,
    sampler: wgpu::Sampler,
    /// A texel of zero that the finest cascade binds as the finer cascades' output.
    zero: wgpu::TextureView,
    pub output: wgpu::Texture,
    pub output_view: wgpu::TextureView,
}

/// How `lpv.apply` reads the volume (its pipeline's constants).
#[derive(Clone, Copy, Debug)]
pub(crate) struct ApplyRule {
    /// The directional-derivative dampening, reading the luminance volume.
    pub dampening: bool,
    /// Cells in front of the surface at which the volume is read.
    pub lookup_offset: f32,
    /// Read only the cells in front of the surface's plane (`reference::sample_in_front`).
    pub in_front: bool,
    /// One of several cascades ([`crate::Cascades`]), whose light is weighed and added to the
    /// finer ones'.
    pub cascaded: bool,
    /// Read the sweep's irradiance by axis ([`crate::LookupBasis::Axes`]), not the SH.
    pub axes: bool,
    /// With `in_front`: weigh the cells by the surfaces between the lookup point and them
    /// ([`crate::Settings::lookup_surfaces`], the geometry resolve's surfaces buffer).
    pub surfaces: bool,
}

impl Apply {
    pub fn new(device: &wgpu::Device, width: u32, height: u32, rule: ApplyRule) -> Self {
        let ApplyRule { dampening, lookup_offset, in_front, cascaded, axes: cube, surfaces } = rule;
        let module = util::shader(device, "lpv.apply", include_str!("apply.wgsl"));
        let d3 = wgpu::TextureViewDimension::D3;
        let filterable = wgpu::TextureSampleType::Float { filterable: true };
        let layout = util::layout(
            device,
            "lpv.apply",
            &[
                util::params(0),
                util::depth_texture(1),
                util::float_texture(2, false),
                util::float_texture(3, false),
                util::texture(4, filterable, d3),
                util::texture(5, filterable, d3),
                util::texture(6, filterable, d3),
                util::sampler(7),
                util::storage_texture(8, INDIRECT_FORMAT, wgpu::TextureViewDimension::D2),
                util::texture(9, filterable, d3),
                util::texture(10, filterable, d3),
                util::texture(11, filterable, d3),
                util::texture(12, filterable, d3),
                util::texture(13, filterable, d3),
                util::float_texture(14, false),
                util::texture(15, filterable, d3),
                util::texture(16, filterable, d3),
                util::storage(17, true),
                util::uniform(18),
            ],
        );
        let constants = [
            ("DAMPENING", dampening as u32 as f64),
            ("LOOKUP_OFFSET", lookup_offset as f64),
            ("IN_FRONT", in_front as u32 as f64),
            ("CASCADED", cascaded as u32 as f64),
            ("CUBE", cube as u32 as f64),
            ("SURFACES", (surfaces && in_front) as u32 as f64),
        ];
        let pipeline = util::compute_pipeline_with(device, "lpv.apply", &module, "apply", &layout, &constants);
        let params = util::params_buffer(device, "lpv.apply.params", std::mem::size_of::<ApplyUniforms>() as u64);
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("lpv.apply.trilinear"),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            ..Default::default()
        });
        let output = util::storage_texture_target(device, "lpv.indirect", (width, height, 1), INDIRECT_FORMAT);
        let output_view = output.create_view(&Default::default());
        let zero = util::storage_texture_target(device, "lpv.apply.zero", (1, 1, 1), INDIRECT_FORMAT)
            .create_view(&Default::default());
        Self { pipeline, layout, params, sampler, zero, output, output_view }
    }

    pub fn bind(
        &self,
        device: &wgpu::Device,
        gbuffer: &GBufferInputs,
        volume: &[wgpu::TextureView; 5],
        ring: Option<&[wgpu::TextureView; 5]>,
        finer: Option<&wgpu::TextureView>,
        surfaces: &wgpu::Buffer,
    ) -> wgpu::BindGroup {
        let ring = ring.unwrap_or(volume);
        util::bind_group(
            device,
            "lpv.apply",
            &self.layout,
            &[
                (0, self.params.as_entire_binding()),
                (18, self.params.as_entire_binding()),
                (1, wgpu::BindingResource::TextureView(gbuffer.depth)),
                (2, wgpu::BindingResource::TextureView(gbuffer.normal)),
                (3, wgpu::BindingResource::TextureView(gbuffer.albedo)),
                (4, wgpu::BindingResource::TextureView(&volume[0])),
                (5, wgpu::BindingResource::TextureView(&volume[1])),
                (6, wgpu::BindingResource::TextureView(&volume[2])),
                (7, wgpu::BindingResource::Sampler(&self.sampler)),
                (8, wgpu::BindingResource::TextureView(&self.output_view)),
                (9, wgpu::BindingResource::TextureView(&volume[3])),
                (10, wgpu::BindingResource::TextureView(&ring[0])),
                (11, wgpu::BindingResource::TextureView(&ring[1])),
                (12, wgpu::BindingResource::TextureView(&ring[2])),
                (13, wgpu::BindingResource::TextureView(&ring[3])),
                (14, wgpu::BindingResource::TextureView(finer.unwrap_or(&self.zero))),
                (15, wgpu::BindingResource::TextureView(&volume[4])),
                (16, wgpu::BindingResource::TextureView(&ring[4])),
                (17, surfaces.as_entire_binding()),
            ],
        )
    }

    pub fn prepare(&self, queue: &wgpu::Queue, grid: GridUniform, world_from_clip: Mat4, role: &CascadeRole) {
        let mut boxes = [[0.0; 4]; crate::cascade::MAX_CASCADES];
        for (b, g) in boxes.iter_mut().zip(role.boxes) {
            *b = [g.origin.x, g.origin.y, g.origin.z, g.cell_size];
        }
        let [r, g, b] = role.debug.unwrap_or([0.0; 3]);
        let u = ApplyUniforms {
            grid,
            world_from_clip: world_from_clip.to_cols_array_2d(),
            boxes,
            index: role.boxes.len() as u32 - 1,
            count: role.count as u32,
            band: role.band,
            debug: role.debug.is_some() as u32,
            palette: [r, g, b, 0.0],
        };
        queue.write_buffer(&self.params, 0, bytemuck::bytes_of(&u));
    }

    pub fn dispatch(&self, pass: &mut wgpu::ComputePass, group: &wgpu::BindGroup) {
        util::dispatch_per_texel(pass, &self.pipeline, group, &self.output);
    }

    pub fn gpu_bytes(&self) -> u64 {
        util::texture_bytes(&self.output) + self.params.size() + 16
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_edge_tolerance_and_the_axis_rise_are_the_reference_s() {
        for want in [
            format!("const EDGE_TOLERANCE_CELLS: f32 = {};", crate::reference::EDGE_TOLERANCE_CELLS),
            format!("const CLEAR_OF_PLANE_MIN_RISE: f32 = {};", crate::reference::CLEAR_OF_PLANE_MIN_RISE),
        ] {
            assert!(include_str!("apply.wgsl").contains(&want), "apply.wgsl lacks `{want}`");
        }
    }

    #[test]
    fn uniforms_match_wgsl_layout() {
        use std::mem::offset_of;
        util::assert_wgsl_layout(
            &format!("{}\n{}", util::SH_WGSL, include_str!("apply.wgsl")),
            "ApplyParams",
            std::mem::size_of::<ApplyUniforms>(),
            &[
                ("grid", offset_of!(ApplyUniforms, grid)),
                ("world_from_clip", offset_of!(ApplyUniforms, world_from_clip)),
                ("boxes", offset_of!(ApplyUniforms, boxes)),
                ("index", offset_of!(ApplyUniforms, index)),
                ("count", offset_of!(ApplyUniforms, count)),
                ("band", offset_of!(ApplyUniforms, band)),
                ("debug", offset_of!(ApplyUniforms, debug)),
                ("palette", offset_of!(ApplyUniforms, palette)),
            ],
        );
    }
}
