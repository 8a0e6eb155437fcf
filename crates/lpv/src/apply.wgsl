// lpv.apply: indirect radiance of every G-buffer pixel from one cascade's volumes, added to what
// the finer cascades' applies wrote. Prepended: sh.wgsl. CPU reference:
// reference::indirect_radiance (one volume), reference::cascade::cascaded_radiance (cascades).

// The directional-derivative dampening (reference::dampening_factor).
override DAMPENING: bool = true;
// Where the volume is read: this many cells in front of the surface, along its normal
// (Settings::lookup_offset_cells; reference::lookup_point).
override LOOKUP_OFFSET: f32 = 0.0;
// Read only the cells whose centres lie in front of the surface's plane, their trilinear weights
// renormalised (Settings::lookup_in_front; reference::sample_in_front).
override IN_FRONT: bool = false;
// Part of nested cascades (Settings::cascades > 1): weigh this cascade's volumes and add them to
// the finer cascades' output. Off: one volume, read at full weight (the same pipeline the
// single volume always had).
override CASCADED: bool = false;
const MAX_CASCADES: u32 = 8u;
// reference::EDGE_TOLERANCE_CELLS.
const EDGE_TOLERANCE_CELLS: f32 = 0.01;
// reference::CLEAR_OF_PLANE_MIN_RISE.
const CLEAR_OF_PLANE_MIN_RISE: f32 = 0.0001;
// Read the sweep's irradiance by axis (cube, ring_cube) instead of the SH volumes' irradiance
// (reference::axis_irradiance).
override CUBE: bool = false;
// With IN_FRONT: each cell's weight times the transmittance of the surfaces between the lookup
// point and its centre (Settings::lookup_surfaces; reference::geometry::CellSurfaces::between).
override SURFACES: bool = false;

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

// Read only for the values that alone steer a branch (index, count, debug); every other value
// from `params`, the same buffer bound as a uniform buffer (lpv::util::uniform).
@group(0) @binding(0) var<storage, read> steer: ApplyParams;
@group(0) @binding(18) var<uniform> params: ApplyParams;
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
// The sweep's irradiance by axis, six slabs of n cells along z: +x, -x, +y, -y, +z, -z (the
// ring volume's; each a texel when not CUBE).
@group(0) @binding(15) var cube: texture_3d<f32>;
@group(0) @binding(16) var ring_cube: texture_3d<f32>;
// [cell][axis] pack2x16unorm(plane's position within the cell, coverage), written by
// lpv.geometry_resolve (zero without the geometry volume; read only when SURFACES).
@group(0) @binding(17) var<storage, read> surfaces: array<u32>;

fn volume_uvw(p: vec3<f32>) -> vec3<f32> {
    return (p - params.grid.origin) / (params.grid.cell_size * f32(params.grid.resolution));
}

// Luminance of the irradiance at p on a surface with normal n, from a luminance volume (sh_l or
// ring_l).
fn luminance_at(l: texture_3d<f32>, p: vec3<f32>, n: vec3<f32>) -> f32 {
    return max(sh_irradiance(textureSampleLevel(l, trilinear, volume_uvw(p), 0.0), -n), 0.0);
}

// Irradiance on a surface with normal n at p, from the clamped trilinear lookup of the cells'
// radiance (their intensity over their cross-section); light reaching the surface travels
// against n.
struct Lookup {
    // Irradiance, clamped at zero keeping its hue (clamp_keeping_hue).
    e: vec3<f32>,
    // Luminance of the unclamped irradiance, clamped at zero (what luminance_at gives).
    lum: f32,
}

fn lookup(r: vec4<f32>, g: vec4<f32>, b: vec4<f32>, n: vec3<f32>) -> Lookup {
    let e = vec3<f32>(sh_irradiance(r, -n), sh_irradiance(g, -n), sh_irradiance(b, -n));
    return Lookup(clamp_keeping_hue(e), max(dot(e, LUMINANCE), 0.0));
}

