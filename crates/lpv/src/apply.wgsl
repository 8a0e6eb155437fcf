// lpv.apply: indirect radiance of every G-buffer pixel from the accumulated volume.
// Prepended: sh.wgsl. CPU reference: reference::indirect_radiance.

// The directional-derivative dampening (reference::dampening_factor).
override DAMPENING: bool = true;
// Where the volume is read: this many cells in front of the surface, along its normal
// (Settings::lookup_offset_cells; reference::lookup_point).
override LOOKUP_OFFSET: f32 = 0.0;

struct ApplyParams {
    grid: Grid,
    world_from_clip: mat4x4<f32>,
}

@group(0) @binding(0) var<uniform> params: ApplyParams;
@group(0) @binding(1) var depth: texture_depth_2d;
@group(0) @binding(2) var normal: texture_2d<f32>;
@group(0) @binding(3) var albedo: texture_2d<f32>;
@group(0) @binding(4) var sh_r: texture_3d<f32>;
@group(0) @binding(5) var sh_g: texture_3d<f32>;
@group(0) @binding(6) var sh_b: texture_3d<f32>;
@group(0) @binding(7) var trilinear: sampler;
@group(0) @binding(8) var out_indirect: texture_storage_2d<rgba32float, write>;
// The luminance of the R, G and B volumes (written by lpv.propagate when DAMPENING is on).
@group(0) @binding(9) var sh_l: texture_3d<f32>;

fn volume_uvw(p: vec3<f32>) -> vec3<f32> {
    return (p - params.grid.origin) / (params.grid.cell_size * f32(params.grid.resolution));
}

// Luminance of the irradiance at p on a surface with normal n, from the luminance volume.
fn luminance_at(p: vec3<f32>, n: vec3<f32>) -> f32 {
    return max(sh_irradiance(textureSampleLevel(sh_l, trilinear, volume_uvw(p), 0.0), -n), 0.0);
}

// Irradiance on a surface with normal n at p, from the clamped trilinear lookup of the cells'
// radiance (their intensity over their cross-section); light reaching the surface travels
// against n.
struct Lookup {
    // Irradiance per channel, clamped at zero.
    e: vec3<f32>,
    // Luminance of the unclamped irradiance, clamped at zero (what luminance_at gives).
    lum: f32,
}

fn irradiance_at(p: vec3<f32>, n: vec3<f32>) -> Lookup {
    let uvw = volume_uvw(p);
    let r = textureSampleLevel(sh_r, trilinear, uvw, 0.0);
    let g = textureSampleLevel(sh_g, trilinear, uvw, 0.0);
    let b = textureSampleLevel(sh_b, trilinear, uvw, 0.0);
    let e = vec3<f32>(sh_irradiance(r, -n), sh_irradiance(g, -n), sh_irradiance(b, -n));
    return Lookup(max(e, vec3<f32>(0.0)), max(dot(e, LUMINANCE), 0.0));
}

@compute @workgroup_size(8, 8, 1)
fn apply(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(out_indirect);
    if any(id.xy >= size) {
        return;
    }
    let d = textureLoad(depth, id.xy, 0);
    var radiance = vec3<f32>(0.0);
    if d < 1.0 {
        let p = world_from_ndc(params.world_from_clip, texel_ndc(id.xy, size, d));
        let uvw = volume_uvw(p);
        if all(uvw >= vec3<f32>(0.0)) && all(uvw <= vec3<f32>(1.0)) {
            let n = normalize(textureLoad(normal, id.xy, 0).xyz);
            let p = p + LOOKUP_OFFSET * params.grid.cell_size * n;
            let here = irradiance_at(p, n);
            var e = here.e;
            if DAMPENING && here.lum > 0.0 && any(e > vec3<f32>(0.0)) {
                let h = 0.5 * params.grid.cell_size;
                let ef = luminance_at(p + h * n, n);
                let eb = luminance_at(p - h * n, n);
                if eb > ef {
                    e *= clamp(1.0 - (eb - ef) / (2.0 * here.lum), 0.0, 1.0);
                }
            }
            radiance = textureLoad(albedo, id.xy, 0).rgb * e * INV_PI;
        }
    }
    textureStore(out_indirect, id.xy, vec4<f32>(radiance, 1.0));
}
