//! Small helpers that keep pipeline and bind-group code declarative; the renderer uses them too.
//! Bind-group layout entries are visible to compute shaders.

use wgpu::{
    BindGroupLayoutEntry, BindingType, ShaderStages, StorageTextureAccess, TextureFormat, TextureSampleType,
    TextureViewDimension,
};

pub const SH_WGSL: &str = include_str!("sh.wgsl");

/// `atomic_add_f32` on the including shader's `volume` binding (lpv.inject, lpv.lights).
pub(crate) const ATOMIC_F32_WGSL: &str = include_str!("atomic_f32.wgsl");

/// A shader module from `sh.wgsl` followed by the pass's own source.
pub fn shader(device: &wgpu::Device, label: &str, source: &str) -> wgpu::ShaderModule {
    device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(label),
        source: wgpu::ShaderSource::Wgsl(format!("{SH_WGSL}\n{source}").into()),
    })
}

pub fn compute_pipeline(
    device: &wgpu::Device,
    label: &str,
    module: &wgpu::ShaderModule,
    entry: &str,
    layout: &wgpu::BindGroupLayout,
) -> wgpu::ComputePipeline {
    compute_pipeline_with(device, label, module, entry, layout, &[])
}

/// [`compute_pipeline`] with values for the shader's `override` constants: one pipeline per
/// combination of settings, so that the shader branches on none of them.
pub fn compute_pipeline_with(
    device: &wgpu::Device,
    label: &str,
    module: &wgpu::ShaderModule,
    entry: &str,
    layout: &wgpu::BindGroupLayout,
    constants: &[(&str, f64)],
) -> wgpu::ComputePipeline {
    let pl = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some(label),
        bind_group_layouts: &[Some(layout)],
        immediate_size: 0,
    });
    device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some(label),
        layout: Some(&pl),
        module,
        entry_point: Some(entry),
        compilation_options: wgpu::PipelineCompilationOptions { constants, ..Default::default() },
        cache: None,
    })
}

/// A pass's parameters: a small struct the host writes and every invocation reads, bound as a
/// read-only storage buffer (`var<storage, read>` in WGSL), not a uniform buffer. Mesa's
/// lavapipe (22.x, Debian 12's) specialises a shader whose control flow depends on uniform-buffer
/// values by compiling it again with the values inlined, at every dispatch, and keeps each copy:
/// for the composite shader 0.5 ms and about 120 KB of host memory per dispatch, without end
/// (found by `lpv soak`, docs/results.md "Soak"). Storage loads are never inlined; lavapipe pays
/// for them per lane instead (13 % of the frame on its timestamps, docs/results.md "Soak").
/// Other drivers are not measured.
pub fn params(binding: u32) -> BindGroupLayoutEntry {
    storage(binding, true)
}

/// A pass's parameters (or a table) bound a second time as a uniform buffer, for the values that
/// every lane reads alike and that steer no branch alone: lavapipe loads a uniform value once for
/// all lanes, a storage value once per lane (measured: the sweep's bin table read from storage
/// cost 115 to 150 of `lpv.propagate`'s 660 ms, docs/results.md). A value that alone (with constants) decides a branch
/// or a loop's end is read from the storage binding of [`params`], never from this one, so that
/// lavapipe has nothing to inline (above).
pub fn uniform(binding: u32) -> BindGroupLayoutEntry {
    entry(
        binding,
        BindingType::Buffer { ty: wgpu::BufferBindingType::Uniform, has_dynamic_offset: false, min_binding_size: None },
    )
}

pub fn storage(binding: u32, read_only: bool) -> BindGroupLayoutEntry {
    entry(
        binding,
        BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only },
            has_dynamic_offset: false,
            min_binding_size: None,
        },
    )
}

pub fn texture(
    binding: u32,
    sample_type: TextureSampleType,
    view_dimension: TextureViewDimension,
) -> BindGroupLayoutEntry {
    entry(binding, BindingType::Texture { sample_type, view_dimension, multisampled: false })
}

pub fn float_texture(binding: u32, filterable: bool) -> BindGroupLayoutEntry {
    texture(binding, TextureSampleType::Float { filterable }, TextureViewDimension::D2)
}

pub fn depth_texture(binding: u32) -> BindGroupLayoutEntry {
    texture(binding, TextureSampleType::Depth, TextureViewDimension::D2)
}

pub fn storage_texture(
    binding: u32,
    format: TextureFormat,
    view_dimension: TextureViewDimension,
) -> BindGroupLayoutEntry {
    entry(binding, BindingType::StorageTexture { access: StorageTextureAccess::WriteOnly, format, view_dimension })
}

pub fn sampler(binding: u32) -> BindGroupLayoutEntry {
    entry(binding, BindingType::Sampler(wgpu::SamplerBindingType::Filtering))
}

fn entry(binding: u32, ty: BindingType) -> BindGroupLayoutEntry {
    BindGroupLayoutEntry { binding, visibility: ShaderStages::COMPUTE, ty, count: None }
}

