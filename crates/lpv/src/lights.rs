//! `lpv.lights`: small point lights cached in the volume (N.5.6.1). Each light's radiance,
//! projected to SH and averaged over every cell it reaches, is added to the propagated sum after
//! the transport (it is the lights' own light, not carried further: propagating it would add
//! the transport's error and carry it past the light's range), and the sum is resolved into the
//! volume textures again. `lpv.apply` then lights every pixel with it at no extra cost per
//! light. CPU reference: `reference::lights`.

use crate::reference::lights as reference;
use crate::util;
use crate::GridUniform;

/// A small light without a shadow map: a point light, or a spot light (`cos_outer` above
/// [`POINT_CONE`]), cached in the volume (point lights of a finite range only) or drawn as a
/// deferred light by `lpv_render`. The GPU layout of WGSL `struct CachedLight`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct CachedLight {
    /// World position (m).
    pub position: [f32; 3],
    /// Distance (m) at which KHR_lights_punctual's window `clamp(1 - (d / range)^4, 0, 1)`
    /// ends the light: at most [`MAX_RANGE_CELLS`] cells of the volume it is cached in.
    /// `f32::INFINITY` for a light without a range (a deferred light only).
    pub range: f32,
    /// Radiant intensity (on the axis of a spot), W/sr per channel.
    pub intensity: [f32; 3],
    /// Cosine of a spot's inner cone angle (full intensity within it).
    pub cos_inner: f32,
    /// A spot's axis: the unit direction it shines in.
    pub direction: [f32; 3],
    /// Cosine of a spot's outer cone angle (no light outside it); [`POINT_CONE`] for a point
    /// light.
    pub cos_outer: f32,
}

/// The cone cosines of a point light: below every direction's cosine, so that glTF's spot
/// falloff (`lpv_render::views::spot_falloff`) is 1 in every direction.
pub const POINT_CONE: f32 = -2.0;

/// The largest range, in cells of the finest volume, of a light that can be cached.
pub const MAX_RANGE_CELLS: f32 = reference::MAX_RANGE_CELLS as f32;

impl CachedLight {
    /// A point light.
    pub fn new(position: glam::Vec3, intensity: glam::Vec3, range: f32) -> Self {
        Self {
            position: position.to_array(),
            range,
            intensity: intensity.to_array(),
            cos_inner: POINT_CONE,
            direction: [0.0, 0.0, -1.0],
            cos_outer: POINT_CONE,
        }
    }

    /// A spot light along `direction` with KHR_lights_punctual's cone angles (radians from the
    /// axis, `0 <= inner <= outer <= pi / 2`) and falloff between them.
    pub fn spot(
        position: glam::Vec3,
        direction: glam::Vec3,
        intensity: glam::Vec3,
        inner_cone: f32,
        outer_cone: f32,
        range: f32,
    ) -> Self {
        Self {
            position: position.to_array(),
            range,
            intensity: intensity.to_array(),
            cos_inner: inner_cone.cos().clamp(0.0, 1.0),
            direction: direction.normalize_or_zero().to_array(),
            // cos(pi / 2) rounds to -4e-8 in f32.
            cos_outer: outer_cone.cos().clamp(0.0, 1.0),
        }
    }

    /// Whether this is a spot light (its cone narrower than the whole sphere).
    pub fn is_spot(&self) -> bool {
        self.cos_outer > POINT_CONE
    }

    /// Finite position, finite non-negative intensity, a positive range (finite or infinite),
    /// and for a spot a unit axis and cones with `0 <= cos_outer <= cos_inner <= 1`; a point
    /// light's cones are both [`POINT_CONE`].
    pub fn is_valid(&self) -> bool {
        let axis = glam::Vec3::from(self.direction);
        let cones = if self.is_spot() {
            axis.is_finite()
                && (axis.length() - 1.0).abs() < 1e-3
                && (0.0..=1.0).contains(&self.cos_outer)
                && (self.cos_outer..=1.0).contains(&self.cos_inner)
        } else {
            self.cos_outer == POINT_CONE && self.cos_inner == POINT_CONE
        };
        self.position.iter().all(|v| v.is_finite())
            && self.intensity.iter().all(|v| v.is_finite() && *v >= 0.0)
            && !self.range.is_nan()
            && self.range > 0.0
            && cones
    }

