//! `lpv.apply`: indirect radiance of every G-buffer pixel from the volume (N.5.5).

use crate::util;
use crate::GridUniform;
use glam::Mat4;
use wgpu::TextureFormat;

/// The renderer's G-buffer, as `lpv.apply` reads it. All the same size as the output.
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
}

pub(crate) struct Apply {
    pipeline: wgpu::ComputePipeline,
    layout: wgpu::BindGroupLayout,
    params: wgpu::Buffer,
    sampler: wgpu::Sampler,
    pub output: wgpu::Texture,
    pub output_view: wgpu::TextureView,
}

impl Apply {
    /// `dampening`: the pipeline applies the directional-derivative dampening, reading the
    /// luminance volume.
    /// `lookup_offset`: cells in front of the surface at which the volume is read.
    pub fn new(device: &wgpu::Device, width: u32, height: u32, dampening: bool, lookup_offset: f32) -> Self {
        let module = util::shader(device, "lpv.apply", include_str!("apply.wgsl"));
        let d3 = wgpu::TextureViewDimension::D3;
        let filterable = wgpu::TextureSampleType::Float { filterable: true };
        let layout = util::layout(
            device,
            "lpv.apply",
            &[
                util::uniform(0),
                util::depth_texture(1),
                util::float_texture(2, false),
                util::float_texture(3, false),
                util::texture(4, filterable, d3),
                util::texture(5, filterable, d3),
                util::texture(6, filterable, d3),
                util::sampler(7),
                util::storage_texture(8, INDIRECT_FORMAT, wgpu::TextureViewDimension::D2),
                util::texture(9, filterable, d3),
            ],
        );
        let constants = [("DAMPENING", dampening as u32 as f64), ("LOOKUP_OFFSET", lookup_offset as f64)];
        let pipeline = util::compute_pipeline_with(device, "lpv.apply", &module, "apply", &layout, &constants);
        let params = util::uniform_buffer(device, "lpv.apply.params", std::mem::size_of::<ApplyUniforms>() as u64);
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("lpv.apply.trilinear"),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            ..Default::default()
        });
        let output = util::storage_texture_target(device, "lpv.indirect", (width, height, 1), INDIRECT_FORMAT);
        let output_view = output.create_view(&Default::default());
        Self { pipeline, layout, params, sampler, output, output_view }
    }

    pub fn bind(
        &self,
        device: &wgpu::Device,
        gbuffer: &GBufferInputs,
        volume: &[wgpu::TextureView; 4],
    ) -> wgpu::BindGroup {
        util::bind_group(
            device,
            "lpv.apply",
            &self.layout,
            &[
                (0, self.params.as_entire_binding()),
                (1, wgpu::BindingResource::TextureView(gbuffer.depth)),
                (2, wgpu::BindingResource::TextureView(gbuffer.normal)),
                (3, wgpu::BindingResource::TextureView(gbuffer.albedo)),
                (4, wgpu::BindingResource::TextureView(&volume[0])),
                (5, wgpu::BindingResource::TextureView(&volume[1])),
                (6, wgpu::BindingResource::TextureView(&volume[2])),
                (7, wgpu::BindingResource::Sampler(&self.sampler)),
                (8, wgpu::BindingResource::TextureView(&self.output_view)),
                (9, wgpu::BindingResource::TextureView(&volume[3])),
            ],
        )
    }

    pub fn prepare(&self, queue: &wgpu::Queue, grid: GridUniform, world_from_clip: Mat4) {
        let u = ApplyUniforms { grid, world_from_clip: world_from_clip.to_cols_array_2d() };
        queue.write_buffer(&self.params, 0, bytemuck::bytes_of(&u));
    }

    pub fn dispatch(&self, pass: &mut wgpu::ComputePass, group: &wgpu::BindGroup) {
        util::dispatch_per_texel(pass, &self.pipeline, group, &self.output);
    }

    pub fn gpu_bytes(&self) -> u64 {
        util::texture_bytes(&self.output) + self.params.size()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
            ],
        );
    }
}