// The trilinear read at q of the cells in front of the plane through s with normal n
// (reference::sample_in_front): the hardware's weights (texel centres at cell centres, clamped
// to the edge), those of the cells behind dropped and the rest renormalised: where no weighted
// cell is behind (walls through the front half of their cells) or no weighted cell is in front
// while some cell is, the plain trilinear sample; where no cell read lies in front (a surface
// facing out of the volume on its face), zero weights; otherwise eight loads per volume.
struct Taps {
    // Eight loads with the weights below; otherwise one sample at uvw.
    loads: bool,
    uvw: vec3<f32>,
    // The lowest corner cell (before the clamp to the edge) and the weights of the cells in
    // front, corners 0-3 (o.z = 0; o.x, o.y = (0,0), (1,0), (0,1), (1,1)) and 4-7 (o.z = 1),
    // already divided by their sum.
    base: vec3<i32>,
    w0: vec4<f32>,
    w1: vec4<f32>,
}

// The transmittance of a plane (position within its cell along `axis` from the cell's lowest
// corner `lo`, coverage) between the grid points `start` and `end`
// (reference::geometry::CellSurfaces::plane_between): 1 - coverage where it lies between them
// or `end` lies on it.
fn plane_between(v: vec2<f32>, lo: f32, start: f32, end: f32) -> f32 {
    let x = lo + v.x;
    let a = start - x;
    if v.y <= 0.0 || a == 0.0 || a * (end - x) > 0.0 {
        return 1.0;
    }
    return 1.0 - v.y;
}

// A cell's three planes, unpacked.
fn cell_planes(cell: vec3<f32>) -> array<vec2<f32>, 3> {
    let n = params.grid.resolution;
    let k = vec3<u32>(cell);
    let base = (k.x + n * (k.y + n * k.z)) * 3u;
    return array<vec2<f32>, 3>(
        unpack2x16unorm(surfaces[base]),
        unpack2x16unorm(surfaces[base + 1u]),
        unpack2x16unorm(surfaces[base + 2u]),
    );
}

// The surfaces between the grid point `g` in cell `home` (planes `hp`) and the centre of cell c
// (reference::geometry::CellSurfaces::between): along each axis home's plane, and c's where c
// lies in the next layer along it.
fn surfaces_between(home: vec3<f32>, hp: array<vec2<f32>, 3>, c: vec3<f32>, g: vec3<f32>) -> f32 {
    let end = c + vec3<f32>(0.5);
    var t = plane_between(hp[0], home.x, g.x, end.x) * plane_between(hp[1], home.y, g.y, end.y)
        * plane_between(hp[2], home.z, g.z, end.z);
    if any(c != home) {
        let cp = cell_planes(c);
        if c.x != home.x {
            t *= plane_between(cp[0], c.x, g.x, end.x);
        }
        if c.y != home.y {
            t *= plane_between(cp[1], c.y, g.y, end.y);
        }
        if c.z != home.z {
            t *= plane_between(cp[2], c.z, g.z, end.z);
        }
    }
    return t;
}

