// render.lights: point and spot lights without a shadow map as deferred lights, the classic
// light-volume pass. Each light is drawn as the screen rectangle that bounds the box around its
// range, the whole screen for a light without one (instanced: one draw for all), and every pixel
// it covers adds the light's unshadowed diffuse radiance from the G-buffer,
// albedo / pi I S W(d) cos / d^2 with KHR_lights_punctual's window W = clamp(1 - (d / range)^4, 0, 1)
// and spot falloff S (1 for a point light), blended additively. Prepended: lpv's sh.wgsl
// (texel_ndc, world_from_ndc, INV_PI).

struct LightsView {
    clip_from_world: mat4x4<f32>,
    world_from_clip: mat4x4<f32>,
}

// lpv_render's GpuSmallLight.
struct SmallLight {
    position: vec3<f32>,
    // 1 / range; 0 for a light without a range.
    inv_range: f32,
    intensity: vec3<f32>,
    cos_inner: f32,
    // A spot's axis (the direction it shines in).
    direction: vec3<f32>,
    // lpv::lights::POINT_CONE (-2) for a point light: the falloff is 1 in every direction.
    cos_outer: f32,
}

@group(0) @binding(0) var<storage, read> view: LightsView;
@group(0) @binding(1) var<storage, read> lights: array<SmallLight>;
@group(0) @binding(2) var depth: texture_depth_2d;
@group(0) @binding(3) var normal: texture_2d<f32>;
@group(0) @binding(4) var albedo: texture_2d<f32>;

struct VsOut {
    @builtin(position) position: vec4<f32>,
    @location(0) @interpolate(flat) light: u32,
}

// Vertex v of instance i (a triangle strip of four): the corners of the light's rectangle in
// clip space, the whole screen where its box reaches behind the eye.
@vertex
fn vs(@builtin(vertex_index) v: u32, @builtin(instance_index) i: u32) -> VsOut {
    let l = lights[i];
    var lo = vec2<f32>(1.0);
    var hi = vec2<f32>(-1.0);
    var behind = l.inv_range == 0.0;
    // A point light's box is the cube around its ball; a spot's, the box around the cylinder
    // from its apex to its range along the axis, of radius range sin(outer cone): it holds the
    // cone and its spherical cap (the outer cone is at most 90 degrees).
    let spot = l.cos_outer > -1.0;
    let a = select(vec3<f32>(1.0, 0.0, 0.0), vec3<f32>(0.0, 1.0, 0.0), abs(l.direction.x) > 0.9);
    let side_u = normalize(cross(l.direction, a));
    let side_v = cross(l.direction, side_u);
    let radius = sqrt(max(1.0 - l.cos_outer * l.cos_outer, 0.0));
    for (var k = 0u; k < 8u && !behind; k++) {
        let s = vec3<f32>(vec3<u32>(k & 1u, (k >> 1u) & 1u, k >> 2u)) * 2.0 - 1.0;
        var corner = s;
        if spot {
            corner = l.direction * (0.5 * s.z + 0.5) + radius * (s.x * side_u + s.y * side_v);
        }
        let c = view.clip_from_world * vec4<f32>(l.position + corner / l.inv_range, 1.0);
        if c.w <= 1e-6 {
            behind = true;
        } else {
            lo = min(lo, c.xy / c.w);
            hi = max(hi, c.xy / c.w);
        }
    }
    if behind {
        lo = vec2<f32>(-1.0);
        hi = vec2<f32>(1.0);
    }
    lo = clamp(lo, vec2<f32>(-1.0), vec2<f32>(1.0));
    hi = clamp(hi, vec2<f32>(-1.0), vec2<f32>(1.0));
    // An empty rectangle (off screen) is a degenerate strip: nothing is rasterised.
    hi = max(hi, lo);
    let corner = vec2<f32>(f32(v & 1u), f32(v >> 1u));
    var out: VsOut;
    out.position = vec4<f32>(mix(lo, hi, corner), 0.0, 1.0);
    out.light = i;
    return out;
}

@fragment
fn fs(in: VsOut) -> @location(0) vec4<f32> {
    let px = vec2<u32>(in.position.xy);
    let size = textureDimensions(depth);
    let d = textureLoad(depth, px, 0);
    if d >= 1.0 {
        discard;
    }
    let l = lights[in.light];
    let p = world_from_ndc(view.world_from_clip, texel_ndc(px, size, d));
    let to_light = l.position - p;
    let d2 = max(dot(to_light, to_light), 1e-8);
    let t = d2 * l.inv_range * l.inv_range;
    let w = to_light * inverseSqrt(d2);
    let n = normalize(textureLoad(normal, px, 0).xyz);
    let cos_theta = dot(n, w);
    // glTF's spot falloff (lpv_render::views::spot_falloff), of the direction of travel -w.
    let f = clamp((dot(-w, l.direction) - l.cos_outer) / max(l.cos_inner - l.cos_outer, 0.001), 0.0, 1.0);
    if t >= 1.0 || cos_theta <= 0.0 || f == 0.0 {
        discard;
    }
    let e = l.intensity * ((1.0 - t * t) * f * f * cos_theta / d2);
    return vec4<f32>(textureLoad(albedo, px, 0).rgb * e * INV_PI, 0.0);
}
