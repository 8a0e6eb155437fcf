//! `render.lights`: point and spot lights without a shadow map as deferred lights (unshadowed, no
//! bounce): the light-volume pass that the volume's cache (`lpv.lights`) replaces for point
//! lights whose range is small next to a cell, and what lights the others, spots and the lights
//! past the RSM budget included.

use glam::Mat4;
use lpv::{util, CachedLight};

/// Radiance of the small lights, rgb: blendable, added by the composite.
pub(crate) const LIGHTS_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct LightsView {
    pub clip_from_world: [[f32; 4]; 4],
    pub world_from_clip: [[f32; 4]; 4],
}

/// A deferred light on the GPU: WGSL `struct SmallLight` ([`CachedLight`] with `1 / range`, 0
/// for a light without a range, in place of its range).
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct GpuSmallLight {
    position: [f32; 3],
    inv_range: f32,
    intensity: [f32; 3],
    cos_inner: f32,
    direction: [f32; 3],
    cos_outer: f32,
}

impl From<&CachedLight> for GpuSmallLight {
    fn from(l: &CachedLight) -> Self {
        Self {
            position: l.position,
            inv_range: if l.range.is_finite() { 1.0 / l.range } else { 0.0 },
            intensity: l.intensity,
            cos_inner: l.cos_inner,
            direction: l.direction,
            cos_outer: l.cos_outer,
        }
    }
}

pub(crate) struct GBufferViews<'a> {
    pub depth: &'a wgpu::TextureView,
    pub normal: &'a wgpu::TextureView,
    pub albedo: &'a wgpu::TextureView,
}

pub(crate) struct DeferredLights {
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    params: wgpu::Buffer,
    lights: Option<wgpu::Buffer>,
    group: Option<wgpu::BindGroup>,
    count: u32,
    /// The output holds zeros (cleared with no lights since): nothing to draw again.
    cleared: bool,
    pub output: wgpu::Texture,
    pub output_view: wgpu::TextureView,
}

fn entry(binding: u32, ty: wgpu::BindingType) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry { binding, visibility: wgpu::ShaderStages::VERTEX_FRAGMENT, ty, count: None }
}

fn texture(binding: u32, sample_type: wgpu::TextureSampleType) -> wgpu::BindGroupLayoutEntry {
    entry(
        binding,
        wgpu::BindingType::Texture { sample_type, view_dimension: wgpu::TextureViewDimension::D2, multisampled: false },
    )
}