fn taps(q: vec3<f32>, s: vec3<f32>, n: vec3<f32>) -> Taps {
    let res = f32(params.grid.resolution);
    let g = clamp((q - params.grid.origin) / params.grid.cell_size, vec3<f32>(0.0), vec3<f32>(res));
    let t = g - vec3<f32>(0.5);
    let i0 = floor(t);
    let f = t - i0;
    var out = Taps(false, g / res, vec3<i32>(i0), vec4<f32>(0.0), vec4<f32>(0.0));
    // The signed distances to the plane of the cells read, after the clamp to the edge: the
    // corner at i0 + o reads the cell lo + o dl (dl = 0 along an axis where both corners clamp
    // to one cell).
    let top = vec3<f32>(res - 1.0);
    let lo = clamp(i0, vec3<f32>(0.0), top);
    let dl = clamp(i0 + vec3<f32>(1.0), vec3<f32>(0.0), top) - lo;
    let m = n * dl;
    let d0 = dot(lo + vec3<f32>(0.5) - (s - params.grid.origin) / params.grid.cell_size, n);
    let d_lo = vec4<f32>(d0) + vec4<f32>(0.0, m.x, m.y, m.x + m.y);
    let d_hi = d_lo + vec4<f32>(m.z);
    let wxy = vec4<f32>((1.0 - f.x) * (1.0 - f.y), f.x * (1.0 - f.y), (1.0 - f.x) * f.y, f.x * f.y);
    let w_lo = wxy * (1.0 - f.z);
    let w_hi = wxy * f.z;
    let b_lo = d_lo <= vec4<f32>(0.0);
    let b_hi = d_hi <= vec4<f32>(0.0);
    // The cells a turned surface cuts (reference::clear_of_plane): weighed by their centre's
    // distance in front over the surface's rise across one cell, r.
    let an = abs(n);
    let r = an.x + an.y + an.z - max(an.x, max(an.y, an.z));
    var unseen_lo = select(w_lo, vec4<f32>(0.0), b_lo);
    var unseen_hi = select(w_hi, vec4<f32>(0.0), b_hi);
    if r > CLEAR_OF_PLANE_MIN_RISE {
        unseen_lo = w_lo * clamp(d_lo / r, vec4<f32>(0.0), vec4<f32>(1.0));
        unseen_hi = w_hi * clamp(d_hi / r, vec4<f32>(0.0), vec4<f32>(1.0));
    }
    var kept_lo = unseen_lo;
    var kept_hi = unseen_hi;
    // No cell in front (a surface on the volume's face, facing out of it): nothing.
    if all(b_lo) && all(b_hi) {
        out.loads = true;
        return out;
    }
    var hidden = false;
    if SURFACES {
        let home = clamp(floor(g), vec3<f32>(0.0), top);
        let hp = cell_planes(home);
        for (var corner = 0u; corner < 8u; corner++) {
            let c = lo + vec3<f32>(vec3<u32>(corner & 1u, (corner >> 1u) & 1u, corner >> 2u)) * dl;
            if corner < 4u {
                if kept_lo[corner] > 0.0 {
                    let t = surfaces_between(home, hp, c, g);
                    hidden = hidden || t < 1.0;
                    kept_lo[corner] *= t;
                }
            } else if kept_hi[corner - 4u] > 0.0 {
                let t = surfaces_between(home, hp, c, g);
                hidden = hidden || t < 1.0;
                kept_hi[corner - 4u] *= t;
            }
        }
    }
    var total = dot(kept_lo + kept_hi, vec4<f32>(1.0));
    // Every cell in front hidden: the weights without the surfaces.
    if total <= 0.0 && hidden {
        kept_lo = unseen_lo;
        kept_hi = unseen_hi;
        total = dot(kept_lo + kept_hi, vec4<f32>(1.0));
        hidden = false;
    }
    if total <= 0.0 || (total >= 1.0 - 1e-6 && !hidden) {
        return out;
    }
    out.loads = true;
    out.w0 = kept_lo / total;
    out.w1 = kept_hi / total;
    return out;
}

fn tap_load(v: texture_3d<f32>, t: Taps, o: vec3<i32>) -> vec4<f32> {
    let hi = vec3<i32>(i32(params.grid.resolution) - 1);
    return textureLoad(v, clamp(t.base + o, vec3<i32>(0), hi), 0);
}

fn tap_read(v: texture_3d<f32>, t: Taps) -> vec4<f32> {
    if !t.loads {
        return textureSampleLevel(v, trilinear, t.uvw, 0.0);
    }
    return t.w0.x * tap_load(v, t, vec3<i32>(0, 0, 0)) + t.w0.y * tap_load(v, t, vec3<i32>(1, 0, 0))
        + t.w0.z * tap_load(v, t, vec3<i32>(0, 1, 0)) + t.w0.w * tap_load(v, t, vec3<i32>(1, 1, 0))
        + t.w1.x * tap_load(v, t, vec3<i32>(0, 0, 1)) + t.w1.y * tap_load(v, t, vec3<i32>(1, 0, 1))
        + t.w1.z * tap_load(v, t, vec3<i32>(0, 1, 1)) + t.w1.w * tap_load(v, t, vec3<i32>(1, 1, 1));
}

