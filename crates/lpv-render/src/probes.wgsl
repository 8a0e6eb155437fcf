// render.probes: deferred irradiance probes (N.6.7), captured on the GPU from the scene as
// rendered and applied in place of the volume's light within their radius. Three entry points:
// - `shade`: one cube face of one probe, from its G-buffer (render.gbuffer at the probe, 90
//   degrees, N x N): the outgoing direct radiance of what it sees, albedo / pi times each sun's
//   E max(0, n.l) V (V one 2 x 2 comparison tap of its shadow map, 1.5 texels off the surface),
//   0 for the background. What the probe sees is the first bounce, as the volume holds it.
// - `project`: one workgroup per probe; the radiance SH to band 2 (9 coefficients per channel)
//   of its 6 N^2 texels, each weighted by its solid angle (2/N)^2 / (1 + u^2 + v^2)^(3/2).
// - `apply`: per pixel, every probe within its radius r at distance d weighs
//   w = (1 - (d / r)^2)^2 (normalised by max(1, sum w)). Each corrects the volume by its own
//   error at its centre: its irradiance at the pixel's normal, the clamped-cosine convolution
//   E_i(n) = sum_l A_l sum_m L_lm Y_lm(n) (A = pi, 2 pi / 3, pi / 4), less the volume's there,
//   E_V(c_i, n) (the volume's radiance SH at c_i, probes_volume.wgsl, in lpv.apply's
//   convention: light travelling against n). Output rgb: albedo / pi sum w (E_i - E_V,i), which
//   may be negative; a: W = min(1, sum w). The composite's indirect light is
//   max(0, volume + rgb): exactly the probe's at its centre, the volume's beyond the radius.
// CPU references: lpv_render::probes. Prepended: lpv's sh.wgsl and sun.wgsl.

const MAX_PROBES: u32 = 64u;

struct ShadeParams {
    world_from_clip: mat4x4<f32>,
    // The face (0 to 5) and the probe.
    face: u32,
    probe: u32,
    sun_count: u32,
    face_size: u32,
}

struct Probe {
    // xyz: position, w: radius (m).
    sphere: vec4<f32>,
    // World from clip of its six faces.
    faces: array<mat4x4<f32>, 6>,
}

struct ProbeSh {
    // Per coefficient (Y00, Y1-1, Y10, Y11, Y2-2, Y2-1, Y20, Y21, Y22): rgb radiance.
    c: array<vec4<f32>, 9>,
}