pub fn bind_group(
    device: &wgpu::Device,
    label: &str,
    layout: &wgpu::BindGroupLayout,
    resources: &[(u32, wgpu::BindingResource<'_>)],
) -> wgpu::BindGroup {
    let entries: Vec<wgpu::BindGroupEntry> = resources
        .iter()
        .map(|(binding, resource)| wgpu::BindGroupEntry { binding: *binding, resource: resource.clone() })
        .collect();
    device.create_bind_group(&wgpu::BindGroupDescriptor { label: Some(label), layout, entries: &entries })
}

pub fn layout(device: &wgpu::Device, label: &str, entries: &[BindGroupLayoutEntry]) -> wgpu::BindGroupLayout {
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor { label: Some(label), entries })
}

/// A buffer for [`params`] (and [`uniform`]): storage and uniform, written from the host.
pub fn params_buffer(device: &wgpu::Device, label: &str, size: u64) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

/// A texture that compute passes write and later passes sample or copy back: storage,
/// sampled and copy-source usage, one mip. `depth` 1 makes a 2D texture, more a 3D one.
pub fn storage_texture_target(
    device: &wgpu::Device,
    label: &str,
    size: (u32, u32, u32),
    format: TextureFormat,
) -> wgpu::Texture {
    let dimension = if size.2 > 1 { wgpu::TextureDimension::D3 } else { wgpu::TextureDimension::D2 };
    storage_texture_target_dim(device, label, size, format, dimension)
}

/// [`storage_texture_target`] of a given dimension (a 3D texture may be one texel deep).
pub fn storage_texture_target_dim(
    device: &wgpu::Device,
    label: &str,
    size: (u32, u32, u32),
    format: TextureFormat,
    dimension: wgpu::TextureDimension,
) -> wgpu::Texture {
    device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d { width: size.0, height: size.1, depth_or_array_layers: size.2 },
        mip_level_count: 1,
        sample_count: 1,
        dimension,
        format,
        usage: wgpu::TextureUsages::STORAGE_BINDING
            | wgpu::TextureUsages::TEXTURE_BINDING
            | wgpu::TextureUsages::COPY_SRC,
        view_formats: &[],
    })
}

/// Bytes of a 2D or 3D texture without mips.
pub fn texture_bytes(t: &wgpu::Texture) -> u64 {
    let s = t.size();
    let block = t.format().block_copy_size(None).unwrap_or(4) as u64;
    s.width as u64 * s.height as u64 * s.depth_or_array_layers as u64 * block
}

/// One thread per texel of `target` in 8 x 8 workgroups (the `@workgroup_size(8, 8, 1)` of the
/// full-screen compute passes).
pub fn dispatch_per_texel(
    pass: &mut wgpu::ComputePass,
    pipeline: &wgpu::ComputePipeline,
    group: &wgpu::BindGroup,
    target: &wgpu::Texture,
) {
    pass.set_pipeline(pipeline);
    pass.set_bind_group(0, group, &[]);
    let s = target.size();
    pass.dispatch_workgroups(workgroups(s.width, 8), workgroups(s.height, 8), 1);
}

pub fn workgroups(n: u32, size: u32) -> u32 {
    n.div_ceil(size)
}

/// Asserts that a `#[repr(C)]` copy of a WGSL struct has the size and member offsets naga gives
/// the WGSL struct (the test that replaces a "keep in sync" comment). `source` is the whole
/// shader, preludes included. For tests: panics with the values on a mismatch.
pub fn assert_wgsl_layout(source: &str, name: &str, rust_size: usize, rust_offsets: &[(&str, usize)]) {
    use wgpu::naga;
    let module = naga::front::wgsl::parse_str(source).unwrap_or_else(|e| panic!("shader does not parse: {e}"));
    let mut layouter = naga::proc::Layouter::default();
    layouter.update(module.to_ctx()).expect("layout");
    let (span, members) = module
        .types
        .iter()
        .find_map(|(_, ty)| match (&ty.inner, ty.name.as_deref()) {
            (naga::TypeInner::Struct { members, span }, Some(n)) if n == name => Some((*span, members.clone())),
            _ => None,
        })
        .unwrap_or_else(|| panic!("struct {name} not found in the shader"));
    assert_eq!(span as usize, rust_size, "size of {name}: WGSL {span}, Rust {rust_size}");
    assert_eq!(
        members.len(),
        rust_offsets.len(),
        "{name}: WGSL has {} members, the test names {}",
        members.len(),
        rust_offsets.len()
    );
    for (m, (rname, roff)) in members.iter().zip(rust_offsets) {
        assert_eq!(m.name.as_deref(), Some(*rname), "{name}: member order");
        assert_eq!(m.offset as usize, *roff, "{name}.{rname}: WGSL offset {}, Rust {roff}", m.offset);
    }
}