// Slab `slot` of an irradiance-by-axis texture, read like tap_read reads a volume: the sample's
// z kept half a texel inside the slab (the clamp to the edge of a volume of its own).
fn cube_read(v: texture_3d<f32>, t: Taps, slot: u32) -> vec3<f32> {
    let res = i32(params.grid.resolution);
    if !t.loads {
        let z = clamp(t.uvw.z * f32(res), 0.5, f32(res) - 0.5) + f32(slot) * f32(res);
        return textureSampleLevel(v, trilinear, vec3<f32>(t.uvw.xy, z / (6.0 * f32(res))), 0.0).rgb;
    }
    let hi = vec3<i32>(res - 1);
    let at = vec3<i32>(0, 0, i32(slot) * res);
    var e = vec3<f32>(0.0);
    for (var corner = 0u; corner < 8u; corner++) {
        let o = vec3<i32>(vec3<u32>(corner & 1u, (corner >> 1u) & 1u, corner >> 2u));
        let w = select(t.w0, t.w1, corner >= 4u)[corner & 3u];
        if w > 0.0 {
            e += w * textureLoad(v, clamp(t.base + o, vec3<i32>(0), hi) + at, 0).rgb;
        }
    }
    return e;
}

// The irradiance on normal n from a texture of irradiance by axis (reference::axis_irradiance):
// sum over the axes of n_i^2 times the slab a_i of n_i's sign, plus the first moment's term
// 1/2 sum_i D_i n_i (1 - |n_i|) (exact for radiance linear in direction), clamped at zero. With
// o_i the opposite slab, D_i n_i = |n_i| (a_i - o_i); on an axis normal every |n_i| (1 - |n_i|)
// is 0 and the opposite slabs are not read.
fn cube_irradiance(v: texture_3d<f32>, t: Taps, n: vec3<f32>) -> Lookup {
    let s = vec3<u32>(n < vec3<f32>(0.0));
    let an = abs(n);
    let a = array<vec3<f32>, 3>(cube_read(v, t, s.x), cube_read(v, t, 2u + s.y), cube_read(v, t, 4u + s.z));
    var e = an.x * an.x * a[0] + an.y * an.y * a[1] + an.z * an.z * a[2];
    let r = 0.5 * an * (vec3<f32>(1.0) - an);
    if any(r != vec3<f32>(0.0)) {
        e += r.x * (a[0] - cube_read(v, t, 1u - s.x)) + r.y * (a[1] - cube_read(v, t, 3u - s.y))
            + r.z * (a[2] - cube_read(v, t, 5u - s.z));
    }
    e = max(e, vec3<f32>(0.0));
    return Lookup(e, dot(e, LUMINANCE));
}

// The irradiance read at q for the surface at s with normal n from R, G and B volumes (sh_r,
// sh_g, sh_b or the ring volume's).
fn irradiance_at(
    r: texture_3d<f32>,
    g: texture_3d<f32>,
    b: texture_3d<f32>,
    q: vec3<f32>,
    s: vec3<f32>,
    n: vec3<f32>,
) -> Lookup {
    if IN_FRONT {
        let t = taps(q, s, n);
        return lookup(tap_read(r, t), tap_read(g, t), tap_read(b, t), n);
    }
    let uvw = volume_uvw(q);
    return lookup(
        textureSampleLevel(r, trilinear, uvw, 0.0),
        textureSampleLevel(g, trilinear, uvw, 0.0),
        textureSampleLevel(b, trilinear, uvw, 0.0),
        n,
    );
}

// The directional-derivative dampening's factor (reference::dampening_factor) from the
// luminance of the irradiance half a cell in front (ef) and behind (eb).
fn dampen(here: Lookup, ef: f32, eb: f32) -> vec3<f32> {
    if eb > ef {
        return here.e * clamp(1.0 - (eb - ef) / (2.0 * here.lum), 0.0, 1.0);
    }
    return here.e;
}