impl DeferredLights {
    pub fn new(device: &wgpu::Device, width: u32, height: u32) -> Self {
        let module = util::shader(device, "render.lights", include_str!("small_lights.wgsl"));
        let buffer = |ty| wgpu::BindingType::Buffer { ty, has_dynamic_offset: false, min_binding_size: None };
        let layout = util::layout(
            device,
            "render.lights",
            &[
                entry(0, buffer(wgpu::BufferBindingType::Storage { read_only: true })),
                entry(1, buffer(wgpu::BufferBindingType::Storage { read_only: true })),
                texture(2, wgpu::TextureSampleType::Depth),
                texture(3, wgpu::TextureSampleType::Float { filterable: false }),
                texture(4, wgpu::TextureSampleType::Float { filterable: false }),
            ],
        );
        let pl = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("render.lights"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let add = wgpu::BlendComponent {
            src_factor: wgpu::BlendFactor::One,
            dst_factor: wgpu::BlendFactor::One,
            operation: wgpu::BlendOperation::Add,
        };
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("render.lights"),
            layout: Some(&pl),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs"),
                compilation_options: Default::default(),
                buffers: &[],
            },
            primitive: wgpu::PrimitiveState { topology: wgpu::PrimitiveTopology::TriangleStrip, ..Default::default() },
            depth_stencil: None,
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some("fs"),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format: LIGHTS_FORMAT,
                    blend: Some(wgpu::BlendState { color: add, alpha: add }),
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            multiview_mask: None,
            cache: None,
        });
        let params = util::params_buffer(device, "render.lights.view", std::mem::size_of::<LightsView>() as u64);
        let output = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("render.lights"),
            size: wgpu::Extent3d { width, height, depth_or_array_layers: 1 },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: LIGHTS_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT
                | wgpu::TextureUsages::TEXTURE_BINDING
                | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let output_view = output.create_view(&Default::default());
        // wgpu zero-initialises a texture before its first use: it starts cleared.
        Self { pipeline, layout, params, lights: None, group: None, count: 0, cleared: true, output, output_view }
    }

    /// The lights to draw from the next frame on (replacing the last list).
    pub fn set(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, gbuffer: &GBufferViews, list: &[CachedLight]) {
        self.count = list.len() as u32;
        if list.is_empty() {
            return;
        }
        let each = std::mem::size_of::<GpuSmallLight>() as u64;
        if self.lights.as_ref().is_none_or(|b| b.size() < list.len() as u64 * each) {
            let buffer = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("render.lights.list"),
                size: (list.len() as u64).next_power_of_two() * each,
                usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            self.group = Some(util::bind_group(
                device,
                "render.lights",
                &self.layout,
                &[
                    (0, self.params.as_entire_binding()),
                    (1, buffer.as_entire_binding()),
                    (2, wgpu::BindingResource::TextureView(gbuffer.depth)),
                    (3, wgpu::BindingResource::TextureView(gbuffer.normal)),
                    (4, wgpu::BindingResource::TextureView(gbuffer.albedo)),
                ],
            ));
            self.lights = Some(buffer);
        }
        let gpu: Vec<GpuSmallLight> = list.iter().map(GpuSmallLight::from).collect();
        queue.write_buffer(self.lights.as_ref().expect("made above"), 0, bytemuck::cast_slice(&gpu));
    }

    pub fn count(&self) -> u32 {
        self.count
    }

    pub fn prepare(&self, queue: &wgpu::Queue, clip_from_world: Mat4) {
        let u = LightsView {
            clip_from_world: clip_from_world.to_cols_array_2d(),
            world_from_clip: clip_from_world.inverse().to_cols_array_2d(),
        };
        queue.write_buffer(&self.params, 0, bytemuck::bytes_of(&u));
    }

    /// Whether [`DeferredLights::encode`] records a pass this frame (lights to draw, or an
    /// output still to clear).
    pub fn runs(&self) -> bool {
        self.count > 0 || !self.cleared
    }

    /// Clear the output and draw every light into it.
    pub fn encode(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        timestamp_writes: Option<wgpu::RenderPassTimestampWrites>,
    ) {
        if !self.runs() {
            return;
        }
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("render.lights"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &self.output_view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                    store: wgpu::StoreOp::Store,
                },
            })],
            timestamp_writes,
            ..Default::default()
        });
        if let (Some(group), true) = (&self.group, self.count > 0) {
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(0, group, &[]);
            pass.draw(0..4, 0..self.count);
        }
        self.cleared = self.count == 0;
    }

    pub fn gpu_bytes(&self) -> u64 {
        util::texture_bytes(&self.output) + self.lights.as_ref().map_or(0, |b| b.size())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniforms_match_wgsl_layout() {
        let src = format!("{}\n{}", util::SH_WGSL, include_str!("small_lights.wgsl"));
        util::assert_wgsl_layout(
            &src,
            "LightsView",
            std::mem::size_of::<LightsView>(),
            &[
                ("clip_from_world", std::mem::offset_of!(LightsView, clip_from_world)),
                ("world_from_clip", std::mem::offset_of!(LightsView, world_from_clip)),
            ],
        );
        util::assert_wgsl_layout(
            &src,
            "SmallLight",
            std::mem::size_of::<GpuSmallLight>(),
            &[
                ("position", std::mem::offset_of!(GpuSmallLight, position)),
                ("inv_range", std::mem::offset_of!(GpuSmallLight, inv_range)),
                ("intensity", std::mem::offset_of!(GpuSmallLight, intensity)),
                ("cos_inner", std::mem::offset_of!(GpuSmallLight, cos_inner)),
                ("direction", std::mem::offset_of!(GpuSmallLight, direction)),
                ("cos_outer", std::mem::offset_of!(GpuSmallLight, cos_outer)),
            ],
        );
    }
}
