// render.rsm: the reflective shadow map. Per texel the world normal (facing the light) and the
// reflected flux of the texel over lpv::RsmFrame::flux_scale:
// - a directional light's (orthographic): albedo * E_perp, times the texel's area perpendicular
//   to the light (the flux scale) the texel's flux;
// - a spot light's (perspective along its axis, flux scale the solid angle of a texel on the
//   axis, Omega_0): albedo * I * falloff * window * cos^3(alpha), alpha the angle off the axis,
//   window the range's. A texel's
//   solid angle is Omega_0 cos^3(alpha), and all the power I * falloff * Omega that leaves the
//   light through it lands on the surface it sees, whatever that surface's slope.
// Prepended: mesh.wgsl.

struct RsmOut {
    @location(0) normal: vec4<f32>,
    @location(1) flux: vec4<f32>,
}

// KHR_lights_punctual's spot falloff of the cosine cd off the axis: the square of the linear ramp
// from the outer cone (0) to the inner one (1), the ramp's width at least 0.001 as the spec
// writes it (lpv_render::spot_falloff).
fn spot_falloff(cd: f32, cos_inner: f32, cos_outer: f32) -> f32 {
    let t = clamp((cd - cos_outer) / max(cos_inner - cos_outer, 0.001), 0.0, 1.0);
    return t * t;
}

@fragment
fn fs_rsm(in: VertexOut) -> RsmOut {
    let n = material_normal(in);
    var to_light = view.towards_viewer.xyz;
    var power = view.irradiance.rgb;
    if view.irradiance.w == 1.0 {
        to_light = normalize(view.towards_viewer.xyz - in.world);
        let cd = dot(-to_light, view.spot_axis.xyz);
        let d = view.towards_viewer.xyz - in.world;
        let q = dot(d, d) * view.spot_cone.y * view.spot_cone.y;
        // KHR_lights_punctual's range window (lpv_render::range_window).
        power *= spot_falloff(cd, view.spot_cone.x, view.spot_axis.w) * cd * cd * cd * clamp(1.0 - q * q, 0.0, 1.0);
    }
    // A surface seen edge-on or from behind reflects nothing (single-sided back faces are culled).
    let lit = select(0.0, 1.0, dot(n, to_light) > 0.0);
    var o: RsmOut;
    o.normal = vec4<f32>(n, 0.0);
    o.flux = vec4<f32>(material_albedo(in.uv).rgb * power * lit, 1.0);
    return o;
}