// Whether the dampening applies to a lookup.
fn damps(here: Lookup) -> bool {
    return DAMPENING && here.lum > 0.0 && any(here.e > vec3<f32>(0.0));
}

// The damped irradiance of a volume's R, G, B and luminance textures (the main volume's or the
// ring volume's; reference::indirect_radiance_with, before the albedo).
fn damped(
    r: texture_3d<f32>,
    g: texture_3d<f32>,
    b: texture_3d<f32>,
    l: texture_3d<f32>,
    c: texture_3d<f32>,
    p: vec3<f32>,
    s: vec3<f32>,
    n: vec3<f32>,
) -> vec3<f32> {
    var here = Lookup(vec3<f32>(0.0), 0.0);
    if CUBE {
        var t = Taps(false, volume_uvw(p), vec3<i32>(0), vec4<f32>(0.0), vec4<f32>(0.0));
        if IN_FRONT {
            t = taps(p, s, n);
        }
        here = cube_irradiance(c, t, n);
        // The dampening's gradient is the SH luminance volume's: so is the irradiance it is
        // measured against (reference::dampening_factor).
        if DAMPENING {
            here.lum = luminance_at(l, p, n);
        }
    } else {
        here = irradiance_at(r, g, b, p, s, n);
    }
    if !damps(here) {
        return here.e;
    }
    let h = 0.5 * params.grid.cell_size;
    return dampen(here, luminance_at(l, p + h * n, n), luminance_at(l, p - h * n, n));
}

@compute @workgroup_size(8, 8, 1)
fn apply(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(out_indirect);
    if any(id.xy >= size) {
        return;
    }
    var radiance = vec3<f32>(0.0);
    if CASCADED && steer.index > 0u {
        radiance = textureLoad(finer, id.xy, 0).rgb;
    }
    let d = textureLoad(depth, id.xy, 0);
    if d < 1.0 {
        let p = world_from_ndc(params.world_from_clip, texel_ndc(id.xy, size, d));
        let uvw = volume_uvw(p);
        // A surface on the volume's bounds (the volume is fitted to the scene's) is inside it:
        // its position, reconstructed from depth, strays across them by f32 rounding
        // (reference::EDGE_TOLERANCE_CELLS).
        let tol = EDGE_TOLERANCE_CELLS / f32(params.grid.resolution);
        if all(uvw >= vec3<f32>(-tol)) && all(uvw <= vec3<f32>(1.0 + tol)) {
            // reference::cascade::weights and ring_weight.
            var own = 1.0;
            var ring = 0.0;
            if CASCADED {
                var rest = 1.0;
                for (var j = 0u; j < steer.index; j++) {
                    rest *= 1.0 - cascade_coverage(p, params.boxes[j], f32(params.grid.resolution), params.band);
                }
                own = rest;
                if steer.index + 1u < steer.count {
                    own *= cascade_coverage(p, params.boxes[steer.index], f32(params.grid.resolution), params.band);
                }
                ring = 1.0 - rest;
            }
            if steer.debug != 0u {
                radiance += own * params.palette.rgb;
            } else if !CASCADED || own > 0.0 || ring > 0.0 {
                let n = normalize(textureLoad(normal, id.xy, 0).xyz);
                let q = p + LOOKUP_OFFSET * params.grid.cell_size * n;
                var e = vec3<f32>(0.0);
                if !CASCADED {
                    e = damped(sh_r, sh_g, sh_b, sh_l, cube, q, p, n);
                } else {
                    if own > 0.0 {
                        e += own * damped(sh_r, sh_g, sh_b, sh_l, cube, q, p, n);
                    }
                    if ring > 0.0 {
                        e += ring * damped(ring_r, ring_g, ring_b, ring_l, ring_cube, q, p, n);
                    }
                }
                radiance += textureLoad(albedo, id.xy, 0).rgb * e * INV_PI;
            }
        }
    }
    textureStore(out_indirect, id.xy, vec4<f32>(radiance, 1.0));
}
