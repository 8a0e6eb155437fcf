// Two-band real SH, order [Y0,0, Y1,-1, Y1,0, Y1,1] = (c0, c1 y, c1 z, c1 x); see sh.rs.
const SH_C0: f32 = 0.28209479177387814;   // 1 / (2 sqrt(pi))
const SH_C1: f32 = 0.4886025119029199;    // sqrt(3 / (4 pi))
const LOBE_C0: f32 = 0.886226925452758;   // sqrt(pi) / 2: clamped cosine, band 0
const LOBE_C1: f32 = 1.0233267079464885;  // sqrt(pi / 3): clamped cosine, band 1
const PI: f32 = 3.14159265358979;
const INV_PI: f32 = 0.3183098861837907;
const LUMINANCE: vec3<f32> = vec3<f32>(0.2126, 0.7152, 0.0722);

fn sh_basis(w: vec3<f32>) -> vec4<f32> {
    return vec4<f32>(SH_C0, SH_C1 * w.y, SH_C1 * w.z, SH_C1 * w.x);
}

fn sh_project_cosine_lobe(n: vec3<f32>) -> vec4<f32> {
    return vec4<f32>(LOBE_C0, LOBE_C1 * n.y, LOBE_C1 * n.z, LOBE_C1 * n.x);
}

fn sh_eval(sh: vec4<f32>, w: vec3<f32>) -> f32 {
    return dot(sh, sh_basis(w));
}

// int L(w) max(0, w.m) dw for the radiance L given by sh.
fn sh_irradiance(sh: vec4<f32>, m: vec3<f32>) -> f32 {
    return dot(sh, sh_project_cosine_lobe(m));
}

// An irradiance whose channels two-band ringing made negative, clamped without tinting
// (reference::clamp_keeping_hue): its luminance kept (zero if that is negative), the colour
// moved towards that grey until the lowest channel is zero.
fn clamp_keeping_hue(e: vec3<f32>) -> vec3<f32> {
    let y = dot(e, LUMINANCE);
    if y <= 0.0 {
        return vec3<f32>(0.0);
    }
    let lowest = min(e.x, min(e.y, e.z));
    if lowest >= 0.0 {
        return e;
    }
    // max: the lowest channel lands on zero up to rounding.
    return max(vec3<f32>(y) + (y / (y - lowest)) * (e - vec3<f32>(y)), vec3<f32>(0.0));
}

// Clip-space position (wgpu: x right, y up, depth 0..1) of the centre of texel xy of a
// size-texel depth buffer holding depth.
fn texel_ndc(xy: vec2<u32>, size: vec2<u32>, depth: f32) -> vec3<f32> {
    let uv = (vec2<f32>(xy) + 0.5) / vec2<f32>(size);
    return vec3<f32>(uv.x * 2.0 - 1.0, 1.0 - uv.y * 2.0, depth);
}

// The world position of a clip-space point, through an inverse view-projection.
fn world_from_ndc(world_from_clip: mat4x4<f32>, ndc: vec3<f32>) -> vec3<f32> {
    let w = world_from_clip * vec4<f32>(ndc, 1.0);
    return w.xyz / w.w;
}

// The volume's placement, shared by every pass (see grid.rs).
struct Grid {
    origin: vec3<f32>,
    cell_size: f32,
    resolution: u32,
    // Cells per channel, resolution^3.
    cell_count: u32,
    _pad0: u32,
    _pad1: u32,
}

// reference::cascade::BORDER_CELLS.
const CASCADE_BORDER_CELLS: f32 = 1.0;

// reference::cascade::coverage: the weight a cascade's box b (origin, cell size) of
// `resolution` cells per side claims at p, with a blend band of `band` cells.
fn cascade_coverage(p: vec3<f32>, b: vec4<f32>, resolution: f32, band: f32) -> f32 {
    let c = (p - b.xyz) / b.w;
    let n = resolution;
    let d = min(min(min(c.x, c.y), c.z), min(min(n - c.x, n - c.y), n - c.z));
    return smoothstep(0.0, 1.0, (d - CASCADE_BORDER_CELLS) / band);
}

fn grid_cell_of(g: Grid, p: vec3<f32>) -> vec3<i32> {
    return vec3<i32>(floor((p - g.origin) / g.cell_size));
}

fn grid_contains(g: Grid, c: vec3<i32>) -> bool {
    let n = i32(g.resolution);
    return all(c >= vec3<i32>(0)) && all(c < vec3<i32>(n));
}

fn grid_index(g: Grid, c: vec3<i32>) -> u32 {
    let n = g.resolution;
    return u32(c.x) + n * (u32(c.y) + n * u32(c.z));
}

// Index of cell c (0 to n along each axis) in the face buffers (transmittance, face albedo):
// (n + 1)^3 cells, so that the faces on the volume's plus boundary (the minus faces of cells at
// n) are stored too.
fn face_index(g: Grid, c: vec3<i32>) -> u32 {
    let m = g.resolution + 1u;
    return u32(c.x) + m * (u32(c.y) + m * u32(c.z));
}

// Bands 0 and 2 of the real SH basis, [Y0,0, Y2,-2, Y2,-1, Y2,0] and [Y2,1, Y2,2, 0, 0]: the
// geometry volume's two-sided blocking (see sh.rs, sh6_basis).
const SH_C2: f32 = 1.0925484305920792;    // sqrt(15 / pi) / 2
const SH_C2_0: f32 = 0.31539156525252005; // sqrt(5 / pi) / 4
const SH_C2_2: f32 = 0.5462742152960396;  // sqrt(15 / pi) / 4
const SQRT_PI: f32 = 1.7724538509055159;

struct Sh6 {
    a: vec4<f32>,
    b: vec4<f32>,
}

fn sh6_basis(w: vec3<f32>) -> Sh6 {
    return Sh6(
        vec4<f32>(SH_C0, SH_C2 * w.x * w.y, SH_C2 * w.y * w.z, SH_C2_0 * (3.0 * w.z * w.z - 1.0)),
        vec4<f32>(SH_C2 * w.x * w.z, SH_C2_2 * (w.x * w.x - w.y * w.y), 0.0, 0.0),
    );
}

// (n.w)^2 in bands 0 and 2, exactly: (2/3) sqrt(pi) Y0,0 and (8 pi / 15) Y2,m(n)
// (sh.rs, sh6_project_squared_cosine).
const SQUARED_COSINE_C0: f32 = 1.1816359006036772;
fn sh6_project_squared_cosine(n: vec3<f32>) -> Sh6 {
    let y = sh6_basis(n);
    let c2 = 8.0 * PI / 15.0;
    return Sh6(vec4<f32>(SQUARED_COSINE_C0, c2 * y.a.yzw), vec4<f32>(c2 * y.b.xy, 0.0, 0.0));
}

// |n.w| in bands 0 and 2: sqrt(pi) Y0,0 and (pi / 2) Y2,m(n) (sh.rs, sh6_project_abs_cosine).
fn sh6_project_abs_cosine(n: vec3<f32>) -> Sh6 {
    let y = sh6_basis(n);
    return Sh6(vec4<f32>(SQRT_PI, 0.5 * PI * y.a.yzw), vec4<f32>(0.5 * PI * y.b.xy, 0.0, 0.0));
}
