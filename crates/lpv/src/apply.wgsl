// lpv.apply: indirect radiance of every G-buffer pixel from one cascade's volumes, added to what
// the finer cascades' applies wrote. Prepended: sh.wgsl. CPU reference:
// reference::indirect_radiance (one volume), reference::cascade::cascaded_radiance (cascades).

// The directional-derivative dampening (reference::dampening_factor).
override DAMPENING: bool = true;
// Where the volume is read: this many cells in front of the surface, along its normal
// (Settings::lookup_offset_cells; reference::lookup_point).
override LOOKUP_OFFSET: f32 = 0.0;
// reference::cascade::BORDER_CELLS.
const BORDER_CELLS: f32 = 1.0;
const MAX_CASCADES: u32 = 8u;

struct ApplyParams {
    grid: Grid,
    world_from_clip: mat4x4<f32>,
    // The boxes of this cascade and the finer ones, finest first: origin, cell size (the
    // resolution is grid.resolution).
    boxes: array<vec4<f32>, MAX_CASCADES>,
    // This cascade's place, finest first, and the count.
    index: u32,
    count: u32,
    // Settings::cascade_blend_cells.
    band: f32,
    // 1: write the cascade's region weight times `palette` instead of light (--debug cascades).
    debug: u32,
    palette: vec4<f32>,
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
// The ring volume D_c (cascades after the first; the volume above otherwise, unread).
@group(0) @binding(10) var ring_r: texture_3d<f32>;
@group(0) @binding(11) var ring_g: texture_3d<f32>;
@group(0) @binding(12) var ring_b: texture_3d<f32>;
@group(0) @binding(13) var ring_l: texture_3d<f32>;
// What the finer cascades' applies wrote (a 1x1 texel of zero for the finest, unread).
@group(0) @binding(14) var finer: texture_2d<f32>;

fn volume_uvw(p: vec3<f32>) -> vec3<f32> {
    return (p - params.grid.origin) / (params.grid.cell_size * f32(params.grid.resolution));
}

// Luminance of the irradiance at p on a surface with normal n, from a luminance volume.
fn luminance_at(l: texture_3d<f32>, p: vec3<f32>, n: vec3<f32>) -> f32 {
    return max(sh_irradiance(textureSampleLevel(l, trilinear, volume_uvw(p), 0.0), -n), 0.0);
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

fn irradiance_at(r_: texture_3d<f32>, g_: texture_3d<f32>, b_: texture_3d<f32>, p: vec3<f32>, n: vec3<f32>) -> Lookup {
    let uvw = volume_uvw(p);
    let r = textureSampleLevel(r_, trilinear, uvw, 0.0);
    let g = textureSampleLevel(g_, trilinear, uvw, 0.0);
    let b = textureSampleLevel(b_, trilinear, uvw, 0.0);
    let e = vec3<f32>(sh_irradiance(r, -n), sh_irradiance(g, -n), sh_irradiance(b, -n));
    return Lookup(max(e, vec3<f32>(0.0)), max(dot(e, LUMINANCE), 0.0));
}

// The damped irradiance of one volume (reference::indirect_radiance_with, before the albedo).
fn damped(here: Lookup, l: texture_3d<f32>, p: vec3<f32>, n: vec3<f32>) -> vec3<f32> {
    var e = here.e;
    if DAMPENING && here.lum > 0.0 && any(e > vec3<f32>(0.0)) {
        let h = 0.5 * params.grid.cell_size;
        let ef = luminance_at(l, p + h * n, n);
        let eb = luminance_at(l, p - h * n, n);
        if eb > ef {
            e *= clamp(1.0 - (eb - ef) / (2.0 * here.lum), 0.0, 1.0);
        }
    }
    return e;
}

// reference::cascade::coverage of the box b.
fn coverage(p: vec3<f32>, b: vec4<f32>) -> f32 {
    let c = (p - b.xyz) / b.w;
    let n = f32(params.grid.resolution);
    let d = min(min(min(c.x, c.y), c.z), min(min(n - c.x, n - c.y), n - c.z));
    return smoothstep(0.0, 1.0, (d - BORDER_CELLS) / params.band);
}

@compute @workgroup_size(8, 8, 1)
fn apply(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(out_indirect);
    if any(id.xy >= size) {
        return;
    }
    var radiance = vec3<f32>(0.0);
    if params.index > 0u {
        radiance = textureLoad(finer, id.xy, 0).rgb;
    }
    let d = textureLoad(depth, id.xy, 0);
    if d < 1.0 {
        let p = world_from_ndc(params.world_from_clip, texel_ndc(id.xy, size, d));
        let uvw = volume_uvw(p);
        if all(uvw >= vec3<f32>(0.0)) && all(uvw <= vec3<f32>(1.0)) {
            // reference::cascade::weights and ring_weight.
            var rest = 1.0;
            for (var j = 0u; j < params.index; j++) {
                rest *= 1.0 - coverage(p, params.boxes[j]);
            }
            var own = rest;
            if params.index + 1u < params.count {
                own *= coverage(p, params.boxes[params.index]);
            }
            let ring = 1.0 - rest;
            if params.debug != 0u {
                radiance += own * params.palette.rgb;
            } else if own > 0.0 || ring > 0.0 {
                let n = normalize(textureLoad(normal, id.xy, 0).xyz);
                let q = p + LOOKUP_OFFSET * params.grid.cell_size * n;
                var e = vec3<f32>(0.0);
                if own > 0.0 {
                    e += own * damped(irradiance_at(sh_r, sh_g, sh_b, q, n), sh_l, q, n);
                }
                if ring > 0.0 {
                    e += ring * damped(irradiance_at(ring_r, ring_g, ring_b, q, n), ring_l, q, n);
                }
                radiance += textureLoad(albedo, id.xy, 0).rgb * e * INV_PI;
            }
        }
    }
    textureStore(out_indirect, id.xy, vec4<f32>(radiance, 1.0));
}
