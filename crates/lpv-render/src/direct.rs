//! `render.direct`: direct diffuse radiance from the suns, spot and point lights, each shadowed
//! by its layers of `render.shadow`'s array.

use glam::{Mat4, Vec3};
use lpv::util;
use lpv_scene::Light;

/// The `Sun` struct of the shaders that read [`GpuSun`]s (direct.wgsl, fog.wgsl).
pub(crate) const SUN_WGSL: &str = include_str!("sun.wgsl");

/// Direct radiance (W m^-2 sr^-1), rgb.
pub(crate) const DIRECT_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Float;

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct DirectUniforms {
    pub world_from_clip: [[f32; 4]; 4],
    pub sun_count: u32,
    pub punctual_count: u32,
    /// Texels per side of every shadow-map layer, and its reciprocal.
    pub shadow_size: f32,
    pub inv_shadow_size: f32,
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct GpuSun {
    pub shadow_from_world: [[f32; 4]; 4],
    pub direction: [f32; 4],
    pub irradiance: [f32; 4],
    pub shadow_texel: [f32; 4],
}

impl GpuSun {
    /// `shadow_texel`: a texel's world-space edge (m); `shadow_size`: the map's texels per side.
    pub fn new(
        shadow_from_world: Mat4,
        direction: Vec3,
        irradiance: Vec3,
        shadow_texel: f32,
        shadow_size: u32,
    ) -> Self {
        Self {
            shadow_from_world: shadow_from_world.to_cols_array_2d(),
            direction: direction.extend(0.0).to_array(),
            irradiance: irradiance.extend(0.0).to_array(),
            shadow_texel: [shadow_texel, shadow_size as f32, 1.0 / shadow_size as f32, 0.0],
        }
    }
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct GpuPunctual {
    pub position: [f32; 4],
    pub direction: [f32; 4],
    pub intensity: [f32; 4],
    pub cone: [f32; 4],
    pub shadow: [f32; 4],
}

impl GpuPunctual {
    /// `None` for directional lights.
    pub fn from_light(l: &Light) -> Option<Self> {
        match l {
            Light::Directional { .. } => None,
            Light::Point { position, intensity, range, .. } => Some(Self {
                position: position.extend(0.0).to_array(),
                direction: [0.0, -1.0, 0.0, 0.0],
                intensity: intensity.extend(0.0).to_array(),
                cone: [-1.0, -1.0, 1.0 / range, 0.0],
                shadow: [0.0; 4],
            }),
            Light::Spot { position, direction, intensity, inner_cone, outer_cone, range, .. } => Some(Self {
                position: position.extend(1.0).to_array(),
                // The falloff needs a unit axis (the RSM normalises its own: PunctualView::of).
                direction: direction.normalize_or_zero().extend(0.0).to_array(),
                intensity: intensity.extend(0.0).to_array(),
                cone: [outer_cone.cos(), inner_cone.cos(), 1.0 / range, 0.0],
                shadow: [0.0; 4],
            }),
        }
    }
}

pub(crate) struct DirectInputs<'a> {
    pub depth: &'a wgpu::TextureView,
    pub normal: &'a wgpu::TextureView,
    pub albedo: &'a wgpu::TextureView,
    pub shadow_maps: &'a wgpu::TextureView,
}

pub(crate) struct DirectPass {
    pipeline: wgpu::ComputePipeline,
    group: wgpu::BindGroup,
    params: wgpu::Buffer,
    /// The suns of the frame ([`GpuSun`]s), which `render.fog` reads too.
    pub suns: wgpu::Buffer,
    punctual_count: u32,
    shadow_size: u32,
    pub output: wgpu::Texture,
    pub output_view: wgpu::TextureView,
}

impl DirectPass {
    /// Room for `suns` suns; the point and spot lights are fixed here.
    pub fn new(
        device: &wgpu::Device,
        width: u32,
        height: u32,
        inputs: &DirectInputs,
        suns: usize,
        punctuals: &[GpuPunctual],
        punctual_shadows: &[Mat4],
    ) -> Self {
        use wgpu::util::DeviceExt;
        // lpv's prelude: its clip-space conventions (texel_ndc, world_from_ndc) and constants.
        let module = util::shader(device, "render.direct", &format!("{SUN_WGSL}\n{}", include_str!("direct.wgsl")));
        let layout = util::layout(
            device,
            "render.direct",
            &[
                util::params(0),
                util::depth_texture(1),
                util::float_texture(2, false),
                util::float_texture(3, false),
                util::texture(4, wgpu::TextureSampleType::Depth, wgpu::TextureViewDimension::D2Array),
                wgpu::BindGroupLayoutEntry {
                    binding: 5,
                    visibility: wgpu::ShaderStages::COMPUTE,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Comparison),
                    count: None,
                },
                util::storage_texture(6, DIRECT_FORMAT, wgpu::TextureViewDimension::D2),
                util::storage(7, true),
                util::storage(8, true),
                util::storage(9, true),
            ],
        );
        let pipeline = util::compute_pipeline(device, "render.direct", &module, "direct", &layout);
        let params = util::params_buffer(device, "render.direct.params", std::mem::size_of::<DirectUniforms>() as u64);
        // Storage buffers may not be empty: at least one (unused) element each.
        let suns_buf = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("render.direct.suns"),
            size: (suns.max(1) * std::mem::size_of::<GpuSun>()) as u64,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let zero = [GpuPunctual::from_light(&Light::Point {
            name: String::new(),
            position: Vec3::ZERO,
            intensity: Vec3::ZERO,
            range: f32::INFINITY,
        })
        .expect("a point light")];
        let punctual_buf = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("render.direct.punctuals"),
            contents: bytemuck::cast_slice(if punctuals.is_empty() { &zero[..] } else { punctuals }),
            usage: wgpu::BufferUsages::STORAGE,
        });
        let matrices: Vec<[[f32; 4]; 4]> = punctual_shadows.iter().map(Mat4::to_cols_array_2d).collect();
        let shadow_buf = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("render.direct.punctual_shadows"),
            contents: bytemuck::cast_slice(if matrices.is_empty() { &[[[0.0f32; 4]; 4]][..] } else { &matrices }),
            usage: wgpu::BufferUsages::STORAGE,
        });
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("render.direct.shadow"),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            compare: Some(wgpu::CompareFunction::LessEqual),
            ..Default::default()
        });
        let output = util::storage_texture_target(device, "render.direct", (width, height, 1), DIRECT_FORMAT);
        let output_view = output.create_view(&Default::default());
        let group = util::bind_group(
            device,
            "render.direct",
            &layout,
            &[
                (0, params.as_entire_binding()),
                (1, wgpu::BindingResource::TextureView(inputs.depth)),
                (2, wgpu::BindingResource::TextureView(inputs.normal)),
                (3, wgpu::BindingResource::TextureView(inputs.albedo)),
                (4, wgpu::BindingResource::TextureView(inputs.shadow_maps)),
                (5, wgpu::BindingResource::Sampler(&sampler)),
                (6, wgpu::BindingResource::TextureView(&output_view)),
                (7, suns_buf.as_entire_binding()),
                (8, punctual_buf.as_entire_binding()),
                (9, shadow_buf.as_entire_binding()),
            ],
        );
        let shadow_size = inputs.shadow_maps.texture().width();
        Self {
            pipeline,
            group,
            params,
            suns: suns_buf,
            punctual_count: punctuals.len() as u32,
            shadow_size,
            output,
            output_view,
        }
    }

    pub fn prepare(&self, queue: &wgpu::Queue, world_from_clip: Mat4, suns: &[GpuSun]) {
        let u = DirectUniforms {
            world_from_clip: world_from_clip.to_cols_array_2d(),
            sun_count: suns.len() as u32,
            punctual_count: self.punctual_count,
            shadow_size: self.shadow_size as f32,
            inv_shadow_size: 1.0 / self.shadow_size as f32,
        };
        queue.write_buffer(&self.params, 0, bytemuck::bytes_of(&u));
        if !suns.is_empty() {
            queue.write_buffer(&self.suns, 0, bytemuck::cast_slice(suns));
        }
    }

    pub fn encode(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        timestamp_writes: Option<wgpu::ComputePassTimestampWrites>,
    ) {
        let mut pass =
            encoder.begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some("render.direct"), timestamp_writes });
        util::dispatch_per_texel(&mut pass, &self.pipeline, &self.group, &self.output);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::mem::{offset_of, size_of};

    #[test]
    fn uniforms_match_wgsl_layout() {
        let src = &format!("{}\n{SUN_WGSL}\n{}", util::SH_WGSL, include_str!("direct.wgsl"));
        util::assert_wgsl_layout(
            src,
            "DirectParams",
            size_of::<DirectUniforms>(),
            &[
                ("world_from_clip", offset_of!(DirectUniforms, world_from_clip)),
                ("sun_count", offset_of!(DirectUniforms, sun_count)),
                ("punctual_count", offset_of!(DirectUniforms, punctual_count)),
                ("shadow_size", offset_of!(DirectUniforms, shadow_size)),
                ("inv_shadow_size", offset_of!(DirectUniforms, inv_shadow_size)),
            ],
        );
        util::assert_wgsl_layout(
            src,
            "Sun",
            size_of::<GpuSun>(),
            &[
                ("shadow_from_world", offset_of!(GpuSun, shadow_from_world)),
                ("direction", offset_of!(GpuSun, direction)),
                ("irradiance", offset_of!(GpuSun, irradiance)),
                ("shadow_texel", offset_of!(GpuSun, shadow_texel)),
            ],
        );
        util::assert_wgsl_layout(
            src,
            "Punctual",
            size_of::<GpuPunctual>(),
            &[
                ("position", offset_of!(GpuPunctual, position)),
                ("direction", offset_of!(GpuPunctual, direction)),
                ("intensity", offset_of!(GpuPunctual, intensity)),
                ("cone", offset_of!(GpuPunctual, cone)),
                ("shadow", offset_of!(GpuPunctual, shadow)),
            ],
        );
    }
}