    /// Whether the volume can cache it ([`crate::Lpv::set_cached_lights`]): a valid point light
    /// of a finite range. Spot lights and lights without a range are drawn as deferred lights.
    pub fn is_cacheable(&self) -> bool {
        self.is_valid() && !self.is_spot() && self.range.is_finite()
    }
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct LightsUniforms {
    pub grid: GridUniform,
    pub hole: GridUniform,
    pub has_hole: u32,
    pub count: u32,
    pub columns: u32,
    /// `reference::lights::read_centroid_cells` of the lookup: slot `m`'s samples are stored
    /// this many cells along `m` (`reference::lights::rule_axes_shape`).
    pub axes_shift: f32,
    pub shells: [[f32; 4]; 2],
    /// The direction sets of [`reference::PAIR_SETS`], one after another.
    pub directions: [[f32; 4]; DIRECTION_SLOTS],
}

/// Directions of all the sets of [`reference::PAIR_SETS`].
const DIRECTION_SLOTS: usize = 240;

/// Workgroups along x of a dispatch of `count` lights (one workgroup each; the rest along y).
fn columns(count: u32) -> u32 {
    count.clamp(1, 32768)
}

/// The cached lights' pass over one transported volume (a cascade's main or ring volume).
pub(crate) struct LightPass {
    inject: wgpu::ComputePipeline,
    resolve: wgpu::ComputePipeline,
    layout: wgpu::BindGroupLayout,
    params: wgpu::Buffer,
    group: Option<wgpu::BindGroup>,
    resolution: u32,
}

impl LightPass {
    /// `axes`: the sum holds the sweep's irradiance by axis after the SH, which the lights add
    /// to too.
    pub fn new(device: &wgpu::Device, resolution: u32, luminance: bool, axes: bool) -> Self {
        use crate::propagate::VOLUME_FORMAT;
        let module =
            util::shader(device, "lpv.lights", &format!("{}\n{}", util::ATOMIC_F32_WGSL, include_str!("lights.wgsl")));
        let d3 = wgpu::TextureViewDimension::D3;
        let layout = util::layout(
            device,
            "lpv.lights",
            &[
                util::params(0),
                util::storage(1, true),
                util::storage(2, false),
                util::storage_texture(3, VOLUME_FORMAT, d3),
                util::storage_texture(4, VOLUME_FORMAT, d3),
                util::storage_texture(5, VOLUME_FORMAT, d3),
                util::storage_texture(6, VOLUME_FORMAT, d3),
            ],
        );
        let constants = [("LUMINANCE_VOLUME", luminance as u32 as f64), ("AXES", axes as u32 as f64)];
        let inject = util::compute_pipeline_with(device, "lpv.lights", &module, "inject_lights", &layout, &constants);
        let resolve =
            util::compute_pipeline_with(device, "lpv.lights.resolve", &module, "resolve", &layout, &constants);
        // The rule's tables are constant: written once here; `prepare` writes the header.
        let params = {
            use wgpu::util::DeviceExt;
            let shells = reference::shell_fractions().map(|t| t as f32);
            let pairs: Vec<glam::DVec3> = reference::PAIR_SETS.into_iter().flat_map(reference::fibonacci).collect();
            let u = LightsUniforms {
                shells: [[shells[0], shells[1], shells[2], shells[3]], [shells[4], shells[5], shells[6], shells[7]]],
                directions: std::array::from_fn(|i| {
                    let w = pairs[i].as_vec3();
                    [w.x, w.y, w.z, 0.0]
                }),
                ..bytemuck::Zeroable::zeroed()
            };
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("lpv.lights.params"),
                contents: bytemuck::bytes_of(&u),
                usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
            })
        };
        Self { inject, resolve, layout, params, group: None, resolution }
    }

    /// Bind the lights buffer and the volume: `accum` (the transport's sum) and its resolved
    /// textures (R, G, B, luminance).
    pub fn bind(
        &mut self,
        device: &wgpu::Device,
        lights: &wgpu::Buffer,
        accum: &wgpu::Buffer,
        views: &[wgpu::TextureView; 5],
    ) {
        let tex = |i: usize| wgpu::BindingResource::TextureView(&views[i]);
        self.group = Some(util::bind_group(
            device,
            "lpv.lights",
            &self.layout,
            &[
                (0, self.params.as_entire_binding()),
                (1, lights.as_entire_binding()),
                (2, accum.as_entire_binding()),
                (3, tex(0)),
                (4, tex(1)),
                (5, tex(2)),
                (6, tex(3)),
            ],
        ));
    }

    /// This frame's placement, hole, light count and the cells the irradiance by axis is
    /// stored along each slot's normal (the header before the constant tables).
    pub fn prepare(
        &self,
        queue: &wgpu::Queue,
        grid: GridUniform,
        hole: Option<&crate::GridPlacement>,
        count: u32,
        axes_shift_cells: f32,
    ) {
        let u = LightsUniforms {
            grid,
            hole: hole.map_or(grid, GridUniform::new),
            has_hole: hole.is_some() as u32,
            count,
            columns: columns(count),
            axes_shift: axes_shift_cells,
            ..bytemuck::Zeroable::zeroed()
        };
        let header = std::mem::offset_of!(LightsUniforms, shells);
        queue.write_buffer(&self.params, 0, &bytemuck::bytes_of(&u)[..header]);
    }

    /// Add `count` lights to the sum and resolve it into the textures.
    pub fn dispatch(&self, pass: &mut wgpu::ComputePass, count: u32) {
        let Some(group) = &self.group else { return };
        if count == 0 {
            return;
        }
        pass.set_bind_group(0, group, &[]);
        pass.set_pipeline(&self.inject);
        let x = columns(count);
        pass.dispatch_workgroups(x, count.div_ceil(x), 1);
        pass.set_pipeline(&self.resolve);
        let n = self.resolution;
        pass.dispatch_workgroups(util::workgroups(n, 8), util::workgroups(n, 4), util::workgroups(n, 2));
    }

    pub fn gpu_bytes(&self) -> u64 {
        self.params.size()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniforms_match_wgsl_layout() {
        let src = format!("{}\n{}\n{}", util::SH_WGSL, util::ATOMIC_F32_WGSL, include_str!("lights.wgsl"));
        util::assert_wgsl_layout(
            &src,
            "LightsParams",
            std::mem::size_of::<LightsUniforms>(),
            &[
                ("grid", std::mem::offset_of!(LightsUniforms, grid)),
                ("hole", std::mem::offset_of!(LightsUniforms, hole)),
                ("has_hole", std::mem::offset_of!(LightsUniforms, has_hole)),
                ("count", std::mem::offset_of!(LightsUniforms, count)),
                ("columns", std::mem::offset_of!(LightsUniforms, columns)),
                ("axes_shift", std::mem::offset_of!(LightsUniforms, axes_shift)),
                ("shells", std::mem::offset_of!(LightsUniforms, shells)),
                ("directions", std::mem::offset_of!(LightsUniforms, directions)),
            ],
        );
        util::assert_wgsl_layout(
            &src,
            "CachedLight",
            std::mem::size_of::<CachedLight>(),
            &[
                ("position", std::mem::offset_of!(CachedLight, position)),
                ("range", std::mem::offset_of!(CachedLight, range)),
                ("intensity", std::mem::offset_of!(CachedLight, intensity)),
                ("cos_inner", std::mem::offset_of!(CachedLight, cos_inner)),
                ("direction", std::mem::offset_of!(CachedLight, direction)),
                ("cos_outer", std::mem::offset_of!(CachedLight, cos_outer)),
            ],
        );
    }

    #[test]
    fn wgsl_constants_match_the_reference() {
        let wgsl = include_str!("lights.wgsl");
        let side = reference::FOOTPRINT_SIDE;
        assert!(wgsl.contains(&format!("const SIDE: u32 = {side}u;")));
        assert!(wgsl.contains(&format!("var<workgroup> shape: array<atomic<i32>, {}>;", 4 * side.pow(3))));
        assert!(wgsl.contains(&format!("var<workgroup> axes_shape: array<atomic<i32>, {}>;", 6 * side.pow(3))));
        assert!(wgsl.contains(&format!("const SHELLS: u32 = {}u;", reference::SHELLS)));
        assert_eq!(reference::PAIR_SETS.iter().sum::<usize>(), DIRECTION_SLOTS);
        assert!(wgsl.contains(&format!("array<vec4<f32>, {DIRECTION_SLOTS}>")));
        // The shader's sets and where each starts.
        let mut first = 0;
        for p in reference::PAIR_SETS {
            assert!(wgsl.contains(&format!("pairs = {p}u;")), "set {p}");
            if p < 128 {
                assert!(wgsl.contains(&format!("need <= {p}.0")) && wgsl.contains(&format!("first = {first}u;")));
            } else {
                assert!(wgsl.contains(&format!("var first = {first}u;")));
            }
            first += p;
        }
        // A ball of the largest range touches at most floor(2 R / h) + 2 cells per axis.
        assert_eq!((2.0 * reference::MAX_RANGE_CELLS) as u32 + 2, side);
    }
}