struct ApplyParams {
    world_from_clip: mat4x4<f32>,
    count: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

// shade
@group(0) @binding(0) var<storage, read> shade_params: ShadeParams;
@group(0) @binding(1) var face_depth: texture_depth_2d;
@group(0) @binding(2) var face_normal: texture_2d<f32>;
@group(0) @binding(3) var face_albedo: texture_2d<f32>;
@group(0) @binding(4) var shadow_maps: texture_depth_2d_array;
@group(0) @binding(5) var shadow_sampler: sampler_comparison;
@group(0) @binding(6) var<storage, read> suns: array<Sun>;
// Every probe's six faces side by side: face f of probe p at (f N, p N).
@group(0) @binding(7) var atlas_out: texture_storage_2d<rgba32float, write>;

@compute @workgroup_size(8, 8, 1)
fn shade(@builtin(global_invocation_id) id: vec3<u32>) {
    let n_face = shade_params.face_size;
    if any(id.xy >= vec2<u32>(n_face)) {
        return;
    }
    let d = textureLoad(face_depth, id.xy, 0);
    var radiance = vec3<f32>(0.0);
    if d < 1.0 {
        let p = world_from_ndc(shade_params.world_from_clip, texel_ndc(id.xy, vec2<u32>(n_face), d));
        let n = normalize(textureLoad(face_normal, id.xy, 0).xyz);
        let albedo = textureLoad(face_albedo, id.xy, 0).rgb;
        for (var i = 0u; i < shade_params.sun_count; i++) {
            let cos_l = dot(n, -suns[i].direction.xyz);
            if cos_l > 0.0 {
                let v = sun_tap(i, p + n * (1.5 * suns[i].shadow_texel.x));
                radiance += albedo * INV_PI * suns[i].irradiance.rgb * (cos_l * v);
            }
        }
    }
    let at = vec2<u32>(shade_params.face * n_face + id.x, shade_params.probe * n_face + id.y);
    textureStore(atlas_out, at, vec4<f32>(radiance, 1.0));
}

// project
@group(0) @binding(0) var<storage, read> project_params: ShadeParams;
@group(0) @binding(1) var atlas: texture_2d<f32>;
@group(0) @binding(2) var<storage, read> probes: array<Probe>;
@group(0) @binding(3) var<storage, read_write> probe_sh: array<ProbeSh>;

// The 9 real SH basis functions to band 2 at unit w (sh.wgsl's bands 0, 1 and sh6's band 2).
fn sh9(w: vec3<f32>) -> array<f32, 9> {
    let a = sh_basis(w);
    let b = sh6_basis(w);
    return array<f32, 9>(a.x, a.y, a.z, a.w, b.a.y, b.a.z, b.a.w, b.b.x, b.b.y);
}

var<workgroup> partial: array<array<vec3<f32>, 9>, 64>;

@compute @workgroup_size(64, 1, 1)
fn project(@builtin(local_invocation_index) t: u32, @builtin(workgroup_id) wg: vec3<u32>) {
    let probe = wg.x;
    let n = project_params.face_size;
    let texels = 6u * n * n;
    var acc: array<vec3<f32>, 9>;
    for (var k = 0u; k < 9u; k++) {
        acc[k] = vec3<f32>(0.0);
    }
    let size = vec2<u32>(n);
    for (var i = t; i < texels; i += 64u) {
        let face = i / (n * n);
        let xy = vec2<u32>(i % n, (i / n) % n);
        let ndc = texel_ndc(xy, size, 0.5);
        let far = world_from_ndc(probes[probe].faces[face], ndc);
        let w = normalize(far - probes[probe].sphere.xyz);
        let solid = 4.0 / f32(n * n) / pow(1.0 + ndc.x * ndc.x + ndc.y * ndc.y, 1.5);
        let l = textureLoad(atlas, vec2<u32>(face * n + xy.x, probe * n + xy.y), 0).rgb * solid;
        let y = sh9(w);
        for (var k = 0u; k < 9u; k++) {
            acc[k] += l * y[k];
        }
    }
    partial[t] = acc;
    workgroupBarrier();
    if t == 0u {
        var out: ProbeSh;
        for (var k = 0u; k < 9u; k++) {
            var s = vec3<f32>(0.0);
            for (var j = 0u; j < 64u; j++) {
                s += partial[j][k];
            }
            out.c[k] = vec4<f32>(s, 0.0);
        }
        probe_sh[probe] = out;
    }
}

// apply
@group(0) @binding(0) var<storage, read> apply_params: ApplyParams;
@group(0) @binding(1) var depth: texture_depth_2d;
@group(0) @binding(2) var normal: texture_2d<f32>;
@group(0) @binding(3) var albedo: texture_2d<f32>;
@group(0) @binding(4) var<storage, read> apply_probes: array<Probe>;
@group(0) @binding(5) var<storage, read> apply_sh: array<ProbeSh>;
@group(0) @binding(6) var out_probes: texture_storage_2d<rgba32float, write>;
// The volume's radiance SH at each probe: texel (i, c) is channel c of probe i.
@group(0) @binding(7) var probe_volume: texture_2d<f32>;

// The clamped-cosine convolution's band factors.
const A0: f32 = 3.14159265358979;
const A1: f32 = 2.0943951023931953;
const A2: f32 = 0.7853981633974483;

@compute @workgroup_size(8, 8, 1)
fn apply(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(out_probes);
    if any(id.xy >= size) {
        return;
    }
    let d = textureLoad(depth, id.xy, 0);
    var e = vec3<f32>(0.0);
    var total = 0.0;
    if d < 1.0 {
        let p = world_from_ndc(apply_params.world_from_clip, texel_ndc(id.xy, size, d));
        let n = normalize(textureLoad(normal, id.xy, 0).xyz);
        let y = sh9(n);
        let a = array<f32, 9>(A0, A1, A1, A1, A2, A2, A2, A2, A2);
        for (var i = 0u; i < apply_params.count; i++) {
            let s = apply_probes[i].sphere;
            let q = length(p - s.xyz) / s.w;
            if q < 1.0 {
                let w = (1.0 - q * q) * (1.0 - q * q);
                var ei = vec3<f32>(0.0);
                for (var k = 0u; k < 9u; k++) {
                    ei += apply_sh[i].c[k].rgb * (a[k] * y[k]);
                }
                let ev = vec3<f32>(
                    sh_irradiance(textureLoad(probe_volume, vec2<u32>(i, 0u), 0), -n),
                    sh_irradiance(textureLoad(probe_volume, vec2<u32>(i, 1u), 0), -n),
                    sh_irradiance(textureLoad(probe_volume, vec2<u32>(i, 2u), 0), -n),
                );
                e += w * (max(ei, vec3<f32>(0.0)) - clamp_keeping_hue(ev));
                total += w;
            }
        }
        e = textureLoad(albedo, id.xy, 0).rgb * INV_PI * e / max(1.0, total);
    }
    textureStore(out_probes, id.xy, vec4<f32>(e, min(total, 1.0)));
}
